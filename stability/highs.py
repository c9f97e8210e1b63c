"""Thin helpers around highspy (HiGHS), the exact LP solver of the measure."""

from __future__ import annotations

from functools import lru_cache

import highspy
import numpy as np

from .errors import SolverError
from .quiet import c_stdout_closed

INF = highspy.kHighsInf
Status = highspy.HighsModelStatus
BASIC = highspy.HighsBasisStatus.kBasic
#: Primal and dual feasibility tolerance of every LP (HiGHS's default is 1e-7).
FEASIBILITY_TOL = 1e-9
LOWER = highspy.HighsBasisStatus.kLower


@lru_cache(maxsize=1)
def _silence_banner() -> None:
    """HiGHS prints its banner to the C-level stdout at the first ``Highs()`` of a process, whatever
    ``output_flag`` says; construct that first one with stdout closed so JSON output stays clean."""
    with c_stdout_closed():
        highspy.Highs()


def new_solver(presolve: bool = True) -> highspy.Highs:
    """A silent, single-threaded HiGHS instance with the tolerances :data:`FEASIBILITY_TOL`.

    ``presolve`` off (``presolve=False``) keeps warm starts and reports unboundedness exactly.
    """
    _silence_banner()
    h = highspy.Highs()
    h.setOptionValue("output_flag", False)
    # One thread: the LPs are tiny, and HiGHS's thread pool costs ~200 us per run (measured).
    h.setOptionValue("threads", 1)
    # The LPs are unit-free (stability.scaling), so tight tolerances are meaningful; they keep
    # admissibility decisions at a support's tipping point the same in every backend.
    h.setOptionValue("primal_feasibility_tolerance", FEASIBILITY_TOL)
    h.setOptionValue("dual_feasibility_tolerance", FEASIBILITY_TOL)
    if not presolve:
        h.setOptionValue("presolve", "off")
    return h


def pass_lp(
    h: highspy.Highs,
    cost: np.ndarray,
    a: np.ndarray,
    row_lower: np.ndarray,
    row_upper: np.ndarray,
    col_lower: np.ndarray,
    col_upper: np.ndarray,
    maximize: bool,
) -> None:
    """Load the LP ``opt costᵀx s.t. row_lower <= A x <= row_upper, col_lower <= x <= col_upper``
    (``A`` dense, stored column-wise with its explicit zeros dropped) into a solver.

    ``h`` is the HiGHS instance the model is passed to (see :func:`new_solver`); ``cost`` the
    objective coefficients, one per column; ``a`` the dense constraint matrix ``A`` (rows x
    columns). ``row_lower`` and ``row_upper`` bound ``A x``, one per row (``-INF`` / ``INF`` for
    none); ``col_lower`` and ``col_upper`` bound ``x``, one per column. ``maximize`` True
    maximizes the objective, False minimizes it.

    Raises :class:`SolverError` when HiGHS refuses the model.
    """
    lp = highspy.HighsLp()
    lp.num_row_, lp.num_col_ = a.shape
    lp.col_cost_ = np.asarray(cost, dtype=float)
    lp.col_lower_ = np.asarray(col_lower, dtype=float)
    lp.col_upper_ = np.asarray(col_upper, dtype=float)
    lp.row_lower_ = np.asarray(row_lower, dtype=float)
    lp.row_upper_ = np.asarray(row_upper, dtype=float)
    lp.sense_ = highspy.ObjSense.kMaximize if maximize else highspy.ObjSense.kMinimize
    nz = a.T != 0.0  # column-major walk
    lp.a_matrix_.format_ = highspy.MatrixFormat.kColwise
    lp.a_matrix_.start_ = np.concatenate([[0], np.cumsum(nz.sum(axis=1))]).astype(np.int32)
    lp.a_matrix_.index_ = np.nonzero(nz)[1].astype(np.int32)
    lp.a_matrix_.value_ = a.T[nz]
    status = h.passModel(lp)
    if status == highspy.HighsStatus.kError:
        raise SolverError("HiGHS refused the LP model", None)


def solve_fresh(cost: np.ndarray, a: np.ndarray, rhs: np.ndarray, z_upper: float) -> tuple[Status, float]:
    """``max costᵀx s.t. A x = rhs, 0 <= x``, the last variable (z) at most ``z_upper``, in a fresh
    model with presolve (then without, when presolve cannot tell unbounded from infeasible):
    (status, objective).

    ``cost`` holds the objective coefficients (one per column of ``a``), ``a`` is the dense
    constraint matrix ``A`` and ``rhs`` the right-hand side of its equality rows.
    """
    n = a.shape[1]
    for presolve in (True, False):
        h = new_solver(presolve=presolve)
        upper = np.full(n, INF)
        upper[-1] = z_upper
        pass_lp(h, cost, a, rhs, rhs, np.zeros(n), upper, maximize=True)
        status = solve(h)
        if status != Status.kUnboundedOrInfeasible:
            break
    return status, objective(h)


_FINAL = {Status.kOptimal, Status.kInfeasible, Status.kUnbounded, Status.kUnboundedOrInfeasible}


#: The feasibility tolerances of the last retry (HiGHS's defaults): a ray that grazes a piece
#: within 1e-9 of its boundary (a support tilted by 1e-5 rad) left every other variant without a
#: verdict, and at 1e-7 HiGHS settles it.
RELAXED_TOL = 1e-7
#: Retries for a run that ends without a verdict: (options, values while retrying, values after).
_RETRIES = (None, (("simplex_strategy",), (4,), (1,)), (("presolve",), ("on",), ("off",)),
            (("solver",), ("ipm",), ("choose",)),
            (("primal_feasibility_tolerance", "dual_feasibility_tolerance"), (RELAXED_TOL, RELAXED_TOL),
             (FEASIBILITY_TOL, FEASIBILITY_TOL)))


def solve(h: highspy.Highs) -> Status:
    """Run HiGHS on the model loaded in ``h`` and return its model status.

    A warm-started dual simplex sometimes ends without a verdict (``kUnknown``, seen on random
    problems with many fingers): it is retried from scratch, then with the primal simplex, then
    with presolve, then with the interior-point solver (which settles the barely infeasible
    equilibrium LPs of a box tilted by ~1e-5 rad, where every simplex variant gave up), then with
    HiGHS's default tolerances (:data:`RELAXED_TOL`).
    """
    h.run()
    status = h.getModelStatus()
    for retry in _RETRIES:
        if status in _FINAL:
            break
        options, trying, after = retry if retry is not None else ((), (), ())
        for option, value in zip(options, trying):
            h.setOptionValue(option, value)
        h.clearSolver()
        h.run()
        status = h.getModelStatus()
        for option, value in zip(options, after):
            h.setOptionValue(option, value)
    return status


def objective(h: highspy.Highs) -> float:
    """The objective value of the last run of ``h``."""
    return float(h.getInfo().objective_function_value)
