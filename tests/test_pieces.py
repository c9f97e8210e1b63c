"""The three rules of measuring a ray (``pieces``): union, admissible and rigid.

Hand-derived thresholds on a ramp, continuity at the tipping point, Section 6 under each rule,
the kernel against the brute force under each rule (cold, warm, with its HiGHS fallback), the
stability radius, and bad input.
"""

import dataclasses
import json
import math

import numpy as np
import pytest

import stability
from stability import Pieces, PointContact, Problem
from stability.backends import brute_force
from stability.backends.fast import FastEngine
from stability.generators import random_problem, tilted

from conftest import PAPER

G = 9.8
CORNERS = [[x, y, -0.5] for x in (-1, 1) for y in (-1, 1)]
TOL = 1e-9
RULES = ("union", "admissible", "rigid")


def ramp(degrees: float, mu: float, directions="paper76", edges: int = 12) -> Problem:
    """The paper's cuboid (2 x 2 x 1 m, 1 kg) on four corners, gravity tilted by ``degrees``
    about y: downhill is -x."""
    a = math.radians(degrees)
    contacts = [PointContact("environment", c, [0, 0, 1], mu, edges) for c in CORNERS]
    return Problem.from_inertia(1.0, np.diag([5 / 12, 5 / 12, 2 / 3]), [-G * math.sin(a), 0, -G * math.cos(a), 0, 0, 0],
                                contacts=contacts, directions=directions)


def _close(a: float, b: float, tol: float = TOL) -> bool:
    return (math.isinf(a) and math.isinf(b)) or abs(a - b) <= tol * max(1.0, abs(b))


def _same(fast, ref):
    assert fast.feasible == ref.feasible and fast.pieces_rule == ref.pieces_rule
    if not ref.feasible:
        return
    assert _close(fast.z, ref.z)
    if fast.direction_exact.all():
        assert np.array_equal(np.isinf(fast.direction_values), np.isinf(ref.direction_values))
        finite = np.isfinite(ref.direction_values)
        np.testing.assert_allclose(fast.direction_values[finite], ref.direction_values[finite], rtol=TOL, atol=TOL)


@pytest.mark.parametrize("degrees", [5.0, 10.0])
@pytest.mark.parametrize("mu", [0.2, 0.4])
def test_the_ramp_by_hand(degrees, mu):
    """Uphill the box holds until it slides, m g (μ cos α + sin α) (a cone edge lies along x); a
    pitch moment until it tips over an edge, m g (cos α ± ½ sin α) N·m (the COM is ½ m above
    the base, 1 m from each edge). The admissibility rule stopped at m g sin α and far below."""
    a = math.radians(degrees)
    problem = ramp(degrees, mu)
    directions = [[1, 0, 0, 0, 0, 0], [0, 0, 0, 0, 1, 0], [0, 0, 0, 0, -1, 0], [-1, 0, 0, 0, 0, 0]]
    expected = [G * (mu * math.cos(a) + math.sin(a)), G * (math.cos(a) + 0.5 * math.sin(a)),
                G * (math.cos(a) - 0.5 * math.sin(a)), G * (mu * math.cos(a) - math.sin(a))]
    for rule in ("union", "rigid"):
        for method in ("fast", "brute_force"):
            got = stability.threshold_along(problem, directions, pieces=rule, method=method)
            np.testing.assert_allclose(got, expected, rtol=1e-9)
    admissible = stability.threshold_along(problem, directions, pieces="admissible")
    assert admissible[0] == pytest.approx(G * math.sin(a), rel=1e-9)  # the centre of pressure leaves two pieces
    assert admissible[1] < 0.1 * expected[1]
    np.testing.assert_allclose(admissible[2:], expected[2:], rtol=1e-9)  # downhill: the pieces that hold it


def test_union_is_continuous_at_the_tipping_point():
    """Flat, the centre of pressure is on the diagonals of all four 3-corner pieces; tilted by ε
    it leaves two of them. The union stays within O(ε) (|Δz| <= 10 ε here, the constant about
    6.6), the admissibility rule drops to about 5 ε."""
    flat = stability.evaluate(ramp(0.0, 0.2)).z
    assert flat == pytest.approx(1.3208191838, rel=1e-9)
    for eps in (1e-9, 1e-6, 1e-3):
        problem = ramp(math.degrees(eps), 0.2)
        for rule in ("union", "rigid"):
            z = stability.evaluate(problem, pieces=rule).z
            assert abs(z - flat) <= 10 * eps, (rule, eps, z)
            assert _close(z, stability.evaluate(problem, pieces=rule, method="brute_force").z)
    for eps in (1e-6, 1e-3):
        z = stability.evaluate(ramp(math.degrees(eps), 0.2), pieces="admissible").z
        assert z == pytest.approx(5.1155 * eps, rel=1e-3)


def test_section_6_under_each_rule():
    """The union changes none of Section 6 (every piece a ray meets there holds the equilibrium);
    rigid gives 1.2697 to both rotations with a COR (one piece: the COR's full cone with every
    normal force), 0.7472 to the vertices alone."""
    expected = {
        "stationary": (1.3208, 1.3208, 1.3208),
        "one_point_push": (0.0, 0.0, 0.0),
        "two_point_push": (0.2642, 0.2642, 0.2642),
        "rotation_vertices": (0.7472, 0.7472, 0.7472),
        "rotation_cor_vertices": (1.1354, 1.1354, 1.2697),
        "rotation_cor_vertices_boundary": (1.2474, 1.2474, 1.2697),
    }
    for name, values in expected.items():
        problem = stability.load_problem(PAPER / f"{name}.json")
        assert problem.pieces is Pieces.UNION
        results = [FastEngine().evaluate(problem, pieces=rule) for rule in RULES]
        assert [round(r.z, 4) for r in results] == list(values), name
        assert results[0].z == results[1].z  # bit for bit (fresh engines: warm ones differ by rounding)
        assert [r.pieces_rule for r in results] == [Pieces.UNION, Pieces.ADMISSIBLE, Pieces.RIGID]
        assert results[2].candidate_pieces == 1


@pytest.mark.parametrize("twist, z", [([0, 1, 0, 0, 0, -1], 0.6883), ([-1, 1, 0, 0, 0, -1], 0.8386)])
def test_a_cor_on_the_boundary(twist, z):
    """Section 6's rotation turned about the middle of the +x edge, then about a corner: the three
    rules agree (every piece a ray meets holds the equilibrium), the brute force too."""
    data = json.loads((PAPER / "rotation_cor_vertices_boundary.json").read_text())
    problem = stability.problem_from_dict({**data, "twist": twist})
    for rule in RULES:
        result = stability.evaluate(problem, pieces=rule)
        assert round(result.z, 4) == z
        assert _close(result.z, stability.evaluate(problem, pieces=rule, method="brute_force").z)


def _support(seed: int) -> Problem:
    """A random polygon of 3 to 6 feet on a tilted table with a small moment, sometimes a pusher:
    where the union and the admissibility rule part (the centre of pressure crosses pieces)."""
    rng = np.random.default_rng(seed)
    angles = np.sort(rng.uniform(0, 2 * np.pi, int(rng.integers(3, 7))))
    mu = float(rng.uniform(0.1, 0.8))
    contacts = [PointContact("environment", [math.cos(a) * rng.uniform(0.5, 1.5), math.sin(a) * rng.uniform(0.5, 1.5),
                                             -0.5], [0, 0, 1], mu, int(rng.choice([4, 8, 12]))) for a in angles]
    if rng.random() < 0.3:
        contacts.append(PointContact("environment", [1.0, 0, 0], [-1, 0, 0], mu, 8))
    t = rng.normal(size=3)
    t[2] = 0.0
    a = rng.uniform(0, 0.4)
    q = np.zeros(6)
    q[:3] = G * (-math.cos(a) * np.array([0, 0, 1]) + math.sin(a) * t / np.linalg.norm(t))
    q[3:] = rng.normal(0, 0.2, 3) * [1, 1, 0.5]
    return Problem.from_inertia(1.0, np.diag([5 / 12, 5 / 12, 2 / 3]), q, contacts=contacts, directions={"sphere": 30})


@pytest.mark.parametrize("seed", range(24))
def test_kernel_matches_brute_force_on_tilted_supports(seed):
    """Every z_i and z under each rule, the engine warm along a walk of gravity; the union never
    below the admissibility rule."""
    problem = _support(seed)
    engine = FastEngine()
    rng = np.random.default_rng(seed)
    for step in range(3):
        for rule in RULES:
            ref = brute_force.evaluate(problem, pieces=rule)
            _same(engine.evaluate(problem, pieces=rule, per_direction=True), ref)
            _same(engine.evaluate(problem, pieces=rule), ref)
        union = engine.evaluate(problem, per_direction=True)
        admissible = engine.evaluate(problem, pieces="admissible", per_direction=True)
        if union.feasible:
            assert np.all(np.nan_to_num(union.direction_values, posinf=1e300)
                          >= np.nan_to_num(admissible.direction_values, posinf=1e300) * (1 - TOL) - TOL)
        problem = tilted(problem, rng, 0.05)


def test_the_union_parts_from_the_admissibility_rule_on_these_supports():
    """The seeds above are not all alike: on some the chain goes past the pieces that hold the equilibrium."""
    parted = 0
    for seed in range(24):
        problem = _support(seed)
        u = stability.evaluate(problem, per_direction=True)
        a = stability.evaluate(problem, pieces="admissible", per_direction=True)
        parted += u.feasible and not np.allclose(np.nan_to_num(u.direction_values, posinf=0),
                                                 np.nan_to_num(a.direction_values, posinf=0))
    assert parted >= 5


@pytest.mark.parametrize("seed", range(40, 60))
def test_random_problems_under_each_rule(seed):
    """Force fingers, surfaces in rotation, sliding: the kernel is the brute force's under each rule."""
    problem = random_problem(seed, directions={"sphere": 20})
    engine = FastEngine()
    for rule in RULES:
        try:
            ref = brute_force.evaluate(problem, pieces=rule)
        except stability.TooManyPieces:
            continue
        _same(engine.evaluate(problem, pieces=rule, per_direction=True), ref)
        _same(engine.evaluate(tilted(problem, np.random.default_rng(seed), 0.2), pieces=rule),
              brute_force.evaluate(tilted(problem, np.random.default_rng(seed), 0.2), pieces=rule))


@pytest.mark.parametrize("seed", [0, 3, 8])
def test_the_chain_on_the_highs_fallback(seed):
    """No simplex pivot allowed: every entry and exit LP of the chain goes to HiGHS, same values."""
    problem = _support(seed)
    engine = FastEngine(max_iterations=0)
    fast = engine.evaluate(problem, per_direction=True)
    assert engine.last_stats["fallbacks"] > 0
    _same(fast, brute_force.evaluate(problem))


def test_thresholds_answer_under_the_union():
    """evaluate(threshold=t) under the union: right on both sides of z (the admissible pieces'
    inequalities alone would say no too early)."""
    problem = ramp(10.0, 0.4)
    z = brute_force.evaluate(problem).z
    assert z == pytest.approx(1.4547167236, rel=1e-9)
    engine = FastEngine()
    for t in (0.5 * z, 0.999 * z, 1.001 * z, 2 * z):
        for e in (FastEngine(), engine):
            r = e.evaluate(dataclasses.replace(problem), threshold=t)
            assert r.meets_threshold == (z >= t)


def test_one_engine_keeps_the_rules_apart():
    """The rules have kernels of their own: admissible values after union evaluations are the
    bits a fresh engine gives."""
    problem = ramp(7.0, 0.3)
    engine = FastEngine()
    engine.evaluate(problem)
    engine.evaluate(tilted(problem, np.random.default_rng(1), 0.05))
    after = engine.evaluate(problem, pieces="admissible", per_direction=True)
    fresh = FastEngine().evaluate(problem, pieces="admissible", per_direction=True)
    assert np.array_equal(after.direction_values, fresh.direction_values)


def _scattered(count: int, seed: int) -> Problem:
    """``count`` contacts on a sphere around the COM, normals inward and tilted: non-coplanar."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, 3))
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    normals = -p + 0.3 * rng.normal(size=(count, 3))
    contacts = [PointContact("environment", pi, ni, 0.3, 8) for pi, ni in zip(p, normals)]
    return Problem.from_inertia(1.0, np.eye(3) * 0.4, [0, 0, -G, 0, 0, 0], contacts=contacts)


def test_rigid_scales_to_many_contacts():
    """32 non-coplanar contacts: one piece under rigid (the brute force's value), where the
    pieces of the other rules are too many (C(32, 6) candidates)."""
    problem = _scattered(32, 5)
    fast = stability.evaluate(problem, pieces="rigid", per_direction=True)
    assert fast.feasible and fast.candidate_pieces == 1
    _same(fast, brute_force.evaluate(problem, pieces="rigid"))
    with pytest.raises(stability.TooManyPieces):
        stability.evaluate(problem)


def test_radius_under_each_rule():
    """r* on the 10° ramp: the union's ball is the rigid one's (1.9450), both certified by the
    facets and equal to the brute force's; the admissibility rule's is 1.0421. Cells (force
    fingers' formulation) certify rigid and admissible."""
    problem = ramp(10.0, 0.4)
    union = stability.radius(problem, tol=1e-7)
    rigid = stability.radius(problem, pieces="rigid", tol=1e-7)
    admissible = stability.radius(problem, pieces="admissible", tol=1e-7)
    assert union.certified and rigid.certified and admissible.certified
    assert union.formulation == "facets" and union.pieces == 4 and rigid.pieces == 1
    assert union.lo == pytest.approx(1.94500895154, rel=1e-9) and rigid.lo == pytest.approx(union.lo, rel=1e-9)
    assert admissible.lo == pytest.approx(1.04210610362, rel=1e-9)
    reference = stability.radius(problem, tol=1e-7, method="brute_force")
    assert reference.lo == pytest.approx(union.lo, rel=1e-7)
    for rule in ("rigid", "admissible"):
        cells = stability.radius(problem, pieces=rule, formulation="cells", tol=1e-6, time_limit=30)
        assert cells.certified and cells.lo == pytest.approx(stability.radius(problem, pieces=rule).lo, rel=1e-5)
    # Sampled unit directions never go below the certified lower bound.
    u = np.random.default_rng(0).normal(size=(200, 6))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    sampled = stability.evaluate(dataclasses.replace(problem, directions=u), per_direction=True).direction_values
    assert sampled.min() >= union.lo * (1 - 1e-9)


def test_cells_under_the_union_give_valid_bounds():
    """Where the chain's links touch exactly (the ramp's pieces swap on the base's diagonals) the
    cells' bound stalls: uncertified, but lo stays below the facets' exact r* and hi above it."""
    problem = ramp(10.0, 0.4)
    exact = stability.radius(problem).lo
    cells = stability.radius(problem, formulation="cells", time_limit=2.0)
    assert cells.lo <= exact * (1 + 1e-9) <= cells.hi * (1 + 1e-9)


def test_threshold_along_by_hand_and_its_input():
    problem = stability.load_problem(PAPER / "stationary.json")
    assert stability.threshold_along(problem, [1, 0, 0, 0, 0, 0]) == pytest.approx(1.96, rel=1e-12)  # μ m g
    lift = stability.threshold_along(problem, [0, 0, 2, 0, 0, 0])
    assert lift == pytest.approx(4.9, rel=1e-12)  # half of m g: d is 2 N
    both = stability.threshold_along(problem, np.array([[0, 0, 0, 1, 0, 0], [0, 0, -1, 0, 0, 0]]))
    assert both[0] == pytest.approx(9.8, rel=1e-12) and math.isinf(both[1])  # tipping over an edge; pressing down
    push = stability.load_problem(PAPER / "two_point_push.json")
    assert stability.threshold_along(push, [0, 1, 0, 0, 0, 0]) == pytest.approx(0.392, rel=1e-9)
    result = stability.evaluate(push)
    assert np.allclose(result.limiting_disturbance, [0, -0.392, 0, 0, 0, 0], atol=1e-12)  # Q_dist = -z l_i
    for bad, words in (([1, 2], r"shape \(n, 6\)"), ([0] * 6, "nonzero"), ("x", "got str"),
                       ([[1, 2, 3, 4, 5, float("nan")]], "finite")):
        with pytest.raises(stability.GrasplessError, match=words) as info:
            stability.threshold_along(push, bad)
        assert info.value.field == "disturbance"


def test_pieces_in_files_and_their_bad_values(tmp_path, capsys):
    from planner.cli import main

    data = json.loads((PAPER / "rotation_cor_vertices.json").read_text())
    for rule, z in (("union", "1.1354"), ("admissible", "1.1354"), ("rigid", "1.2697")):
        path = tmp_path / f"{rule}.json"
        path.write_text(json.dumps({**data, "pieces": rule}))
        problem = stability.load_problem(path)
        assert problem.pieces is Pieces(rule)
        assert main(["z", str(path)]) == 0
        row = capsys.readouterr().out.splitlines()[2].split()
        assert row[2:4] == [z, rule]
    assert main(["z", str(tmp_path / "union.json"), "--pieces", "rigid"]) == 0
    assert capsys.readouterr().out.splitlines()[2].split()[2:4] == ["1.2697", "rigid"]
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps({**data, "pieces": "all"}))
    assert main(["z", str(bad)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "bad.json: pieces: Expected one of 'union', 'admissible', 'rigid', got 'all'" in err
    assert main(["z", str(tmp_path / "union.json"), "--pieces", "Rigid"]) == 2
    assert "--pieces: Expected one of" in capsys.readouterr().err
    for call in (lambda: stability.evaluate(problem, pieces=3), lambda: stability.radius(problem, pieces="none"),
                 lambda: Problem(np.eye(6), [0, 0, -1, 0, 0, 0], pieces=["union"])):
        with pytest.raises(stability.GrasplessError) as info:
            call()
        assert info.value.field == "pieces"


def test_pieces_in_scene_and_scenario_files():
    import robots
    from planner import load_scenario

    scene = robots.load_scene(robots_scene("rigid"))
    assert scene.problem().pieces is Pieces.RIGID
    assert round(stability.evaluate(scene.problem()).z, 4) == 0.93
    with pytest.raises(stability.GrasplessError, match="measure.pieces: Expected one of"):
        robots.load_scene(robots_scene("both"))
    scenario = load_scenario_with("examples/scenarios/push_along_wall.toml", "rigid")
    assert load_scenario(scenario).scene.pieces is Pieces.RIGID
    with pytest.raises(stability.GrasplessError, match="measure.pieces: Expected one of"):
        load_scenario(load_scenario_with("examples/scenarios/push_along_wall.toml", 1))


def robots_scene(rule) -> dict:
    import tomllib

    data = tomllib.loads((PAPER.parent / "scenes" / "box_across_an_icy_patch.toml").read_text())
    data["measure"]["pieces"] = rule
    return data


def load_scenario_with(path: str, rule) -> dict:
    import tomllib

    data = tomllib.loads((PAPER.parent.parent / path).read_text())
    data.setdefault("measure", {})["pieces"] = rule
    return data
