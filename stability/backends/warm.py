"""One warm-started HiGHS model per piece, every direction solved (the first main path, kept for comparison).

The LP of Eq. (12) (``pieces.ray_lp``) is built once per piece; for each direction only the six
coefficients of the ``z`` column change, so the simplex restarts from the previous direction's
optimal basis. The same
model with ``z`` fixed at 0 tests whether the piece holds the undisturbed equilibrium.
"""

from __future__ import annotations

import math

import numpy as np

from .. import highs
from ..directions import disturbance_directions
from ..internal_force import any_internal_force
from ..pieces import Piece, enumerate_pieces, ray_lp
from ..problem import Problem
from ..result import Result, summarize


class PieceModel:
    """The ray-shooting LP of one piece, kept in one HiGHS instance."""

    def __init__(self, piece: Piece, known_wrench: np.ndarray, first_direction: np.ndarray):
        cost, a, rhs = ray_lp(piece, known_wrench, first_direction)
        n = piece.size
        self.z_col = n
        self.h = highs.new_solver(presolve=False)
        upper = np.full(n + 1, highs.INF)
        highs.pass_lp(self.h, cost, a, rhs, rhs, np.zeros(n + 1), upper, maximize=True)
        self.solves = 0

    def holds_equilibrium(self) -> bool:
        """Whether ``−Q_known`` is in the piece (the LP with ``z = 0`` is feasible)."""
        self.h.changeColBounds(self.z_col, 0.0, 0.0)
        status = self._solve()
        self.h.changeColBounds(self.z_col, 0.0, highs.INF)
        if status == highs.Status.kOptimal:
            return True
        if status == highs.Status.kInfeasible:
            return False
        raise RuntimeError(f"HiGHS failed on the equilibrium LP: {status}")

    def ray(self, direction: np.ndarray) -> float:
        """``z_ij``: how far along ``direction`` from ``−Q_known`` the piece reaches (inf if unbounded)."""
        for row in range(6):
            self.h.changeCoeff(row, self.z_col, -float(direction[row]))
        status = self._solve()
        if status == highs.Status.kOptimal:
            return highs.objective(self.h)
        # The z = 0 point is feasible (the piece holds the equilibrium), so "unbounded or
        # infeasible" can only be unbounded.
        if status in (highs.Status.kUnbounded, highs.Status.kUnboundedOrInfeasible):
            return math.inf
        raise RuntimeError(f"HiGHS failed on a ray LP: {status}")

    def _solve(self) -> highs.Status:
        self.solves += 1
        return highs.solve(self.h)


def evaluate(problem: Problem) -> Result:
    """Evaluate z and every z_i with warm-started per-piece models (no pruning, no certificates)."""
    points = problem.contact_points()
    directions = disturbance_directions(problem.directions, problem.mass_matrix)
    candidates = enumerate_pieces(points)
    admissible: list[Piece] = []
    columns = []
    solves = 0
    for piece in candidates:
        model = PieceModel(piece, problem.known_wrench, directions[0])
        if model.holds_equilibrium():
            admissible.append(piece)
            columns.append([model.ray(d) for d in directions])
        solves += model.solves
    values = np.max(np.array(columns), axis=0) if columns else np.zeros(0)
    return summarize(
        values,
        directions,
        points,
        [p.members for p in admissible],
        len(candidates),
        lambda: any_internal_force(admissible),
        "warm",
        solves,
    )
