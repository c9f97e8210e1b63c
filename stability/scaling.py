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
- each ray ``R l_i`` (``l_i = M^½ u_i``) is divided by its largest entry ``1 / c_i``.

The LP of direction i then returns ``z'' = z_i / (s c_i)``, so ``z_i = s c_i z''`` exactly.

The rays mix ``√m`` (force rows) and ``√I / L`` (moment rows): when the radii of gyration of
``M`` and ``L`` differ by many orders of magnitude, part of every ray is below what HiGHS resolves
(it drops coefficients under 1e-9). :func:`check_conditioning` refuses such problems with the
reason.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .contacts import ContactPoint
from .errors import GrasplessError

#: Largest spread of the radii of gyration of ``M`` and the lever scale (the largest of them over
#: the smallest): a ray's parts then stay above 1e-8 of its largest entry, ten times what HiGHS
#: keeps (1e-9). (On Section 6's problems z stays exact far beyond, but there the dropped part
#: never limits z; it could.)
MAX_GYRATION_RATIO = 1e8


def gyration_radii(mass_matrix: np.ndarray) -> np.ndarray:
    """The radii of gyration ``ρ = √(λ(I_com) / m)`` [m] of ``M`` (its blocks, for a general M).

    ``mass_matrix`` is the 6 x 6 M; ``m`` is the smallest eigenvalue of its force block.
    """
    m = np.linalg.eigvalsh(mass_matrix[:3, :3]).min()
    return np.sqrt(np.linalg.eigvalsh(mass_matrix[3:, 3:]) / m)


def lever_scale(reach: float, mass_matrix: np.ndarray) -> float:
    """``L`` [m]: ``reach``, the largest distance of a contact point from the COM, or the largest
    radius of gyration of ``M`` (``mass_matrix``, 6 x 6) when every contact is at the COM (then no
    contact has a moment).

    Not larger: the moment rows of the contacts would shrink by ``reach / L``, and with them the
    precision of every equilibrium decision."""
    return reach if reach > 0.0 else float(gyration_radii(mass_matrix).max())


def gyration_ratio(mass_matrix: np.ndarray, lever: float) -> float:
    """The spread of ``diag(1, 1/L) M^½``'s singular values (the largest over the smallest), which is
    that of ``{L, ρ_1, ρ_2, ρ_3}`` for a body ``diag(m I, I_com)``.

    ``mass_matrix`` is the 6 x 6 M and ``lever`` the lever scale ``L`` [m] (:func:`lever_scale`).
    """
    rows = np.concatenate([np.ones(3), np.full(3, 1.0 / lever)])
    w = np.linalg.eigvalsh(rows[:, None] * mass_matrix * rows[None, :])
    return float(np.sqrt(w.max() / w.min()))


def check_conditioning(lever: float, mass_matrix: np.ndarray) -> None:
    """Refuse a mass matrix whose radii of gyration are too far from the contacts' lever arm ``lever`` [m].

    ``mass_matrix`` is the 6 x 6 M; raises :class:`GrasplessError` when :func:`gyration_ratio`
    exceeds :data:`MAX_GYRATION_RATIO`.
    """
    ratio = gyration_ratio(mass_matrix, lever)
    if ratio > MAX_GYRATION_RATIO:
        rho = gyration_radii(mass_matrix)
        raise GrasplessError(
            f"Expected radii of gyration sqrt(I/m) and the contacts' lever arm ({lever:.3g} m) within a factor "
            f"{MAX_GYRATION_RATIO:g} of each other, got radii of {rho.min():.3g} to {rho.max():.3g} m (a spread of "
            f"{ratio:.3g}): the LPs cannot resolve that; check the units of the mass and the inertia (and the "
            f"contact positions)",
            "mass_matrix",
        )


@dataclass(frozen=True, eq=False)
class LpScaling:
    """Row transformation ``R`` (``diag(1, 1/L)``, ``diag(1/ρ)``) and right-hand-side size ``s``."""

    wrench_rows: np.ndarray  # (6,): 1 (force rows), 1/L (moment rows)
    torque_rows: np.ndarray  # (r,): 1/ρ
    rhs_scale: float  # s

    @classmethod
    def for_problem(cls, points: list[ContactPoint], lever: float, known_wrench: np.ndarray) -> LpScaling:
        """The scaling of a problem's LPs (``lever``: its :func:`lever_scale` [m]).

        ``points`` are the problem's contact points (the force fingers' rows ``Jᵀ C`` give the
        torque rows' factors) and ``known_wrench`` [N, N·m] its Q_known (6,), which with the
        fingers' torques sets the right-hand-side size ``s``.
        """
        w = np.concatenate([np.ones(3), np.full(3, 1.0 / lever)])
        rho = [np.abs(p.jacobian.T @ p.edges).max(axis=1) for p in points if not p.in_env]
        rho = np.concatenate(rho) if rho else np.zeros(0)
        t = 1.0 / np.where(rho > 0.0, rho, 1.0)
        tau = np.concatenate([p.torque for p in points if not p.in_env]) if rho.size else np.zeros(0)
        size = max(float(np.abs(w * known_wrench).max()), float(np.abs(t * tau).max(initial=0.0)))
        return cls(w, t, size if size > 0.0 else 1.0)

    def rows(self, a: np.ndarray) -> np.ndarray:
        """``R a`` for ``a``, a matrix (or vector) whose first 6 rows are wrench rows and whose
        other rows are the force fingers' torque rows."""
        return np.concatenate([(a[:6].T * self.wrench_rows).T, (a[6:].T * self.torque_rows).T])

    def rhs(self, rhs: np.ndarray) -> np.ndarray:
        """The scaled right-hand side ``R rhs / s`` of ``rhs``, a vector laid out as for :meth:`rows`."""
        return self.rows(rhs) / self.rhs_scale

    def direction(self, l: np.ndarray) -> tuple[np.ndarray, np.ndarray | float]:
        """The scaled ray ``c R l`` of ``l`` (6,), or of each row of (N, 6), and its factor ``c``
        (1 / the largest entry of ``R l``): ``z = s c z''``."""
        r = l * self.wrench_rows
        largest = np.abs(r).max(axis=-1, keepdims=True)
        c = 1.0 / np.where(largest > 0.0, largest, 1.0)  # 0: the equilibrium LP's ray
        return r * c, (c[..., 0] if c.ndim > 1 else float(c[0]))


def normalize_columns(a: np.ndarray) -> np.ndarray:
    """Each column of ``a`` divided by its norm (zero columns kept): ``k' = ‖a_k‖ k`` leaves z unchanged."""
    norms = np.linalg.norm(a, axis=0)
    return a / np.where(norms > 0.0, norms, 1.0)
