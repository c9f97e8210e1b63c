"""The stability radius r*: the measure over every direction, with certified bounds.

The paper's z takes the worst of finitely many directions. The radius of the largest
M⁻¹-weighted ball of disturbances that the contacts resist is, over every unit direction u of
the weighted space (``l = M^½ u``)::

    r* = inf_u f(u),   f(u) = z(u) along the ray of u, by the rule ``pieces``.

Under ``"admissible"`` (and ``"rigid"``, one piece) ``f(u) = max_j ρ_j(u)`` over the pieces
``T_j`` that hold the undisturbed equilibrium (0): each is convex, their union is star-shaped
about 0, and r* is the distance from 0 to its boundary. Under ``"union"`` (the default) f is the
end of the chain of every piece's interval along the ray, and r* is the radius of the ball
about 0 inside the union of all the pieces (the distance from 0 to its complement). Two
formulations, chosen by ``formulation`` (as hpp-centroidal-dynamics chooses its equilibrium's):

- ``"facets"`` (:mod:`stability.radius_facets`): with position contacts only, every piece is a
  translated cone; its facets (Qhull) turn r* into a least-distance problem over one facet per
  piece, solved exactly by branch and bound (lo = hi to rounding; Section 6 in under 0.4 s each).
- ``"cells"`` (:mod:`stability.radius_cells`): from the certified LP values alone, by branch and
  bound over simplicial cells of the 5-sphere: force fingers, cones whose facets Qhull cannot find.

``"auto"`` takes the facets where they apply. Unit directions sampled give only upper bounds
of r*; the paper's directions, scaled to circumscribe the unit sphere, make z a lower bound of
r* when the union is convex (one piece), and neither bound in general.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import nnls

from .backends import brute_force, fast
from .directions import sqrt_psd
from .errors import GrasplessError
from .pieces import MAX_PIECES, Pieces, chain_ends, check_max_pieces
from .problem import Problem, check_problem
from .radius_cells import CellSearch
from .radius_facets import FacetSearch, NotPointed, PieceFacets, cone_facets
from .result import z_to_json
from .validation import check_choice, check_integer, check_number

#: The backends of the pieces' LP values, as :data:`stability.METHODS`.
RADIUS_METHODS = {"fast": fast.PieceRays, "brute_force": brute_force.PieceRays}
#: The formulations of the search.
FORMULATIONS = ("auto", "facets", "cells")
#: [s] Default time limit of :func:`radius`; the search then reports the bounds it reached.
DEFAULT_TIME_LIMIT_S = 60.0
#: Relative agreement of the facets' radial distance with the LPs' at the limiting direction.
AGREEMENT_RTOL = 1e-7


@dataclass(frozen=True, eq=False)
class RadiusResult:
    """The stability radius r* of a problem, bracketed: ``lo <= r* <= hi``.

    ``lo`` is a proven lower bound of r* (to the LPs' and NNLS's rounding); ``hi`` the radial
    distance f(u) at ``direction``, from the LPs of the measure: an upper bound. ``direction`` is
    a unit vector u (6,) of the M⁻¹-weighted space where f(u) = hi (None when r* is infinite or
    the problem infeasible); the ray of the LPs is ``l = M^½ u`` [N, N·m].
    ``limiting_disturbance`` is ``−hi · M^½ u`` [N, N·m], the disturbance at the limit (as
    :attr:`Result.limiting_disturbance`).

    ``certified`` is whether ``hi − lo <= tol · max(1, hi)`` was reached (False when the time
    limit stopped the search first, and for an infeasible problem); ``feasible`` is False when
    no piece holds the undisturbed equilibrium (``lo`` and ``hi`` are then nan). ``pieces`` is
    the number of pieces whose union was measured: those that hold the equilibrium, and under
    ``"union"`` every candidate piece.

    ``formulation`` is the search that ran, ``"facets"`` or ``"cells"``; ``regions`` the regions
    bounded: facet selections (``"facets"``) or cells of the 5-sphere (``"cells"``);
    ``iterations`` the regions refined (branched or bisected); ``time_s`` [s] the wall time;
    ``tol`` the relative tolerance asked for.
    """

    lo: float
    hi: float
    direction: np.ndarray | None
    limiting_disturbance: np.ndarray | None
    certified: bool
    feasible: bool
    pieces: int
    formulation: str
    regions: int
    iterations: int
    time_s: float
    tol: float

    def to_dict(self) -> dict:
        """A JSON-ready summary (``"inf"`` for infinite bounds, None for nan)."""

        def vector(v: np.ndarray | None) -> list[float] | None:
            return None if v is None else [float(x) + 0.0 for x in v]

        return {
            "lo": z_to_json(self.lo),
            "hi": z_to_json(self.hi),
            "certified": self.certified,
            "direction": vector(self.direction),
            "limiting_disturbance": vector(self.limiting_disturbance),
            "pieces": self.pieces,
            "formulation": self.formulation,
            "regions": self.regions,
            "iterations": self.iterations,
            "time_s": self.time_s,
            "tol": self.tol,
        }


def radius(
    problem: Problem,
    tol: float = 1e-6,
    time_limit: float | None = None,
    *,
    formulation: str = "auto",
    method: str = "fast",
    pieces: Pieces | str | None = None,
    max_pieces: int = MAX_PIECES,
    max_regions: int = 1_000_000,
) -> RadiusResult:
    """The stability radius ``r* = inf_u max_j z_j(u)`` over every unit direction, bracketed, of
    ``problem`` (as for :func:`stability.evaluate`; its ``directions`` are not used).

    ``tol`` is relative (default 1e-6): the search stops once ``hi − lo <= tol · max(1, hi)``
    (certified). ``time_limit`` [s] stops it after this long with the bounds reached
    (``certified`` False; default :data:`DEFAULT_TIME_LIMIT_S`), and so does bounding
    ``max_regions`` regions (default 1,000,000). ``formulation`` is ``"auto"`` (the default),
    ``"facets"`` or ``"cells"`` (see the module's docstring). ``method`` computes the pieces' LP
    values: ``"fast"`` (the default, the compiled kernel) or ``"brute_force"`` (one fresh HiGHS
    LP per piece and direction: the reference). ``pieces`` is how each ray is measured
    (:class:`stability.Pieces`), as in :func:`stability.evaluate`; None (the default): the
    problem's own. ``max_pieces`` is as in :func:`stability.evaluate`.

    >>> import stability
    >>> r = stability.radius(stability.load_problem("examples/paper/two_point_push.json"))
    >>> r.certified, round(r.lo, 6), round(r.hi, 6)
    (True, 0.384092, 0.384092)
    """
    check_problem(problem)
    tol = check_number(tol, "tol", minimum=0.0)
    limit = DEFAULT_TIME_LIMIT_S if time_limit is None else check_number(time_limit, "time_limit", minimum=0.0)
    max_regions = check_integer(max_regions, "max_regions", minimum=64)
    formulation = check_choice(formulation, "formulation", FORMULATIONS)
    backend = RADIUS_METHODS[check_choice(method, "method", RADIUS_METHODS)]
    rule = problem.pieces if pieces is None else Pieces.parse(pieces)
    start = time.perf_counter()
    values_at = backend(problem, check_max_pieces(max_pieces), rule)
    n_pieces = len(values_at.members)
    if n_pieces == 0:
        return RadiusResult(math.nan, math.nan, None, None, False, False, 0, formulation, 0, 0,
                            time.perf_counter() - start, tol)
    deadline = start + limit
    facets = None if formulation == "cells" else problem_facets(problem, values_at.members, values_at.held,
                                                                 _axis_bound(values_at))
    if facets is None and formulation == "facets":
        raise GrasplessError(
            "Expected position contacts only, whose pieces are cones with facets, for formulation='facets': "
            "use formulation='cells' (or 'auto') for force fingers and cones whose facets Qhull cannot find",
            "formulation")
    if facets is not None:
        search = FacetSearch(facets, tol)
        search.run(deadline, max_regions)
        hi = _lp_value(values_at, search.best)
        if abs(hi - search.hi) <= AGREEMENT_RTOL * max(1.0, abs(hi)) or (math.isinf(hi) and math.isinf(search.hi)):
            return _result(problem, search, hi, n_pieces, "facets", start, tol)
        if formulation == "facets":
            raise GrasplessError(f"The facets give {search.hi!r} where the LPs give {hi!r}: use formulation='cells'",
                                 "formulation")
    search = CellSearch(values_at, tol)
    search.run(deadline, max_regions)
    return _result(problem, search, search.hi, n_pieces, "cells", start, tol)


def problem_facets(problem: Problem, members: np.ndarray, held: np.ndarray | None = None,
                   reach: float = math.inf) -> list[PieceFacets] | None:
    """Each piece (its contact points ``members``) as facets in the weighted coordinates, the
    pieces that are not full-dimensional left out; None when the facets do not apply (a force
    finger, a cone that holds a line).

    ``problem`` gives the contact points, M and Q_known; ``members`` holds one row of point
    indices per piece, and ``held`` (default: all) flags those that hold the equilibrium.
    ``reach`` is an upper bound of r*: a piece farther from 0 (its least distance, by NNLS) meets
    no ball of radius r* and is left out too (the union's far pieces: no Qhull for them).
    """
    points = problem.contact_points()
    if any(not p.in_env for p in points):
        return None
    inverse_sqrt = np.linalg.inv(sqrt_psd(problem.mass_matrix))
    apex = inverse_sqrt @ problem.known_wrench
    out = []
    held = np.ones(len(members), bool) if held is None else held
    for row, h in zip(members, held):
        generators = inverse_sqrt @ np.hstack([points[i].wrench_edges for i in row])
        if not h and math.isfinite(reach) and nnls(generators, -apex)[1] > reach * (1 + 1e-6) + 1e-12:
            continue
        try:
            piece = cone_facets(generators, apex, bool(h))
        except NotPointed:
            return None
        if piece is not None:
            out.append(piece)
    return out


def _axis_bound(values_at) -> float:
    """An upper bound of r* under the union: the least f over the 12 axis directions of the
    weighted space (inf under the other rules, whose pieces all contain 0: nothing to leave out)."""
    if values_at.held.all():
        return math.inf
    return min(_lp_value(values_at, sign * axis) for axis in np.eye(6) for sign in (1.0, -1.0))


def _lp_value(values_at, u: np.ndarray | None) -> float:
    if u is None:
        return math.inf
    lo, hi = values_at(u)
    return float(chain_ends(lo[:, None], hi[:, None], values_at.unit(u))[0])


def _result(problem: Problem, search, hi: float, pieces: int, formulation: str, start: float,
            tol: float) -> RadiusResult:
    lo = min(search.lower(), hi)
    unbounded = math.isinf(hi) and math.isinf(lo)
    certified = unbounded or hi - lo <= tol * max(1.0, hi)
    u = None if search.best is None or math.isinf(hi) else search.best
    disturbance = None if u is None else -hi * (sqrt_psd(problem.mass_matrix) @ u) + 0.0
    return RadiusResult(lo, hi, u, disturbance, bool(certified), True, pieces, formulation, search.regions,
                        search.iterations, time.perf_counter() - start, tol)
