"""The plan search: levels, the lexicographic cost, the bottleneck search and the motion cost."""

from __future__ import annotations

import dataclasses
import math
import time
import types

import numpy as np
import pinocchio as pin
import pytest
from ompl import base as ob

from planner import build_model, load_any_scenario, load_scenario, plan
from planner.plugin.cost import MotionCost, ObjectiveSettings, objective_settings
from planner.models.modes import ModeModel
from planner.scenarios.modes import load_mode_scenario
from planner.plugin.model import RunContext
from planner.plugin.objective import LexicographicObjective
from planner.geometry import dubins
from planner.models.push import LEVEL_RTOL, PushModel, distinct_levels
from planner.models.weave import WEAVE_ANGLE
from stability.errors import GrasplessError

from conftest import ROOT

SCENARIOS = ROOT / "examples" / "scenarios"
#: The plans' search budgets [work units], not seconds (a timed plan depends on the machine's
#: load). paper_push and flip_then_push reach their certified plans in ~200 units (their direct
#: motion, lifted, before any planner runs), narrow_gap's slit in ~500.
BUDGET = 2000


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario(SCENARIOS / "paper_push.toml")
    return sc, PushModel(sc)


@pytest.fixture(scope="module")
def flip():
    ms = load_mode_scenario(SCENARIOS / "flip_then_push.toml")
    return ms, ModeModel(ms)


def with_objective(sc, **changes):
    return dataclasses.replace(sc, objective=dataclasses.replace(sc.objective, **changes))


# --- levels and costs ---------------------------------------------------------------------------------

def test_levels_merge_rounding_twins_to_the_smaller_and_drop_unreachable_rests():
    z = 0.3462428151737415
    levels = distinct_levels([0.2642, z, z * (1 + 0.5 * LEVEL_RTOL), math.inf, 0.05], [1.32, 0.2], 0.1)
    assert levels == [0.2, 0.2642, z]  # 0.05 < min_margin, rest 1.32 above every motion, inf left out


def test_paper_push_levels_are_the_straight_push_and_the_arcs(paper):
    """The arcs measured by the union (the default): 0.4573; by the admissibility rule they were 0.3462."""
    _, model = paper
    assert model.levels() == pytest.approx([0.2642, 0.4573], abs=1e-4)


def test_motion_cost_adds_up_and_prices_each_term():
    s = ObjectiveSettings(rotation_weight=2.0, replacement_cost=3.0, tumble_cost=5.0, pivot_phase_cost=0.5)
    c = MotionCost(1.0, 0.5, 1) + MotionCost(2.0, 0.0, 0, 2, 3)
    assert c == MotionCost(3.0, 0.5, 1, 2, 3)
    assert s.total(c) == pytest.approx(3.0 + 2.0 * 0.5 + 3.0 + 2 * 5.0 + 3 * 0.5)
    assert s.floor(0.4, 0.1) == pytest.approx(0.4 * (1 - 1e-6))
    assert ObjectiveSettings(z_tolerance=0.25).floor(0.3462, 0.1) == pytest.approx(0.3462 * 0.75)
    assert ObjectiveSettings(z_tolerance=0.9).floor(0.3462, 0.1) == 0.1  # never below min_margin


def test_objective_defaults_scale_with_the_object():
    s = objective_settings({}, 0.5)
    assert (s.strategy, s.z_tolerance, s.rotation_weight, s.replacement_cost) == ("bottleneck", 1e-6, 0.5, 1.0)


@pytest.mark.parametrize("table, field, text", [
    ({"strategy": "fastest"}, "objective.strategy", "'bottleneck'"),
    ({"z_tolerance": 1.0}, "objective.z_tolerance", "[0, 1)"),
    ({"z_tolerance": -0.1}, "objective.z_tolerance", ">= 0"),
    ({"rotation_weight": float("nan")}, "objective.rotation_weight", "nan"),
    ({"tumble_cost": -1}, "objective.tumble_cost", ">= 0"),
    ({"turning": 1}, "objective.turning", "nknown"),
])
def test_bad_objective_tables_name_the_field(table, field, text):
    data = load_document_dict(SCENARIOS / "paper_push.toml")
    data["objective"] = table
    with pytest.raises(GrasplessError) as info:
        load_scenario(data, name="paper_push.toml")
    assert info.value.field == field and text in str(info.value)


def load_document_dict(path):
    import tomllib

    return tomllib.loads(path.read_text())


class _Levels:
    """A stand-in margin model for the lexicographic cost."""

    def levels(self):
        return [0.2, 0.26, 0.3, 0.35]

    def margin_ok(self, z, run):
        return z >= 0.1


def test_lexicographic_cost_orders_by_z_class_then_cost():
    si = ob.SpaceInformation(ob.RealVectorStateSpace(1))
    lex = LexicographicObjective(si, _Levels(), ObjectiveSettings(z_tolerance=0.25))
    assert lex.tops == [0.35, 0.26]  # 0.3 is within 25 % of 0.35; 0.26 starts a class holding 0.2
    a = lex.rank(0.35) * lex.SCALE + 50.0  # best class, long
    b = lex.rank(0.3) * lex.SCALE + 10.0  # best class, shorter
    c = lex.rank(0.2) * lex.SCALE + 1.0  # lower class, shortest
    assert lex.isCostBetterThan(ob.Cost(b), ob.Cost(a)) and lex.isCostBetterThan(ob.Cost(a), ob.Cost(c))
    both = lex.combineCosts(ob.Cost(a), ob.Cost(c)).value()
    assert lex.split(both) == (0.26, pytest.approx(51.0))  # the worse class, the costs summed
    assert lex.combineCosts(lex.identityCost(), ob.Cost(b)).value() == b
    assert math.isinf(lex.rank(0.05))


# --- plans ------------------------------------------------------------------------------------------

def test_paper_push_with_a_wide_tolerance_pushes_straight(paper):
    """z_tolerance = 0.45: the straight push (z 0.2642) is within 45 % of the arcs' 0.4573."""
    sc, model = paper
    result = plan(with_objective(sc, z_tolerance=0.45), model=model, budget=BUDGET, seed=1)
    assert result.solved
    assert [s.kind for s in result.segments] == ["S"]
    assert result.segments[0].length == pytest.approx(10.0, abs=1e-9)
    assert result.min_z == pytest.approx(0.26416, abs=1e-4)
    data = result.to_dict()
    assert data["bottleneck"]["floor"] == pytest.approx(data["bottleneck"]["z"] * 0.55)
    assert data["cost"] == {"length_m": pytest.approx(10.0), "turning_rad": 0.0, "replacements": 0, "tumbles": 0,
                            "pivot_phases": 0, "total": pytest.approx(10.0)}


def test_paper_push_bottleneck_is_certified_at_the_arcs(paper):
    sc, model = paper
    result = plan(sc, model=model, budget=BUDGET, seed=1)
    data = result.to_dict()
    b = data["bottleneck"]
    assert result.solved and b["certified"] and b["z"] == pytest.approx(0.457269, abs=1e-6)
    assert result.min_z == pytest.approx(0.457269, abs=1e-6)
    assert {s.kind for s in result.segments} <= {"L", "R"}  # the straight push is below the bottleneck
    tried = b["thresholds_tried"]
    assert tried[0]["found"] and tried[-1]["found"] and tried[-1]["threshold"] == pytest.approx(b["z"])
    # the cost terms are those of the written segments
    assert data["cost"]["length_m"] == pytest.approx(sum(s["length_m"] for s in data["segments"]), abs=1e-6)
    assert data["cost"]["total"] == pytest.approx(data["cost"]["length_m"]
                                                  + sc.objective.rotation_weight * data["cost"]["turning_rad"])
    assert not hasattr(model, "threshold")  # the search writes nothing into the model:
    assert result.search.run.threshold == result.search.floor  # its run context holds the floor


def test_a_weave_replaces_the_straight_push_by_arcs_of_the_model(paper):
    """The 10 m straight (z 0.2642) lifted to the arcs' z 0.4573: every motion one arc between
    two states, the last state the straight's end, at most 2 % longer, turning length / ρ."""
    sc, model = paper
    run = RunContext(threshold=model.levels()[-1])
    a, b = (0.0, 0.0, math.pi, 0), (-10.0, 0.0, math.pi, 0)
    assert not model.check(a, b, run)[0]
    states = model.lift([a, b], run)
    checked = [model.check(u, v, run) for u, v in zip(states, states[1:])]
    words = [dubins.shortest_path(u[:3], v[:3], model.radius) for u, v in zip(states, states[1:])]
    assert states[0] == a and states[-1] == b
    assert len(states) % 2 == 0  # an even number of chords: the two half arcs' swings cancel
    assert all(len(w) == 1 and w[0].kind in "LR" for w in words)
    assert all(valid and z == pytest.approx(0.457269, abs=1e-6) for valid, z, _ in checked)
    length = sum(t.length for _, _, t in checked)
    assert 10.0 < length <= 10.0 * WEAVE_ANGLE / math.sin(WEAVE_ANGLE) + 1e-9
    assert sum(t.turning for _, _, t in checked) == pytest.approx(length / model.radius, rel=1e-12)
    swing = model.radius * (1 - math.cos(WEAVE_ANGLE))
    assert max(abs(s[1]) for s in states) <= swing + 1e-12
    # the last chord ends on the straight's end (the state before b is one arc from it)
    end = dubins.advance(np.array(states[-2][:3]), words[-1][0].kind, words[-1][0].length, model.radius)
    assert end == pytest.approx([-10.0, 0.0, math.pi], abs=1e-9)


def test_lift_level_is_the_straight_below_the_arcs(paper):
    _, model = paper
    z_straight, z_arc = model.levels()
    assert model.lift_level(z_arc) == pytest.approx(z_straight)
    assert model.lift_level(z_straight) is None  # nothing below it to lift
    assert model.lift_level(z_arc * 1.01) is None  # arcs too weak
    run = RunContext(threshold=z_arc * 1.01)
    assert model.lift([(0.0, 0.0, math.pi, 0), (-10.0, 0.0, math.pi, 0)], run) is None


def test_paper_push_bottleneck_plan_weaves_along_the_straight(paper):
    """At the certified bottleneck (arcs only) the plan is the weave of the direct push: 10.2 m,
    not the 19 to 52 m of planners chaining random arcs."""
    sc, model = paper
    result = plan(sc, model=model, budget=BUDGET, seed=2)
    assert result.solved and result.search.certified
    assert result.min_z == pytest.approx(0.457269, abs=1e-6)
    assert 10.0 < result.terms.length <= 10.0 * WEAVE_ANGLE / math.sin(WEAVE_ANGLE) + 1e-6
    assert result.terms.turning == pytest.approx(result.terms.length / model.radius, rel=1e-9)


def test_length_strategy_ignores_the_bottleneck(paper):
    sc, model = paper
    result = plan(sc, model=model, budget=BUDGET, seed=1, strategy="length")
    assert [s.kind for s in result.segments] == ["S"] and result.min_z == pytest.approx(0.26416, abs=1e-4)
    with pytest.raises(GrasplessError, match="'bottleneck'"):
        plan(sc, model=model, budget=BUDGET, strategy="quick")


def test_flip_then_push_tumbles_once_then_pushes_straight(flip):
    ms, model = flip
    result = plan(ms, model=model, budget=BUDGET, seed=1)
    data = result.to_dict()
    assert result.solved and result.modes() == ["tumble", "push"]
    assert result.min_z == pytest.approx(0.98792, abs=1e-4) and data["bottleneck"]["certified"]
    assert data["cost"]["tumbles"] == 1 and data["cost"]["length_m"] == pytest.approx(0.72, abs=1e-6)
    assert data["final_pose_error"]["position_m"] <= ms.base.position_tolerance
    assert data["final_pose_error"]["yaw_rad"] <= ms.base.yaw_tolerance


def test_tumble_poses_move_no_point_more_than_the_collision_step(flip):
    ms, model = flip
    result = plan(ms, model=model, budget=BUDGET, seed=1)
    tumble = next(s for s in result.to_dict()["segments"] if s["mode"] == "tumble")
    assert len(tumble["poses"]) == len(tumble["angles_rad"]) > len(tumble["z_profile"]["angles_rad"])
    corners = ms.base.object.shape.vertices
    worst = 0.0
    for a, b in zip(tumble["poses"], tumble["poses"][1:]):
        pa, pb = (pin.XYZQUATToSE3(np.array(p)) for p in (a, b))
        worst = max(worst, float(np.linalg.norm((corners @ np.asarray(pa.rotation).T + pa.translation)
                                                - (corners @ np.asarray(pb.rotation).T + pb.translation), axis=1).max()))
    assert 0.5 * ms.base.collision_step < worst <= ms.base.collision_step * (1 + 1e-9)


@pytest.mark.parametrize("scenario", ["paper_push.toml", "flip_then_push.toml"])
def test_cli_refuses_a_bad_objective_in_one_line(tmp_path, capsys, scenario):
    from planner.cli import main

    source = SCENARIOS / scenario
    bad = tmp_path / scenario
    bad.write_text(source.read_text().replace("[measure]", "[objective]\nz_tolerance = 2\n\n[measure]"))
    out = tmp_path / "plan.json"
    for argv, prefix in (([bad], f"{bad}: objective.z_tolerance: "), ([source, "--strategy", "quickest"], "--strategy: ")):
        assert main(["plan", *map(str, argv), "-o", str(out)]) == 2
        stdout, err = capsys.readouterr()
        assert stdout == "" and err.count("\n") == 1 and "Traceback" not in err
        assert err.startswith(f"graspless: error: {prefix}Expected"), err
        assert not out.exists()


@pytest.fixture(scope="module")
def gap():
    sc = load_scenario(SCENARIOS / "narrow_gap.toml")
    return sc, PushModel(sc)


def test_narrow_gap_takes_the_stable_detour_at_a_small_tolerance(gap):
    """z_tolerance = 0.05: the side-on placements (arcs 1.2833) cannot pass the slit, and the
    end-on one (0.8814) is below the floor: the plan goes round the wall. 20000 units (it was
    6 s): by 10000 the search has its 1.2833 (at 5000 it still has only the slit's 0.8814); the
    route round is 6.2 m on this budget, 3.1 m on 40000."""
    sc, model = gap
    result = plan(sc, model=model, budget=20000, seed=1)
    assert result.min_z == pytest.approx(1.28333, abs=1e-4)
    assert {s.placement for s in result.segments} <= {1, 2}  # side-on only
    assert result.terms.length > 3.0  # round an end of the wall (the slit route is 1.2 m)


def test_narrow_gap_pushes_through_the_slit_at_a_large_tolerance(gap):
    sc, model = gap
    result = plan(with_objective(sc, z_tolerance=0.5), model=model, budget=BUDGET, seed=1)
    assert [(s.kind, s.placement) for s in result.segments] == [("S", 0)]
    assert result.segments[0].length == pytest.approx(1.2, abs=1e-9)
    assert result.min_z == pytest.approx(0.88139, abs=1e-4)


def test_a_found_plan_is_kept_when_the_raised_floor_has_none_free_at_the_written_poses():
    """A loaded CI machine found a push_around_wall path at 1.03, raised the floor to 1.32 on a
    path that grazed the wall between two checks, and wrote no plan: now the search keeps the
    best path that is free at the written poses and lowers its bottleneck to that path's."""
    from types import SimpleNamespace

    from planner.plugin.search import SearchResult, _keep_cheapest

    low, high = [(0.0, 0.0, 0.0, 0)], [(1.0, 0.0, 0.0, 0)]
    model = SimpleNamespace(min_margin=0.05, exact_levels=True, written_free=lambda states, run: states is low)
    runner = SimpleNamespace(model=model, run_context=RunContext(threshold=1.32), threshold=1.32)
    settings = ObjectiveSettings(z_tolerance=1e-6)
    found = [(1.0332, 3.0, low, MotionCost(3.0)), (1.3222, 2.0, high, MotionCost(2.0))]
    out = SearchResult("bottleneck", levels=[1.0332, 1.3222, 1.3959], bottleneck=1.3222, floor=1.3222)
    _keep_cheapest(runner, out, found, settings)
    assert out.states is low and out.min_z == 1.0332
    assert out.bottleneck == 1.0332 and not out.certified
    assert out.floor == pytest.approx(1.0332 * (1 - 1e-6)) and runner.threshold == out.floor
    # with the free path at the floor, it is the cheapest there that is kept, bottleneck unchanged
    model.written_free = lambda states, run: True
    out = SearchResult("bottleneck", levels=[1.0332, 1.3222, 1.3959], bottleneck=1.3222, floor=1.3222)
    _keep_cheapest(runner, out, found, settings)
    assert out.states is high and out.bottleneck == 1.3222


def test_a_budget_of_work_units_caps_the_search(paper):
    """``budget``: the validator refuses every motion once the run has spent it and the search
    stops (a 60 s limit is not waited for). What finishes the paths already found (their checks and
    simplification) may pass it by a few dozen units. With 40 units the paper's push still reaches
    its best bottleneck, 0.4573: the direct motion lifted to a weave of arcs needs no planner."""
    sc, model = paper
    result = plan(sc, model=model, time_limit=60.0, seed=1, budget=40)
    run = result.search.run
    assert run.budget == 40 and run.work == result.work and 40 <= result.work <= 40 + 100
    assert result.motion_checks <= run.checks and result.planning_time_s < 10.0
    assert result.solved and result.min_z == pytest.approx(0.4573, abs=5e-5)
    assert result.to_dict()["budget"] == 40 and result.to_dict()["work"] == result.work
    assert RunContext(budget=3, checks=3).refuses() and not RunContext(budget=3, checks=2).refuses()
    assert RunContext(budget=5, checks=2, costs=2, polls=1).refuses()  # every kind of work counts


TIMING = {"planning_time_s", "first_solution_s", "time_s", "motion_evaluations"}


def _untimed(data):
    """A plan file without its timing fields (and the model's cache statistics)."""
    if isinstance(data, dict):
        return {k: _untimed(v) for k, v in data.items() if k not in TIMING}
    if isinstance(data, list):
        return [_untimed(v) for v in data]
    return data


@pytest.mark.parametrize("name, budget", [("push_around_wall", 6000), ("push_along_wall", 600)])
def test_a_budget_gives_the_same_plan_under_any_load(name, budget, monkeypatch):
    """With a budget and a seed the plan file is the same, timing fields aside, when the machine is
    so loaded that every clock reading is 1,000 times later (a timed search would stop at once):
    the search's allowances are counted in work units, not seconds. Table (push_around_wall) and
    live (push_along_wall) models; the model is reused (its z caches only save time). A fresh
    process gives the same file too (compared by hand: ``graspless plan --budget`` twice)."""
    from planner.plans import plan as plans
    from planner.plugin import model as run_module
    from planner.plugin import search as search_module

    sc = load_any_scenario(SCENARIOS / f"{name}.toml")
    model = build_model(sc)
    quiet = plan(sc, model=model, seed=4, budget=budget)
    assert quiet.solved and quiet.budget == budget
    real = time.perf_counter
    loaded = types.SimpleNamespace(perf_counter=lambda: 1000.0 * real())
    for module in (search_module, run_module, plans):
        monkeypatch.setattr(module, "time", loaded)
    busy = plan(sc, model=model, seed=4, budget=budget)
    assert busy.planning_time_s > 5 * quiet.planning_time_s  # the clock ran 1,000 times faster (the caches are warm)
    assert _untimed(busy.to_dict()) == _untimed(quiet.to_dict())
    timed = plan(sc, model=model, seed=4, time_limit=quiet.planning_time_s)  # the same search, timed, stops at once
    assert timed.work < quiet.work


def test_the_models_own_their_space_endpoints_and_samples(paper, flip):
    """The protocol of docs/planning.md on the push and the mode model: the space's discrete range,
    the endpoints' candidates (one per placement or hold of the face), and ``sample`` at the
    model's resolution from the first state's pose to the last's."""
    sc, model = paper
    space = model.space()
    ends = model.endpoints()
    assert space.getSubspace(1).getStateCount() == max(len(sc.placements), 2)
    assert len(ends.starts) == len(ends.goals) == len(sc.placements)
    assert ends.threshold == min(sc.position_tolerance, model.radius * sc.yaw_tolerance)
    a, b = (0.0, 0.0, math.pi, 0), (-1.0, 0.2, math.pi, 0)
    poses = model.sample(a, b)
    com = np.array([p.translation for p in poses])
    assert com[0] == pytest.approx([0.0, 0.0, sc.rest_height])
    assert com[-1] == pytest.approx([-1.0, 0.2, sc.rest_height])
    assert np.linalg.norm(np.diff(com, axis=0), axis=1).max() <= model.resolution * (1 + 1e-9)
    ms, modes = flip
    ends = modes.endpoints()
    holds = [h for h in modes.holds if modes.faces[h.face].face.index == ms.start_face.index]
    assert len(ends.starts) == len(holds)
    assert modes.space().getSubspace(1).getStateCount() == max(len(modes.holds), 2)
    result = plan(ms, model=modes, time_limit=30.0, seed=1, budget=2000)
    states = result.search.states
    parts = modes.segments(states, result.search.run)
    assert [p.kind for p in parts] == [p.kind for p in result.parts] and "tumble" in result.modes()
    poses = [p for a, b in zip(states, states[1:]) for p in modes.sample(a, b, result.search.run)]
    # the first pose is the tumble's first, tilted by FACE_CLEARANCE (1e-3 rad) about its edge
    assert poses[0].translation[:2] == pytest.approx(np.array(states[0][:2]), abs=1e-3 * ms.base.object.shape.size)
    assert poses[-1].translation[:2] == pytest.approx(np.array(states[-1][:2]), abs=1e-9)
