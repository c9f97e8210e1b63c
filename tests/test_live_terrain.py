"""The live model on terrain: the ramp scenario, the icy patch, and bad terrain in scenario files."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

from conftest import ROOT
from planner import load_scenario, plan
from planner.cli import main
from planner.models.live import LiveStabilityModel
from planner.models.push import PushModel
from planner.plugin.model import RunContext

SCENARIOS = ROOT / "examples" / "scenarios"
Z_FLAT, Z_FLAT_ARC, Z_UPHILL, Z_DOWNHILL = 1.0642566782, 0.9291984394, 1.5101030679, 0.0901028775
Z_OPEN, Z_ICE = 1.1672035498, 0.1652708698  # straight pushes off and on the ice


@pytest.fixture(scope="module")
def ramp():
    sc = load_scenario(SCENARIOS / "push_up_ramp.toml")
    return sc, LiveStabilityModel(sc)


def test_z_up_the_ramp_over_the_platform_and_down(ramp):
    """Straight pushes (yaw 0): 1.064 on the floor and the platform, 1.510 up the 10° ramp (the
    pusher presses harder), 0.090 down the 20° one; across the ramp's foot the cube rests on both."""
    sc, model = ramp
    assert model.pose_z(0.0, 0.0, 0.0, 0, "S") == pytest.approx(Z_FLAT, rel=1e-9)
    assert model.pose_z(0.9, 0.0, 0.0, 0, "S") == pytest.approx(Z_UPHILL, rel=1e-9)
    assert model.pose_z(1.5, 0.0, 0.0, 0, "S") == pytest.approx(Z_FLAT, rel=1e-9)
    assert model.pose_z(1.95, 0.0, 0.0, 0, "S") == pytest.approx(Z_DOWNHILL, rel=1e-9)
    assert set(model.rest(0.55, 0.0, 0.0).bodies) == {"table", "ramp up"}
    heights = [float(model.pose3(x, 0.0, 0.0).translation[2]) for x in (0.0, 0.9, 1.5, 1.95, 2.5)]
    assert heights == pytest.approx([0.1, 0.1 + 0.3 * math.tan(math.radians(10)) + 0.1 * (1 / math.cos(math.radians(10)) - 1),
                                     0.205796, 0.105796 - 0.15 * math.tan(math.radians(20)) + 0.1 / math.cos(math.radians(20)),
                                     0.1], abs=1e-6)
    # The straight route over the ramps: at its samples the least z is the way down's, but where the
    # support changes the poses are refined: pushed over the top of the ramp the cube tips forward
    # (no equilibrium), and over the far edge of the platform z falls to 0 (its COM over the ridge).
    bound = RunContext(threshold=0.0).bound(model.min_margin)
    over = model.motion((-0.073, 0.0, 0.0, 0), (2.5, 0.0, 0.0, 0), bound)
    sampled = PushModel.poses(model, over)[0]
    assert min(model.pose_z(x, y, yaw, 0, "S") for x, y, yaw in sampled.tolist()) == pytest.approx(Z_DOWNHILL, rel=1e-6)
    refined = model.poses(over)[0]
    zs = {round(x, 4): model.pose_z(x, y, yaw, 0, "S") for x, y, yaw in refined.tolist()}
    assert over.margin == -math.inf and zs[1.1996] == -math.inf and 0 < zs[1.7996] < 0.05
    # The rest turns there by the crease's 10° and 20°, the COM at its balance point on both sides:
    # a tip over the crease, not a step (LiveStabilityModel.tips); it is z that refuses the motion.
    assert model.motion_is_free(over)
    # Down the 20° ramp only a push straight down holds: turned by 0.2 rad the cube runs off.
    assert model.pose_z(1.95, 0.0, 0.2, 0, "S") == -math.inf


def test_a_step_up_is_not_a_push(ramp):
    """From the floor onto the platform's 10.6 cm side: the rest jumps, the motion is refused."""
    sc, model = ramp
    bound = RunContext(threshold=0.0).bound(model.min_margin)
    motion = model.motion((1.5, -0.55, math.pi / 2, 0), (1.5, -0.2, math.pi / 2, 0), bound)
    assert not model.motion_is_free(motion)


def _heights(data: dict) -> np.ndarray:
    return np.array([p[2] for s in data["segments"] for p in s["poses"]])


def test_the_ramp_plan_goes_around_by_the_bottleneck(ramp):
    """Around the platform the bottleneck is the flat arcs' 0.929; over it, the way down's 0.090:
    the plan goes around, on the floor all the way, and every written pose re-evaluated by a fresh
    model has at least its segment's z. On a budget (it was the scenario's 10 s): 300 units find
    the way around, 200 none."""
    sc, model = ramp
    result = plan(sc, model=model, seed=1, budget=1000)
    assert result.solved and result.min_z == pytest.approx(Z_FLAT_ARC, rel=1e-9)
    data = result.to_dict()
    assert _heights(data) == pytest.approx(0.1, abs=1e-9)  # never on the terrain
    assert not data["bottleneck"]["certified"]
    fresh = LiveStabilityModel(sc)
    for s in result.segments:
        for x, y, yaw in s.poses[:: max(1, len(s.poses) // 10)]:
            assert fresh.pose_z(float(x), float(y), float(yaw), s.placement, s.kind) >= s.z * (1 - 1e-9)


@pytest.mark.parametrize("name, expected, crosses, budget", [
    ("icy_patch.toml", None, False, 800),
    ("icy_patch_wall_to_wall.toml", Z_ICE, True, 100),
])
def test_the_icy_patch_is_avoided_where_a_route_exists(name, expected, crosses, budget):
    """Straight on the ice z is 0.165 (off it 1.167): the plan goes around the patch when the
    table leaves room (no pose with its whole face on the ice: min z far above the ice's; it may
    clip a corner, where the support is cut and z is not lower), and crosses it when it spans
    the table. On a budget (it was the scenario's 10 s; under load, a timed run planned straight
    over the ice): icy_patch goes around from 200 units (on 100 it crosses, its first path);
    wall to wall, the crossing is the first path, found in 30."""
    sc = load_scenario(SCENARIOS / name)
    model = LiveStabilityModel(sc)
    assert model.pose_z(0.8, 0.0, 0.0, 0, "S") == pytest.approx(Z_ICE, rel=1e-5)
    assert model.pose_z(0.2, 0.0, 0.0, 0, "S") == pytest.approx(Z_OPEN, rel=1e-9)
    result = plan(sc, model=model, seed=1, budget=budget)
    assert result.solved
    on_ice = np.concatenate([s.pose_z for s in result.segments]) <= Z_ICE * (1 + 1e-6)  # the whole face on ice
    assert on_ice.any() == crosses
    if expected is None:
        assert result.min_z > 2 * Z_ICE
    else:
        assert result.min_z == pytest.approx(expected, rel=1e-5)
    data = result.to_dict()
    assert all(len(s["pose_z"]) == len(s["poses"]) for s in data["segments"])  # z at every written pose


def _write(tmp_path, doc: dict) -> str:
    path = tmp_path / "bad.json"  # scenario files may be JSON
    path.write_text(json.dumps(doc))
    return str(path)


def _doc(name: str) -> dict:
    return tomllib.loads((SCENARIOS / name).read_text())


def _hang(doc):
    doc["start"].update(x=1.5, y=0.36)  # the cube's COM 1 cm beyond the platform's side: it tips off


def _overlap(doc):
    doc["environment"]["obstacles"][1]["pose"]["position"][0] = 1.45  # the platform into the ramp up


def _outside(doc):
    doc["environment"]["table"]["patches"][0]["polygon"][1][0] = 3.0


def _concave(doc):
    doc["environment"]["table"]["patches"][0]["polygon"].insert(2, [0.8, 0.0])


def _table(doc):
    doc["planning"]["stability"] = "table"


@pytest.mark.parametrize("scenario, mutate, field, words", [
    ("push_up_ramp.toml", _hang, "start", "no stable rest"),
    ("push_up_ramp.toml", _overlap, "environment.obstacles[1]", "do not overlap"),
    ("icy_patch.toml", _outside, "environment.table.patches[0].polygon", "inside the planning bounds"),
    ("icy_patch.toml", _concave, "environment.table.patches[0].polygon", "non-convex"),
    ("icy_patch.toml", _table, "environment.table.patches", 'stability = "live"'),
])
def test_bad_terrain_is_one_line_exit_2_and_nothing_written(tmp_path, capsys, scenario, mutate, field, words):
    doc = _doc(scenario)
    mutate(doc)
    path = _write(tmp_path, doc)
    out = tmp_path / "plan.json"
    assert main(["plan", path, "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"graspless: error: {path}: {field}") and words in err, err
    assert not out.exists()


def test_live_and_table_agree_on_a_flat_table_for_the_same_seed():
    """paper_push on its flat table: live z equals the table's, and the search is the same, so the
    plans are the same path (the lifted direct motion, found before any planner runs)."""
    sc = load_scenario(SCENARIOS / "paper_push.toml")
    table = plan(sc, seed=3, budget=2000)
    live = plan(dataclasses.replace(sc, stability="live"), seed=3, budget=2000)
    assert table.solved and live.solved
    assert live.min_z == pytest.approx(table.min_z, rel=1e-12)
    assert [s.kind for s in live.segments] == [s.kind for s in table.segments]
    assert np.vstack([s.poses for s in live.segments]) == pytest.approx(np.vstack([s.poses for s in table.segments]),
                                                                        abs=1e-12)
    json.dumps(live.to_dict())
