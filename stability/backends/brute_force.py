"""The reference path, written plainly: one fresh HiGHS LP per direction per piece.

Independent of the main path in what can go wrong there: the pieces come from testing every
subset of C_env of the right size for independence (``itertools.combinations`` and
``numpy.linalg.matrix_rank``), and every LP is a new model solved from scratch with presolve.
Under ``pieces = "union"`` each piece that does not hold the equilibrium gets two LPs per
direction (the entry ``a_ij`` and the exit ``b_ij`` of the ray), and the chain of intervals is
walked in numpy (:func:`stability.pieces.chain_ends`).
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .. import highs
from ..directions import disturbance_directions, sqrt_psd
from ..internal_force import InternalForceCheck
from ..pieces import (MAX_PIECES, Piece, Pieces, TooManyPieces, build_pieces, chain_ends, normal_wrenches,
                      rank_tolerance, ray_lp, rigid_basis)
from ..problem import Problem
from ..scaling import LpScaling
from ..errors import SolverError
from ..result import Result, summarize


def all_bases(normal_wrenches: np.ndarray, limit: int | None = None) -> list[tuple[int, ...]]:
    """Every subset of the rows of ``normal_wrenches`` of the rank's size that is linearly independent.

    ``normal_wrenches`` (k, 6) are the unit-free normal wrenches of the C_env points
    (:func:`stability.pieces.normal_wrenches`); the subsets are tuples of row indices.

    Refuses (:class:`TooManyPieces`) when there are more than ``limit`` subsets to try.
    """
    if len(normal_wrenches) == 0:
        return [()]
    tol = rank_tolerance(normal_wrenches)
    rank = int(np.linalg.matrix_rank(normal_wrenches, tol=tol))
    if limit is not None and math.comb(len(normal_wrenches), rank) > limit:
        raise TooManyPieces.found(math.comb(len(normal_wrenches), rank), limit, len(normal_wrenches), rank, exact=True)
    return [
        subset
        for subset in itertools.combinations(range(len(normal_wrenches)), rank)
        if np.linalg.matrix_rank(normal_wrenches[list(subset)], tol=tol) == rank
    ]


def candidate_pieces(problem: Problem, rule: Pieces, max_pieces: int) -> list[Piece]:
    """The pieces of ``problem`` before the equilibrium test: one per basis of C_env (every
    independent subset, at most ``max_pieces`` tried), or the single piece of every contact when
    ``rule`` is :attr:`Pieces.RIGID`."""
    points = problem.contact_points()
    if rule is Pieces.RIGID:
        return build_pieces(points, [rigid_basis(points)])
    return build_pieces(points, all_bases(normal_wrenches(points, problem.lever_scale), max_pieces))


def ray_value(piece: Piece, known_wrench: np.ndarray, direction: np.ndarray, scaling: LpScaling) -> float:
    """``z_ij`` from a fresh LP of ``piece``, the admissible piece ``j``; inf when unbounded.

    ``known_wrench`` is Q_known [N, N·m] (6,), in the object frame at the COM; ``direction`` the
    ray ``l_i`` (6,) of the disturbance direction; ``scaling`` the problem's
    :class:`stability.scaling.LpScaling`.
    """
    status, value = highs.solve_fresh(*ray_lp(piece, known_wrench, direction, scaling), z_upper=highs.INF)
    if status == highs.Status.kOptimal:
        return max(0.0, value) * scaling.rhs_scale * scaling.direction(direction)[1]
    if status == highs.Status.kUnbounded:
        return math.inf
    if status == highs.Status.kInfeasible:  # z = 0 holds the equilibrium up to HiGHS's tolerance
        return 0.0
    raise SolverError("a ray LP", status)


#: The bound on the unit-free z of an exit LP retried bounded (rhs and rays are at most 1, the
#: columns unit vectors: a z'' beyond 1e6 is no physical limit).
BOUNDED_EXIT = 1e6


def ray_interval(piece: Piece, known_wrench: np.ndarray, direction: np.ndarray,
                 scaling: LpScaling) -> tuple[float, float]:
    """``[a_ij, b_ij]``: the t >= 0 where ``t l_i`` stays in a piece (that need not hold the
    equilibrium), from two fresh LPs (min t, max t); ``(nan, nan)`` when the ray misses it.

    ``piece`` is the piece ``j``; ``known_wrench`` Q_known [N, N·m] (6,), in the object frame at
    the COM; ``direction`` the ray ``l_i`` (6,) of the disturbance direction; ``scaling`` the
    problem's :class:`stability.scaling.LpScaling`.
    """
    cost, a, rhs = ray_lp(piece, known_wrench, direction, scaling)
    unit = scaling.rhs_scale * scaling.direction(direction)[1]
    # Where the ray grazes the piece within the tolerances HiGHS settles one of the two LPs as
    # infeasible and may end the other without a verdict (kUnknown): one infeasible is a miss.
    (exit_status, exit_value), (entry_status, entry_value) = (
        highs.solve_fresh(c, a, rhs, z_upper=highs.INF) for c in (cost, -cost))
    if highs.Status.kInfeasible in (exit_status, entry_status):
        return math.nan, math.nan
    if entry_status != highs.Status.kOptimal:
        raise SolverError("a ray's entry LP", entry_status)
    if exit_status not in (highs.Status.kOptimal, highs.Status.kUnbounded):  # bounded, HiGHS may settle it
        exit_status, exit_value = highs.solve_fresh(cost, a, rhs, z_upper=BOUNDED_EXIT)
        if exit_status == highs.Status.kOptimal and exit_value >= 0.5 * BOUNDED_EXIT:
            exit_status = highs.Status.kUnbounded
    if exit_status not in (highs.Status.kOptimal, highs.Status.kUnbounded):
        raise SolverError("a ray's exit LP", exit_status)
    entry = max(0.0, -entry_value) * unit
    return entry, math.inf if exit_status == highs.Status.kUnbounded else max(entry, max(0.0, exit_value) * unit)


def holds_equilibrium(piece: Piece, known_wrench: np.ndarray, scaling: LpScaling) -> bool:
    """Whether ``piece`` holds the undisturbed equilibrium against ``known_wrench`` [N, N·m]
    (the ray LP with a zero ray and ``z = 0``, fresh, feasible), LPs scaled by ``scaling``."""
    status, _ = highs.solve_fresh(*ray_lp(piece, known_wrench, np.zeros(6), scaling), z_upper=0.0)
    if status not in (highs.Status.kOptimal, highs.Status.kInfeasible):
        raise SolverError("the equilibrium LP", status)
    return status == highs.Status.kOptimal


def intervals(pieces: list[Piece], held: list[bool], known_wrench: np.ndarray, directions: np.ndarray,
              scaling: LpScaling) -> tuple[np.ndarray, np.ndarray]:
    """Each piece's interval along each ray, (P, N) twice: ``[0, z_ij]`` for a piece that holds
    the equilibrium (``held``), two LPs for the others (:func:`ray_interval`).

    ``pieces`` and ``held`` are the candidate pieces and their equilibrium test, ``known_wrench``
    [N, N·m] Q_known, ``directions`` the rays ``l_i`` (N, 6) and ``scaling`` the problem's LP scaling.
    """
    lo = np.zeros((len(pieces), len(directions)))
    hi = np.zeros_like(lo)
    for j, (piece, h) in enumerate(zip(pieces, held)):
        for i, d in enumerate(directions):
            if h:
                hi[j, i] = ray_value(piece, known_wrench, d, scaling)
            else:
                lo[j, i], hi[j, i] = ray_interval(piece, known_wrench, d, scaling)
    return lo, hi


def evaluate(problem: Problem, max_pieces: int = MAX_PIECES, pieces: Pieces | str | None = None) -> Result:
    """Evaluate z of ``problem`` by brute force: every direction against every piece.

    ``max_pieces`` caps the subsets of C_env tried (:class:`stability.pieces.TooManyPieces` beyond);
    ``pieces`` is the rule of :class:`stability.Pieces` (None: the problem's).
    """
    rule = problem.pieces if pieces is None else Pieces.parse(pieces)
    points = problem.contact_points()
    directions = disturbance_directions(problem.directions, problem.mass_matrix)
    candidates = candidate_pieces(problem, rule, max_pieces)
    scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
    held = [holds_equilibrium(p, problem.known_wrench, scaling) for p in candidates]
    admissible = [p for p, h in zip(candidates, held) if h]
    lp_solves = len(candidates)
    if not admissible:
        values = np.zeros(0)
    elif rule is Pieces.UNION:
        lo, hi = intervals(candidates, held, problem.known_wrench, directions, scaling)
        unit = scaling.rhs_scale * scaling.direction(directions)[1]
        values = chain_ends(lo, hi, unit)
        lp_solves += lo.size + int(np.sum(~np.asarray(held)[:, None] & ~np.isnan(lo)))
    else:
        table = np.array([[ray_value(p, problem.known_wrench, d, scaling) for p in admissible] for d in directions])
        values = table.max(axis=1)
        lp_solves += table.size
    return summarize(
        values,
        directions,
        points,
        [p.members for p in admissible],
        len(candidates),
        InternalForceCheck(tuple(points) if admissible else ()),
        "brute_force",
        lp_solves,
        rule=rule,
    )


class PieceRays:
    """Each piece's interval ``[a_ij, b_ij]`` along ``l = M^½ u``, fresh HiGHS LPs: the
    reference of :class:`stability.backends.fast.PieceRays`.

    Built for ``problem``, with at most ``max_pieces`` subsets of C_env tried, under the rule
    ``pieces`` (None: the problem's): the pieces are the admissible ones (``a_ij = 0``), or under
    ``"union"`` every candidate. ``members`` holds their point indices, one row each, and
    ``held`` which of them hold the equilibrium; calling it with a unit ``u`` (6,) returns
    ``(lo, hi)`` (P,) each (nan where the ray misses a piece).
    """

    def __init__(self, problem: Problem, max_pieces: int = MAX_PIECES, pieces: Pieces | str | None = None):
        self.rule = problem.pieces if pieces is None else Pieces.parse(pieces)
        points = problem.contact_points()
        candidates = candidate_pieces(problem, self.rule, max_pieces)
        self._known = problem.known_wrench
        self._scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
        self._sqrt_m = sqrt_psd(problem.mass_matrix)
        held = [holds_equilibrium(p, problem.known_wrench, self._scaling) for p in candidates]
        if self.rule is not Pieces.UNION or not any(held):
            candidates, held = [p for p, h in zip(candidates, held) if h], [True] * sum(held)
        self._pieces = candidates
        self.held = np.array(held, dtype=bool)
        self.members = np.array([p.members for p in self._pieces], dtype=np.intp).reshape(len(self._pieces), -1)

    def unit(self, u: np.ndarray) -> float:
        """The LPs' unit along the unit direction ``u`` (what :data:`stability.pieces.CHAIN_RTOL` is relative to)."""
        return self._scaling.rhs_scale * self._scaling.direction(self._sqrt_m @ u)[1]

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        lo, hi = intervals(self._pieces, list(self.held), self._known, (self._sqrt_m @ u)[None, :], self._scaling)
        return lo[:, 0], hi[:, 0]
