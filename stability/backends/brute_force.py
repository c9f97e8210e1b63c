"""The reference path, written plainly: one fresh HiGHS LP per direction per piece.

Independent of the main path in what can go wrong there: the pieces come from testing every
subset of C_env of the right size for independence (``itertools.combinations`` and
``numpy.linalg.matrix_rank``), and every LP is a new model solved from scratch with presolve.
"""

from __future__ import annotations

import itertools
import math

import numpy as np

from .. import highs
from ..directions import disturbance_directions, sqrt_psd
from ..internal_force import InternalForceCheck
from ..pieces import MAX_PIECES, Piece, TooManyPieces, build_pieces, normal_wrenches, rank_tolerance, ray_lp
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


def ray_value(piece: Piece, known_wrench: np.ndarray, direction: np.ndarray, scaling: LpScaling) -> float:
    """``z_ij`` from a fresh LP of an admissible piece; inf when unbounded.

    Args:
        piece: the admissible piece ``j``
        known_wrench: Q_known [N, N·m] (6,), in the object frame at the COM
        direction: the ray ``l_i`` (6,) of the disturbance direction
        scaling: the problem's :class:`stability.scaling.LpScaling`
    """
    status, value = highs.solve_fresh(*ray_lp(piece, known_wrench, direction, scaling), z_upper=highs.INF)
    if status == highs.Status.kOptimal:
        return max(0.0, value) * scaling.rhs_scale * scaling.direction(direction)[1]
    if status == highs.Status.kUnbounded:
        return math.inf
    if status == highs.Status.kInfeasible:  # z = 0 holds the equilibrium up to HiGHS's tolerance
        return 0.0
    raise SolverError("a ray LP", status)


def holds_equilibrium(piece: Piece, known_wrench: np.ndarray, scaling: LpScaling) -> bool:
    """Whether ``piece`` holds the undisturbed equilibrium against ``known_wrench`` [N, N·m]
    (the ray LP with a zero ray and ``z = 0``, fresh, feasible), LPs scaled by ``scaling``."""
    status, _ = highs.solve_fresh(*ray_lp(piece, known_wrench, np.zeros(6), scaling), z_upper=0.0)
    if status not in (highs.Status.kOptimal, highs.Status.kInfeasible):
        raise SolverError("the equilibrium LP", status)
    return status == highs.Status.kOptimal


def evaluate(problem: Problem, max_pieces: int = MAX_PIECES) -> Result:
    """Evaluate z of ``problem`` by brute force: every direction against every admissible piece.

    ``max_pieces`` caps the subsets of C_env tried (:class:`stability.pieces.TooManyPieces` beyond).
    """
    points = problem.contact_points()
    directions = disturbance_directions(problem.directions, problem.mass_matrix)
    candidates = build_pieces(points, all_bases(normal_wrenches(points, problem.lever_scale), max_pieces))
    scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
    admissible = [p for p in candidates if holds_equilibrium(p, problem.known_wrench, scaling)]
    table = np.array([[ray_value(p, problem.known_wrench, d, scaling) for p in admissible] for d in directions])
    values = table.max(axis=1) if admissible else np.zeros(0)
    return summarize(
        values,
        directions,
        points,
        [p.members for p in admissible],
        len(candidates),
        InternalForceCheck(tuple(points) if admissible else ()),
        "brute_force",
        len(candidates) + table.size,
    )


class PieceRays:
    """``z_ij`` of every admissible piece along ``l = M^½ u``, one fresh HiGHS LP each: the
    reference of :class:`stability.backends.fast.PieceRays`.

    Built for ``problem``, with at most ``max_pieces`` subsets of C_env tried; ``members`` holds
    the admissible pieces' point indices, one row each, and calling it with a unit ``u`` (6,)
    returns the values (P,).
    """

    def __init__(self, problem: Problem, max_pieces: int = MAX_PIECES):
        points = problem.contact_points()
        candidates = build_pieces(points, all_bases(normal_wrenches(points, problem.lever_scale), max_pieces))
        self._known = problem.known_wrench
        self._scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
        self._sqrt_m = sqrt_psd(problem.mass_matrix)
        self._pieces = [p for p in candidates if holds_equilibrium(p, problem.known_wrench, self._scaling)]
        self.members = np.array([p.members for p in self._pieces], dtype=np.intp).reshape(len(self._pieces), -1)

    def __call__(self, u: np.ndarray) -> np.ndarray:
        l = self._sqrt_m @ u
        return np.array([ray_value(p, self._known, l, self._scaling) for p in self._pieces])
