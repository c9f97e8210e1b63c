"""The main path against the brute-force reference on seeded random problems."""

import dataclasses
import math

import numpy as np
import pytest

import stability
from stability.generators import random_problem

SEEDS = range(30)


def _assert_same(problem, ref):
    """The pruned main path gives ref's z; with per_direction=True every z_i too."""
    pruned = stability.evaluate(problem)
    assert pruned.feasible == ref.feasible
    if ref.feasible:
        assert pruned.z == ref.z or abs(pruned.z - ref.z) <= 1e-7 * max(1.0, ref.z)
        exact = pruned.direction_exact
        assert exact.any()
        np.testing.assert_allclose(pruned.direction_values[exact], ref.direction_values[exact], rtol=1e-7, atol=1e-7)
        assert np.all(pruned.direction_values[~exact] >= pruned.z)  # pruned: lower bounds at least z
    fast = stability.evaluate(problem, per_direction=True)
    assert fast.direction_exact.all()
    assert fast.feasible == ref.feasible
    if not fast.feasible:
        return
    assert fast.pieces == ref.pieces
    finite = np.isfinite(ref.direction_values)
    assert np.array_equal(finite, np.isfinite(fast.direction_values))
    scale = np.maximum(1.0, np.abs(ref.direction_values[finite]))
    assert np.all(np.abs(fast.direction_values[finite] - ref.direction_values[finite]) <= 1e-7 * scale)
    if math.isinf(ref.z):
        assert math.isinf(fast.z)
    else:
        assert abs(fast.z - ref.z) <= 1e-7 * max(1.0, ref.z)
    assert fast.internal_force_unbounded == ref.internal_force_unbounded


@pytest.mark.parametrize("seed", SEEDS)
def test_random_problem_matches_brute_force(seed):
    problem = random_problem(seed, directions={"sphere": 24})
    _assert_same(problem, stability.evaluate(problem, method="brute_force"))


def test_random_set_is_not_trivial():
    """The seeded set mixes feasible and infeasible cases, sliding, surfaces and force fingers."""
    problems = [random_problem(seed, directions={"sphere": 24}) for seed in SEEDS]
    results = [stability.evaluate(p) for p in problems]
    feasible = [r for r in results if r.feasible]
    assert 8 <= len(feasible) < len(results)
    assert any(r.z > 0.5 for r in feasible if math.isfinite(r.z))
    assert any(any(pt.sliding for pt in r.points) for r in feasible)
    assert any(p.surfaces for p in problems) and any(c.kind.value == "force_finger" for p in problems for c in p.contacts)


def test_paper76_directions_on_random_problems():
    for seed in (1, 3, 7):
        problem = random_problem(seed)
        _assert_same(problem, stability.evaluate(problem, method="brute_force"))


def test_brute_force_pieces_match_the_depth_first_enumeration():
    from stability.backends.brute_force import all_bases
    from stability.pieces import independent_bases

    rng = np.random.default_rng(0)
    for _ in range(20):
        m, r = int(rng.integers(1, 9)), int(rng.integers(1, 7))
        vectors = rng.normal(size=(m, r)) @ rng.normal(size=(r, 6))
        vectors[rng.random(m) < 0.2] *= 0.0  # zero rows are never in a basis
        if rng.random() < 0.5 and m > 2:
            vectors[1] = 2.0 * vectors[0]  # a parallel pair
        assert [tuple(b) for b in independent_bases(vectors).tolist()] == all_bases(vectors)


def test_cached_geometry_under_new_gravity_twist_and_friction_stays_exact():
    """The engine reuses bases across problems of one contact structure; the certificates must keep
    every value equal to the reference when gravity, the twist's speed, friction or τ change."""
    from stability.backends.fast import FastEngine

    engine = FastEngine()
    base = stability.load_problem("examples/paper/two_point_push.json")
    rng = np.random.default_rng(5)
    for step in range(12):
        tilt = rng.normal(0.0, 0.15, 2)
        gravity = 9.8 * np.array([tilt[0], tilt[1], -1.0]) / np.linalg.norm([tilt[0], tilt[1], -1.0])
        mu = float(rng.uniform(0.1, 0.4))
        problem = stability.Problem(
            base.mass_matrix,
            np.concatenate([gravity, np.zeros(3)]),
            contacts=[dataclasses.replace(c, friction=mu) for c in base.contacts],
            surfaces=[dataclasses.replace(s, friction=mu) for s in base.surfaces],
            # A new speed keeps the sliding directions; a sideways component turns them (new A).
            twist=[-float(rng.uniform(0.5, 2.0)), float(rng.choice([0.0, rng.uniform(-0.2, 0.2)])), 0, 0, 0, 0],
        )
        ref = stability.evaluate(problem, method="brute_force")
        got = engine.evaluate(problem)
        assert got.feasible == ref.feasible
        if ref.feasible:
            assert got.z == pytest.approx(ref.z, rel=1e-7, abs=1e-9), step
            assert got.internal_force_unbounded == ref.internal_force_unbounded


@pytest.mark.parametrize("directions", [{"sphere": 16}, "paper76"])
def test_tipping_point_decided_alike_by_warm_cold_and_reference(directions):
    """At a tipping point (gravity tilted by ~1e-6 rad on the cuboid: the centre of pressure ~1e-7
    from the vertex triangles' diagonal) which pieces hold the equilibrium is decided within LP
    tolerances; warm and cold fast paths and the reference must decide alike (found by review)."""
    base = dataclasses.replace(stability.load_problem("examples/paper/stationary.json"), directions=directions)
    a = dataclasses.replace(base, known_wrench=[1.1902935567600211e-07, -5.38086572002988e-07, -9.799999999999985, 0, 0, 0])
    b = dataclasses.replace(base, known_wrench=[1.741953800517073e-06, 5.1462818517889355e-08, -9.799999999999846, 0, 0, 0])
    from stability.backends.fast import FastEngine

    engine = FastEngine()
    engine.evaluate(a)
    warm, cold = engine.evaluate(b), FastEngine().evaluate(b)
    ref = stability.evaluate(b, method="brute_force")
    assert warm.pieces == cold.pieces == ref.pieces
    assert warm.z == pytest.approx(ref.z, rel=1e-7, abs=1e-12) and cold.z == pytest.approx(ref.z, rel=1e-7, abs=1e-12)


def test_certificates_use_only_the_pieces_own_columns():
    """HiGHS may keep another piece's column (fixed at 0) in a degenerate optimal basis; reused
    for new data it would certify with a contact the piece does not have (found by review, with
    a duplicated foot). Warm must equal cold and the reference."""
    from stability.backends.fast import FastEngine

    m = np.diag([2.976481620811111] * 3 + [1.7465609693693087, 1.5115986351778152, 1.0390343589556175])
    feet = [[0.5676578673442795, -0.6377042698868762], [-0.6365631631799742, 0.8012686982989127],
            [-0.6365631631799742, -0.8012686982989127], [0.6365631631799742, 0.8012686982989127],
            [0.5676578673442795, -0.6377042698868762]]  # the last one duplicates the first
    contacts = [stability.PointContact("environment", [x, y, -1.0575110985841176], [0, 0, 1], 0.2575411552702012, 4)
                for x, y in feet]
    a = stability.Problem(m, [0, 0, -29.199284700157, 0, 0, 0], contacts=contacts, directions={"sphere": 16})
    b = stability.Problem(m, [0.0040761310746472825, -0.14215617306417752, -29.19893837125655, 0, 0, 0],
                          contacts=contacts, directions={"sphere": 16})
    engine = FastEngine()
    engine.evaluate(a)
    warm, ref = engine.evaluate(b), stability.evaluate(b, method="brute_force")
    assert warm.pieces == ref.pieces
    assert warm.z == pytest.approx(ref.z, rel=1e-7)
