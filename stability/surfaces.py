"""Representative points of surface contacts (Sections 4.1 and 4.2 of Maeda & Arai).

A surface (a convex polygon, or a segment for a line contact) becomes finitely many point
contacts. Without rotation about the surface normal, its vertices represent it exactly. In
rotation about the instantaneous centre of rotation (COR), every contact force on a half-line
from the COR has the same direction, so boundary points along half-lines represent it: with the
COR inside, vertices + the COR (sticking) + H boundary points on half-lines at angles 2πk/H from
t1 towards t2; with the COR outside, vertices + the two boundary crossings of H half-lines spread
evenly strictly between the two tangent directions from the COR to the polygon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .errors import GrasplessError
from .friction import STICKING_RTOL, tangent_basis
from .vec import cross, norm

#: Relative tolerance (of the polygon's diameter) for planarity, convexity and coincidence.
GEOMETRY_TOL = 1e-7


@dataclass(frozen=True, eq=False)
class PolygonFrame:
    """A validated surface in its own plane.

    ``uv`` are the vertices [m] in the tangent basis (t1, t2) about ``origin``, ordered
    counter-clockwise; ``halfplanes`` (A, b) describe the polygon as ``A @ uv <= b`` (empty for
    a segment).
    """

    origin: np.ndarray  # (3,) [m] centroid of the vertices, object frame
    t1: np.ndarray
    t2: np.ndarray
    normal: np.ndarray
    uv: np.ndarray  # (m, 2) [m]
    halfplanes: tuple[np.ndarray, np.ndarray]
    diameter: float  # [m]

    def to_object(self, uv: np.ndarray) -> np.ndarray:
        """Map in-plane coordinates ``uv`` (…, 2) [m], along (t1, t2) about ``origin``, to
        object-frame points (…, 3) [m]."""
        return self.origin + uv[..., :1] * self.t1 + uv[..., 1:2] * self.t2

    @property
    def is_segment(self) -> bool:
        """True for a line contact: two vertices, no half-planes."""
        return len(self.uv) == 2

    @property
    def vertices(self) -> np.ndarray:
        """The vertices [m] (m, 3) in the object frame, in the counter-clockwise order of ``uv``."""
        return self.to_object(self.uv)


def polygon_frame(polygon: np.ndarray, normal: np.ndarray) -> PolygonFrame:
    """Check that ``polygon`` is a convex polygon (or a segment) perpendicular to ``normal``."""
    origin = polygon.mean(axis=0)
    rel = polygon - origin
    diameter = float(np.max(np.linalg.norm(rel[:, None] - rel[None], axis=-1)))
    if diameter <= 1e-12:
        raise GrasplessError("Expected distinct vertices, got all vertices at one point", "polygon")
    tol = GEOMETRY_TOL * diameter
    off_plane = np.abs(rel @ normal)
    if off_plane.max() > max(tol, 1e-9):
        raise GrasplessError(
            f"Expected vertices in one plane perpendicular to the normal, got a vertex {off_plane.max():.3g} m off it",
            "polygon",
        )
    t1, t2 = tangent_basis(normal)
    uv = np.column_stack([rel @ t1, rel @ t2])
    if len(uv) == 2:
        return PolygonFrame(origin, t1, t2, normal, uv, (np.zeros((0, 2)), np.zeros(0)), diameter)
    if _second_singular_value(uv) <= tol:
        raise GrasplessError(
            f"Expected a polygon with area (or 2 vertices for a line contact), got {len(uv)} collinear vertices",
            "polygon",
        )
    a, b = _hull_halfplanes(uv)
    depth = np.min(b[None, :] - uv @ a.T, axis=1)  # distance inside the nearest hull edge
    inner = np.flatnonzero(depth > tol)
    if inner.size:
        raise GrasplessError(
            f"Expected a convex polygon, got vertex {int(inner[0])} inside the hull of the others", "polygon"
        )
    centre = uv.mean(axis=0)
    order = np.argsort(np.arctan2(uv[:, 1] - centre[1], uv[:, 0] - centre[0]))
    return PolygonFrame(origin, t1, t2, normal, uv[order], (a, b), diameter)


def _second_singular_value(uv: np.ndarray) -> float:
    """The smaller singular value of the centred points (m, 2): their width across the best line."""
    c = uv - uv.mean(axis=0)
    sxx, syy, sxy = float(c[:, 0] @ c[:, 0]), float(c[:, 1] @ c[:, 1]), float(c[:, 0] @ c[:, 1])
    mean, half = 0.5 * (sxx + syy), math.hypot(0.5 * (sxx - syy), sxy)
    return math.sqrt(max(mean - half, 0.0))


def _hull_halfplanes(uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The convex hull of the points (m, 2) as unit outward normals A and offsets b (A x <= b),
    by Andrew's monotone chain (points on an edge dropped)."""
    pts = sorted(map(tuple, uv.tolist()))

    def turn(o, p, q):
        return (p[0] - o[0]) * (q[1] - o[1]) - (p[1] - o[1]) * (q[0] - o[0])

    chain: list[tuple[float, float]] = []
    for sweep in (pts, pts[::-1]):
        start = len(chain)
        for q in sweep:
            while len(chain) >= start + 2 and turn(chain[-2], chain[-1], q) <= 0.0:
                chain.pop()
            chain.append(q)
        chain.pop()  # the last point of one half is the first of the other
    hull = np.array(chain)  # counter-clockwise
    edge = np.roll(hull, -1, axis=0) - hull
    normal = np.column_stack([edge[:, 1], -edge[:, 0]]) / np.linalg.norm(edge, axis=1)[:, None]
    return normal, np.einsum("ij,ij->i", normal, hull)


@dataclass(frozen=True)
class RepresentativePoint:
    """A point of a surface standing for part of it; ``velocity`` None means sticking."""

    p_in_object: np.ndarray  # (3,) [m]
    velocity: np.ndarray | None  # (3,) [m/s] relative to the touching body
    label: str  # "vertex 2", "COR", "boundary 1"


def center_of_rotation(frame: PolygonFrame, twist: np.ndarray, speed_scale: float) -> np.ndarray | None:
    """The point (uv) of the surface's plane with zero tangential velocity, or None without rotation
    about the normal (the surface turns by at most :data:`STICKING_RTOL` of ``speed_scale``).

    With ``w = P_t (v + ω × o)`` the tangential velocity at the plane origin ``o`` and
    ``ω_n = ω · n``, a point ``o + d`` moves tangentially with ``w + ω_n n × d``; zero at
    ``d = n × w / ω_n``.

    ``frame`` is the checked surface (its plane, origin and tangent basis); ``twist`` is
    [v (m/s), ω (rad/s)] (6,) of the object relative to the touching body, in the object frame at
    the COM; ``speed_scale`` [m/s] is the speed scale of the motion.
    """
    v, omega = twist[:3], twist[3:]
    omega_n = float(omega @ frame.normal)
    if abs(omega_n) * frame.diameter <= STICKING_RTOL * speed_scale:
        return None
    vel = v + cross(omega, frame.origin)
    w = vel - (vel @ frame.normal) * frame.normal
    d = cross(frame.normal, w) / omega_n
    return np.array([d @ frame.t1, d @ frame.t2])


def representative_points(
    frame: PolygonFrame, twist: np.ndarray, rotation: bool, half_lines: int, speed_scale: float | None = None
) -> list[RepresentativePoint]:
    """Representative points of a surface moving with ``twist`` relative to the touching body.

    ``frame`` is the checked surface (:func:`polygon_frame`); ``twist`` is [v (m/s), ω (rad/s)]
    (6,) in the object frame at the COM; ``half_lines`` is the number H of half-lines of the
    rotation representation.

    ``rotation`` selects the Section 4.2 representation; without rotation about the normal it
    falls back to the vertices, which are then exact. ``speed_scale`` [m/s]: see
    :func:`center_of_rotation` (default: the fastest a point of the surface could move).
    """
    if speed_scale is None:
        reach = norm(frame.origin) + frame.diameter
        speed_scale = float(norm(twist[:3]) + norm(twist[3:]) * reach)
    cor = center_of_rotation(frame, twist, speed_scale) if rotation else None
    tol = GEOMETRY_TOL * frame.diameter
    points = []  # (uv, label, sticking); the COR goes first so that it wins over a coinciding vertex
    if cor is not None and _contains(frame, cor, tol):
        points.append((cor, "COR", True))
        boundary = _half_line_exits(frame, cor, half_lines, tol)
    elif cor is not None:
        boundary = _line_crossings(frame, cor, half_lines, tol)
    else:
        boundary = []
    points += [(uv, f"vertex {i}", False) for i, uv in enumerate(frame.uv)]
    points += [(uv, f"boundary {k}", False) for k, uv in enumerate(boundary)]
    v, omega = twist[:3], twist[3:]
    out: list[RepresentativePoint] = []
    for uv, label, sticking in points:
        p = frame.to_object(uv)
        if all(norm(p - r.p_in_object) > tol for r in out):
            out.append(RepresentativePoint(p, None if sticking else v + cross(omega, p), label))
    return out


def _contains(frame: PolygonFrame, uv: np.ndarray, tol: float) -> bool:
    if frame.is_segment:
        a, b = frame.uv
        s = float(np.clip((uv - a) @ (b - a) / ((b - a) @ (b - a)), 0.0, 1.0))
        return bool(norm(a + s * (b - a) - uv) <= tol)
    a, b = frame.halfplanes
    return bool(np.all(a @ uv - b <= tol))


def _half_line_exits(frame: PolygonFrame, cor: np.ndarray, half_lines: int, tol: float) -> list[np.ndarray]:
    """Boundary points where half-lines from an inner COR at angles 2πk/H leave the polygon."""
    if frame.is_segment:
        return []  # the half-lines along the segment end at its vertices
    a, b = frame.halfplanes
    exits = []
    for k in range(half_lines):
        theta = 2.0 * np.pi * k / half_lines
        d = np.array([np.cos(theta), np.sin(theta)])
        rate = a @ d
        slack = b - a @ cor
        ahead = rate > 1e-12
        t = float(np.min(slack[ahead] / rate[ahead]))
        if t > tol:
            exits.append(cor + t * d)
    return exits


def _line_crossings(frame: PolygonFrame, cor: np.ndarray, half_lines: int, tol: float) -> list[np.ndarray]:
    """Both boundary crossings of H half-lines from an outer COR, spread evenly strictly between
    the two tangent directions from the COR to the polygon."""
    rel = frame.uv - cor
    centre_angle = np.arctan2(*(frame.uv.mean(axis=0) - cor)[::-1])
    angles = np.angle(np.exp(1j * (np.arctan2(rel[:, 1], rel[:, 0]) - centre_angle)))
    lo, hi = float(angles.min()), float(angles.max())
    if hi - lo < 1e-12:
        return []  # the COR is on the line of a segment: every half-line ends at a vertex
    crossings = []
    for k in range(1, half_lines + 1):
        theta = centre_angle + lo + (hi - lo) * k / (half_lines + 1)
        d = np.array([np.cos(theta), np.sin(theta)])
        if frame.is_segment:
            e0, e1 = frame.uv
            t, _ = np.linalg.solve(np.column_stack([d, e0 - e1]), e0 - cor)
            crossings.append(cor + t * d)
            continue
        a, b = frame.halfplanes
        rate = a @ d
        slack = b - a @ cor
        enter = float(np.max(slack[rate < -1e-12] / rate[rate < -1e-12]))
        leave = float(np.min(slack[rate > 1e-12] / rate[rate > 1e-12]))
        crossings.append(cor + enter * d)
        if leave - enter > tol:
            crossings.append(cor + leave * d)
    return crossings
