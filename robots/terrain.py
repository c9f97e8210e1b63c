"""Terrain: friction patches on the table, and the pose the object settles in on whatever supports it.

A *support plane* is the table's plane or an upward face of an obstacle (its outward normal
within :data:`MAX_SUPPORT_TILT` of the vertical): ramps, platforms, steps, any convex body at
any pose. For a planar state (x, y, yaw) of the COM and a face down, :func:`settle` puts that
face flat on each support plane under the object (the COM's x, y kept) and keeps the lowest
pose that overlaps no body; where every such pose overlaps one (the object straddles a concave
crease, the foot of a ramp), it tilts the face about the crease until it rests on both planes.
No pose at all is the answer "no rest here"; whether a rest is *stable* is the measure's answer
(z > 0 of the object alone there, :meth:`robots.Scene.rest`).

The face down is flat on its plane: the object's rotation is ``A(n) · Rz(yaw) · R_face``, with
``R_face`` turning the face's outward normal to −ẑ and ``A(n)`` the least rotation turning ẑ
to the support's normal ``n`` (on the table, ``Rz(yaw)`` alone).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

import numpy as np
import pinocchio as pin
from scipy.optimize import brentq
from scipy.spatial import ConvexHull

from stability.errors import GrasplessError
from stability.validation import check_array, check_friction

#: [rad] Steepest face that supports the object; steeper faces are walls (a contact, not a floor).
MAX_SUPPORT_TILT = math.radians(45.0)
#: Crease tilts are solved to this [rad].
CREASE_XTOL = 1e-13
#: Corners of one friction patch: every support near its boundary is cut along each edge whose line
#: crosses it, and each cut is a support of the measure (a 32-gon is within 0.5 % of a disc).
MAX_PATCH_CORNERS = 32
#: Corners of the pieces one support is cut into by the patches, in all: beyond it the cutting stops
#: and the pose is refused (the measure's own cap on pieces refuses far fewer contact points).
MAX_SUPPORT_CORNERS = 256


class TooManyCorners(GrasplessError):
    """A support the friction patches cut into more than :data:`MAX_SUPPORT_CORNERS` corners: the
    object rests there, but its supports refuse the pose (the field ``pose``)."""


@dataclass(frozen=True)
class FrictionPatch:
    """A convex region of the table with its own Coulomb coefficient.

    ``polygon_in_world`` [m]: its corners (k x 2, x and y on the table), counter-clockwise.
    """

    name: str
    polygon_in_world: np.ndarray
    friction: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise GrasplessError(f"Expected a non-empty name, got {self.name!r}", "name")
        corners = check_array(self.polygon_in_world, "polygon", (None, 2), "polygon corners [[x, y], ...]")
        if len(corners) > MAX_PATCH_CORNERS:
            raise GrasplessError(f"Expected at most {MAX_PATCH_CORNERS} corners, got {len(corners)}", "polygon")
        poly = check_convex_polygon(corners, "polygon")
        object.__setattr__(self, "polygon_in_world", poly)
        object.__setattr__(self, "friction", check_friction(self.friction))
        # Its edges as half-planes (exactly as the cuts use them), and as arrays for the quick tests.
        planes = _half_planes(poly)
        object.__setattr__(self, "_planes", planes)
        object.__setattr__(self, "_normals", np.array([n for n, _ in planes]))
        object.__setattr__(self, "_offsets", np.array([d for _, d in planes]))
        object.__setattr__(self, "_box", np.array([poly.min(axis=0), poly.max(axis=0)]))
        object.__setattr__(self, "_bounds", _bounds(poly))
        object.__setattr__(self, "_reach", float(np.abs(self._offsets).max()))


def check_convex_polygon(value, field: str) -> np.ndarray:
    """The convex polygon ``value`` (k >= 3 corners [m], k x 2, in order either way, no repeated or
    collinear corner), returned counter-clockwise; a non-convex or degenerate one is refused, the
    error on ``field``."""
    poly = check_array(value, field, (None, 2), "polygon corners [[x, y], ...]")
    if len(poly) < 3:
        raise GrasplessError(f"Expected at least 3 corners, got {len(poly)}", field)
    edges = np.roll(poly, -1, axis=0) - poly
    scale = float(np.abs(poly - poly.mean(axis=0)).max())
    turns = edges[:, 0] * np.roll(edges, -1, axis=0)[:, 1] - edges[:, 1] * np.roll(edges, -1, axis=0)[:, 0]
    if scale == 0 or np.abs(turns).min() <= 1e-12 * scale * scale:
        raise GrasplessError("Expected a polygon with distinct, non-collinear consecutive corners", field)
    if not (np.all(turns > 0) or np.all(turns < 0)):
        raise GrasplessError("Expected a convex polygon (every corner turning the same way), got a non-convex one",
                             field)
    winding = sum(np.arctan2(turns, (edges * np.roll(edges, -1, axis=0)).sum(axis=1)))
    if abs(abs(winding) - 2 * math.pi) > 1e-6:
        raise GrasplessError("Expected a simple convex polygon, got one that winds more than once", field)
    return poly if turns[0] > 0 else poly[::-1].copy()


def polygons_overlap(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether the convex polygons ``a`` and ``b`` (k x 2 corners [m], counter-clockwise) overlap by
    more than ``tol`` [m]: no edge of either separates them (separating axes; touching along an
    edge is not overlapping)."""
    for poly, other in ((a, b), (b, a)):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.column_stack([edges[:, 1], -edges[:, 0]]) / np.linalg.norm(edges, axis=1)[:, None]
        for n, p in zip(normals, poly):  # the outward normal of the edge starting at p
            if ((other - p) @ n).min() >= -tol:
                return False
    return True


def _clip(poly: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """``poly`` (k x 2, convex, in order) cut to ``{p : normal · p <= offset}`` (Sutherland–Hodgman)."""
    if len(poly) == 0:
        return poly
    side = poly @ normal - offset
    out = []
    for i in range(len(poly)):
        j = (i + 1) % len(poly)
        if side[i] <= 0:
            out.append(poly[i])
        if (side[i] < 0 < side[j]) or (side[j] < 0 < side[i]):
            t = side[i] / (side[i] - side[j])
            out.append(poly[i] + t * (poly[j] - poly[i]))
    return np.array(out).reshape(-1, 2)


def _half_planes(patch: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """The patch (counter-clockwise) as ``normal · p <= offset`` per edge (outward normals)."""
    out = []
    for p, q in zip(patch, np.roll(patch, -1, axis=0)):
        n = np.array([q[1] - p[1], p[0] - q[0]])
        n /= np.linalg.norm(n)
        out.append((n, float(n @ p)))
    return out


def split_by_patches(points_xy: np.ndarray, patches: tuple[FrictionPatch, ...], friction: float,
                     tol: float) -> list[tuple[np.ndarray, float, str | None]]:
    """A support on the table, ``points_xy`` (1 point, 2 ends of a line or a convex polygon in
    order, world x, y [m], k x 2), cut into the pieces inside each of the :class:`FrictionPatch`
    ``patches`` (the patch's μ and name) and the rest (``friction``, None), each a point, a segment
    or a convex polygon in the same order. Pieces thinner than
    ``tol`` [m] are dropped: they change the support by less than the contact tolerance. More than
    :data:`MAX_SUPPORT_CORNERS` corners in all (many patches smaller than the support) raise
    :class:`TooManyCorners`.

    The rest of a polygon outside a convex patch is cut into convex pieces, one per patch edge: the
    part beyond edge k and inside edges 0 .. k-1. A piece is cut only by the patches whose bounding
    box meets its own, and only along the edges whose line it is not clear inside of.
    """
    if len(points_xy) == 1:
        p = points_xy[0]
        for patch in patches:
            if _point_inside(patch, p, tol):
                return [(points_xy, patch.friction, patch.name)]
        return [(points_xy, friction, None)]
    polygon = len(points_xy) > 2
    cut_by = _clip if polygon else _cut_segment
    pieces: list[tuple[np.ndarray, float, str | None]] = []
    rest = [(points_xy, _bounds(points_xy))]  # each with its bounding box (x0, y0, x1, y1)
    x0, y0, x1, y1 = rest[0][1]
    corners = 0  # of the pieces inside patches so far
    for patch in patches:
        px0, py0, px1, py1 = patch._bounds
        if px0 > x1 or x0 > px1 or py0 > y1 or y0 > py1:
            continue  # apart from the whole support
        kept = []
        for piece, (a0, b0, a1, b1) in rest:
            if px0 > a1 or a0 > px1 or py0 > b1 or b0 > py1:
                kept.append((piece, (a0, b0, a1, b1)))  # apart: the patch leaves it whole
                continue
            # Edges the piece is clear inside of cut nothing off it (nor off what earlier cuts leave of it).
            sides = piece @ patch._normals.T - patch._offsets
            slack = 1e-9 * (max(abs(a0), abs(b0), abs(a1), abs(b1)) + patch._reach)
            for k in np.flatnonzero(sides.max(axis=0) >= -slack).tolist():
                n, d = patch._planes[k]
                cut = cut_by(piece, -n, -d)
                if _size(cut, polygon) > tol:
                    kept.append((cut, _bounds(cut)))
                piece = cut_by(piece, n, d)
                if len(piece) == 0:
                    break
            if _size(piece, polygon) > tol:
                pieces.append((piece, patch.friction, patch.name))
                corners += len(piece)
        rest = kept
        total = corners + sum(len(p) for p, _ in rest)
        if total > MAX_SUPPORT_CORNERS:
            raise TooManyCorners(
                f"Expected a support the friction patches cut into pieces of at most {MAX_SUPPORT_CORNERS} corners "
                f"in all, got {total} or more here (the patches under the object are too many or too small)", "pose")
    return pieces + [(p, friction, None) for p, _ in rest]


def _bounds(piece: np.ndarray) -> tuple[float, float, float, float]:
    """The bounding box (x0, y0, x1, y1) [m] of a piece (k x 2), in plain floats."""
    (x0, y0), (x1, y1) = piece.min(axis=0).tolist(), piece.max(axis=0).tolist()
    return x0, y0, x1, y1


def _point_inside(patch: FrictionPatch, p: np.ndarray, tol: float) -> bool:
    """Whether the point ``p`` [m] is within ``tol`` [m] of every edge's half-plane of ``patch``: the
    quick test on the arrays decides unless a side is within rounding of ``tol``, then each edge's own."""
    sides = patch._normals @ p - patch._offsets
    slack = 1e-9 * (float(np.abs(p).max()) + patch._reach + tol)
    if sides.max() > tol + slack:
        return False
    if sides.max() < tol - slack:
        return True
    return all(n @ p <= d + tol for n, d in patch._planes)


def _cut_segment(seg: np.ndarray, normal: np.ndarray, offset: float) -> np.ndarray:
    """The part of a segment (2 x 2, or empty) in ``{normal · p <= offset}``."""
    if len(seg) < 2:
        return seg.reshape(-1, 2)[:0]
    s = seg @ normal - offset
    if s[0] > 0 and s[1] > 0:
        return seg[:0]
    if s[0] <= 0 and s[1] <= 0:
        return seg
    t = s[0] / (s[0] - s[1])
    cross = seg[0] + t * (seg[1] - seg[0])
    return np.array([seg[0], cross]) if s[0] <= 0 else np.array([cross, seg[1]])


def _size(piece: np.ndarray, polygon: bool) -> float:
    """The width [m] of a piece: its smallest extent for a polygon (0 for what a cut left of one
    along a line: a patch's edge it touches, not a support), its length for a segment."""
    if len(piece) < (3 if polygon else 2):
        return 0.0
    if len(piece) == 2:
        return float(np.linalg.norm(piece[1] - piece[0]))
    return float(np.linalg.svd(piece - piece.mean(axis=0), compute_uv=False)[-1])


# --- resting poses ---------------------------------------------------------------------------------


@dataclass(frozen=True)
class SupportPlane:
    """A plane the object can rest on: ``normal_in_world · w = offset`` [m], of body ``body``
    (index in the scene's bodies), with the x, y box of its face [[x_min, y_min], [x_max, y_max]]."""

    body: int
    name: str
    normal_in_world: np.ndarray
    offset: float
    box_xy: np.ndarray  # inf for the table
    hull_xy: np.ndarray | None = None  # the face's x, y as ConvexHull equations (k x 3); None: the table (unbounded)

    @cached_property
    def rotation(self) -> np.ndarray:
        """A(n): the least rotation taking ẑ to the plane's normal (computed once)."""
        return up_to(self.normal_in_world)


@dataclass(frozen=True)
class Rest:
    """The object at rest at a planar state: its settled ``pose`` (None: no pose rests there, see
    ``reason``), the support bodies, and z of the object alone there (-inf: no equilibrium)."""

    pose: pin.SE3 | None
    z: float
    bodies: tuple[str, ...] = ()
    reason: str = ""

    @property
    def stable(self) -> bool:
        """Whether the object rests there and resists some disturbance (z > 0)."""
        return self.pose is not None and self.z > 0


@dataclass(frozen=True)
class RestPose:
    """Where the object settles at a planar state: ``pose`` (``world_T_object``), or None with the
    ``reason``; ``bodies``: the support planes it rests on. ``sole_body``: the index of the body
    whose face holds the object's whole face down while every other body is clear of it (its
    supports are then known without coal), else None; ``supports``: those supports, as the scene
    gives them."""

    pose: pin.SE3 | None
    bodies: tuple[str, ...] = ()
    reason: str = ""
    sole_body: int | None = None
    supports: tuple | None = None


def upward_faces(obstacle) -> list[tuple[np.ndarray, float, np.ndarray]]:
    """The faces of ``obstacle`` (a :class:`robots.Obstacle`) that support (outward normal within
    :data:`MAX_SUPPORT_TILT` of the vertical), as (unit normal, offset, corners [m]) in the world:
    the face is ``normal · w = offset``."""
    rotation = np.asarray(obstacle.pose.rotation)
    translation = np.asarray(obstacle.pose.translation)
    world = obstacle.shape.vertices @ rotation.T + translation
    normals = obstacle.shape.facet_normals @ rotation.T
    offsets = obstacle.shape.facet_offsets - normals @ translation  # n · w + offset <= 0 inside
    tol = 1e-7 * obstacle.shape.size
    cos_tilt = math.cos(MAX_SUPPORT_TILT)
    return [(n / np.linalg.norm(n), float(-d), world[np.abs(world @ n + d) <= tol])
            for n, d in zip(normals, offsets) if n[2] >= cos_tilt]


def climbable(obstacle, table_height: float, height: float) -> bool:
    """Whether an upward face of ``obstacle`` comes down to at most ``height`` [m] above the table
    at world height ``table_height`` [m] (an object that tall can be pushed onto it: a ramp, a low
    platform)."""
    return any(face[:, 2].min() - table_height <= height for _, _, face in upward_faces(obstacle))


def support_planes(bodies: list[tuple[str, object, object, float]], obstacles: list, table_height: float | None
                   ) -> list[SupportPlane]:
    """The table's plane and every upward face of the obstacles (:func:`upward_faces`).

    ``bodies``: the scene's (name, coal shape, placement, μ), the table first if there is one;
    ``obstacles``: the :class:`robots.Obstacle` objects in the same order; ``table_height``: the
    table's world height [m], ``None`` without a table.
    """
    out = []
    first = 0
    if table_height is not None:
        out.append(SupportPlane(0, "table", np.array([0.0, 0.0, 1.0]), table_height,
                                np.array([[-math.inf, -math.inf], [math.inf, math.inf]])))
        first = 1
    for i, o in enumerate(obstacles):
        for n, offset, face in upward_faces(o):
            xy = face[:, :2]
            out.append(SupportPlane(first + i, o.name, n, offset, np.array([xy.min(axis=0), xy.max(axis=0)]),
                                    ConvexHull(xy).equations))
    return out


def up_to(normal: np.ndarray) -> np.ndarray:
    """The least rotation taking ẑ to the unit vector ``normal`` (Rodrigues; identity for ẑ)."""
    x, y, z = normal
    if z > 1.0 - 1e-15:
        return np.eye(3)
    if math.hypot(x, y) == 0.0:  # -ẑ: a half turn, about x (any horizontal axis is as short)
        return np.diag([1.0, -1.0, -1.0])
    k = np.array([-y, x, 0.0]) / math.hypot(x, y)  # ẑ × n, normalized
    c, s = z, math.hypot(x, y)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.eye(3) + s * kx + (1 - c) * kx @ kx


def yaw_rotation(yaw: float) -> np.ndarray:
    """Rz(yaw): the 3 x 3 rotation by ``yaw`` [rad] about the z axis."""
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


@dataclass(eq=False)
class Settler:
    """What :func:`settle` needs of a scene, computed once: the support planes, the object's
    vertices and face, the bodies' planes (for the quick separation test) and an overlap test.

    ``overlap(rotation, translation, body) -> depth [m]``: coal's penetration of the object into
    body ``body`` at that pose (0 when apart), asked only when no face plane separates them.
    """

    planes: list[SupportPlane]
    vertices: np.ndarray  # object frame [m]
    face_rotation: np.ndarray  # R_face: the face's outward normal to -ẑ
    face_distance: float  # [m] from the COM to the face's plane
    body_planes: list[tuple[np.ndarray, np.ndarray] | None]  # per body (normals, offsets); None: the table
    table_height: float | None
    tolerance: float
    overlap: object
    names: list[str]
    body_boxes: list = None  # per body its world bounding box [[min xyz], [max xyz]]; None: the table

    def __post_init__(self) -> None:
        self.radius = float(np.linalg.norm(self.vertices, axis=1).max())
        down = (self.vertices @ self.face_rotation.T)[:, 2]  # heights with the face turned down
        self.face_in_object = self.vertices[down <= down.min() + 1e-9 * (1 + self.radius)]
        # The face down as a polygon in order (its corners by angle about their centre, face-down frame).
        flat = (self.face_in_object - self.face_in_object.mean(axis=0)) @ self.face_rotation.T
        self.face_polygon = self.face_in_object[np.argsort(np.arctan2(flat[:, 1], flat[:, 0]))]
        self.overlapped: set[str] = set()  # the bodies the candidates of the last settle overlapped
        if self.body_boxes is None:
            self.body_boxes = [None] * len(self.body_planes)
        # Per body its bounding box grown by the object's reach, as plain floats (x0, y0, z0, x1, y1, z1).
        reach = self.radius + 2 * self.tolerance
        self._reach_boxes = [None if box is None else (*(box[0] - reach).tolist(), *(box[1] + reach).tolist())
                             for box in self.body_boxes]

    def free(self, rotation: np.ndarray, centre: np.ndarray) -> set[int] | None:
        """None if the object at (``rotation``, ``centre``) overlaps a body by more than the tolerance;
        else the bodies it may touch (those not clear of it by more than the tolerance), as indices
        into the scene's bodies.

        ``rotation`` is the object's 3 x 3 rotation in the world, ``centre`` its COM [m] in the world.
        """
        tol = self.tolerance
        near: set[int] = set()
        x, y, z = centre.tolist()
        world = None
        for b, planes in enumerate(self.body_planes):
            box = self._reach_boxes[b]
            if box is not None and not (box[0] <= x <= box[3] and box[1] <= y <= box[4] and box[2] <= z <= box[5]):
                continue  # the object's sphere is outside the body's bounding box
            if world is None:
                world = self.vertices @ rotation.T + centre
            if planes is None:
                low = float(world[:, 2].min()) - self.table_height
                if low < -tol:
                    self.overlapped.add(self.names[b])
                    return None
                if low <= tol:
                    near.add(b)
                continue
            normals, offsets = planes
            signed = world @ normals.T + offsets  # vertex x body face
            gap = float(signed.min(axis=0).max())
            if gap > tol:  # a face plane of the body keeps the object clear of it
                continue
            if gap < -tol and (float(signed.max(axis=1).min()) < -tol  # a vertex deep inside the body
                               or self.overlap(rotation, centre, b) > tol):
                self.overlapped.add(self.names[b])
                return None
            near.add(b)
        return near

    def whole_face_on(self, rotation: np.ndarray, centre: np.ndarray, plane: SupportPlane) -> bool:
        """Whether the object's face down, the object at (``rotation``, ``centre``) as in :meth:`free`,
        lies within the face (x, y) of support plane ``plane``."""
        if plane.hull_xy is None:
            return True
        face = self.face_in_object @ rotation[:2].T + centre[:2]
        return bool(np.all(face @ plane.hull_xy[:, :2].T + plane.hull_xy[:, 2] <= self.tolerance))

    def holds(self, rotation: np.ndarray, centre: np.ndarray, plane: SupportPlane) -> bool:
        """Whether gravity's line through the COM meets the support region at this pose, the face
        down cut to the plane's face (x, y; both convex): a box flat on a platform with its COM
        beyond the edge tips over it instead. Coplanar neighbours are not added: their pose is the
        same, and the measure sees all of them there.

        The object is at (``rotation``, ``centre``) as in :meth:`free`; ``plane`` is the
        :class:`SupportPlane` it rests on.
        """
        region = self.face_polygon @ rotation[:2].T + centre[:2]
        for a, b, c in plane.hull_xy:  # a x + b y + c <= 0 inside
            region = _clip(region, np.array([a, b]), -c + self.tolerance)
            if len(region) == 0:
                return False
        if len(region) < 3:
            return False
        edges = np.roll(region, -1, axis=0) - region
        rel = centre[:2] - region
        cross = edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]
        lengths = np.linalg.norm(edges, axis=1)
        return bool(np.all(cross >= -self.tolerance * lengths) or np.all(cross <= self.tolerance * lengths))


def settle(s: Settler, x: float, y: float, yaw: float) -> RestPose:
    """The resting pose of the object (its face down) with its COM above (``x``, ``y``) [m] at
    ``yaw`` [rad] (see the module), from the scene data ``s`` (built once per face for
    :meth:`robots.Scene.rest_pose`)."""
    s.overlapped = set()
    near = [p for p in s.planes
            if p.box_xy[0, 0] <= x + s.radius and x - s.radius <= p.box_xy[1, 0]
            and p.box_xy[0, 1] <= y + s.radius and y - s.radius <= p.box_xy[1, 1]]
    turn = yaw_rotation(yaw) @ s.face_rotation
    candidates = []
    for p in near:
        n = p.normal_in_world
        candidates.append(((p.offset + s.face_distance - n[0] * x - n[1] * y) / n[2], p))
    best: tuple | None = None
    fallback = None
    for height, p in sorted(candidates, key=lambda c: c[0]):
        rotation = p.rotation @ turn
        centre = np.array([x, y, height])
        touching = s.free(rotation, centre)
        if touching is None:
            continue
        whole = s.whole_face_on(rotation, centre, p)
        found = (height, rotation, centre, (p.name,), p.body if whole and touching <= {p.body} else None)
        if whole or s.holds(rotation, centre, p):
            best = found
            break
        fallback = fallback or found
    best = best or fallback
    if best is None:
        for i, p in enumerate(near):
            for q in near[i + 1:]:
                found = _crease(s, p, q, x, y, turn)
                if found is not None and (best is None or found[0] < best[0]):
                    best = found
    if best is None:
        names = sorted({p.name for p in near})
        what = " and ".join(map(repr, names)) if names else "nothing"
        hit = " or ".join(map(repr, sorted(s.overlapped))) or "a body"
        return RestPose(None, (), f"no pose at ({x:.4g}, {y:.4g}) rests on {what} without overlapping {hit}")
    return RestPose(pin.SE3(best[1], best[2]), best[3], sole_body=best[4])


def _crease(s: Settler, p: SupportPlane, q: SupportPlane, x: float, y: float, turn: np.ndarray):
    """The object tilted between planes ``p`` and ``q`` (its face's normal turned from ``p``'s toward
    ``q``'s about their crease) until it rests on both; None if they are parallel or it overlaps a body."""
    n1, n2 = p.normal_in_world, q.normal_in_world
    sine = float(np.linalg.norm(np.cross(n1, n2)))
    if sine < 1e-9:
        return None
    u = n2 - (n2 @ n1) * n1
    u /= np.linalg.norm(u)
    angle = math.atan2(sine, float(n1 @ n2))
    xy0 = np.array([x, y, 0.0])
    turned = s.face_in_object @ turn.T  # the face's corners turned by yaw (and face down), before the tilt
    base1, base2 = p.offset - n1 @ xy0, q.offset - n2 @ xy0

    def heights(alpha: float) -> tuple[float, float, np.ndarray]:
        tilt = up_to(math.cos(alpha) * n1 + math.sin(alpha) * u)
        h1 = float((base1 - turned @ (tilt.T @ n1)).max()) / n1[2]
        h2 = float((base2 - turned @ (tilt.T @ n2)).max()) / n2[2]
        return h1, h2, tilt

    def gap(alpha: float) -> float:
        h1, h2, _ = heights(alpha)
        return h1 - h2

    if not gap(0.0) < 0 < gap(angle):
        return None
    alpha = brentq(gap, 0.0, angle, xtol=CREASE_XTOL)
    h1, h2, tilt = heights(alpha)
    rotation = tilt @ turn
    centre = np.array([x, y, max(h1, h2)])
    if s.free(rotation, centre) is None:
        return None
    return centre[2], rotation, centre, (p.name, q.name), None


def face_rotation(outward_normal: np.ndarray) -> np.ndarray:
    """R_face: the least rotation turning the object's face normal ``outward_normal`` (a unit
    vector, outward, object frame) to −ẑ."""
    return up_to(-outward_normal).T
