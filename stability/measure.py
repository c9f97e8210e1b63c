"""The entry point of the measure: ``evaluate(problem, method=...)``."""

from __future__ import annotations

import dataclasses
import math

from .backends import brute_force, fast
from .errors import GrasplessError
from .pieces import MAX_PIECES
from .problem import Problem
from .result import Result
from .validation import check_integer, check_number

#: Relative tolerance of threshold queries: z >= t (1 - 1e-9) counts as z >= t.
THRESHOLD_RTOL = 1e-9

#: Backends by name: the main path and the plain reference it is checked against.
METHODS = {"fast": fast.evaluate, "brute_force": brute_force.evaluate}


def evaluate(
    problem: Problem,
    *,
    method: str = "fast",
    threshold: float | None = None,
    per_direction: bool = False,
    max_pieces: int = MAX_PIECES,
    progress: bool = False,
) -> Result:
    """The stability measure z of Maeda & Arai (Eq. 10-12) for ``problem``.

    ``z = min_i max_j z_ij`` where ``z_ij`` is the largest ``z >= 0`` with
    ``z l_i = Q_known + W_j C_j k``, ``τ_j = J_jᵀ C_j k``, ``k >= 0``, over the directions
    ``l_i = M^½ u_i`` and the pieces ``j`` of A that hold the undisturbed equilibrium.

    Parameters
    ----------
    problem:
        The problem (see :func:`stability.load_problem` to read one from a file).
    method:
        ``"fast"`` (the default: pruned search with basis certificates, caches per geometry) or
        ``"brute_force"`` (one fresh LP per direction per piece: the reference).
    threshold:
        Answer "z >= threshold?" (``Result.meets_threshold``, up to a relative 1e-9), stopping as
        soon as that is known; ``z`` is then a bound (see :class:`Result`), unless
        ``per_direction`` asks for every value.
    per_direction:
        Compute every ``z_i`` exactly (the fast path otherwise stops on a direction as soon as it
        cannot be the minimum).
    max_pieces:
        Refuse (:class:`stability.pieces.TooManyPieces`, a :class:`GrasplessError`) a problem whose
        decomposition of C_env has more candidate pieces (the brute force: more subsets to try).
        They grow combinatorially: C(k, 3) for a support polygon of k vertices (16: 560, 32:
        4,960, 64: 41,664).
    progress:
        Show a progress bar (tqdm, on stderr) once the fast path has taken 3 s (only the fast
        path: the brute force is the reference, for small problems).
    """
    if not isinstance(problem, Problem):
        raise GrasplessError(f"Expected a stability.Problem, got {type(problem).__name__}", "problem")
    max_pieces = check_integer(max_pieces, "max_pieces", minimum=1)
    if threshold is not None:
        threshold = check_number(threshold, "threshold")
        # "z >= t" up to a relative THRESHOLD_RTOL, so that t = z (from any path) answers yes.
        query = threshold - THRESHOLD_RTOL * abs(threshold)
    if method == "fast":
        if threshold is None:
            return fast.evaluate(problem, per_direction=per_direction, max_pieces=max_pieces, progress=progress)
        result = fast.evaluate(problem, threshold=query, per_direction=per_direction, max_pieces=max_pieces,
                               progress=progress)
        return dataclasses.replace(result, threshold=threshold)
    try:
        backend = METHODS[method]
    except KeyError:
        raise GrasplessError(f"Expected a method in {sorted(METHODS)}, got {method!r}", "method") from None
    result = backend(problem, max_pieces=max_pieces)
    if threshold is None:
        return result
    meets = result.feasible and (math.isinf(result.z) or result.z >= query)
    return dataclasses.replace(result, threshold=threshold, meets_threshold=meets)
