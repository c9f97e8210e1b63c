"""Section 6 of Maeda & Arai, with the conventions of the problem-file format."""

import math

import numpy as np
import pytest

import stability
from conftest import PAPER

# (file, ours, paper): ours as the issue states them, to 1e-3.
SECTION_6 = [
    ("stationary", 1.321, 1.3),
    ("one_point_push", 0.0, 0.0),
    ("two_point_push", 0.264, 0.23),
    ("rotation_cor_vertices_boundary", 1.247, 1.2),
    ("rotation_cor_vertices", 1.135, 1.1),
    ("rotation_vertices", 0.747, 0.7),
]


@pytest.mark.parametrize("name, expected, paper", SECTION_6)
def test_section_6_value(name, expected, paper):
    result = stability.evaluate(stability.load_problem(PAPER / f"{name}.json"))
    assert result.feasible
    assert result.z == pytest.approx(expected, abs=1e-3)
    assert abs(result.z - paper) < 0.05  # the paper prints one or two digits
    assert not result.internal_force_unbounded
    assert result.direction_values.shape == result.direction_exact.shape == (76,)
    assert result.z == result.direction_values[result.direction_exact].min()
    assert np.all(result.direction_values >= result.z)


@pytest.mark.parametrize("name, expected, paper", SECTION_6)
def test_section_6_brute_force_agrees(name, expected, paper):
    problem = stability.load_problem(PAPER / f"{name}.json")
    fast = stability.evaluate(problem, per_direction=True)
    ref = stability.evaluate(problem, method="brute_force")
    assert ref.z == pytest.approx(fast.z, rel=1e-7, abs=1e-7)
    np.testing.assert_allclose(ref.direction_values, fast.direction_values, rtol=1e-7, atol=1e-7)
    assert ref.pieces == fast.pieces


def test_rotation_example_pieces():
    """COR + 4 vertices + 4 boundary points + 2 fingers: 84 triples of the 9 bottom points minus the 8
    collinear ones give 76 pieces; 56 of them hold the equilibrium."""
    result = stability.evaluate(stability.load_problem(PAPER / "rotation_cor_vertices_boundary.json"))
    assert len(result.points) == 11
    assert result.candidate_pieces == 76
    assert len(result.pieces) == 56


def test_rotation_example_representative_points():
    result = stability.evaluate(stability.load_problem(PAPER / "rotation_cor_vertices_boundary.json"))
    bottom = {tuple(np.round(p.p_in_object, 9)): p for p in result.points if p.source.startswith("surfaces")}
    expected = {(0, 0), (1, 1), (1, -1), (-1, 1), (-1, -1), (1, 0), (0, 1), (-1, 0), (0, -1)}
    assert {(x, y) for x, y, _ in bottom} == expected
    assert all(z == -0.5 for _, _, z in bottom)
    cor = bottom[(0.0, 0.0, -0.5)]
    assert not cor.sliding and cor.edges.shape == (3, 12)
    # ω = −ẑ: the point (1, 0) moves along −ŷ, so friction at it points along +ŷ.
    edge = bottom[(1.0, 0.0, -0.5)].edges[:, 0]
    np.testing.assert_allclose(edge, np.array([0.0, 0.2, 1.0]) / math.hypot(0.2, 1.0), atol=1e-12)


def test_limiting_disturbance_is_minus_z_times_direction():
    result = stability.evaluate(stability.load_problem(PAPER / "two_point_push.json"))
    i = result.limiting_direction
    np.testing.assert_allclose(result.limiting_disturbance, -result.z * result.directions[i])
    # Its M-norm is z (Eq. 8), since the directions circumscribe the unit sphere in that norm.
    m_inv = np.linalg.inv(stability.load_problem(PAPER / "two_point_push.json").mass_matrix)
    norm = math.sqrt(result.limiting_disturbance @ m_inv @ result.limiting_disturbance)
    u = stability.paper76()[i]
    assert norm == pytest.approx(result.z * np.linalg.norm(u), rel=1e-12)
