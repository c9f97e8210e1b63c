"""Nominal contact forces (stability.nominal_forces, OSQP): the least squeeze that holds the
undisturbed equilibrium, checked against the equilibrium, the friction cones and the fingers' τ."""

from __future__ import annotations

import math

import numpy as np
import pytest

import robots
import stability
from conftest import ROOT
from stability import GrasplessError, PointContact
from stability.generators import random_problem
from stability.nominal import BALANCE_RTOL, nominal_forces

PAPER = ROOT / "examples" / "paper"
SCENES = ROOT / "examples" / "scenes"


def _friction(problem: stability.Problem, source: str) -> float:
    """μ of the problem's contact a contact point came from."""
    name, index = source.split(" ")[0].rstrip("]").split("[")
    return getattr(problem, name)[int(index)].friction


def check_forces(problem: stability.Problem, forces) -> None:
    """Independently of the QP: the forces and their moments balance the known wrench, each lies in
    its contact's circular friction cone (a sliding point's on the edge opposing its motion), and
    a force finger's Jᵀ f is its τ."""
    total = sum((np.concatenate([f.force_in_object, np.cross(f.p_in_object, f.force_in_object)])
                 for f in forces.points), np.zeros(6))
    scale = max(float(np.abs(problem.known_wrench).max()), 1.0)
    assert np.abs(total + problem.known_wrench).max() <= 10 * BALANCE_RTOL * scale
    by_point = {p.source: p for p in problem.contact_points()}
    for f in forces.points:
        normal_part = float(f.force_in_object @ f.normal_in_object)
        tangential = f.force_in_object - normal_part * f.normal_in_object
        size = float(np.linalg.norm(f.force_in_object))
        assert normal_part >= -1e-9 * scale
        assert np.linalg.norm(tangential) <= _friction(problem, f.source) * normal_part + 1e-9 * scale
        edges = by_point[f.source].edges
        if edges.shape[1] == 1:  # sliding: along the one edge
            assert np.linalg.norm(np.cross(f.force_in_object, edges[:, 0])) <= 1e-9 * max(size, 1.0)
    for i, c in enumerate(problem.contacts):
        if c.torque is not None:
            assert forces.finger_torques[i] == pytest.approx(c.torque, rel=BALANCE_RTOL, abs=BALANCE_RTOL * scale)


def test_a_box_at_rest_shares_its_weight_equally_over_its_corners():
    """The paper's 2 x 2 x 1 cuboid at rest on its face: the least squeeze is mg/4 straight up at
    each corner (by symmetry, and Σ‖f‖² is least for equal shares), no friction force."""
    problem = stability.load_problem(PAPER / "stationary.json")
    forces = nominal_forces(problem)
    check_forces(problem, forces)
    vertical = [f.force_in_object for f in forces.points if np.linalg.norm(f.force_in_object) > 1e-9]
    assert len(vertical) == 4
    for f in vertical:
        assert f == pytest.approx([0.0, 0.0, 9.8 / 4], abs=1e-7)
    assert forces.squeeze == pytest.approx(4 * (9.8 / 4) ** 2, rel=1e-7)
    force, moment = forces.resultants()["surfaces[0]"]
    assert force == pytest.approx([0.0, 0.0, 9.8], abs=1e-7) and moment == pytest.approx(np.zeros(3), abs=1e-7)


@pytest.mark.parametrize("name", ["two_point_push", "one_point_push", "rotation_vertices", "rotation_cor_vertices",
                                  "rotation_cor_vertices_boundary"])
def test_the_paper_examples_balance_inside_their_cones(name):
    """Sliding pushes and rotations: the table's friction opposes the motion at every point."""
    problem = stability.load_problem(PAPER / f"{name}.json")
    forces = nominal_forces(problem)
    check_forces(problem, forces)
    assert forces.residual <= BALANCE_RTOL


def test_the_two_point_push_lifts_with_its_friction_and_pushes_against_the_tables():
    """Pushed along -x at constant speed, the table's friction is μ N along +x (sliding: on the cone's
    boundary). The least squeeze lets the pushers' friction lift the box as far as it can, which
    lowers N and so the push: P = μ (m g − μ_p P), P = μ m g / (1 + μ μ_p) = 1.8846 N."""
    problem = stability.load_problem(PAPER / "two_point_push.json")
    forces = nominal_forces(problem)
    resultants = forces.resultants()
    table = resultants["surfaces[0]"][0]
    pushers = resultants["contacts[0]"][0] + resultants["contacts[1]"][0]
    mu, mu_p, weight = problem.surfaces[0].friction, problem.contacts[0].friction, 9.8
    push = mu * weight / (1 + mu * mu_p)
    assert pushers == pytest.approx([-push, 0.0, mu_p * push], abs=1e-6)
    assert table == pytest.approx([mu * (weight - mu_p * push), 0.0, weight - mu_p * push], abs=1e-6)


def test_a_force_finger_applies_its_torques():
    """finger_edu pressing with 1 N: Jᵀ f of the nominal force is the finger's constant τ, and the
    force it applies is the 1 N along -x (τ = Jᵀ f has one solution for a rank-3 J)."""
    problem = robots.load_scene(SCENES / "finger_edu_force.toml").problem()
    forces = nominal_forces(problem)
    check_forces(problem, forces)
    (i, _), = [(i, c) for i, c in enumerate(problem.contacts) if c.torque is not None]
    force, _ = forces.resultants()[f"contacts[{i}]"]
    assert force == pytest.approx([-1.0, 0.0, 0.0], abs=1e-6)


@pytest.mark.parametrize("seed", range(40))
def test_random_problems_balance_or_say_why_not(seed):
    """Seeded random problems: where z > -inf the forces balance inside their cones; where the
    undisturbed equilibrium does not hold, the same answer from the QP."""
    problem = random_problem(seed)
    feasible = stability.evaluate(problem).feasible
    if feasible:
        check_forces(problem, nominal_forces(problem))
    else:
        with pytest.raises(GrasplessError, match="hold the undisturbed equilibrium"):
            nominal_forces(problem)


def test_no_contacts_under_gravity_is_no_equilibrium():
    problem = stability.Problem(np.eye(6), [0, 0, -9.8, 0, 0, 0])
    with pytest.raises(GrasplessError, match="hold the equilibrium") as info:
        nominal_forces(problem)
    assert info.value.field == "contacts"


def test_a_lone_upward_point_under_the_com_holds_the_weight():
    problem = stability.Problem(np.eye(6), [0, 0, -9.8, 0, 0, 0],
                                contacts=(PointContact("environment", [0, 0, -0.5], [0, 0, 1], 0.3, 8),))
    forces = nominal_forces(problem)
    assert forces.points[0].force_in_object == pytest.approx([0.0, 0.0, 9.8], abs=1e-8)
    assert math.isclose(forces.squeeze, 9.8**2, rel_tol=1e-8)
