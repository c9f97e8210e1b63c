"""The stability radius by branch and bound over cells of the 5-sphere, from LP values alone.

The general formulation (force fingers, cones with a line): it needs only the pieces' radial
values ``ρ_j(v)`` at directions, from the certified LPs of the measure.

**Lower bound of a cell.** The 5-sphere is cut into simplicial cones ``cone(v_1 .. v_6)``. For u
in a cell, ``u = V λ`` with ``λ >= 0``, and the gauge ``γ_j = 1 / ρ_j`` of the convex piece is
convex and positively homogeneous: ``γ_j(u) <= Σ_i λ_i γ_j(v_i)``. If ``f(u) = r`` then every
``γ_j(u) >= 1 / r``, so ``h = r u`` satisfies ``Σ_i λ'_i c_ji >= 1`` for all j (``λ' = r λ``,
``c_ji = 1 / ρ_j(v_i)``): r is at least the least distance of ``{h = V λ' : C λ' >= 1, λ' >= 0}``
(:func:`stability.radius_facets.least_distance`). Where every piece is linear on the cell, the
bound is the exact minimum of f there. A piece with ρ = 0 at a vertex is left out of that cell's
bound (weaker, still valid); one unbounded at every vertex makes f = inf on the cell.

**The union's chain** (``pieces = "union"``). A piece that does not hold the equilibrium meets
the ray ``t u`` on ``[a_j(u), b_j(u)]`` (where it meets it at all: on the convex cone over the
piece). There ``1 / a_j`` is concave and ``1 / b_j`` convex, both positively homogeneous, so on a
cell whose six vertices all meet the piece, with ``|u| = 1 <= Σ λ_i`` and ``Σ λ_i <= 1 / min_i c·v_i``
(c the unit mean of the vertices)::

    a_j(u) <= max_i a_j(v_i),   b_j(u) >= min_i b_j(v_i) · min_i c·v_i,

a fixed interval inside every ray's own. The chain of those intervals from the admissible
pieces' bound is a lower bound of f on the cell, which tightens as the cells shrink.

**Limits.** A piece that holds the equilibrium on its boundary (ρ_j = 0 on a half-space of
directions, as at a tipping point) is left out of every cell that straddles that boundary, so
the bound may stall below hi: the search then stops at its time limit, uncertified.

**Upper bound.** ``f`` at the vertices and at the least-distance points of the cells refined.
The cell with the smallest bound is bisected on its longest edge (the mid-point is shared with
the neighbours) until that bound is within ``tol · max(1, hi)`` of hi. The first cells are the 64
orthants of a fixed, seeded rotation of the axes, so that the problem's symmetries do not put
vertices on the pieces' facets.
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable

import numpy as np

from .pieces import chain_ends
from .radius_facets import least_distance

#: Seed of the rotation of the starting orthants.
ROTATION_SEED = 20261223


def starting_rotation() -> np.ndarray:
    """The fixed orthogonal matrix (6, 6) whose columns and their negatives are the first vertices."""
    q, r = np.linalg.qr(np.random.default_rng(ROTATION_SEED).normal(size=(6, 6)))
    return q * np.sign(np.diag(r))


def cell_bound(vertices: np.ndarray, values: np.ndarray, entries: np.ndarray | None = None,
               exits: np.ndarray | None = None, unit: float = 1.0) -> tuple[float, np.ndarray | None]:
    """A lower bound of f on the cell ``cone(vertices)`` ∩ sphere and the least-distance point of
    its relaxation (None when there is none).

    ``vertices`` (6, 6) holds unit vectors as columns; ``values`` (P, 6) the ρ_j of the pieces that
    hold the equilibrium at them (inf: unbounded), whose ``f = max_j ρ_j``. Under the union,
    ``entries`` and ``exits`` (Q, 6) are the intervals ``[a_j, b_j]`` of the other pieces at the
    vertices (nan where the ray misses one), which f follows on along the chain (see the module's
    docstring); ``unit`` is the LPs' unit at the vertices (what the chain's tolerance is relative to).
    """
    bound, point = _admissible_bound(vertices, values)
    if entries is None or not len(entries) or math.isinf(bound):
        return bound, point
    met = ~np.isnan(entries).any(axis=1)
    if not met.any():
        return bound, point
    centre = vertices.sum(axis=1)
    shrink = float((vertices.T @ (centre / np.linalg.norm(centre))).min())
    lo = np.concatenate([[0.0], entries[met].max(axis=1)])
    hi = np.concatenate([[bound], exits[met].min(axis=1) * max(shrink, 0.0)])
    return float(chain_ends(lo[:, None], hi[:, None], unit)[0]), point


def _admissible_bound(vertices: np.ndarray, values: np.ndarray) -> tuple[float, np.ndarray | None]:
    if np.any(np.all(np.isinf(values), axis=1)):
        return math.inf, None  # a piece holds the whole cone of the cell
    usable = np.all(values > 0.0, axis=1)
    if not usable.any():
        return 0.0, None
    inverse = np.linalg.inv(vertices)
    c = 1.0 / values[usable]  # γ_j(v_i); 0 where unbounded
    g = np.vstack([c @ inverse, inverse])  # G h >= b: C λ >= 1 and λ >= 0, with λ = V⁻¹ h
    b = np.concatenate([np.ones(len(c)), np.zeros(6)])
    return least_distance(g, b)


class CellSearch:
    """The branch and bound over cells; ``values_at(u)`` gives the pieces' intervals ``(lo, hi)``
    (P,) each at a unit u.

    ``values_at`` is the pieces' LP values (a ``PieceRays`` of a backend: its ``held`` flags the
    pieces that hold the equilibrium, its ``unit(u)`` the LPs' unit) and ``tol`` the relative
    tolerance: the search stops once the smallest bound is within ``tol · max(1, hi)`` of ``hi``.
    After :meth:`run`, ``hi`` and ``best`` are the smallest f found and its unit direction, and
    :meth:`lower` the proven lower bound.
    """

    def __init__(self, values_at: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]], tol: float):
        self.values_at, self.tol = values_at, tol
        self.held = np.asarray(values_at.held, dtype=bool)
        self.vertices: list[np.ndarray] = []
        self.values: list[np.ndarray] = []  # each vertex's (lo, hi) of every piece, (2, P)
        self.units: list[float] = []
        self.midpoints: dict[tuple[int, int], int] = {}
        self.heap: list[tuple[float, int, tuple[int, ...], np.ndarray | None]] = []
        self.pruned = math.inf  # the smallest bound of the cells set aside
        self.hi, self.best = math.inf, None
        self.regions = self.iterations = 0
        self._count = 0

    def value(self, u: np.ndarray) -> tuple[np.ndarray, float, float]:
        """The pieces' intervals (2, P) at the unit vector ``u`` (6,), f there (the chain's end) and
        the LPs' unit along ``u``."""
        lo, hi = self.values_at(u)
        unit = self.values_at.unit(u)
        return np.array([lo, hi]), float(chain_ends(lo[:, None], hi[:, None], unit)[0]), unit

    def vertex(self, u: np.ndarray) -> int:
        """Add the unit vector ``u`` (6,) as a vertex, with the pieces' values at it (offered as
        an upper bound); returns its index."""
        values, f, unit = self.value(u)
        self.vertices.append(u)
        self.values.append(values)
        self.units.append(unit)
        self.offer(u, f)
        return len(self.vertices) - 1

    def offer(self, u: np.ndarray, f: float) -> None:
        """Keep ``f``, the value of f at the unit vector ``u``, as ``hi`` (and ``u`` as ``best``) if it
        is smaller."""
        if f < self.hi or self.best is None:
            self.hi, self.best = f, u

    def gap(self) -> float:
        """The absolute tolerance ``tol · max(1, hi)`` (0 while ``hi`` is infinite)."""
        return self.tol * max(1.0, self.hi) if math.isfinite(self.hi) else 0.0

    def push(self, cell: tuple[int, ...]) -> None:
        """Bound the ``cell`` (six vertex indices) by :func:`cell_bound` and queue it, unless f is
        infinite on it or its bound is within the gap of ``hi`` (then it is set aside)."""
        self.regions += 1
        spans = np.stack([self.values[i] for i in cell], axis=-1)  # (2, P, 6)
        others = ~self.held
        bound, point = cell_bound(np.column_stack([self.vertices[i] for i in cell]), spans[1, self.held],
                                  spans[0, others], spans[1, others], min(self.units[i] for i in cell))
        if math.isinf(bound):
            return
        if bound >= self.hi - self.gap():
            self.pruned = min(self.pruned, bound)
            return
        self._count += 1
        heapq.heappush(self.heap, (bound, self._count, cell, point))

    def lower(self) -> float:
        """The smallest bound of the cells left (a lower bound of r*)."""
        return min(self.heap[0][0] if self.heap else math.inf, self.pruned, self.hi)

    def run(self, deadline: float, max_regions: int) -> None:
        """Search from the 64 starting orthants, bisecting the cell of the smallest bound, until the
        bounds meet, the clock ``time.perf_counter()`` passes ``deadline`` [s], or ``max_regions``
        cells have been bounded."""
        axes = starting_rotation()
        ids = [self.vertex(axes[:, k] * s) for s in (1.0, -1.0) for k in range(6)]
        for signs in range(64):
            self.push(tuple(ids[k + 6 * ((signs >> k) & 1)] for k in range(6)))
        while self.heap and time.perf_counter() < deadline and self.regions < max_regions:
            bound, _, cell, point = self.heap[0]
            if bound >= self.hi - self.gap():
                break
            heapq.heappop(self.heap)
            if point is not None:  # where the relaxation of this cell is reached
                u = point / np.linalg.norm(point)
                self.offer(u, self.value(u)[1])
                if bound >= self.hi - self.gap():
                    self.pruned = min(self.pruned, bound)
                    continue
            self.iterations += 1
            for child in self.split(cell):
                self.push(child)

    def split(self, cell: tuple[int, ...]) -> tuple[tuple[int, ...], tuple[int, ...]]:
        """Bisect the ``cell`` (six vertex indices) at the mid-point of its longest edge (shared
        with the neighbours): the two halves, as vertex indices."""
        v = np.column_stack([self.vertices[i] for i in cell])
        cosines = v.T @ v + 2.0 * np.eye(6)
        a, b = np.unravel_index(int(np.argmin(cosines)), cosines.shape)
        key = (min(cell[a], cell[b]), max(cell[a], cell[b]))
        mid = self.midpoints.get(key)
        if mid is None:
            w = v[:, a] + v[:, b]
            mid = self.midpoints[key] = self.vertex(w / np.linalg.norm(w))
        first, second = list(cell), list(cell)
        first[a], second[b] = mid, mid
        return tuple(first), tuple(second)
