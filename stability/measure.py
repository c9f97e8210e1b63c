"""The entry point of the measure: ``evaluate(problem, method=...)``."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .backends import brute_force, fast
from .directions import sqrt_psd
from .errors import GrasplessError
from .pieces import MAX_PIECES, Pieces, check_max_pieces
from .problem import Problem, check_problem
from .result import BatchResult, Result
from .validation import check_array, check_choice, check_flag, check_threshold, check_wrenches

#: Relative tolerance of threshold queries: z >= t (1 - 1e-9) counts as z >= t.
THRESHOLD_RTOL = 1e-9

#: Backends by name: the main path and the plain reference it is checked against.
METHODS = {"fast": fast.evaluate, "brute_force": brute_force.evaluate}


def equilibrium(problem: Problem, *, pieces: Pieces | str | None = None, max_pieces: int = MAX_PIECES) -> bool:
    """Whether the undisturbed motion of ``problem`` is possible: some piece of A holds
    ``Q_known + W_j C_j k = 0``, ``τ_j = J_jᵀ C_j k``, ``k >= 0`` (Eq. 12 at t = 0), the same answer
    as ``evaluate(problem, pieces=pieces).feasible`` without measuring any direction.

    The fast path's caches serve it: the piece that held last time is tried first, then kept
    bases and Farkas certificates, then one phase-1 LP per piece until one holds. On a layout the
    engine has not evaluated, one LP over every contact answers first (infeasible: no piece holds;
    its basis's points independent: they extend to a piece that holds), and the pieces are
    enumerated only when it does not settle the question, so it may answer where :func:`evaluate`
    refuses more than ``max_pieces`` pieces. Within about 1e-10 of a tipping point the two LPs'
    tolerances may decide it differently. ``pieces`` and ``max_pieces`` are as for :func:`evaluate`.
    """
    check_problem(problem)
    return fast.equilibrium(problem, pieces=problem.pieces if pieces is None else Pieces.parse(pieces),
                            max_pieces=check_max_pieces(max_pieces))


def evaluate_batch(problem: Problem, known_wrenches: Any, *, pieces: Pieces | str | None = None,
                   threshold: float | None = None, max_pieces: int = MAX_PIECES) -> BatchResult:
    """z of ``problem`` under each row of ``known_wrenches`` (B, 6) [N, N·m] (gravity at B
    orientations, B pusher forces) in one call of the compiled kernel, as arrays
    (:class:`stability.BatchResult`).

    Row b is answered as ``evaluate(problem.with_known_wrench(known_wrenches[b]))`` would be,
    on the fast path's engine after the rows before it: the same contacts, twist, inertia and
    directions, one LP matrix, its bases and certificates carried from row to row. ``pieces``,
    ``threshold`` (each row's "z >= threshold?", up to a relative 1e-9) and ``max_pieces`` are as
    for :func:`evaluate`.
    """
    check_problem(problem)
    rule = problem.pieces if pieces is None else Pieces.parse(pieces)
    threshold = check_threshold(threshold)
    query = None if threshold is None else threshold - THRESHOLD_RTOL * abs(threshold)
    return fast.evaluate_batch(problem, check_wrenches(known_wrenches), pieces=rule, threshold=query,
                               max_pieces=check_max_pieces(max_pieces))


def equilibrium_batch(problem: Problem, known_wrenches: Any, *, pieces: Pieces | str | None = None,
                      max_pieces: int = MAX_PIECES) -> np.ndarray:
    """:func:`equilibrium` of ``problem`` under each row of ``known_wrenches`` (B, 6) [N, N·m] in one
    kernel call: a (B,) bool array, row b the answer for ``problem.with_known_wrench(known_wrenches[b])``.
    ``pieces`` and ``max_pieces`` are as for :func:`evaluate`."""
    check_problem(problem)
    return fast.equilibrium_batch(problem, check_wrenches(known_wrenches),
                                  pieces=problem.pieces if pieces is None else Pieces.parse(pieces),
                                  max_pieces=check_max_pieces(max_pieces))


def evaluate(
    problem: Problem,
    *,
    method: str = "fast",
    pieces: Pieces | str | None = None,
    threshold: float | None = None,
    per_direction: bool = False,
    max_pieces: int = MAX_PIECES,
    progress: bool = False,
) -> Result:
    """The stability measure z of Maeda & Arai (Eq. 10-12) for ``problem``.

    ``z = min_i z_i`` over the directions ``l_i = M^½ u_i``. Each piece ``j`` of A holds the ray
    ``t l_i = Q_known + W_j C_j k``, ``τ_j = J_jᵀ C_j k``, ``k >= 0`` on an interval
    ``[a_ij, b_ij]`` of t, and ``z_i`` is, by the rule ``pieces``: the end of the chain of those
    intervals from 0 (``"union"``, Eq. 10 over the union A); ``max_j b_ij`` over the pieces with
    ``a_ij = 0`` (``"admissible"``, the paper's LP (11)-(12) with the admissibility rule); or
    ``b_i`` of one piece holding every contact (``"rigid"``, rigid-body statics). The disturbance
    at the limit of direction i is ``Q_dist = −z_i l_i``.

    ``problem`` is the problem (see :func:`stability.load_problem` to read one from a file).
    ``method`` is ``"fast"`` (the default: pruned search with basis certificates, caches per
    geometry) or ``"brute_force"`` (one fresh LP per direction per piece: the reference).
    ``pieces`` is ``"union"``, ``"admissible"`` or ``"rigid"`` (:class:`stability.Pieces`); None
    (the default): the problem's own (:attr:`Problem.pieces`, ``"union"`` unless it says
    otherwise).

    ``threshold`` answers "z >= threshold?" (``Result.meets_threshold``, up to a relative 1e-9),
    stopping as soon as that is known; ``z`` is then a bound (see :class:`Result`), unless
    ``per_direction`` asks for every value: it computes every ``z_i`` exactly (the fast path
    otherwise stops on a direction as soon as it cannot be the minimum).

    A problem whose decomposition of C_env has more candidate pieces than ``max_pieces`` (the
    brute force: more subsets to try) is refused (:class:`stability.pieces.TooManyPieces`, a
    :class:`GrasplessError`). They grow combinatorially: C(k, 3) for a support polygon of k
    vertices (16: 560, 32: 4,960, 64: 41,664). ``progress`` shows a progress bar (tqdm, on
    stderr) once the fast path has taken 3 s (only the fast path: the brute force is the
    reference, for small problems).
    """
    check_problem(problem)
    max_pieces = check_max_pieces(max_pieces)
    method = check_choice(method, "method", METHODS)
    rule = problem.pieces if pieces is None else Pieces.parse(pieces)
    threshold = check_threshold(threshold)
    per_direction = check_flag(per_direction, "per_direction")
    if threshold is not None:
        # "z >= t" up to a relative THRESHOLD_RTOL, so that t = z (from any path) answers yes.
        query = threshold - THRESHOLD_RTOL * abs(threshold)
    if method == "fast":
        if threshold is None:
            return fast.evaluate(problem, pieces=rule, per_direction=per_direction, max_pieces=max_pieces,
                                 progress=progress)
        result = fast.evaluate(problem, pieces=rule, threshold=query, per_direction=per_direction,
                               max_pieces=max_pieces, progress=progress)
        return dataclasses.replace(result, threshold=threshold)
    result = METHODS[method](problem, max_pieces=max_pieces, pieces=rule)
    if threshold is None:
        return result
    meets = result.feasible and (math.isinf(result.z) or result.z >= query)
    return dataclasses.replace(result, threshold=threshold, meets_threshold=meets)


def threshold_along(
    problem: Problem,
    disturbance: Any,
    *,
    method: str = "fast",
    pieces: Pieces | str | None = None,
    max_pieces: int = MAX_PIECES,
) -> np.ndarray | float:
    """The largest multiple ``s`` of a physical disturbance that the contacts of ``problem`` resist:
    every ``Q_dist = σ d`` with ``0 <= σ < s`` leaves the motion unchanged (z along that one direction).

    ``disturbance`` is ``d`` [N, N·m]: a wrench (6,) in the object frame, a force at the COM and a
    moment about it, or several as rows (K, 6); the answer is in units of ``d`` (N for a unit
    force, N·m for a unit moment), one per row, ``inf`` where no multiple breaks the motion and
    ``nan`` when the problem is infeasible. It is Eq. (12) along the ray ``l = −d / ‖d‖_M``
    (``u = −M^-½ d / ‖M^-½ d‖``, the disturbance being ``−z l``): ``s = z / ‖d‖_M``, with
    ``‖d‖_M = √(dᵀ M⁻¹ d)``. ``method``, ``pieces`` and ``max_pieces`` are as for :func:`evaluate`.

    >>> import stability
    >>> p = stability.load_problem("examples/paper/stationary.json")
    >>> round(float(stability.threshold_along(p, [1, 0, 0, 0, 0, 0])), 4)  # μ m g along an edge [N]
    1.96
    """
    check_problem(problem)
    single = isinstance(disturbance, (list, tuple, np.ndarray)) and len(disturbance) == 6 and all(
        np.ndim(x) == 0 for x in disturbance)
    rows = check_array([disturbance] if single else disturbance, "disturbance", (None, 6),
                       "a wrench [fx, fy, fz, mx, my, mz] or a list of them")
    if len(rows) == 0 or np.any(np.abs(rows).max(axis=1) == 0.0):
        raise GrasplessError("Expected nonzero wrenches", "disturbance")
    inverse_sqrt = np.linalg.inv(sqrt_psd(problem.mass_matrix))
    weighted = rows @ inverse_sqrt  # M^-½ d (M^-½ is symmetric)
    norms = np.linalg.norm(weighted, axis=1)
    along = dataclasses.replace(problem, directions=-weighted / norms[:, None])
    result = evaluate(along, method=method, pieces=pieces, per_direction=True, max_pieces=max_pieces)
    values = result.direction_values / norms
    return float(values[0]) if single else values
