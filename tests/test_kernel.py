"""The compiled kernel of the fast path against the brute force: seeded, degenerate, and its HiGHS fallback."""

import dataclasses
import math

import numpy as np
import pytest

import stability
from stability import PointContact, Problem, SurfaceContact
from stability.backends import brute_force
from stability.backends.fast import FastEngine
from stability.generators import random_problem, tilted

G = 9.8
BOTTOM = [[-1, -1, -0.5], [1, -1, -0.5], [1, 1, -0.5], [-1, 1, -0.5]]
TOL = 1e-9  # max |dz| / max(1, z), the agreement


def _same(fast, ref, per_direction=False):
    """fast gives ref's feasibility, pieces and z (and every z_i when per_direction) to TOL."""
    assert fast.feasible == ref.feasible
    if not ref.feasible:
        return
    assert fast.pieces == ref.pieces
    if math.isinf(ref.z):
        assert math.isinf(fast.z)
    else:
        assert abs(fast.z - ref.z) <= TOL * max(1.0, ref.z)
    if per_direction:
        assert fast.direction_exact.all()
        finite = np.isfinite(ref.direction_values)
        assert np.array_equal(finite, np.isfinite(fast.direction_values))
        diff = np.abs(fast.direction_values[finite] - ref.direction_values[finite])
        assert np.all(diff <= TOL * np.maximum(1.0, np.abs(ref.direction_values[finite])))


@pytest.mark.parametrize("seed", range(40, 70))
def test_cold_and_warm_match_brute_force(seed):
    """A fresh engine, then the same engine along a walk of gravity (its kept bases and inverses)."""
    problem = random_problem(seed, directions={"sphere": 20})
    engine = FastEngine()
    _same(engine.evaluate(problem), brute_force.evaluate(problem))
    rng = np.random.default_rng(seed)
    for _ in range(3):
        problem = tilted(problem, rng, 0.05)
        _same(engine.evaluate(problem), brute_force.evaluate(problem))
    _same(engine.evaluate(problem, per_direction=True), brute_force.evaluate(problem), per_direction=True)


def _box(contacts=(), surfaces=(), gravity=(0, 0, -G, 0, 0, 0), directions="paper76", twist=None):
    inertia = np.diag([5 / 12, 5 / 12, 2 / 3])
    kwargs = {} if twist is None else {"twist": twist}
    return Problem.from_inertia(1.0, inertia, list(gravity), contacts=list(contacts), surfaces=list(surfaces),
                                directions=directions, **kwargs)


def _corners(mu=0.3, edges=8):
    return [PointContact("environment", p, [0, 0, 1], mu, edges) for p in BOTTOM]


def test_coplanar_normals():
    """Eight contacts on the table, all normals +z: rank 3, C(8, 3) candidate pieces, many degenerate."""
    ring = [[math.cos(a), math.sin(a), -0.5] for a in np.linspace(0, 2 * math.pi, 8, endpoint=False)]
    problem = _box(contacts=[PointContact("environment", p, [0, 0, 1], 0.3, 8) for p in ring])
    ref = brute_force.evaluate(problem)
    assert ref.feasible and ref.candidate_pieces == 56
    _same(FastEngine().evaluate(problem, per_direction=True), ref, per_direction=True)
    _same(FastEngine().evaluate(problem), ref)


@pytest.mark.parametrize("offset", [0.0, 1e-12, -1e-12])
def test_symmetric_support_at_its_tipping_point(offset):
    """Two contacts at x = ±1 (a knife edge along y would be the limit): gravity through x = 0 with a
    sideways moment that puts the centre of pressure exactly on the contact x = 1: z = 0 there,
    and the same decision as the reference just inside and outside."""
    contacts = [PointContact("environment", [x, y, -0.5], [0, 0, 1], 0.5, 8) for x in (-1, 1) for y in (-1, 1)]
    # Moment about y moving the centre of pressure to x = 1 (+ offset): M_y = -m g (1 + offset).
    problem = _box(contacts=contacts, gravity=(0, 0, -G, 0, -G * (1.0 + offset), 0))
    ref = brute_force.evaluate(problem)
    fast = FastEngine().evaluate(problem, per_direction=True)
    _same(fast, ref, per_direction=True)
    if ref.feasible:
        assert ref.z == pytest.approx(0.0, abs=1e-9)


def test_unbounded_directions():
    """Pressing into the table is resisted at any magnitude: those z_i are inf, the rest finite."""
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.5, 12)
    problem = _box(surfaces=[table], directions={"sphere": 30})
    ref = brute_force.evaluate(problem)
    assert np.isinf(ref.direction_values).any() and np.isfinite(ref.direction_values).any()
    _same(FastEngine().evaluate(problem, per_direction=True), ref, per_direction=True)


def test_force_closure_every_direction_unbounded():
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1]]) / math.sqrt(3)
    fingers = [PointContact("position_finger", p, -p, 0.5, 12) for p in tet]
    problem = Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=fingers)
    fast = FastEngine().evaluate(problem)
    assert fast.feasible and math.isinf(fast.z)
    _same(fast, brute_force.evaluate(problem))


def test_force_finger_with_a_singular_jacobian():
    """J with two equal rows (a redundant joint): the torque rows are dependent, so every basis of
    the LP keeps an artificial variable at zero; the values must still be the reference's."""
    jac = np.array([[1.0, 0.3, 0.0], [1.0, 0.3, 0.0], [0.0, 0.4, 1.2]])
    f0 = np.array([-2.0, 0.1, 0.3])
    finger = PointContact("force_finger", [1, 0.2, 0.1], [-1, 0, 0], 0.5, 12, jacobian=jac, torque=jac.T @ f0)
    pusher = PointContact("position_finger", [-1, 0, 0], [1, 0, 0], 0.3, 12)
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.4, 12)
    problem = _box(contacts=[pusher, finger], surfaces=[table], directions={"sphere": 24})
    ref = brute_force.evaluate(problem)
    assert ref.feasible and ref.z > 0.0
    _same(FastEngine().evaluate(problem, per_direction=True), ref, per_direction=True)
    _same(FastEngine().evaluate(problem), ref)


@pytest.mark.parametrize("name", ["stationary", "two_point_push", "rotation_cor_vertices_boundary"])
def test_highs_fallback_gives_the_same_values(name):
    """With no simplex pivots allowed every LP the kernel cannot certify goes to HiGHS."""
    problem = stability.load_problem(f"examples/paper/{name}.json")
    engine = FastEngine(max_iterations=0)
    fast = engine.evaluate(problem)
    assert engine.last_stats["fallbacks"] > 0
    _same(fast, brute_force.evaluate(problem))


@pytest.mark.parametrize("seed", [1, 3, 7, 11])
def test_highs_fallback_on_random_problems(seed):
    problem = random_problem(seed, directions={"sphere": 16})
    engine = FastEngine(max_iterations=0)
    _same(engine.evaluate(problem, per_direction=True), brute_force.evaluate(problem), per_direction=True)


def test_kept_bases_answer_a_repeated_evaluation_without_lps():
    """The same problem again: every direction is answered by a kept basis inverse."""
    problem = stability.load_problem("examples/paper/two_point_push.json")
    engine = FastEngine()
    first = engine.evaluate(problem)
    again = engine.evaluate(dataclasses.replace(problem))
    assert again.z == first.z
    assert engine.last_stats["certified_rays"] >= len(first.directions) - 2
    assert engine.last_stats["ray_lps"] <= 2


def test_a_many_contact_support_matches_the_reference_on_a_sample():
    """A polygon of 12 vertices (220 pieces): the duals of one direction bound its other pieces."""
    d = np.linspace(0, 2 * math.pi, 12, endpoint=False)
    table = SurfaceContact("environment", [[math.cos(a), math.sin(a), -0.5] for a in d], [0, 0, 1], 0.5, 8)
    problem = _box(surfaces=[table], directions={"sphere": 16})
    engine = FastEngine()
    fast = engine.evaluate(problem)
    assert engine.last_stats["bounded_by_duals"] > 0
    _same(fast, brute_force.evaluate(problem))


def test_paper76_inradius_is_qhulls():
    """paper76 is scaled by a stored inradius (no qhull import at run time): the hull's own."""
    from stability.directions import circumscribe, paper76, paper76_vertices

    np.testing.assert_allclose(paper76(), circumscribe(paper76_vertices()), rtol=1e-14, atol=0)


@pytest.mark.parametrize("seed", [1, 3, 5, 7, 11, 13, 14, 17])
def test_threshold_answers_against_the_exact_value(seed):
    """evaluate(threshold=t): the right yes/no on a cold and on a warm engine; a 'no' carries an
    upper bound below t, a 'yes' a proven lower bound at least t (both bound the exact z)."""
    problem = random_problem(seed, directions={"sphere": 20})
    z = brute_force.evaluate(problem).z
    assert math.isfinite(z)  # the seeds are chosen feasible and bounded
    warm = FastEngine()
    warm.evaluate(problem)
    for t in (0.5 * z, 0.999 * z, 1.001 * z + 1e-6, 2.0 * z + 0.1):
        for engine in (FastEngine(), warm):
            r = engine.evaluate(dataclasses.replace(problem), threshold=t)
            assert r.meets_threshold == (z >= t)
            if r.meets_threshold:
                assert t <= r.z <= z + TOL * max(1.0, z)
            else:
                assert z - TOL * max(1.0, z) <= r.z < t


def _wedge(seed: int) -> Problem:
    """The object held in a shallow wedge: four position fingers whose normals are 1e-4 to 0.3 rad
    from opposing each other, friction about the wedge angle, sometimes a table contact and a force
    finger. Large contact forces (x_B up to ~1e4) and nearly parallel columns: a review found the
    kernel's tolerances, scaled by the duals, accepting a suboptimal basis and a finite ray of an
    unbounded LP here."""
    rng = np.random.default_rng(seed)
    th = float(10 ** rng.uniform(-4, -0.5))
    mu = float(rng.choice([0.0, th * rng.uniform(0, 0.95), th * rng.uniform(0.9, 1.1)]))
    e = int(rng.choice([4, 8, 12]))
    y0 = float(rng.uniform(-0.5, 0.5))
    z0 = float(rng.uniform(-0.3, 0.3)) if rng.random() < 0.3 else 0.0
    contacts = []
    for zz in (z0 - 0.3, z0 + 0.3):
        for xs in (1, -1):
            yy = y0 + float(rng.uniform(-0.3, 0.3)) * (rng.random() < 0.5)
            t2 = th * (1 + float(rng.normal(0, 0.2)) * (rng.random() < 0.3))
            contacts.append(PointContact("position_finger", [xs, yy, zz], [-xs * math.cos(t2), math.sin(t2), 0], mu, e))
    if rng.random() < 0.5:
        contacts.append(PointContact("environment", [float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1)), -0.5],
                                     [0, 0, 1], float(rng.uniform(0, 0.6)), e))
    if rng.random() < 0.5:
        jac = np.eye(3) + rng.normal(0, 0.5, (3, 3))
        normal = np.array([0, -math.cos(th), math.sin(th)])
        f = normal * rng.uniform(0.5, 5)
        contacts.append(PointContact("force_finger", [0, 1, float(rng.uniform(-.3, .3))], normal, mu, e, jacobian=jac,
                                     torque=jac.T @ f))
    g = np.zeros(6)
    g[:3] = np.array([0, -G, 0]) + rng.normal(0, 0.2, 3) * G * rng.uniform(0.0, 1)
    g[3:] = rng.normal(0, 0.5, 3) * (rng.random() < 0.15)
    directions = "paper76" if rng.random() < 0.5 else {"sphere": int(rng.integers(12, 30))}
    return Problem.from_inertia(float(rng.uniform(0.2, 3)), np.diag(rng.uniform(0.1, 1, 3)), g, contacts=contacts,
                                directions=directions)


@pytest.mark.parametrize("seed", [11, 53, 659, 680, 724])
def test_wedge_grasps_match_brute_force(seed):
    """Seed 11: three unbounded directions came back finite (z 2.81 instead of 7.64), then one
    bounded one infinite; seed 53: a ray 3e-6 too low; 659, 680, 724: z off by up to 5e-5."""
    problem = _wedge(seed)
    ref = brute_force.evaluate(problem)
    _same(FastEngine().evaluate(problem, per_direction=True), ref, per_direction=True)
    _same(FastEngine().evaluate(problem), ref)


def test_results_do_not_share_writable_directions():
    """The engine keeps the directions for later problems: a caller's result must not be able to change them."""
    problem = random_problem(3)
    engine = FastEngine()
    first = engine.evaluate(problem)
    with pytest.raises(ValueError):
        first.directions[:] *= 2.0
    again = engine.evaluate(problem)
    np.testing.assert_allclose(again.limiting_disturbance, brute_force.evaluate(problem).limiting_disturbance, rtol=1e-9)
