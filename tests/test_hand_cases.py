"""Cases whose value follows by hand."""

import math

import numpy as np
import pytest

import stability
from stability import PointContact, Problem, SurfaceContact

G = 9.8
BOTTOM = [[-1, -1, -0.5], [1, -1, -0.5], [1, 1, -0.5], [-1, 1, -0.5]]


def box_on_table(mass: float, directions, mu: float = 0.2) -> Problem:
    inertia = mass * np.diag([5 / 12, 5 / 12, 2 / 3])
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], mu, 12)
    return Problem.from_inertia(mass, inertia, [0, 0, -mass * G, 0, 0, 0], surfaces=[table], directions=directions)


@pytest.mark.parametrize("mass", [1.0, 4.0])
def test_lifting_disturbance_is_the_weight(mass):
    """u = −ẑ: l = √m (0,0,−1); the table must supply m g − z √m >= 0, so z = √m g."""
    result = stability.evaluate(box_on_table(mass, [[0, 0, -1, 0, 0, 0]]))
    assert result.z == pytest.approx(math.sqrt(mass) * G, rel=1e-9)
    np.testing.assert_allclose(result.limiting_disturbance, [0, 0, mass * G, 0, 0, 0], atol=1e-9)


def test_pressing_disturbance_is_unbounded():
    """u = +ẑ: pressing the box into the table is resisted at any magnitude."""
    result = stability.evaluate(box_on_table(1.0, [[0, 0, 1, 0, 0, 0]]))
    assert result.feasible and result.unbounded and result.z == math.inf
    assert result.limiting_disturbance is None


@pytest.mark.parametrize("mu", [0.2, 0.5])
def test_sideways_disturbance_is_the_friction_limit(mu):
    """u = x̂: the cone edge c_0 = normalize(n + μ x̂) lies along the needed force, so z = μ m g
    (the centre of pressure moves to x = −0.5 z / (m g), still inside the footprint)."""
    result = stability.evaluate(box_on_table(1.0, [[1, 0, 0, 0, 0, 0]], mu))
    assert result.z == pytest.approx(mu * G, rel=1e-9)


def test_force_closure_is_unbounded_with_internal_force():
    """Three frictional fingers at tetrahedron vertices of a sphere, normals to its centre: force closure."""
    tet = np.array([[1, 1, 1], [1, -1, -1], [-1, 1, -1]]) / math.sqrt(3)
    fingers = [PointContact("position_finger", p, -p, 0.5, 12) for p in tet]
    result = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=fingers))
    assert result.feasible and result.z == math.inf
    assert np.all(np.isinf(result.direction_values))
    assert result.internal_force_unbounded


def test_no_contact_is_infeasible():
    result = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0]))
    assert not result.feasible
    assert math.isnan(result.z) and result.pieces == () and result.limiting_disturbance is None
    assert result.to_dict()["z"] is None


def test_frictionless_slope_is_infeasible():
    """A box on a 30° frictionless slope slides: no piece holds the equilibrium."""
    n = np.array([-math.sin(math.pi / 6), 0.0, math.cos(math.pi / 6)])
    t = np.cross([0, 1, 0], n)
    polygon = [list(-0.5 * n + a * t + b * np.array([0, 1, 0])) for a, b in [(-1, -1), (1, -1), (1, 1), (-1, 1)]]
    slope = SurfaceContact("environment", polygon, n, 0.0, 12)
    result = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], surfaces=[slope]))
    assert not result.feasible
    # With friction above tan 30° it holds.
    grippy = SurfaceContact("environment", polygon, n, 0.7, 12)
    assert stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], surfaces=[grippy])).feasible


def test_force_finger_with_invertible_jacobian_is_a_known_force():
    """τ = Jᵀ f₀ with J invertible fixes the finger force to f₀: the same z as adding (f₀, p × f₀)
    to the known wrench and removing the finger."""
    p, n = np.array([1.0, 0.2, 0.1]), np.array([-1.0, 0.0, 0.0])
    f0 = np.array([-2.0, 0.1, 0.3])  # inside the μ = 0.5 cone of n
    jac = np.array([[1.0, 0.3, 0.0], [0.2, 0.8, 0.1], [0.0, 0.4, 1.2]])
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.4, 12)
    pusher = PointContact("position_finger", [-1, 0, 0], [1, 0, 0], 0.3, 12)
    finger = PointContact("force_finger", p, n, 0.5, 12, jacobian=jac, torque=jac.T @ f0)
    gravity = np.array([0, 0, -G, 0, 0, 0])
    with_finger = Problem(np.eye(6), gravity, contacts=[pusher, finger], surfaces=[table])
    known = gravity + np.concatenate([f0, np.cross(p, f0)])
    without = Problem(np.eye(6), known, contacts=[pusher], surfaces=[table])
    a, b = stability.evaluate(with_finger, per_direction=True), stability.evaluate(without, per_direction=True)
    assert a.feasible and a.z > 0.1
    assert a.z == pytest.approx(b.z, rel=1e-7)
    np.testing.assert_allclose(a.direction_values, b.direction_values, rtol=1e-7, atol=1e-9)


def test_force_finger_torque_outside_its_cone_is_infeasible():
    """τ asking the finger to pull (a force against its normal) cannot be met: infeasible."""
    jac = np.eye(3)
    finger = PointContact("force_finger", [1, 0, 0], [-1, 0, 0], 0.5, 12, jacobian=jac, torque=[2.0, 0, 0])
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.4, 12)
    assert not stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[finger], surfaces=[table])).feasible


def test_internal_force_between_two_fingers_across_the_com():
    """Fingers at (±1, 0, 0) with normals tilted 0.1 rad off the x axis (so their normal wrenches are
    independent) can squeeze along the x axis when μ = 0.5 > tan 0.1: unbounded internal force."""
    a = PointContact("position_finger", [1, 0, 0], [-1, 0.1, 0], 0.5, 12)
    b = PointContact("position_finger", [-1, 0, 0], [1, 0.1, 0], 0.5, 12)
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.2, 12)
    result = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[a, b], surfaces=[table]))
    assert result.feasible and result.internal_force_unbounded
    # With too little friction to hold the squeeze (μ < tan 0.1) there is none.
    a2 = PointContact("position_finger", [1, 0, 0], [-1, 0.1, 0], 0.05, 12)
    b2 = PointContact("position_finger", [-1, 0, 0], [1, 0.1, 0], 0.05, 12)
    result = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[a2, b2], surfaces=[table]))
    assert result.feasible and not result.internal_force_unbounded


def test_sliding_contact_uses_one_edge_against_the_motion():
    contact = PointContact("environment", [0, 0, -0.5], [0, 0, 1], 0.2, 12)
    points = Problem(np.eye(6), np.zeros(6), contacts=[contact], twist=[0, 3.0, 0, 0, 0, 0]).contact_points()
    np.testing.assert_allclose(points[0].edges[:, 0], np.array([0, -0.2, 1]) / math.hypot(0.2, 1), atol=1e-12)
    # Sticking is relative to the motion: a push at 1e-12 m/s slides like one at 3 m/s ...
    slow = Problem(np.eye(6), np.zeros(6), contacts=[contact], twist=[0, 3e-12, 0, 0, 0, 0]).contact_points()
    np.testing.assert_allclose(slow[0].edges, points[0].edges, atol=1e-12)
    # ... a point that moves 1e-8 of the motion's speed scale (a turn about an axis 1e-8 m from
    # it, 0.5 m from the COM: |v| + |w| L = 1 m/s) sticks: the full cone; at 1e-6 it slides.
    still = Problem(np.eye(6), np.zeros(6), contacts=[contact], twist=[0.5 + 1e-8, 0, 0, 0, 1, 0]).contact_points()
    assert still[0].edges.shape == (3, 12)
    moving = Problem(np.eye(6), np.zeros(6), contacts=[contact], twist=[0.5 + 1e-6, 0, 0, 0, 1, 0]).contact_points()
    assert moving[0].edges.shape == (3, 1)


def test_given_sliding_velocity_overrides_the_twist_and_fingers_stick_by_default():
    finger = PointContact("position_finger", [1, 0, 0], [-1, 0, 0], 0.2, 12)
    sliding = PointContact("position_finger", [1, 0, 0], [-1, 0, 0], 0.2, 12, sliding_velocity=[0, 0, 1])
    points = Problem(np.eye(6), np.zeros(6), contacts=[finger, sliding], twist=[0, 1, 0, 0, 0, 0]).contact_points()
    assert points[0].edges.shape == (3, 12)
    np.testing.assert_allclose(points[1].edges[:, 0], np.array([-1, 0, -0.2]) / math.hypot(0.2, 1), atol=1e-12)


def test_internal_force_of_a_clamp():
    """Exactly opposed fingers (dependent normal wrenches, never in one piece) still squeeze."""
    a = PointContact("position_finger", [1, 0, 0], [-1, 0, 0], 0.2, 12)
    b = PointContact("position_finger", [-1, 0, 0], [1, 0, 0], 0.2, 12)
    table = SurfaceContact("environment", BOTTOM, [0, 0, 1], 0.2, 12)
    clamp = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[a, b], surfaces=[table]))
    assert clamp.feasible and clamp.internal_force_unbounded
    one_side = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], contacts=[a], surfaces=[table]))
    assert one_side.feasible and not one_side.internal_force_unbounded
    # A box between floor and ceiling, both as vertex surfaces.
    top = SurfaceContact("environment", [[x, y, 0.5] for x, y, _ in BOTTOM], [0, 0, -1], 0.2, 12)
    pressed = stability.evaluate(Problem(np.eye(6), [0, 0, -G, 0, 0, 0], surfaces=[table, top]))
    assert pressed.feasible and pressed.internal_force_unbounded


@pytest.mark.parametrize("scale", [1e-9, 1e-4, 1e4, 1e9])
@pytest.mark.parametrize("method", ["fast", "brute_force"])
def test_values_do_not_depend_on_units(scale, method):
    """The LPs are unit-free: z scales with the known wrench from 1e-9 to 1e9 (and with √m)."""
    import dataclasses

    from conftest import PAPER

    for name, expected in [("two_point_push", 0.26416), ("rotation_vertices", 0.74717)]:
        p = stability.load_problem(PAPER / f"{name}.json")
        scaled = dataclasses.replace(p, known_wrench=scale * p.known_wrench)
        assert stability.evaluate(scaled, method=method).z / scale == pytest.approx(expected, abs=1e-5)
        tiny = dataclasses.replace(p, mass_matrix=scale * p.mass_matrix, known_wrench=scale * p.known_wrench)
        assert stability.evaluate(tiny, method=method).z / math.sqrt(scale) == pytest.approx(expected, abs=1e-5)
