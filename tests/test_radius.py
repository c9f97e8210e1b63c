"""The stability radius r* (stability.radius): checked against independent formulations."""

import dataclasses
import itertools
import json
import math
from pathlib import Path

import numpy as np
import pytest

import stability
from stability import GrasplessError, PointContact, Problem, SurfaceContact
from stability.directions import sqrt_psd

PAPER = Path(__file__).resolve().parent.parent / "examples" / "paper"
G = 9.8
BOTTOM = [[-1, -1, -0.5], [1, -1, -0.5], [1, 1, -0.5], [-1, 1, -0.5]]

#: r* of the Section 6 examples (certified to 1e-9 by the facets; the cells bracket them below).
SECTION6 = {
    "stationary": 1.8588458125,
    "one_point_push": 0.0,
    "two_point_push": 0.3840922828,
    "rotation_vertices": 1.0410797918,
    "rotation_cor_vertices": 1.0410797918,
    "rotation_cor_vertices_boundary": 1.1558488705,
}


def tripod(mu: float = 0.4, edges: int = 4, com=(0.1, -0.05)) -> Problem:
    """A body on three support points with independent normal wrenches: one piece."""
    feet = [PointContact("environment", [x - com[0], y - com[1], -0.5], [0, 0, 1], mu, edges)
            for x, y in [(-1, -1), (1, -0.8), (0.2, 1)]]
    return Problem.from_inertia(2.0, np.diag([0.3, 0.4, 0.5]), [0, 0, -2 * G, 0, 0, 0], contacts=feet)


def facet_distance_by_subsets(problem: Problem) -> float:
    """r* of a one-piece problem another way: every hyperplane through 5 of the generators that
    leaves them all on one side is a facet of the cone (no Qhull); r* is the nearest facet."""
    points = problem.contact_points()
    w_inv = np.linalg.inv(sqrt_psd(problem.mass_matrix))
    gens = w_inv @ np.hstack([p.wrench_edges for p in points])
    apex = w_inv @ problem.known_wrench
    best = math.inf
    for subset in itertools.combinations(range(gens.shape[1]), 5):
        _, s, vt = np.linalg.svd(gens[:, subset].T)
        if s[-1] < 1e-9:
            continue  # the five do not span a hyperplane
        n = vt[-1]
        side = n @ gens
        if np.all(side <= 1e-9):
            pass
        elif np.all(side >= -1e-9):
            n = -n
        else:
            continue
        best = min(best, float(n @ apex))  # T = apex + cone: n · x <= n · apex
    return best


def test_one_piece_matches_the_nearest_facet():
    problem = tripod()
    result = stability.radius(problem, tol=1e-12)
    assert result.pieces == 1 and result.formulation == "facets" and result.certified
    expected = facet_distance_by_subsets(problem)
    assert result.lo == pytest.approx(expected, abs=1e-9)
    assert result.hi == pytest.approx(expected, abs=1e-9)


def test_one_piece_cells_agree_with_the_facets():
    problem = tripod()
    cells = stability.radius(problem, tol=1e-6, formulation="cells", time_limit=60)
    assert cells.formulation == "cells" and cells.certified
    assert cells.lo <= facet_distance_by_subsets(problem) + 1e-9 <= cells.hi + 2e-9
    assert cells.hi - cells.lo <= 1e-6 * max(1.0, cells.hi)


def unit_rows(n: int, seed: int) -> np.ndarray:
    u = np.random.default_rng(seed).normal(size=(n, 6))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def random_problem(seed: int) -> Problem:
    """A box on a random support polygon, pushed by one or two random fingers."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, 4))
    polygon = [[1.2 * math.cos(a), 1.2 * math.sin(a), -0.5] for a in angles]
    table = SurfaceContact("environment", polygon, [0, 0, 1], float(rng.uniform(0.2, 0.8)), 8)
    fingers = []
    for _ in range(int(rng.integers(1, 3))):
        y, z = rng.uniform(-0.5, 0.5, 2)
        fingers.append(PointContact("position_finger", [1.0, y, z * 0.8], [-1, 0, 0], float(rng.uniform(0.1, 0.6)), 8))
    mass = float(rng.uniform(0.5, 3.0))
    return Problem.from_inertia(mass, mass * np.diag(rng.uniform(0.2, 0.7, 3)), [0, 0, -mass * G, 0, 0, 0],
                                contacts=fingers, surfaces=[table])


@pytest.mark.parametrize("seed", [0, 1, 3, 4, 5, 7])  # the feasible ones of 0 .. 7
def test_lower_bound_is_below_every_sampled_direction(seed):
    """lo <= the LP's radial distance along 20,000 random unit directions; hi is one of them."""
    problem = random_problem(seed)
    result = stability.radius(problem, tol=1e-9)
    u = unit_rows(20_000, seed)
    sampled = stability.evaluate(Problem(problem.mass_matrix, problem.known_wrench, contacts=problem.contacts,
                                         surfaces=problem.surfaces, twist=problem.twist, directions=u),
                                 per_direction=True)
    assert result.certified
    assert result.lo <= sampled.direction_values.min() + 1e-9 * max(1.0, result.lo)
    assert result.hi >= result.lo
    # hi is the brute force's radial distance at the reported direction.
    at = stability.evaluate(Problem(problem.mass_matrix, problem.known_wrench, contacts=problem.contacts,
                                    surfaces=problem.surfaces, twist=problem.twist,
                                    directions=result.direction[None, :]), method="brute_force")
    assert at.z == pytest.approx(result.hi, rel=1e-7, abs=1e-9)


@pytest.mark.parametrize("name", sorted(SECTION6))
def test_section6_is_certified(name):
    problem = stability.load_problem(PAPER / f"{name}.json")
    result = stability.radius(problem, tol=1e-9)
    assert result.certified and result.formulation == "facets"
    assert result.hi - result.lo <= 1e-9 * max(1.0, result.hi)
    assert result.lo == pytest.approx(SECTION6[name], abs=2e-10)
    if result.hi > 0:
        np.testing.assert_allclose(np.linalg.norm(result.direction), 1.0, rtol=1e-12)
        l = sqrt_psd(problem.mass_matrix) @ result.direction
        np.testing.assert_allclose(result.limiting_disturbance, -result.hi * l, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("name", ["two_point_push", "rotation_vertices"])
def test_section6_cells_bracket_the_facets(name):
    """The cells (LP values only, another algorithm) bracket the facets' value."""
    problem = stability.load_problem(PAPER / f"{name}.json")
    cells = stability.radius(problem, tol=1e-3, formulation="cells", time_limit=60)
    assert cells.certified
    assert cells.lo - 1e-9 <= SECTION6[name] <= cells.hi + 1e-9


def test_brute_force_values_give_the_same_radius():
    problem = stability.load_problem(PAPER / "two_point_push.json")
    fast = stability.radius(problem, tol=1e-9)
    brute = stability.radius(problem, tol=1e-9, method="brute_force")
    assert brute.certified and brute.lo == pytest.approx(fast.lo, abs=1e-10)


def test_unbounded_directions_leave_a_finite_radius():
    """Pressing the box into the table is resisted at any size, yet r* is finite."""
    problem = stability.load_problem(PAPER / "stationary.json")
    down = Problem(problem.mass_matrix, problem.known_wrench, surfaces=problem.surfaces, directions=[[0, 0, 1, 0, 0, 0]])
    assert stability.evaluate(down).z == math.inf
    result = stability.radius(problem)
    assert result.certified and 0 < result.hi < math.inf


def test_tipping_point_has_zero_radius():
    """The centre of mass above the support's edge: a tipping disturbance of any size wins."""
    edge = [[0.0, -1, -0.5], [2.0, -1, -0.5], [2.0, 1, -0.5], [0.0, 1, -0.5]]
    table = SurfaceContact("environment", edge, [0, 0, 1], 0.5, 12)
    problem = Problem(np.eye(6), [0, 0, -G, 0, 0, 0], surfaces=[table])
    assert stability.evaluate(problem).feasible
    result = stability.radius(problem)
    assert result.certified and result.lo == 0.0 and result.hi == pytest.approx(0.0, abs=1e-9)


def test_force_closure_is_unbounded():
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1]]) / math.sqrt(3)
    fingers = [PointContact("position_finger", p, -p, 0.5, 12) for p in tet]
    result = stability.radius(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=fingers))
    assert result.formulation == "cells"  # the cone holds lines: no facets
    assert result.certified and result.lo == math.inf and result.hi == math.inf and result.direction is None


def test_force_finger_is_a_known_force():
    """τ = Jᵀ f₀ with J invertible fixes the finger's force: the cells (the finger) bracket the
    facets of the same problem with f₀ in the known wrench."""
    p, n = np.array([1.0, 0.2, 0.1]), np.array([-1.0, 0.0, 0.0])
    f0 = np.array([-2.0, 0.1, 0.3])
    jac = np.array([[1.0, 0.3, 0.0], [0.2, 0.8, 0.1], [0.0, 0.4, 1.2]])
    feet = [PointContact("environment", [x, y, -0.5], [0, 0, 1], 0.4, 8) for x, y in [(-1, -1), (1, -0.8), (0.2, 1)]]
    pusher = PointContact("position_finger", [-1, 0, 0], [1, 0, 0], 0.3, 8)
    finger = PointContact("force_finger", p, n, 0.5, 8, jacobian=jac, torque=jac.T @ f0)
    gravity = np.array([0, 0, -G, 0, 0, 0])
    with_finger = Problem(np.eye(6), gravity, contacts=[pusher, finger, *feet])
    known = gravity + np.concatenate([f0, np.cross(p, f0)])
    without = Problem(np.eye(6), known, contacts=[pusher, *feet])
    cells = stability.radius(with_finger, tol=1e-4, time_limit=60)
    facets = stability.radius(without, tol=1e-9)
    assert cells.formulation == "cells" and facets.formulation == "facets"
    assert cells.certified and facets.certified
    assert cells.lo - 1e-7 <= facets.lo <= cells.hi + 1e-7


def test_infeasible_is_as_evaluate():
    result = stability.radius(Problem(np.eye(6), [0, 0, -G, 0, 0, 0]))
    assert not result.feasible and not result.certified
    assert math.isnan(result.lo) and math.isnan(result.hi) and result.direction is None
    assert result.to_dict()["lo"] is None


def test_time_limit_reports_the_bounds_reached():
    problem = stability.load_problem(PAPER / "two_point_push.json")
    result = stability.radius(problem, tol=1e-9, time_limit=0.0, formulation="cells")
    assert not result.certified and result.lo <= SECTION6["two_point_push"] <= result.hi


@pytest.mark.parametrize("kwargs, field", [
    ({"tol": -1e-6}, "tol"), ({"tol": math.nan}, "tol"), ({"time_limit": -1}, "time_limit"),
    ({"formulation": "qhull"}, "formulation"), ({"method": "simplex"}, "method"),
])
def test_bad_arguments(kwargs, field):
    problem = stability.load_problem(PAPER / "two_point_push.json")
    with pytest.raises(GrasplessError) as info:
        stability.radius(problem, **kwargs)
    assert info.value.field == field


def test_facets_refuse_force_fingers():
    jac = np.eye(3)
    finger = PointContact("force_finger", [1, 0, 0], [-1, 0, 0], 0.5, 8, jacobian=jac, torque=[-1.0, 0, 0])
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.4, 8)
    with pytest.raises(GrasplessError, match="formulation='cells'"):
        stability.radius(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[finger], surfaces=[table]),
                         formulation="facets")


def test_cli_table_and_json(capsys):
    from planner.cli import main

    files = [str(PAPER / "two_point_push.json"), str(PAPER / "stationary.json")]
    assert main(["z", "--radius", *files]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines[0].split()[-7:] == ["r*", "lo", "r*", "hi", "certified", "r*", "time"]
    row = lines[2].split()
    assert row[8:11] == ["0.38409228", "0.38409228", "yes"]
    assert main(["z", "--radius", "--json", "--tol", "1e-9", files[0]]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["radius"]["certified"] is True and data["radius"]["formulation"] == "facets"
    assert data["radius"]["lo"] == pytest.approx(SECTION6["two_point_push"], abs=1e-9)
    assert len(data["radius"]["direction"]) == 6


@pytest.mark.parametrize("flag, value", [("--tol", "-1"), ("--tol", "nan"), ("--time-limit", "-2")])
def test_cli_bad_radius_options(flag, value, capsys):
    from planner.cli import main

    assert main(["z", "--radius", flag, value, str(PAPER / "two_point_push.json")]) == 2
    err = capsys.readouterr().err
    assert flag in err and len(err.strip().splitlines()) == 1


SCENARIOS = PAPER.parent / "scenarios"


def test_scenario_plans_on_the_radius():
    """[measure] objective = "radius": the push tables hold r* (its certified lower bound)."""
    from planner import load_scenario
    from planner.models.build import push_model

    base = load_scenario(SCENARIOS / "paper_push.toml")
    assert base.measure == "z"
    on_radius = push_model(dataclasses.replace(base, measure="radius"))
    on_z = push_model(base)
    straight = on_z.problem(base.placements[0], on_z.twist(base.placements[0], "S", 1.0))
    assert on_radius.z_push[0, 0] == pytest.approx(stability.radius(straight, tol=1e-6).lo, rel=1e-9)
    assert on_z.z_push[0, 0] == pytest.approx(stability.evaluate(straight).z, rel=1e-12)
    assert on_radius.z_rest == pytest.approx(SECTION6["stationary"], abs=1e-6)


@pytest.mark.parametrize("measure, planning, message", [
    ('objective = "sampled"', "", "measure.objective"),
    ('objective = "radius"', 'stability = "live"', "measure.objective"),
])
def test_scenario_bad_measure_objective(tmp_path, measure, planning, message):
    from planner import load_scenario

    source = (SCENARIOS / "paper_push.toml").read_text()
    source = source.replace("[measure]\n", f"[measure]\n{measure}\n").replace("[planning]\n", f"[planning]\n{planning}\n")
    path = tmp_path / "bad.toml"
    path.write_text(source)
    with pytest.raises(GrasplessError) as info:
        load_scenario(path)
    assert message in str(info.value) and str(path) in str(info.value)


def test_mode_scenario_refuses_the_radius(tmp_path):
    """Tumbles and pivots keep tables of many problems: r* there is refused, with the field."""
    from planner.scenarios.modes import load_mode_scenario

    source = (SCENARIOS / "flip_then_push.toml").read_text().replace("[measure]\n", '[measure]\nobjective = "radius"\n')
    path = tmp_path / "modes.toml"
    path.write_text(source)
    with pytest.raises(GrasplessError) as info:
        load_mode_scenario(path)
    assert info.value.field == "measure.objective" and "stability = 'table'" in str(info.value)


def test_plan_on_the_radius_says_so(tmp_path, capsys):
    """A plan on r* names its measure in the plan file, the summary line and the picture."""
    from planner.cli import main

    text = (SCENARIOS / "paper_push.toml").read_text().replace('# objective = "radius"', 'objective = "radius"  #')
    scenario = tmp_path / "on_radius.toml"
    scenario.write_text(text)
    out, picture = tmp_path / "plan.json", tmp_path / "plan.png"
    assert main(["plan", str(scenario), "--budget", "1000", "-o", str(out), "--plot", str(picture)]) == 0  # not timed
    assert "min r* = " in capsys.readouterr().out
    data = json.loads(out.read_text())
    assert data["measure"] == "radius"
    # The bottleneck is on r*: at least the straight push's r* (the arcs' is larger).
    assert data["min_z"] >= SECTION6["two_point_push"] - 1e-9
    assert picture.stat().st_size > 10_000


def test_facets_of_a_cone_that_holds_a_line():
    """±e1 and e2 .. e6: the cone is the line along e1 plus the orthant of the others; its facets
    are -e2 .. -e6 (normal to the line), found in the line's complement."""
    from stability.radius_facets import cone_facets

    g = np.hstack([np.eye(6)[:, :1], -np.eye(6)[:, :1], np.eye(6)[:, 1:], (np.eye(6)[:, 1:] + np.eye(6)[:, :1])])
    piece = cone_facets(g, np.zeros(6))
    expected = -np.eye(6)[1:]
    assert sorted(map(tuple, np.round(piece.normals, 12))) == sorted(map(tuple, expected))


def test_facets_where_qhull_misses_the_apex():
    """paper_push's arcs at a turning radius of half the size: Qhull on the generators and the
    origin does not find the apex of some pieces a vertex; cut by a plane their facets are found,
    so r* is certified by the facets on both arcs (mirror images: the same r*) under the union and
    the admissibility rule, and agrees with the cells where those certify (the admissibility rule)."""
    from planner import load_scenario
    from planner.models.push import PushModel

    sc = load_scenario(PAPER.parent / "scenarios" / "paper_push.toml")
    model = PushModel(sc)
    placement = sc.placements[0]
    values = {}
    for kind in "LR":
        problem = model.problem(placement, model.twist(placement, kind, 0.5 * sc.object.shape.size))
        for rule in ("union", "admissible"):
            r = stability.radius(problem, pieces=rule, time_limit=20)
            assert r.certified and r.formulation == "facets", (kind, rule)
            values[kind, rule] = r.lo
        cells = stability.radius(problem, pieces="admissible", formulation="cells", tol=1e-6, time_limit=20)
        assert cells.certified and cells.lo == pytest.approx(values[kind, "admissible"], rel=1e-5)
    assert values["L", "union"] == pytest.approx(values["R", "union"], rel=1e-9) == pytest.approx(0.5291181, rel=1e-6)
    assert values["L", "admissible"] == pytest.approx(0.4876668, rel=1e-6)
