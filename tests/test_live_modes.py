"""Mode planning with live stability: pushes and tumbles on terrain, pivots on the flat table (patches, obstacles)."""

from __future__ import annotations

import dataclasses
import json
import math
import tomllib

import numpy as np
import pytest

import robots
from conftest import ROOT
from planner import load_mode_scenario
from planner.cli import main
from planner.models.live import LiveStabilityModel
from planner.models.modes import ModeModel
from planner.models.pivot import pivot_models
from planner.plans.plan import plan

SCENARIOS = ROOT / "examples" / "scenarios"
Z_FLOOR, Z_UPHILL = 0.7366131658, 1.1982122676  # the box lying flat, pushed straight on the floor / up the ramp
PLATFORM = 0.105796  # [m] the platform's height
RAMP = math.atan2(PLATFORM, 0.6)  # [rad] the ramp's slope: 10° to 1e-6


def _doc(name: str) -> dict:
    return tomllib.loads((SCENARIOS / name).read_text())


@pytest.fixture(scope="module")
def ramp():
    ms = load_mode_scenario(SCENARIOS / "stand_up_the_ramp.toml")
    return ms, ModeModel(ms)


def test_the_box_is_tumbled_on_the_floor_and_pushed_live_up_the_ramp(ramp):
    """Standing on its end at the start, lying flat on the platform at the goal: the plan tumbles it
    on the open floor (z inf: two position-controlled points and the floor) and pushes it straight up
    the ramp, z at every written pose from the live model (higher uphill), the bottleneck the floor's
    straight push. A fresh model gives the same z at every written pose. On a budget (1,000 units)."""
    ms, _ = ramp
    result = plan(ms, seed=1, budget=1000)  # counted: the same plan under any load
    assert result.solved and result.modes() == ["tumble", "push"]
    assert result.min_z == pytest.approx(Z_FLOOR, rel=1e-6)
    assert result.terms.turning == pytest.approx(0.0, abs=1e-9) and result.terms.replacements == 0
    model = result.model
    tumble, push = (p for p in result.parts if p.kind != "rest")
    assert model.on_open_ground(model.part_poses(tumble))
    doc = result.to_dict()
    segment = next(s for s in doc["segments"] if s["mode"] == "push")
    heights = [p[2] for p in segment["poses"]]
    assert heights[0] == pytest.approx(0.04, abs=1e-9) and heights[-1] == pytest.approx(PLATFORM + 0.04, abs=1e-6)
    assert max(heights) < PLATFORM + 0.04 / math.cos(RAMP)  # the COM 4 cm above the ramp, tilted
    pitch = max(2 * math.asin(min(1.0, math.hypot(p[3], p[4]))) for p in segment["poses"])  # tilt of the written poses
    assert pitch == pytest.approx(RAMP, abs=1e-9)  # on the ramp the box lies tilted with it
    assert min(segment["pose_z"]) == pytest.approx(Z_FLOOR, rel=1e-6)
    assert max(segment["pose_z"]) == pytest.approx(Z_UPHILL, rel=1e-6)
    pm = model.faces[push.face].push
    fresh = LiveStabilityModel(pm.scenario)
    written = pm.poses(push.push, pm.written_step)
    again = np.concatenate(fresh.pose_margins(push.push, written))
    assert again == pytest.approx(np.array(segment["pose_z"], dtype=float), rel=1e-12)
    assert again.min() >= segment["z"] * (1 - 1e-12)


def test_a_tumble_on_the_ramp_is_live_and_rests_there_are_live(ramp):
    """The tumble's table is used on open floor only: on the ramp the tumble is evaluated live (from
    the box's settled, tilted pose; it lands lying on the ramp, tilted with it; z inf there too: two
    position-controlled points and the ramp; tests/test_terrain_modes.py checks live values). A rest
    on the ramp is evaluated where the box settles (tilted), not taken from the face's table."""
    ms, model = ramp
    stand, flat = (model.face_of[f.index] for f in (ms.start_face, ms.goal_face))
    t, choice = next((t, c) for t, c in model.faces[stand].tumbles if model.face_of[t.target] == flat)
    on_floor = model._tumble_at(np.zeros(3), stand, flat, t, choice)
    on_ramp = model._tumble_at(np.array([0.8, 0.0, 0.0]), stand, flat, t, choice)
    assert on_floor[1].z == choice.profile.min_z and on_floor[1].live is None
    assert on_ramp[1].live is not None and on_ramp[1].z == on_ramp[1].live.profile.min_z == math.inf
    landed = np.asarray(model.frame_pose(flat, on_ramp[1].end).rotation)
    assert math.acos(landed[2, 2]) == pytest.approx(RAMP, abs=1e-9)
    fm = model.faces[flat]
    assert model.rest_z(flat, (0.0, 0.0, 0.0)) == fm.z_rest
    scene = model.faces[flat].push.scenario.scene
    z_ramp = model.rest_z(flat, (0.8, 0.0, 0.0))
    assert z_ramp == pytest.approx(scene.rest(0.8, 0.0, 0.0).z, rel=1e-12)
    assert abs(z_ramp - fm.z_rest) > 1e-3
    tilt = np.asarray(model.frame_pose(flat, (0.8, 0.0, 0.0)).rotation)
    assert math.acos(tilt[2, 2]) == pytest.approx(RAMP, abs=1e-9)
    assert model.exact_levels is False and model.levels()[0] == pytest.approx(ms.base.min_margin)


def test_a_pivot_keeps_its_table_on_open_ground_and_is_live_near_a_patch():
    """pivot_walk with live stability and a slippery mat (μ 0.3) under the start: the phase tables
    are still the table's own (built on the table alone), a pivot walk away from the mat has the
    table's z (no phase live), one that starts on it is evaluated live where the mat is within
    reach (its first tilt entirely on the mat: the z of the same edge's tables on a table of μ
    0.3), the others keep the table's z; the rest on the mat is the whole scene's (lower)."""
    doc = _doc("pivot_walk.toml")
    table = ModeModel(load_mode_scenario(doc))
    doc["planning"]["stability"] = "live"
    doc["environment"]["table"]["patches"] = [
        {"name": "mat", "friction": 0.3, "polygon": [[-0.1, -0.1], [0.1, -0.1], [0.1, 0.1], [-0.1, 0.1]]}]
    ms = load_mode_scenario(doc)
    model = ModeModel(ms)
    hold = next(h for h in model.holds if h.mode == "pivot")
    pm = model.faces[hold.face].pivots[hold.index]
    live_profiles = pm.profiles
    table_profiles = table.faces[hold.face].pivots[hold.index].profiles
    assert live_profiles.keys() == table_profiles.keys()
    for key, z in live_profiles.items():
        assert np.asarray(z) == pytest.approx(np.asarray(table_profiles[key]), rel=1e-12)
    away = model.continuous(hold, np.array([0.3, 0.0, 0.0]), np.array([0.5, 0.0, 0.0]), 0.0)
    on_mat = model.continuous(hold, np.zeros(3), np.array([0.3, 0.0, 0.0]), 0.0)
    assert away.z == away.pivot.margin > 0 and away.live_phases is None
    assert on_mat.pivot.margin > 0 and on_mat.live_phases is not None and 0 < on_mat.z < math.inf
    first = on_mat.live_phases[0]
    assert first is not None and first.key == "tilt_up"
    slippery = robots.Environment(robots.Table(0.3, 0.0), (), ms.base.environment.gravity)
    scene = dataclasses.replace(model.faces[hold.face].scene, environment=slippery)
    mu03 = next(m for m in pivot_models(scene, 0.0, ms.pivot_fingers, ms.pivot_tilt, ms.pivot_max_turn,
                                        ms.pivot_samples) if m.edge.name == pm.edge.name)
    assert first.margin() == pytest.approx(mu03.phase_margin("tilt_up"), rel=1e-9)
    assert abs(first.margin() - pm.phase_margin("tilt_up")) > 1e-3
    margins = [pm.phase_margin(p.kind, p.angle) if lp is None else lp.margin(p.angle)
               for p, lp in zip(on_mat.pivot.phases, on_mat.live_phases)]
    assert on_mat.z == min(margins)
    assert any(lp is None for lp in on_mat.live_phases)  # the walk's end is off the mat's reach
    z_table = model.faces[hold.face].z_rest
    assert model.rest_z(hold.face, (0.5, 0.0, 0.0)) == z_table
    assert 0 < model.rest_z(hold.face, (0.0, 0.0, 0.0)) < z_table - 0.1  # on the mat: less friction to resist with


def test_a_live_mode_goal_without_a_stable_rest_is_one_line_exit_2(tmp_path, capsys):
    """The goal's rest is checked on the goal's face: lying flat with its COM 3 cm beyond the
    platform's far edge, the box tips off it."""
    doc = _doc("stand_up_the_ramp.toml")
    doc["goal"]["x"] = 1.63
    doc["planning"]["bounds"]["x"] = [-0.3, 1.8]
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(doc))
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "-o", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and err.startswith(f"graspless: error: {path}: goal") and "no stable rest" in err, err
    assert not out.exists()

