"""Friction cones, disturbance directions and surface representative points."""

import math

import numpy as np
import pytest
from scipy.spatial import ConvexHull

import stability
from stability.directions import sqrt_psd
from stability.friction import cone_edges, tangent_basis
from stability.surfaces import polygon_frame, representative_points


@pytest.mark.parametrize("normal", [[0, 0, 1], [1, 0, 0], [0.95, 0.1, 0.3], [-0.2, 0.5, -0.8]])
@pytest.mark.parametrize("mu, s", [(0.2, 12), (0.7, 4), (0.0, 6)])
def test_cone_edges(normal, mu, s):
    n = np.array(normal, float) / np.linalg.norm(normal)
    t1, t2 = tangent_basis(n)
    np.testing.assert_allclose([t1 @ n, t2 @ n, t1 @ t2], 0, atol=1e-12)
    np.testing.assert_allclose(np.cross(t1, t2), n, atol=1e-12)
    axis = [0, 1, 0] if abs(n[0]) > 0.9 else [1, 0, 0]
    assert t1 @ axis > 0  # the projection of x̂ (or ŷ), not its opposite
    c = cone_edges(n, mu, s)
    assert c.shape == (3, s)
    np.testing.assert_allclose(np.linalg.norm(c, axis=0), 1.0)
    np.testing.assert_allclose(np.arctan2(np.linalg.norm(np.cross(n, c.T), axis=1), n @ c), math.atan(mu), atol=1e-12)
    np.testing.assert_allclose(c[:, 0], (n + mu * t1) / math.hypot(1, mu), atol=1e-12)


def test_paper76_circumscribes_the_unit_sphere():
    u = stability.paper76()
    assert u.shape == (76, 6)
    norms = np.linalg.norm(u, axis=1)
    np.testing.assert_allclose(norms, norms[0])  # all on one sphere
    hull = ConvexHull(u)
    assert np.min(-hull.equations[:, -1]) == pytest.approx(1.0, abs=1e-12)
    np.testing.assert_allclose(u[:12], norms[0] * np.vstack([np.eye(6), -np.eye(6)]), atol=1e-12)


@pytest.mark.parametrize("n", [12, 40, 150])
def test_sphere_directions_are_deterministic_and_circumscribe(n):
    u = stability.sphere(n)
    assert u.shape == (n, 6)
    np.testing.assert_array_equal(u, stability.sphere(n))
    assert np.min(-ConvexHull(u).equations[:, -1]) == pytest.approx(1.0, abs=1e-12)
    # Quasi-uniform: every point of the unit sphere is within 1.3 rad of a direction... for n = 150
    if n == 150:
        probe = np.random.default_rng(0).normal(size=(2000, 6))
        probe /= np.linalg.norm(probe, axis=1, keepdims=True)
        cosines = probe @ (u / np.linalg.norm(u, axis=1, keepdims=True)).T
        assert np.arccos(cosines.max(axis=1)).max() < 1.0


def test_directions_are_scaled_by_the_metric():
    m = np.diag([2.0, 2.0, 2.0, 0.5, 0.4, 0.3])
    m[3, 4] = m[4, 3] = 0.1
    half = sqrt_psd(m)
    np.testing.assert_allclose(half @ half, m, atol=1e-12)
    np.testing.assert_allclose(half, half.T)
    l = stability.disturbance_directions("paper76", m)
    u = stability.paper76()
    norms = np.sqrt(np.einsum("ij,jk,ik->i", l, np.linalg.inv(m), l))
    np.testing.assert_allclose(norms, np.linalg.norm(u, axis=1))  # ‖l_i‖_M = ‖u_i‖


SQUARE = np.array([[-1, -1, -0.5], [1, -1, -0.5], [1, 1, -0.5], [-1, 1, -0.5]], float)
UP = np.array([0.0, 0.0, 1.0])


def _uv(points):
    return {tuple(np.round(p.p_in_object[:2], 9)) for p in points}


def test_rotation_with_the_cor_inside():
    frame = polygon_frame(SQUARE[[2, 0, 3, 1]], UP)  # any order of the vertices
    twist = np.array([0.3, 0.0, 0, 0, 0, 1.0])  # ω = ẑ and v = −ω × c: the COR is c = (0, 0.3)
    pts = representative_points(frame, twist, rotation=True, half_lines=4)
    cor = [p for p in pts if p.label == "COR"]
    assert len(cor) == 1 and cor[0].velocity is None
    np.testing.assert_allclose(cor[0].p_in_object, [0, 0.3, -0.5], atol=1e-12)
    boundary = sorted(_uv(p for p in pts if p.label.startswith("boundary")))
    assert boundary == sorted({(1.0, 0.3), (0.0, 1.0), (-1.0, 0.3), (0.0, -1.0)})
    for p in pts:
        if p.velocity is not None:  # every other point slides tangentially about the COR
            np.testing.assert_allclose(p.velocity, np.cross([0, 0, 1.0], p.p_in_object - cor[0].p_in_object), atol=1e-12)


def test_rotation_with_the_cor_outside():
    frame = polygon_frame(SQUARE, UP)
    cor = np.array([3.0, 0.0, -0.5])
    twist = np.concatenate([-np.cross([0, 0, 2.0], cor), [0, 0, 2.0]])
    pts = representative_points(frame, twist, rotation=True, half_lines=3)
    assert not any(p.label == "COR" for p in pts)
    crossings = [p.p_in_object for p in pts if p.label.startswith("boundary")]
    assert len(crossings) == 6  # two per half-line
    for q in crossings:  # on the boundary of the square
        assert max(abs(q[0]), abs(q[1])) == pytest.approx(1.0)
    # The tangents from (3, 0) touch (1, ±1), at ±atan(1/2) from the −x̂ direction; three half-lines
    # spread evenly strictly between them sit at −atan(1/2)/2, 0 and +atan(1/2)/2.
    angles = sorted({round(math.atan2(q[1], 3.0 - q[0]), 9) for q in crossings})
    half = math.atan(0.5)
    np.testing.assert_allclose(angles, [-half / 2, 0.0, half / 2], atol=1e-9)


def test_no_rotation_about_the_normal_gives_the_vertices():
    frame = polygon_frame(SQUARE, UP)
    pts = representative_points(frame, np.array([1.0, 0.5, 0, 0, 0, 0]), rotation=True, half_lines=4)
    assert [p.label for p in pts] == ["vertex 0", "vertex 1", "vertex 2", "vertex 3"]


def test_line_contact_rotating_about_its_endpoint():
    """A bottom edge pivoting about the vertical axis through one endpoint (Section 4.2 for a line)."""
    segment = np.array([[-1.0, -1.0, -0.5], [1.0, -1.0, -0.5]])
    frame = polygon_frame(segment, UP)
    end = segment[0]
    twist = np.concatenate([-np.cross([0, 0, 1.0], end), [0, 0, 1.0]])
    pts = representative_points(frame, twist, rotation=True, half_lines=4)
    assert len(pts) == 2
    sticking = [p for p in pts if p.velocity is None]
    assert len(sticking) == 1
    np.testing.assert_allclose(sticking[0].p_in_object, end)


@pytest.mark.parametrize(
    "polygon, message",
    [
        ([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0]], "one plane"),
        ([[0, 0, 0], [2, 0, 0], [1, 0.2, 0], [2, 2, 0], [0, 2, 0]], "convex"),
        ([[0, 0, 0], [1, 0, 0], [2, 0, 0]], "collinear"),
        ([[0, 0, 0], [0, 0, 0]], "distinct"),
    ],
)
def test_bad_polygons(polygon, message):
    with pytest.raises(stability.GrasplessError, match=message):
        polygon_frame(np.array(polygon, float), UP)


def test_many_sphere_directions_repel_their_neighbours():
    """Beyond ALL_PAIRS_SPHERE the repulsion acts between neighbours only: still deterministic,
    circumscribing and quasi-uniform (no two directions much closer than the typical spacing)."""
    from stability.directions import ALL_PAIRS_SPHERE

    n = ALL_PAIRS_SPHERE + 500
    u = stability.sphere(n)
    np.testing.assert_array_equal(u, stability.sphere(n))
    assert np.min(-ConvexHull(u).equations[:, -1]) == pytest.approx(1.0, abs=1e-12)
    unit = u / np.linalg.norm(u, axis=1, keepdims=True)
    cosines = unit @ unit.T
    np.fill_diagonal(cosines, -1.0)
    nearest = np.arccos(np.clip(cosines.max(axis=1), -1.0, 1.0))
    assert nearest.min() > 0.7 * np.median(nearest)
