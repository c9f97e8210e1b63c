"""Unit-free LPs: the row scaling every backend applies before calling HiGHS.

HiGHS's tolerances are absolute (1e-7), so LPs in raw units give answers that depend on the units
(a 0.1 mg object, positions in mm). The wrench rows are multiplied by ``M^-½`` (the direction
column becomes the unit-free ``u_i``), each torque row is divided by its largest coefficient,
every column by its norm, and the right-hand side by its size ``s``; the LP then returns
``z' = z / s``. None of this changes the feasible set, so ``z = s z'`` exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contacts import ContactPoint
from .directions import sqrt_psd


@dataclass(frozen=True, eq=False)
class LpScaling:
    """Row transformation ``R`` (block ``M^-½``, ``diag(1/ρ)``) and right-hand-side size ``s``."""

    wrench_rows: np.ndarray  # (6, 6): M^-½
    torque_rows: np.ndarray  # (r,): 1/ρ
    rhs_scale: float  # s

    @classmethod
    def for_problem(cls, points: list[ContactPoint], mass_matrix: np.ndarray, known_wrench: np.ndarray) -> LpScaling:
        w = np.linalg.inv(sqrt_psd(mass_matrix))
        rho = [np.abs(p.jacobian.T @ p.edges).max(axis=1) for p in points if not p.in_env]
        rho = np.concatenate(rho) if rho else np.zeros(0)
        t = 1.0 / np.where(rho > 0.0, rho, 1.0)
        tau = np.concatenate([p.torque for p in points if not p.in_env]) if rho.size else np.zeros(0)
        size = max(float(np.abs(w @ known_wrench).max()), float(np.abs(t * tau).max(initial=0.0)))
        return cls(w, t, size if size > 0.0 else 1.0)

    def rows(self, a: np.ndarray) -> np.ndarray:
        """``R a`` for a matrix (or vector) whose first 6 rows are wrench rows."""
        return np.concatenate([self.wrench_rows @ a[:6], (a[6:].T * self.torque_rows).T])

    def rhs(self, rhs: np.ndarray) -> np.ndarray:
        return self.rows(rhs) / self.rhs_scale

    def direction(self, l: np.ndarray) -> np.ndarray:
        """The scaled ray of ``l`` (6,) or of rows (N, 6): ``M^-½ l``, i.e. ``u_i``."""
        return l @ self.wrench_rows.T


def normalize_columns(a: np.ndarray) -> np.ndarray:
    """Each column divided by its norm (zero columns kept): k' = ‖a_k‖ k leaves z unchanged."""
    norms = np.linalg.norm(a, axis=0)
    return a / np.where(norms > 0.0, norms, 1.0)
