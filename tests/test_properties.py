"""Seeded property tests: invariance under 90° rotations, scaling with the known wrench."""

import dataclasses
import math

import numpy as np
import pytest

import stability
from stability import PointContact, Problem, SurfaceContact
from conftest import PAPER
from stability.generators import random_problem


def _rotation(axis: str) -> np.ndarray:
    c, s = 0.0, 1.0  # 90°
    return {
        "x": np.array([[1, 0, 0], [0, c, -s], [0, s, c]]),
        "y": np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]),
        "z": np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]),
    }[axis].astype(float)


def rotated(problem: Problem, r: np.ndarray) -> Problem:
    """The same physical problem expressed in an object frame rotated by ``r`` (v' = r v)."""
    r6 = np.kron(np.eye(2), r)

    def point(c: PointContact) -> PointContact:
        return dataclasses.replace(
            c,
            p_in_object=r @ c.p_in_object,
            normal=r @ c.normal,
            sliding_velocity=None if c.sliding_velocity is None else r @ c.sliding_velocity,
            jacobian=None if c.jacobian is None else r @ c.jacobian,
        )

    def surface(s: SurfaceContact) -> SurfaceContact:
        twist = None if s.relative_twist is None else r6 @ s.relative_twist
        return dataclasses.replace(s, polygon=s.polygon @ r.T, normal=r @ s.normal, relative_twist=twist)

    return Problem(
        r6 @ problem.mass_matrix @ r6.T,
        r6 @ problem.known_wrench,
        contacts=[point(c) for c in problem.contacts],
        surfaces=[surface(s) for s in problem.surfaces],
        twist=r6 @ problem.twist,
        directions=problem.directions,
    )


@pytest.mark.parametrize("axis", ["x", "y", "z"])
@pytest.mark.parametrize("seed", range(8))
def test_z_is_invariant_under_a_90_degree_rotation(seed, axis):
    """paper76 is invariant under signed permutations and the cones (s = 4, 8, 12) and half-line
    fans (H = 0, 2, 4) map onto themselves, so z must not change."""
    problem = random_problem(seed, edges=[4, 8, 12][seed % 3])
    if any(s.half_lines == 2 for s in problem.surfaces):
        problem = dataclasses.replace(problem, surfaces=[dataclasses.replace(s, half_lines=4) for s in problem.surfaces])
    a = stability.evaluate(problem, per_direction=True)
    b = stability.evaluate(rotated(problem, _rotation(axis)), per_direction=True)
    assert a.feasible == b.feasible
    if a.feasible:
        assert b.z == pytest.approx(a.z, rel=1e-7, abs=1e-9) or (math.isinf(a.z) and math.isinf(b.z))
        assert sorted(np.round(a.direction_values, 6)) == sorted(np.round(b.direction_values, 6))


def test_paper_rotation_example_is_invariant_under_rotation():
    problem = stability.load_problem(PAPER / "rotation_cor_vertices_boundary.json")
    for axis in "xyz":
        assert stability.evaluate(rotated(problem, _rotation(axis))).z == pytest.approx(1.2474, abs=1e-4)


@pytest.mark.parametrize("seed", range(10))
@pytest.mark.parametrize("scale", [0.5, 2.5])
def test_z_scales_with_the_known_wrench_and_torques(seed, scale):
    problem = random_problem(seed, directions={"sphere": 16})
    scaled = dataclasses.replace(
        problem,
        known_wrench=scale * problem.known_wrench,
        contacts=[c if c.torque is None else dataclasses.replace(c, torque=scale * c.torque) for c in problem.contacts],
    )
    a, b = stability.evaluate(problem), stability.evaluate(scaled)
    assert a.feasible == b.feasible
    if a.feasible and math.isfinite(a.z):
        assert b.z == pytest.approx(scale * a.z, rel=1e-7, abs=1e-9)
