"""The entry point of the measure: ``evaluate(problem, method=...)``."""

from __future__ import annotations

from .backends import brute_force, fast
from .errors import GrasplessError
from .problem import Problem
from .result import Result

#: Backends by name: the main path and the plain reference it is checked against.
METHODS = {"fast": fast.evaluate, "brute_force": brute_force.evaluate}


def evaluate(problem: Problem, *, method: str = "fast") -> Result:
    """The stability measure z of Maeda & Arai (Eq. 10-12) for ``problem``.

    ``z = min_i max_j z_ij`` where ``z_ij`` is the largest ``z >= 0`` with
    ``z l_i = Q_known + W_j C_j k``, ``τ_j = J_jᵀ C_j k``, ``k >= 0``, over the directions
    ``l_i = M^½ u_i`` and the pieces ``j`` of A that hold the undisturbed equilibrium.

    Parameters
    ----------
    problem:
        The problem (see :func:`stability.load_problem` to read one from a file).
    method:
        ``"fast"`` (warm-started HiGHS models, the default) or ``"brute_force"`` (one fresh LP per
        direction per piece, the reference).
    """
    if not isinstance(problem, Problem):
        raise GrasplessError(f"Expected a stability.Problem, got {type(problem).__name__}", "problem")
    try:
        backend = METHODS[method]
    except KeyError:
        raise GrasplessError(f"Expected a method in {sorted(METHODS)}, got {method!r}", "method") from None
    return backend(problem)
