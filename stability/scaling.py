"""Unit-free LPs: the row and column scaling every backend applies before calling HiGHS.

HiGHS's tolerances are absolute (1e-9 here), so LPs in raw units give answers that depend on the
units (a 2 nm box, a 0.1 mg object, positions in mm). Any invertible row transformation ``R``
and positive column scaling leave the feasible set unchanged, so they are chosen for the
numbers alone:

- the moment rows are divided by the lever scale ``L`` (the farthest contact point from the
  COM), so that force and moment rows of the contacts' wrenches are of one size whatever the
  units and whatever the inertia (the equilibrium does not depend on ``M``);
- each torque row of a force finger is divided by its largest coefficient;
- every column is divided by its norm;
- the right-hand side is divided by its size ``s``;
- the rays ``R l_i`` (``l_i = M^½ u_i``) are divided by their common largest entry ``c⁻¹``.

The LP then returns ``z' = z / (s c)``, so ``z = s c z'`` exactly.

The rays mix ``√m`` (force rows) and ``√I / L`` (moment rows): when the radius of gyration of
``M`` differs from ``L`` by many orders of magnitude, one of the two parts of every ray is below
what the LP resolves. :func:`check_conditioning` refuses such problems with the reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contacts import ContactPoint
from .errors import GrasplessError

#: Largest ratio between the radii of gyration of ``M`` and the lever scale (either way): rays
#: then keep parts of at least 1e-10 of their largest entry, above the smallest coefficient
#: HiGHS keeps (1e-12). Measured on Section 6's problems: z equals its limit to 1e-15 up to
#: 1e16, but below 1e-12 HiGHS would drop a part that could be the one that limits z.
MAX_GYRATION_RATIO = 1e10


def lever_scale(points: list[ContactPoint], mass_matrix: np.ndarray) -> float:
    """``L`` [m]: the largest distance of a contact point from the COM, or the largest radius of
    gyration of ``M`` when every contact is at the COM (then no contact has a moment)."""
    reach = max((float(np.linalg.norm(p.p_in_object)) for p in points), default=0.0)
    if reach > 0.0:
        return reach
    return float(np.sqrt(np.linalg.eigvalsh(mass_matrix[3:, 3:]).max() / np.linalg.eigvalsh(mass_matrix[:3, :3]).min()))


def gyration_ratio(mass_matrix: np.ndarray, lever: float) -> float:
    """The spread of ``diag(1, 1/L) M^½``'s singular values: ``max(ρ_max / L, L / ρ_min)`` for a
    body ``diag(m I, I_com)`` with radii of gyration ``ρ = √(λ(I_com) / m)``."""
    rows = np.concatenate([np.ones(3), np.full(3, 1.0 / lever)])
    w = np.linalg.eigvalsh(rows[:, None] * mass_matrix * rows[None, :])
    return float(np.sqrt(w.max() / w.min()))


def check_conditioning(points: list[ContactPoint], mass_matrix: np.ndarray) -> None:
    """Refuse a mass matrix whose radii of gyration are too far from the contacts' lever arms."""
    lever = lever_scale(points, mass_matrix)
    ratio = gyration_ratio(mass_matrix, lever)
    if ratio > MAX_GYRATION_RATIO:
        m = np.linalg.eigvalsh(mass_matrix[:3, :3]).min()
        rho = np.sqrt(np.linalg.eigvalsh(mass_matrix[3:, 3:]) / m)
        raise GrasplessError(
            f"Expected radii of gyration sqrt(I/m) within {MAX_GYRATION_RATIO:g} times the contacts' lever arm "
            f"({lever:.3g} m), got {rho.min():.3g} to {rho.max():.3g} m (a ratio of {ratio:.3g}): the measure would be "
            f"numerically meaningless; check the units of the mass and the inertia",
            "mass_matrix",
        )


@dataclass(frozen=True, eq=False)
class LpScaling:
    """Row transformation ``R`` (``diag(1, 1/L)``, ``diag(1/ρ)``), right-hand-side size ``s`` and
    ray factor ``c``."""

    wrench_rows: np.ndarray  # (6,): 1 (force rows), 1/L (moment rows)
    torque_rows: np.ndarray  # (r,): 1/ρ
    rhs_scale: float  # s
    ray_scale: float  # c

    @classmethod
    def for_problem(
        cls, points: list[ContactPoint], mass_matrix: np.ndarray, known_wrench: np.ndarray, directions: np.ndarray
    ) -> LpScaling:
        """The scaling of a problem's LPs; ``directions`` are the rays ``l_i`` (N, 6) [N, N·m]."""
        w = np.concatenate([np.ones(3), np.full(3, 1.0 / lever_scale(points, mass_matrix))])
        rho = [np.abs(p.jacobian.T @ p.edges).max(axis=1) for p in points if not p.in_env]
        rho = np.concatenate(rho) if rho else np.zeros(0)
        t = 1.0 / np.where(rho > 0.0, rho, 1.0)
        tau = np.concatenate([p.torque for p in points if not p.in_env]) if rho.size else np.zeros(0)
        size = max(float(np.abs(w * known_wrench).max()), float(np.abs(t * tau).max(initial=0.0)))
        reach = float(np.abs(directions * w).max(initial=0.0))
        return cls(w, t, size if size > 0.0 else 1.0, 1.0 / reach if reach > 0.0 else 1.0)

    @property
    def z_scale(self) -> float:
        """``s c``: z of the problem from ``z'`` of its scaled LP."""
        return self.rhs_scale * self.ray_scale

    def rows(self, a: np.ndarray) -> np.ndarray:
        """``R a`` for a matrix (or vector) whose first 6 rows are wrench rows."""
        return np.concatenate([(a[:6].T * self.wrench_rows).T, (a[6:].T * self.torque_rows).T])

    def rhs(self, rhs: np.ndarray) -> np.ndarray:
        return self.rows(rhs) / self.rhs_scale

    def direction(self, l: np.ndarray) -> np.ndarray:
        """The scaled ray ``c R l`` of ``l`` (6,) or of rows (N, 6)."""
        return l * (self.ray_scale * self.wrench_rows)


def normalize_columns(a: np.ndarray) -> np.ndarray:
    """Each column divided by its norm (zero columns kept): k' = ‖a_k‖ k leaves z unchanged."""
    norms = np.linalg.norm(a, axis=0)
    return a / np.where(norms > 0.0, norms, 1.0)
