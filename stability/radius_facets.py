"""The stability radius by branch and bound over the pieces' facets (H-representation).

With position contacts only, each piece is a translated cone in the weighted coordinates
(``x = M^-½ Q``)::

    T_j = a + cone(G_j),   a = M^-½ Q_known,   G_j = M^-½ W_j C_j,

whose facets ``n_k · y <= 0`` of ``cone(G_j)`` (Qhull, through ``scipy.spatial.ConvexHull`` of
the generators and the origin) give ``T_j = {x : n_k · x <= b_k}`` with ``b_k = n_k · a`` (>= 0
for a piece that holds the equilibrium, which contains 0; any sign for the others, which the
union of ``pieces = "union"`` counts too). A disturbance x escapes the union iff it leaves every
piece, i.e. violates one facet of each::

    r* = inf |x|  s.t.  for every j, some k:  n_jk · x > b_jk.

**Branch and bound.** A node fixes one facet for some pieces; its bound is the least distance of
``{x : n · x >= b}`` over the fixed facets (Lawson and Hanson's least-distance programming by
``scipy.optimize.nnls``; the NNLS multipliers π prove the bound by themselves,
``|x| >= bᵀπ / |Nᵀπ|``, whatever their accuracy). If the nearest point lies inside (or on) a
piece not yet fixed, the node branches on that piece's facets closer than the best value found;
otherwise it is a point of the union's boundary (checked to have open space beside it: facets
``b + ε``), an upper bound. Nodes are taken smallest bound first, so the search ends with
``lo = hi`` to the NNLS's accuracy. A piece whose cone is not full-dimensional is left out: its
interior is empty, so it changes no radial distance but on a set of directions of measure zero.
"""

from __future__ import annotations

import heapq
import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from . import highs
from .errors import SolverError
from .pieces import chain_ends

#: Tolerance of the facets through the origin (``|offset|`` of Qhull's unit normals) and of a
#: facet's validity on the generators.
FACET_TOL = 1e-10
#: Relative rank tolerance of a piece's generators: below full rank the piece is left out.
RANK_RTOL = 1e-9
#: Relative margin of a facet selection: its half-spaces must leave open space wider than this · max(1, hi).
OPEN_RTOL = 1e-12
#: Random directions (seeded) that start the upper bound.
SAMPLES = 2000
SAMPLE_SEED = 18


def least_distance(g: np.ndarray, b: np.ndarray) -> tuple[float, np.ndarray | None]:
    """``min |x|`` subject to ``g x >= b`` (least-distance programming by NNLS, Lawson and
    Hanson, ch. 23): (a proven lower bound, the nearest point); ``(inf, None)`` when infeasible.

    ``g`` (m, n) holds the constraints' rows and ``b`` (m,) their right-hand sides.
    """
    n = g.shape[1]
    e = np.vstack([g.T, b[None, :]])
    target = np.zeros(n + 1)
    target[n] = 1.0
    pi, residual = nnls(e, target, maxiter=50 * max(e.shape))
    if residual <= 1e-12:  # E π = e_n: a Farkas certificate, no x
        return math.inf, None
    w = g.T @ pi
    bpi = float(b @ pi)
    norm = float(np.linalg.norm(w))
    point = w / (1.0 - bpi)
    # For every feasible x: (Gᵀπ) · x >= bᵀπ, so |x| >= bᵀπ / |Gᵀπ| (π >= 0).
    if bpi <= 0.0:
        return 0.0, point
    return (bpi / norm if norm > 0.0 else math.inf), point


@dataclass(frozen=True, eq=False)
class PieceFacets:
    """One piece as ``{x : normals @ x <= offsets}`` (unit normals (K, 6), offsets (K,): all >= 0
    when the piece holds the equilibrium)."""

    normals: np.ndarray
    offsets: np.ndarray

    def interval(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The t where ``t u`` is in the piece, ``[lo, hi]`` along each unit row of ``u`` (N, 6), as
        two (N,) arrays (hi inf where no facet is ahead; nan, nan where the ray misses the piece);
        lo is 0 for a piece that holds the equilibrium."""
        rate = u @ self.normals.T
        b = self.offsets[None, :]
        with np.errstate(divide="ignore", invalid="ignore"):
            hi = np.where(rate > 0.0, b / rate, math.inf).min(axis=1)
            lo = np.maximum(np.where(rate < 0.0, b / rate, 0.0).max(axis=1), 0.0)
        miss = (hi < lo) | np.any((rate == 0.0) & (b < 0.0), axis=1)
        return np.where(miss, math.nan, lo), np.where(miss, math.nan, hi)


class NotPointed(Exception):
    """A piece's cone holds a line (or all of R⁶): its facets are not those of Qhull's hull."""


def cone_facets(generators: np.ndarray, apex: np.ndarray, held: bool = True) -> PieceFacets | None:
    """The facets of ``apex + cone(generators)`` (6, n) in R⁶; None when the cone is not
    full-dimensional. Raises :class:`NotPointed` when its facets cannot be found (Qhull fails,
    or the cone is all of R⁶).

    Where Qhull on the generators and the origin does not find the apex a vertex (nearly coplanar
    facets merged), the cone is cut by a plane ``c·x = 1`` with ``c·g > 0`` on every generator (an
    LP) and Qhull runs on the cut, whose facets are the cone's. A cone that holds a line (no such
    c) is the sum of its lineality space L (spanned by the generators whose
    opposites it holds, each found by NNLS) and a pointed cone in L's orthogonal complement: its
    facets are those of that pointed cone, normal to L (Qhull in the complement's dimension).

    ``generators`` (6, n) are the cone's generators as columns and ``apex`` (6,) its apex, both
    in the weighted coordinates (``M^-½ W_j C_j`` and ``M^-½ Q_known``). ``held``: the piece holds
    the equilibrium (the LPs said so), so that its offsets are >= 0 (rounding below 0 is clipped).
    """
    norms = np.linalg.norm(generators, axis=0)
    g = generators[:, norms > 0.0] / norms[norms > 0.0]
    if g.shape[1] < 6 or np.linalg.matrix_rank(g, tol=RANK_RTOL * max(1.0, float(np.abs(g).max()))) < 6:
        return None
    try:
        normals = _pointed_facets(g)
    except NotPointed:  # Qhull's merging can miss the apex of a pointed cone: cut it by a plane
        normals = _cut_facets(g)
    offsets = normals @ apex
    return PieceFacets(normals, np.maximum(offsets, 0.0) if held else offsets)


#: A generator's opposite is in the cone when NNLS reaches it to this residual (unit generators).
LINE_TOL = 1e-9


def _pointed_facets(g: np.ndarray) -> np.ndarray:
    """The unit facet normals (K, d) of the pointed cone of the unit columns of ``g`` (d, n), by
    Qhull on the generators and the origin; raises :class:`NotPointed` when the cone is not."""
    from scipy.spatial import ConvexHull, QhullError  # here: scipy.spatial takes 0.5 s to import

    d = g.shape[0]
    if d == 1:  # a half-line: one facet
        if np.ptp(np.sign(g[0])) > 0:
            raise NotPointed("a line")
        return -np.sign(g[:, :1].T)
    try:
        hull = ConvexHull(np.vstack([np.zeros(d), g.T]))
    except QhullError as error:
        raise NotPointed(str(error)) from None
    if 0 not in hull.vertices:  # the origin inside the hull: the cone is not pointed
        raise NotPointed("the origin is not a vertex of the generators' hull")
    through = np.abs(hull.equations[:, -1]) <= FACET_TOL
    normals = hull.equations[through, :d]
    normals = np.unique(np.round(normals, 13), axis=0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(normals @ g > 1e3 * FACET_TOL):
        raise NotPointed("a facet is not valid on the generators")
    return normals


def _cut_facets(g: np.ndarray) -> np.ndarray:
    """The unit facet normals (K, 6) of the cone of the unit columns of ``g`` (6, n) from its cut
    by a plane ``ĉ·x = 1`` (ĉ a unit vector with ``ĉ·g_i >= t > 0``, the largest t by one LP):
    a facet ``a·y <= b`` of the cut, in coordinates y = Qᵀx of the plane (Q orthonormal, ⊥ ĉ), is
    the cone's ``(Q a − b ĉ)·x <= 0``. No such ĉ: the cone holds a line (:func:`_facets_with_lines`)."""
    from scipy.spatial import ConvexHull, QhullError

    n = g.shape[1]
    a = np.hstack([g.T, -np.ones((n, 1))])  # g_iᵀ c − t >= 0
    cost = np.zeros(7)
    cost[6] = 1.0
    h = highs.new_solver()
    highs.pass_lp(h, cost, a, np.zeros(n), np.full(n, highs.INF), np.concatenate([-np.ones(6), [-highs.INF]]),
                  np.concatenate([np.ones(6), [1.0]]), maximize=True)
    if highs.solve(h) != highs.Status.kOptimal:
        raise SolverError("the LP of a cone's cutting plane", h.getModelStatus())
    solution = np.array(h.getSolution().col_value)
    if solution[6] <= LINE_TOL:
        return _facets_with_lines(g)
    c = solution[:6] / np.linalg.norm(solution[:6])
    q = np.linalg.svd(c[:, None])[0][:, 1:]  # an orthonormal basis of the plane's directions
    y = (q.T @ g) / (c @ g)
    try:
        hull = ConvexHull(y.T)
    except QhullError as error:
        raise NotPointed(str(error)) from None
    normals = hull.equations[:, :5] @ q.T + hull.equations[:, 5:] * c  # a·y + e <= 0: b = −e
    normals = np.unique(np.round(normals / np.linalg.norm(normals, axis=1, keepdims=True), 13), axis=0)
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(normals @ g > 1e3 * FACET_TOL):
        raise NotPointed("a facet is not valid on the generators")
    return normals


def _facets_with_lines(g: np.ndarray) -> np.ndarray:
    """The unit facet normals (K, 6) of a cone of the unit columns of ``g`` (6, n) that holds a
    line: those of its pointed part in the complement of its lineality space."""
    lines = [k for k in range(g.shape[1]) if nnls(g, -g[:, k])[1] <= LINE_TOL]
    if not lines:
        raise NotPointed("not pointed, but no generator's opposite is in the cone")
    u, sv, _ = np.linalg.svd(g[:, lines])
    rank = int(np.sum(sv > RANK_RTOL * max(1.0, float(sv.max()))))
    complement = u[:, rank:]  # an orthonormal basis of the lineality space's complement
    if complement.shape[1] == 0:
        raise NotPointed("the cone is all of R^6")
    h = complement.T @ g
    h = h[:, np.linalg.norm(h, axis=0) > LINE_TOL]
    h /= np.linalg.norm(h, axis=0)
    normals = _pointed_facets(h) @ complement.T
    normals /= np.linalg.norm(normals, axis=1, keepdims=True)
    if np.any(normals @ g > 1e3 * FACET_TOL):
        raise NotPointed("a facet is not valid on the generators")
    return normals


class FacetSearch:
    """The branch and bound over facets (see the module's docstring).

    ``pieces`` are the admissible pieces as :class:`PieceFacets` (from :func:`cone_facets`) and
    ``tol`` the relative tolerance: the search stops once the smallest bound is within
    ``tol · max(1, hi)`` of ``hi``. After :meth:`run`, ``hi`` and ``best`` are the smallest radial
    distance found and its unit direction, and :meth:`lower` the proven lower bound.
    """

    def __init__(self, pieces: list[PieceFacets], tol: float):
        self.pieces, self.tol = pieces, tol
        self.hi, self.best = math.inf, None
        self.regions = self.iterations = 0
        # (bound, order, fixed facets, their nearest point, a point with open space beside it)
        self.heap: list[tuple[float, int, tuple[tuple[int, int], ...], np.ndarray, np.ndarray | None]] = []
        self.floor = math.inf  # the smallest bound of the nodes closed without a point

    def f(self, u: np.ndarray) -> np.ndarray:
        """The union's radial distance along the unit rows of ``u`` (N, 6): the end of the chain of
        the pieces' intervals from 0 (the largest exit when every piece holds the equilibrium)."""
        if not self.pieces:
            return np.zeros(len(u))
        spans = [piece.interval(u) for piece in self.pieces]
        return chain_ends(np.array([lo for lo, _ in spans]), np.array([hi for _, hi in spans]))

    def offer(self, u: np.ndarray) -> None:
        """Keep the radial distance along the unit vector ``u`` (6,) as ``hi`` (and ``u`` as
        ``best``) if it is smaller."""
        value = float(self.f(u[None, :])[0])
        if value < self.hi or self.best is None:
            self.hi, self.best = value, u

    def scale(self) -> float:
        """The size the tolerances are relative to: max(1, hi) (1 while hi is infinite)."""
        return max(1.0, self.hi) if math.isfinite(self.hi) else 1.0

    def gap(self) -> float:
        """The absolute tolerance ``tol · max(1, hi)`` (0 while ``hi`` is infinite)."""
        return self.tol * self.scale() if math.isfinite(self.hi) else 0.0

    def rows(self, fixed: tuple[tuple[int, int], ...]) -> tuple[np.ndarray, np.ndarray]:
        """The unit normals (as rows) and offsets of the ``fixed`` facets, given as (piece, facet)
        index pairs."""
        g = np.array([self.pieces[j].normals[k] for j, k in fixed])
        return g, np.array([self.pieces[j].offsets[k] for j, k in fixed])

    def lower(self) -> float:
        """The smallest bound of the nodes left or closed without a point (a lower bound of r*)."""
        return min(self.heap[0][0] if self.heap else math.inf, self.floor, self.hi)

    def run(self, deadline: float, max_regions: int) -> None:
        """Start ``hi`` from seeded random directions, then branch smallest bound first until the
        bounds meet, the clock ``time.perf_counter()`` passes ``deadline`` [s], or ``max_regions``
        facet selections have been bounded."""
        u = np.random.default_rng(SAMPLE_SEED).normal(size=(SAMPLES, 6))
        u /= np.linalg.norm(u, axis=1, keepdims=True)
        values = self.f(u)
        self.hi, self.best = float(values.min()), u[int(np.argmin(values))]
        if not self.pieces:
            return
        count = 0
        self.heap = [(0.0, 0, (), np.zeros(6), None)]
        while self.heap and time.perf_counter() < deadline and self.regions < max_regions:
            bound, _, fixed, x, interior = self.heap[0]
            if bound >= self.hi - self.gap():
                return
            heapq.heappop(self.heap)
            self.iterations += 1
            j = self.inside(x, {p for p, _ in fixed})
            if j is None:  # x leaves every piece: a point of the boundary
                self.floor = min(self.floor, bound)
                for point in (x, interior):
                    if point is not None and np.linalg.norm(point) > 0.0:
                        self.offer(point / np.linalg.norm(point))
                continue
            piece = self.pieces[j]
            for k in np.flatnonzero(piece.offsets < self.hi - self.gap()):
                child = fixed + ((j, int(k)),)
                self.regions += 1
                child_bound, point = least_distance(*self.rows(child))
                if point is None or child_bound >= self.hi - self.gap():
                    continue
                open_point = self.open_point(child)
                if open_point is None:
                    continue  # no open space: the facets meet in a lower-dimensional set
                count += 1
                heapq.heappush(self.heap, (max(child_bound, bound), count, child, point, open_point))

    def open_point(self, fixed: tuple[tuple[int, int], ...]) -> np.ndarray | None:
        """A point strictly beyond every fixed facet, within the box where distances matter
        (one LP: the largest margin t of ``n · x >= b + t``), or None when the margin is at most
        OPEN_RTOL · max(1, hi): the facets' half-spaces meet in a lower-dimensional set.

        ``fixed`` are the selected facets, as (piece, facet) index pairs."""
        scale = self.scale()
        g, b = self.rows(fixed)
        a = np.hstack([g, -np.ones((len(g), 1))])
        box = 4.0 * scale if math.isfinite(self.hi) else 1e6
        lower = np.concatenate([np.full(6, -box), [-highs.INF]])
        upper = np.concatenate([np.full(6, box), [scale]])
        cost = np.zeros(7)
        cost[6] = 1.0
        h = highs.new_solver()
        highs.pass_lp(h, cost, a, b, np.full(len(b), highs.INF), lower, upper, maximize=True)
        if highs.solve(h) != highs.Status.kOptimal:
            raise SolverError("the open-space LP of a facet selection", h.getModelStatus())
        solution = np.array(h.getSolution().col_value)
        return solution[:6] if solution[6] > OPEN_RTOL * scale else None

    def inside(self, x: np.ndarray, fixed: set[int]) -> int | None:
        """The piece not yet fixed that holds ``x`` deepest (on its boundary counts), or None.

        ``x`` (6,) is a point of the weighted coordinates; ``fixed`` holds the indices of the pieces
        already fixed, which are skipped."""
        margin = OPEN_RTOL * self.scale()
        best, arg = math.inf, None
        for j, piece in enumerate(self.pieces):
            if j in fixed:
                continue
            slack = float(np.max(piece.normals @ x - piece.offsets))
            if slack < margin and slack < best:
                best, arg = slack, j
        return arg
