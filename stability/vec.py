"""Small-vector helpers for the problem set-up, which runs once per planner state."""

from __future__ import annotations

import math

import numpy as np


def norm(v: np.ndarray) -> float:
    """``np.linalg.norm(v)`` of ``v``, a float64 vector, bit for bit (numpy computes it as
    ``sqrt(v.dot(v))``), without its general path's overhead (about 2 µs a call)."""
    return math.sqrt(v.dot(v))


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a × b`` over the last axis (length 3), broadcasting; same result as ``np.cross``.

    ``a`` and ``b`` are arrays whose last axis has length 3 (a single 3-vector, rows of 3-vectors,
    or any broadcastable stack of them); the result has the broadcast shape.

    ``np.cross`` spends ~10 µs per call on axis handling, which dominated building a problem: two
    3-vectors are crossed in Python floats, a 3-vector with rows of b as one product with its
    skew matrix.
    """
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if a.shape == (3,):
        a0, a1, a2 = a.tolist()
        if b.shape == (3,):
            b0, b1, b2 = b.tolist()
            return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])
        if b.ndim == 2 and b.shape[1] == 3:
            return b @ np.array([[0.0, a2, -a1], [-a2, 0.0, a0], [a1, -a0, 0.0]])
    return np.stack(
        [
            a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1],
            a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2],
            a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0],
        ],
        axis=-1,
    )
