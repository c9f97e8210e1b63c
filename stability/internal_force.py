"""The paper's check for excessive internal force (Section 5.1)."""

from __future__ import annotations

import numpy as np

from . import highs
from .pieces import Piece

#: Largest ``1ᵀk`` (with ``0 <= k <= 1``) still taken as no internal force.
INTERNAL_FORCE_TOL = 1e-6


def admits_internal_force(piece: Piece) -> bool:
    """Whether a nonzero ``k >= 0`` has ``W C k = 0`` and ``Jᵀ C k = 0``: the contacts of the piece
    could then squeeze the object with an unbounded internal force.

    Solved as ``max 1ᵀk`` over ``0 <= k <= 1`` on that null space (the maximum is 0 otherwise).
    """
    if piece.size == 0:
        return False
    a = np.vstack([piece.wrenches, piece.torque_map])
    zeros = np.zeros(len(a))
    h = highs.new_solver()
    highs.pass_lp(h, np.ones(piece.size), a, zeros, zeros, np.zeros(piece.size), np.ones(piece.size), maximize=True)
    status = highs.solve(h)
    if status != highs.Status.kOptimal:
        raise RuntimeError(f"HiGHS failed on the internal-force LP: {status}")
    return highs.objective(h) > INTERNAL_FORCE_TOL


def any_internal_force(pieces: list[Piece]) -> bool:
    return any(admits_internal_force(p) for p in pieces)
