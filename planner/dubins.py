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
WORDS = ("LSL", "LSR", "RSL", "RSR", "RLR", "LRL")


@dataclass(frozen=True)
class Segment:
    """One piece of a Dubins path: ``kind`` in L, S, R and its ``length`` [m] along the path."""

    kind: str
    length: float


def _mod(angle: float) -> float:
    return angle - TWO_PI * math.floor(angle / TWO_PI)


def _word(word: str, d: float, a: float, b: float) -> tuple[float, float, float] | None:
    """Normalized lengths (t, p, q) of ``word`` (radius 1), or None where it does not exist."""
    sa, sb, ca, cb, cab = math.sin(a), math.sin(b), math.cos(a), math.cos(b), math.cos(a - b)
    if word == "LSL":
        p2 = 2 + d * d - 2 * cab + 2 * d * (sa - sb)
        if p2 < 0:
            return None
        tmp = math.atan2(cb - ca, d + sa - sb)
        return _mod(-a + tmp), math.sqrt(p2), _mod(b - tmp)
    if word == "RSR":
        p2 = 2 + d * d - 2 * cab + 2 * d * (sb - sa)
        if p2 < 0:
            return None
        tmp = math.atan2(ca - cb, d - sa + sb)
        return _mod(a - tmp), math.sqrt(p2), _mod(-b + tmp)
    if word == "LSR":
        p2 = -2 + d * d + 2 * cab + 2 * d * (sa + sb)
        if p2 < 0:
            return None
        p = math.sqrt(p2)
        tmp = math.atan2(-ca - cb, d + sa + sb) - math.atan2(-2.0, p)
        return _mod(-a + tmp), p, _mod(-_mod(b) + tmp)
    if word == "RSL":
        p2 = d * d - 2 + 2 * cab - 2 * d * (sa + sb)
        if p2 < 0:
            return None
        p = math.sqrt(p2)
        tmp = math.atan2(ca + cb, d - sa - sb) - math.atan2(2.0, p)
        return _mod(a - tmp), p, _mod(b - tmp)
    if word == "RLR":
        c = (6 - d * d + 2 * cab + 2 * d * (sa - sb)) / 8
        if abs(c) > 1:
            return None
        p = _mod(TWO_PI - math.acos(c))
        t = _mod(a - math.atan2(ca - cb, d - sa + sb) + p / 2)
        return t, p, _mod(a - b - t + p)
    c = (6 - d * d + 2 * cab + 2 * d * (sb - sa)) / 8  # LRL
    if abs(c) > 1:
        return None
    p = _mod(TWO_PI - math.acos(c))
    t = _mod(-a + math.atan2(cb - ca, d + sa - sb) + p / 2)
    return t, p, _mod(b - a - t + p)


def shortest_path(start: np.ndarray, goal: np.ndarray, radius: float) -> list[Segment]:
    """The shortest forward path of bounded curvature 1/``radius`` from ``start`` to ``goal``.

    Poses are ``(x, y, heading)`` [m, m, rad]. Segments of zero length are dropped; an
    identical start and goal give an empty list.
    """
    dx, dy = goal[0] - start[0], goal[1] - start[1]
    d = math.hypot(dx, dy) / radius
    phi = math.atan2(dy, dx) if d > 0 else 0.0
    a, b = _mod(start[2] - phi), _mod(goal[2] - phi)
    best, best_len = None, math.inf
    for word in WORDS:
        lengths = _word(word, d, a, b)
        if lengths is not None and sum(lengths) < best_len - 1e-12:
            best, best_len = (word, lengths), sum(lengths)
    assert best is not None  # LSL or RSR always exists
    word, lengths = best
    return [Segment(k, radius * t) for k, t in zip(word, lengths) if radius * t > 1e-12]


def advance(pose: np.ndarray, kind: str, s: float | np.ndarray, radius: float) -> np.ndarray:
    """Poses (..., 3) reached from ``pose`` after moving ``s`` [m] along a segment of ``kind``."""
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


def sample(start: np.ndarray, segments: list[Segment], radius: float, step: float) -> list[np.ndarray]:
    """Poses along each segment, at most ``step`` [m] apart, both ends included: one (k, 3) array
    per segment, each starting where the previous one ended."""
    out = []
    pose = np.asarray(start, dtype=float)
    for seg in segments:
        n = max(1, math.ceil(seg.length / step))
        poses = advance(pose, seg.kind, np.linspace(0.0, seg.length, n + 1), radius)
        out.append(poses)
        pose = poses[-1]
    return out
