"""Dubins paths as segments: which arcs and lines (and how long) join two headings.

OMPL's ``DubinsStateSpace`` plans with these paths, but its Python bindings expose only a path's
length, not its segments, and the stability of a push depends on the segment: a straight push
and a left or right arc of radius ρ are three different constant twists of the object. This
module solves the six Dubins words (Shkel & Lumelsky, 2001) for the segments; the tests check
the lengths against OMPL's ``distance`` and the poses against its ``interpolate``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

TWO_PI = 2 * math.pi
#: Curvature sign of each segment kind: left (counter-clockwise), straight, right.
TURN = {"L": 1, "S": 0, "R": -1}
#: Segments shorter than this, times the radius, are dropped (OMPL's DUBINS_EPS is 1e-6).
MIN_LENGTH = 1e-9
#: Normalized angles within this of 2π (or of 0 from below) are 0: a target exactly on one arc
#: otherwise gains a full circle from rounding (OMPL snaps the same way).
SNAP = 5e-7


@dataclass(frozen=True)
class Segment:
    """One piece of a Dubins path: ``kind`` in L, S, R and its ``length`` [m] along the path."""

    kind: str
    length: float


def _wrap(angle: float) -> float:
    """``angle`` in [0, 2π), with values a rounding error below 0 or 2π set to 0."""
    r = angle % TWO_PI
    return 0.0 if r > TWO_PI - SNAP else r


def _best_word(d: float, a: float, b: float) -> tuple[str, float, float, float]:
    """The shortest Dubins word and its normalized lengths (t, p, q) for radius 1.

    Written out word by word, in two calls (not one per word): the planner calls it for every new
    motion cost, so its Python overhead is the planner's speed.
    """
    sa, sb, ca, cb = math.sin(a), math.sin(b), math.cos(a), math.cos(b)
    cab = ca * cb + sa * sb  # cos(a - b)
    best = _csc_word(d, a, b, sa, sb, ca, cb, cab)
    best = _ccc_word(d, a, b, sa, sb, ca, cb, cab, best)
    return best[0], best[2], best[3], best[4]


def _csc_word(d: float, a: float, b: float, sa: float, sb: float, ca: float, cb: float,
              cab: float) -> tuple[str, float, float, float, float]:
    """The shortest of LSL, RSR, LSR and RSL as (word, length, t, p, q) (``""``, inf: none)."""
    best = ("", math.inf, 0.0, 0.0, 0.0)
    # LSL and RSR: when both arcs lie on one circle (p = 0) the tangent direction is undefined
    # and splitting the turn between t and q could add a full circle: turn it all in t.
    p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
    if p2 >= -SNAP:
        if p2 <= SNAP * SNAP:
            t, p, q = _wrap(b - a), 0.0, 0.0
        else:
            tmp = math.atan2(cb - ca, d + sa - sb)
            t, p, q = _wrap(tmp - a), math.sqrt(p2), _wrap(b - tmp)
        if t + p + q < best[1]:
            best = ("LSL", t + p + q, t, p, q)
    p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
    if p2 >= -SNAP:
        if p2 <= SNAP * SNAP:
            t, p, q = _wrap(a - b), 0.0, 0.0
        else:
            tmp = math.atan2(ca - cb, d - sa + sb)
            t, p, q = _wrap(a - tmp), math.sqrt(p2), _wrap(tmp - b)
        if t + p + q < best[1]:
            best = ("RSR", t + p + q, t, p, q)
    p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        t, q = _wrap(tmp - a), _wrap(tmp - b % TWO_PI)
        if t + p + q < best[1]:
            best = ("LSR", t + p + q, t, p, q)
    p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
    if p2 >= 0:
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        t, q = _wrap(a - tmp), _wrap(b - tmp)
        if t + p + q < best[1]:
            best = ("RSL", t + p + q, t, p, q)
    return best


def _ccc_word(d: float, a: float, b: float, sa: float, sb: float, ca: float, cb: float, cab: float,
              best: tuple[str, float, float, float, float]) -> tuple[str, float, float, float, float]:
    """``best`` (word, length, t, p, q), or RLR or LRL where shorter."""
    c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
    if abs(c) <= 1:
        p = _wrap(TWO_PI - math.acos(c))
        t = _wrap(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        q = _wrap(a - b - t + p)
        if t + p + q < best[1]:
            best = ("RLR", t + p + q, t, p, q)
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8
    if abs(c) <= 1:
        p = _wrap(TWO_PI - math.acos(c))
        t = _wrap(-a + math.atan2(cb - ca, d + sa - sb) + p / 2)
        q = _wrap(b - a - t + p)
        if t + p + q < best[1]:
            best = ("LRL", t + p + q, t, p, q)
    return best


def shortest_word(start, goal, radius: float) -> tuple[str, float, float, float]:
    """The shortest path's word (e.g. ``"LSR"``) and its three segment lengths [m] (some may be 0)
    from ``start`` to ``goal``, poses ``(x, y, heading)`` [m, m, rad], for the turning ``radius``
    [m]."""
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    phi = math.atan2(dy, dx) if d > 0 else 0.0
    word, t, p, q = _best_word(d, _wrap(start[2] - phi), _wrap(goal[2] - phi))  # LSL or RSR always exists
    return word, radius * t, radius * p, radius * q


def shortest_path(start, goal, radius: float) -> list[Segment]:
    """The shortest forward path of bounded curvature 1/``radius`` from ``start`` to ``goal``.

    Poses are ``(x, y, heading)`` [m, m, rad]. Segments of zero length are dropped; an
    identical start and goal give an empty list.
    """
    word, *lengths = shortest_word(start, goal, radius)
    return [Segment(k, x) for k, x in zip(word, lengths) if x > MIN_LENGTH * radius]


def advance(pose: np.ndarray, kind: str, s: float | np.ndarray, radius: float) -> np.ndarray:
    """Poses (..., 3) reached from ``pose`` after moving ``s`` [m] along a segment of ``kind``
    (``"L"``, ``"S"`` or ``"R"``) with the turning ``radius`` [m]; poses are ``(x, y, heading)``
    [m, m, rad]."""
    x, y, h = pose
    s = np.asarray(s, dtype=float)
    turn = TURN[kind]
    if turn == 0:
        return np.stack([x + s * math.cos(h), y + s * math.sin(h), np.full_like(s, h)], axis=-1)
    heading = h + turn * s / radius
    return np.stack(
        [x + turn * radius * (np.sin(heading) - math.sin(h)), y - turn * radius * (np.cos(heading) - math.cos(h)), heading],
        axis=-1,
    )


def sample(start: np.ndarray, segments: list[Segment], radius: float, step: float,
           arc_step: float | None = None) -> list[np.ndarray]:
    """Poses along each of the ``segments`` from the pose ``start`` ``(x, y, heading)``
    [m, m, rad] with the turning ``radius`` [m], at most ``step`` [m] apart on lines and
    ``arc_step`` [m] on arcs (default ``step``), both ends included: one (k, 3) array per
    segment, each starting where the previous one ended."""
    out = []
    pose = np.asarray(start, dtype=float)
    for seg in segments:
        h = step if seg.kind == "S" or arc_step is None else arc_step
        n = max(1, math.ceil(seg.length / h))
        poses = advance(pose, seg.kind, np.linspace(0.0, seg.length, n + 1), radius)
        out.append(poses)
        pose = poses[-1]
    return out
