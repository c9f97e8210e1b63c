"""The paper's check for excessive internal force (Section 5.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import highs
from .contacts import ContactPoint
from .errors import SolverError
from .pieces import union_matrix
from .scaling import normalize_columns

#: Largest ``1ᵀk`` (with ``0 <= k <= 1`` on unit columns) still taken as no internal force.
INTERNAL_FORCE_TOL = 1e-6


def admits_internal_force(points: list[ContactPoint]) -> bool:
    """Whether the contact ``points`` together can squeeze the object without bound.

    True when a nonzero ``k >= 0`` has ``W C k = 0`` and ``Jᵀ C k = 0`` over all contact points,
    solved as ``max 1ᵀk`` over ``0 <= k <= 1`` on that null space (0 when there is none). All the
    points, not piece by piece: two exactly opposed contacts squeeze the object although Eq. (6)
    never puts their dependent normals in one piece.
    """
    a, _, _ = union_matrix(points)
    n = a.shape[1]
    if n == 0:
        return False
    a = normalize_columns(a)
    a = a / np.maximum(np.abs(a).max(axis=1, keepdims=True), 1e-300)
    zeros = np.zeros(len(a))
    h = highs.new_solver()
    highs.pass_lp(h, np.ones(n), a, zeros, zeros, np.zeros(n), np.ones(n), maximize=True)
    status = highs.solve(h)
    if status != highs.Status.kOptimal:
        raise SolverError("the internal-force LP", status)
    return highs.objective(h) > INTERNAL_FORCE_TOL


@dataclass(frozen=True, eq=False)
class InternalForceCheck:
    """The check, deferred until a result is asked for it (picklable, for worker processes)."""

    points: tuple[ContactPoint, ...]

    def __call__(self) -> bool:
        return bool(self.points) and admits_internal_force(list(self.points))
