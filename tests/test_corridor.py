"""The L-shaped corridor (examples/scenarios/corridor_turn.toml): a 90° turn inside a 40 cm corner
square. RRTConnect alone finds no path there; the search's feasibility phase (the scenario's
planner with the length objective, to its first path) does, and the bottleneck search then
certifies the best z. Planned on the scenario's budget (60,000 work units, about 3 s here)."""

from __future__ import annotations

import math

import pytest

from planner import build_model, load_any_scenario, plan

from conftest import ROOT

SCENARIO = ROOT / "examples" / "scenarios" / "corridor_turn.toml"


@pytest.fixture(scope="module")
def corridor():
    sc = load_any_scenario(SCENARIO)
    return sc, build_model(sc)


@pytest.mark.parametrize("seed", [1, 3])
def test_the_corridor_is_solved_at_its_certified_bottleneck(corridor, seed):
    """The first RRTConnect run fails, the feasibility phase's RRT* finds the first path, and the
    plan reaches the model's largest z (the wide pusher's arcs, 1.3959: certified) in under 1 m,
    turning the corner once (the weave's wiggles aside) and keeping to the corridor."""
    sc, model = corridor
    result = plan(sc, model=model, seed=seed)
    data = result.to_dict()
    assert data["budget"] == 60000 and 60000 <= result.work <= 60000 + 100
    trials = data["bottleneck"]["thresholds_tried"]
    assert not trials[0]["found"] and trials[1]["found"]  # RRTConnect, then the feasibility phase's planner
    assert result.solved and result.min_z == pytest.approx(1.3959, abs=5e-5) and data["bottleneck"]["certified"]
    cost = data["cost"]
    assert 0.80 < cost["length_m"] < 1.0 and cost["turning_rad"] < 7.0 and cost["replacements"] <= 1
    assert data["final_pose_error"]["position_m"] <= 0.02 and data["final_pose_error"]["yaw_rad"] <= 0.05
    end = result.final_pose()
    assert end[2] == pytest.approx(math.pi / 2, abs=0.05)


def test_the_length_strategy_finds_a_plan_no_better_than_the_bottleneck(corridor):
    """What the issue found: `--strategy length` solved the corridor where the bottleneck search did
    not. Both solve it now, and the bottleneck plan's min z is at least the length plan's."""
    sc, model = corridor
    length = plan(sc, model=model, seed=1, strategy="length")
    assert length.solved and length.min_z >= 1.0331 and length.to_dict()["cost"]["length_m"] < 0.9
    assert plan(sc, model=model, seed=1).min_z >= length.min_z
