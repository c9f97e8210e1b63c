"""Polyhedral Coulomb friction cones (Section 3.2 of Maeda & Arai)."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from .vec import cross, norm

#: A contact sticks when its tangential speed is at most this fraction of the motion's speed
#: scale (``|v| + |ω| L``, L the farthest contact point from the COM): unit-free, so a push at
#: 1e-12 m/s slides like one at 1 m/s. Not tighter: contact points from geometry (coal patches,
#: composed poses) are exact to about 1e-9 of the object's size, and the ends of an edge the
#: object tilts about then move at about 1e-9 of the motion's speed: they must stick.
STICKING_RTOL = 1e-7


def tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Tangent directions ``(t1, t2)`` of the unit ``normal`` (a 3-vector).

    ``t1`` is the unit projection of x̂ on the tangent plane (ŷ instead when
    ``|n·x̂| > 0.9``) and ``t2 = n × t1``, so ``(t1, t2, n)`` is right-handed.
    """
    axis = np.array([0.0, 1.0, 0.0]) if abs(normal[0]) > 0.9 else np.array([1.0, 0.0, 0.0])
    t1 = axis - (axis @ normal) * normal
    t1 /= np.linalg.norm(t1)
    return t1, cross(normal, t1)


def cone_edges(normal: np.ndarray, friction: float, edges: int) -> np.ndarray:
    """Unit edges of the polyhedral friction cone, as columns of a 3 x ``edges`` matrix.

    ``c_k = normalize(n + μ (cos θ_k t1 + sin θ_k t2))`` with ``θ_k = 2πk/s``, where ``n`` is the
    unit contact ``normal`` (pointing into the object), ``μ`` the Coulomb coefficient ``friction``
    (unitless), ``s`` the number of ``edges`` and ``(t1, t2)`` the :func:`tangent_basis` of ``n``.
    """
    t1, t2 = tangent_basis(normal)
    theta = 2.0 * np.pi * np.arange(edges) / edges
    c = normal[:, None] + friction * (np.outer(t1, np.cos(theta)) + np.outer(t2, np.sin(theta)))
    return c / np.linalg.norm(c, axis=0)


def tangential(velocity: np.ndarray, normal: np.ndarray) -> np.ndarray:
    """The part of ``velocity`` in the tangent plane of ``normal``."""
    return velocity - (velocity @ normal) * normal


def sliding_edge(normal: np.ndarray, friction: float, v_tangential: np.ndarray) -> np.ndarray:
    """The single cone edge ``c' = normalize(n − μ v̂)`` opposing the sliding velocity, as a 3 x 1 matrix.

    ``n`` is the unit contact ``normal``, ``μ`` the Coulomb coefficient ``friction`` and ``v̂`` the
    unit direction of ``v_tangential`` [m/s], the nonzero tangential velocity of the object point
    relative to the touching body.
    """
    v_hat = v_tangential / norm(v_tangential)
    c = normal - friction * v_hat
    return (c / norm(c))[:, None]


def contact_edges(
    normal: np.ndarray, friction: float, edges: int, velocity: np.ndarray | None, speed_scale: float = 0.0
) -> np.ndarray:
    """Cone edges of a contact whose object point moves with ``velocity`` relative to the touching body.

    Sticking (no velocity, or a tangential speed of at most :data:`STICKING_RTOL` times
    ``speed_scale`` [m/s], the speed scale of the motion) gives the full cone, sliding gives the
    single edge opposing the motion (:func:`sliding_edge`). ``normal`` is the unit contact normal,
    ``friction`` the Coulomb coefficient μ and ``edges`` the edge count of the full cone (see
    :func:`cone_edges`). A full cone is remembered by its normal's bits, μ and the
    edge count (every problem of a planner has the same table and fingers): read-only, shared.
    """
    if velocity is not None:
        vt = tangential(velocity, normal)
        if norm(vt) > STICKING_RTOL * speed_scale:
            return sliding_edge(normal, friction, vt)
    return _full_cone(normal.tobytes(), float(friction), int(edges))


@lru_cache(maxsize=256)
def _full_cone(normal: bytes, friction: float, edges: int) -> np.ndarray:
    out = cone_edges(np.frombuffer(normal, dtype=float), friction, edges)
    out.setflags(write=False)
    return out
