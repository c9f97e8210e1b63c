"""Disturbance directions: vertices of a polytope circumscribing the unit sphere of R⁶ (Section 5.2).

The measure's LPs shoot rays ``z l_i`` with ``l_i = M^½ u_i``, where ``u_i`` are the vertices of
a polytope circumscribing the unit sphere, so that ``‖l_i‖_M = ‖u_i‖`` for the norm
``‖Q‖_M = sqrt(Qᵀ M⁻¹ Q)`` of Eq. (8).
"""

from __future__ import annotations

import itertools
from functools import lru_cache
from typing import Any

import numpy as np

from .errors import GrasplessError
from .validation import check_array, check_integer, shown

#: Most quasi-uniform directions generated.
MAX_SPHERE = 10_000
#: Most explicit directions a problem may list (4 million took 3.4 GB; 100,000 take about 0.1 GB).
MAX_DIRECTIONS = 100_000
#: Up to this many, the repulsion acts between all pairs (O(N²) in memory); beyond, between
#: each point and its NEIGHBOURS nearest (scipy's cKDTree).
ALL_PAIRS_SPHERE = 2000
NEIGHBOURS = 32

#: Accepted forms of a direction specification.
DirectionSpec = str | dict | np.ndarray


def circumscribe(points: np.ndarray) -> np.ndarray:
    """Scale ``points`` so that their convex hull circumscribes the unit sphere (inradius 1)."""
    from scipy.spatial import ConvexHull  # here: scipy.spatial takes 0.5 s to import

    hull = ConvexHull(points)
    inradius = float(np.min(-hull.equations[:, -1]))
    if inradius <= 1e-9:
        raise GrasplessError("Expected directions whose convex hull contains the origin in its interior", "directions")
    return points / inradius


#: The inradius of the hull of the 76 unit vectors below (its 3935 facets, computed by qhull:
#: ``circumscribe`` gives the same; a test checks it), so that paper76 needs no qhull at run time.
PAPER76_INRADIUS = 0.6738873386790492


def paper76_vertices() -> np.ndarray:
    """The 12 cross-polytope and 64 hypercube vertices of R⁶, all of unit length. Shape (76, 6)."""
    cross = np.vstack([np.eye(6), -np.eye(6)])
    cube = np.array(list(itertools.product((1.0, -1.0), repeat=6))) / np.sqrt(6.0)
    return np.vstack([cross, cube])


@lru_cache(maxsize=None)
def _paper76() -> np.ndarray:
    return paper76_vertices() / PAPER76_INRADIUS


def paper76() -> np.ndarray:
    """The paper's 76 directions: the 12 cross-polytope and 64 hypercube vertices on one sphere,
    scaled so that their hull circumscribes the unit sphere. Shape (76, 6)."""
    return _paper76().copy()


@lru_cache(maxsize=8)  # bounded: a long process asked for many sizes keeps only the latest
def _sphere(n: int) -> np.ndarray:
    from scipy.stats import norm, qmc  # here: scipy.stats takes 0.6 s to import, every process would pay it

    halton = qmc.Halton(d=6, scramble=False).random(n + 1)[1:]
    x = norm.ppf(np.clip(halton, 1e-6, 1 - 1e-6))
    x /= np.linalg.norm(x, axis=1, keepdims=True)
    # Steps of Riesz-energy repulsion make the quasi-random points quasi-uniform.
    for _ in range(100):
        force, nearest = _repulsion(x) if n <= ALL_PAIRS_SPHERE else _neighbour_repulsion(x)
        force -= np.einsum("ik,ik->i", force, x)[:, None] * x
        x = x + 0.2 * nearest * force / float(np.linalg.norm(force, axis=1).max())
        x /= np.linalg.norm(x, axis=1, keepdims=True)
    return circumscribe(x)


def _repulsion(x: np.ndarray) -> tuple[np.ndarray, float]:
    """The Riesz (s = 2) force on each point from all the others, and the smallest distance."""
    n = len(x)
    diff = x[:, None, :] - x[None, :, :]
    dist2 = np.einsum("ijk,ijk->ij", diff, diff) + np.eye(n)
    force = np.einsum("ij,ijk->ik", dist2**-2.0, diff)
    return force, float(np.sqrt(np.min(dist2 + 4.0 * np.eye(n))))


def _neighbour_repulsion(x: np.ndarray) -> tuple[np.ndarray, float]:
    """The same force from each point's NEIGHBOURS nearest only (the far ones nearly cancel)."""
    from scipy.spatial import cKDTree

    dist, index = cKDTree(x).query(x, k=NEIGHBOURS + 1)
    diff = x[:, None, :] - x[index[:, 1:]]
    force = np.einsum("ij,ijk->ik", dist[:, 1:] ** -4.0, diff)
    return force, float(dist[:, 1].min())


def sphere(n: int) -> np.ndarray:
    """``n`` deterministic quasi-uniform points of the unit sphere, scaled to circumscribe it. Shape (n, 6)."""
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)):
        raise GrasplessError(f"Expected an integer number of sphere directions, got {shown(n)}", "directions")
    n = int(n)
    if n < 12:
        raise GrasplessError(f"Expected at least 12 sphere directions to enclose the origin, got {n}", "directions")
    if n > MAX_SPHERE:
        raise GrasplessError(f"Expected at most {MAX_SPHERE} sphere directions, got {n}", "directions")
    return _sphere(n).copy()


def unit_directions(spec: Any) -> np.ndarray:
    """The vertices ``u_i`` (N, 6) for a specification ``spec``.

    ``spec`` is ``"paper76"`` (:func:`paper76`); ``{"sphere": N}`` (:func:`sphere`); or an explicit
    (N, 6) list of nonzero 6-vectors, used as given (your polytope).
    """
    if isinstance(spec, str):
        if spec == "paper76":
            return paper76()
        raise GrasplessError(f"Expected 'paper76', {{'sphere': N}} or a list of 6-vectors, got {spec!r}", "directions")
    if isinstance(spec, dict):
        if set(spec) != {"sphere"}:
            raise GrasplessError(f"Expected {{'sphere': N}}, got keys {sorted(spec)}", "directions")
        return sphere(check_integer(spec["sphere"], "directions.sphere", minimum=1))
    if isinstance(spec, (list, tuple, np.ndarray)) and len(spec) > MAX_DIRECTIONS:  # before converting millions
        raise GrasplessError(f"Expected at most {MAX_DIRECTIONS} directions, got {len(spec)}", "directions")
    u = check_array(spec, "directions", (None, 6), "a list of 6-vectors")
    if len(u) == 0 or np.any(np.linalg.norm(u, axis=1) < 1e-12):
        raise GrasplessError("Expected at least one nonzero 6-vector", "directions")
    return u


def sqrt_psd(matrix: np.ndarray) -> np.ndarray:
    """The symmetric square root ``M^½`` of ``matrix``, a symmetric positive-definite matrix."""
    w, v = np.linalg.eigh(matrix)
    return (v * np.sqrt(w)) @ v.T


def disturbance_directions(spec: Any, mass_matrix: np.ndarray) -> np.ndarray:
    """The rays ``l_i = M^½ u_i`` as rows (N, 6), in physical units [N, N·m].

    ``spec`` is a direction specification (see :func:`unit_directions`) and ``mass_matrix`` the
    6 x 6 generalized inertia M (see :func:`stability.mass_matrix`).
    """
    return unit_directions(spec) @ sqrt_psd(mass_matrix)
