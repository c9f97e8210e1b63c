"""Scenes: the object, the table and obstacles (coal geometry), and the fingers that touch it.

:meth:`Scene.contacts` turns an object pose and finger contacts into a complete
:class:`stability.Problem`: the support polygons between the object and the environment come
from coal's contact patches (face, edge or vertex contact, overhangs clipped), expressed in the
object frame at the COM, with gravity in the object frame and the object's mass matrix.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from stability import ContactKind, PointContact, Problem, Representation, SurfaceContact, mass_matrix
from stability.contacts import MAX_EDGES, MAX_HALF_LINES
from stability.directions import unit_directions
from stability.errors import GrasplessError
from stability.friction import tangent_basis
from stability.validation import check_integer, check_number, check_unit_direction, check_vector

from .finger import Finger
from .poses import check_pose, to_coal
from .shapes import RigidObject, Shape

#: Default gap up to which two bodies count as touching (and overlap beyond which is a collision),
#: times the object's size: 1e-6 m for a 1 m object, in any unit of length.
CONTACT_RTOL = 1e-6
#: Default coal ``patch_tolerance``, times the object's size: how far a slightly tilted face may lift
#: and still count as a face (about 1e-4 rad of tilt).
PATCH_RTOL = 1e-4
#: Angle [rad] within which a contact normal is taken to be the face normal of either body.
NORMAL_SNAP = 1e-3
#: Support-polygon corners nearer than this (times the object's size) to a straight boundary are dropped.
POLYGON_RTOL = 1e-5


@dataclass(frozen=True)
class Table:
    """The table: the half-space below the plane z = ``height`` [m] of the world."""

    friction: float
    height: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", check_number(self.friction, "friction", minimum=0.0))
        object.__setattr__(self, "height", check_number(self.height, "height"))


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed convex body: its shape, its placement ``world_T_obstacle`` and its friction coefficient."""

    name: str
    shape: Shape
    pose: pin.SE3
    friction: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", check_pose(self.pose, "pose"))
        object.__setattr__(self, "friction", check_number(self.friction, "friction", minimum=0.0))

    def planes(self) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle as ``{x : normals @ x + offsets <= 0}`` in the world (outward unit normals)."""
        normals = self.shape.facet_normals @ np.asarray(self.pose.rotation).T
        return normals, self.shape.facet_offsets - normals @ np.asarray(self.pose.translation)


@dataclass(frozen=True, eq=False)
class Environment:
    """What the object may touch besides the fingers, and gravity [m/s²] in the world."""

    table: Table | None = None
    obstacles: tuple[Obstacle, ...] = ()
    gravity: Any = (0.0, 0.0, -9.81)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "gravity", check_vector(self.gravity, "gravity", 3))
        names = [o.name for o in self.obstacles]
        if "table" in names or len(set(names)) != len(names):
            raise GrasplessError(f"Expected distinct obstacle names other than 'table', got {names}", "obstacles")
        bodies = [(o.name, o.shape.geometry, to_coal(o.pose), o.friction) for o in self.obstacles]
        normals = [o.shape.facet_normals @ np.asarray(o.pose.rotation).T for o in self.obstacles]
        if self.table is not None:
            plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), self.table.height)
            bodies.insert(0, ("table", plane, coal.Transform3s(), self.table.friction))
            normals.insert(0, np.array([[0.0, 0.0, 1.0]]))
        object.__setattr__(self, "_bodies", bodies)
        object.__setattr__(self, "_normals", normals)

    def bodies(self) -> list[tuple[str, coal.ShapeBase, coal.Transform3s, float]]:
        """(name, coal shape, placement, friction) of the table and each obstacle."""
        return list(self._bodies)

    def face_normals(self, index: int) -> np.ndarray:
        """Outward unit normals [world] of the faces of body ``index`` of :meth:`bodies`."""
        return self._normals[index]


@dataclass(frozen=True, eq=False)
class FingerContact:
    """A finger (or a rigid pusher point) touching the object at ``p_in_object``.

    Attributes
    ----------
    p_in_object:
        Contact point [m] on the object's surface, object frame.
    finger:
        The finger whose tip is placed there by IK; ``None`` for an ideal pusher point
        (position-controlled, no kinematics).
    control:
        ``"position"`` (a C_env contact: the finger holds its position) or ``"force"`` (C_rob:
        constant joint torques τ, with J at the IK configuration).
    friction, edges:
        Coulomb coefficient at the fingertip and edges of its cone (``None``: the scene's).
    normal:
        Unit normal into the object; ``None``: the object's face normal at the point.
    force:
        Force control: the force [N] the tip applies to the object, object axes; τ = Jᵀ f.
    torque:
        Force control: the joint torques τ directly (instead of ``force``).
    q0:
        Start configuration for the IK (chooses the branch, e.g. elbow up or down).
    """

    p_in_object: Any
    finger: Finger | None = None
    control: str = "position"
    friction: Any = 0.0
    edges: int | None = None
    normal: Any = None
    force: Any = None
    torque: Any = None
    q0: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_in_object", check_vector(self.p_in_object, "contact", 3))
        object.__setattr__(self, "friction", check_number(self.friction, "friction", minimum=0.0))
        if self.control not in ("position", "force"):
            raise GrasplessError(f"Expected 'position' or 'force', got {self.control!r}", "control")
        if self.normal is not None:
            object.__setattr__(self, "normal", check_unit_direction(self.normal, "normal"))
        if self.edges is not None:
            object.__setattr__(self, "edges", check_integer(self.edges, "edges", minimum=3, maximum=MAX_EDGES))
        if self.control == "force":
            if self.finger is None:
                raise GrasplessError("Expected a robot for a force-controlled finger (τ = Jᵀ f needs its J)", "robot")
            if (self.force is None) == (self.torque is None):
                raise GrasplessError("Expected exactly one of 'force' [N] and 'torque' for a force-controlled finger",
                                     "force")
            if self.force is not None:
                object.__setattr__(self, "force", check_vector(self.force, "force", 3))
            else:
                object.__setattr__(self, "torque", check_vector(self.torque, "torque", self.finger.dof))
        elif self.force is not None or self.torque is not None:
            name = "force" if self.force is not None else "torque"
            raise GrasplessError(f"Expected no {name} for a position-controlled finger", name)
        if self.q0 is not None:
            if self.finger is None:
                raise GrasplessError("Expected no q0 for a pusher point without a robot", "q0")
            object.__setattr__(self, "q0", self.finger.check_configuration(self.q0, "q0"))

    def tip_centre(self, object_pose: Any, normal: np.ndarray) -> np.ndarray:
        """Where the tip frame goes [m, world]: the tip sphere's centre, its radius out along the normal."""
        pose = check_pose(object_pose, "object_pose")
        radius = self.finger.tip_radius if self.finger is not None else 0.0
        return np.asarray(pose.act(self.p_in_object - radius * normal))

    def configuration(self, object_pose: Any, normal: np.ndarray) -> np.ndarray | None:
        """The finger's joint configuration (IK) with its tip touching the contact point from outside
        (``normal``: into the object, object frame); ``None`` for a pusher point."""
        if self.finger is None:
            return None
        target = self.tip_centre(object_pose, normal)
        key = target.tobytes()
        memo = self.__dict__.setdefault("_ik", {})
        if key not in memo:
            try:
                memo.clear()  # one pose at a time is what callers ask
                memo[key] = self.finger.ik(target, self.q0)
            except GrasplessError as exc:
                raise GrasplessError(exc.message, "contact", exc.source) from None
        return memo[key].copy()


@dataclass(frozen=True, eq=False)
class Support:
    """Where the object touches one environment body, in the object frame.

    ``points_in_object`` [m] are 1 point (vertex contact), 2 (edge: a line contact) or the
    vertices of the support polygon in order; ``normal_in_object`` points into the object.
    """

    body: str
    points_in_object: np.ndarray
    normal_in_object: np.ndarray
    friction: float


@dataclass(frozen=True)
class Collision:
    """Two bodies overlapping by ``depth`` [m] (> the scene's contact tolerance)."""

    first: str
    second: str
    depth: float


@dataclass(eq=False)
class Scene:
    """The object and its environment, with the options that turn contacts into a stability problem.

    Attributes
    ----------
    object:
        The manipulated object (frame at its COM).
    environment:
        Table, obstacles and gravity.
    edges:
        Edges of every polyhedral friction cone (unless a finger says otherwise).
    surface, half_lines:
        How support polygons are represented: ``"vertices"`` (no rotation about the normal) or
        ``"rotation"`` (Section 4.2, with ``half_lines`` half-lines from the COR).
    directions:
        Disturbance directions: ``"paper76"``, ``{"sphere": N}`` or an explicit (N, 6) list.
    contact_tolerance:
        Gap [m] still counted as touching; overlap beyond it is a collision (> 0, at most 1 % of
        the object's size; default: 1e-6 of the object's size).
    patch_tolerance:
        coal's patch tolerance [m]: a face lifted by less than this still counts as a face
        (default: 1e-4 of the object's size).
    """

    object: RigidObject
    environment: Environment
    edges: int = 12
    surface: Any = Representation.VERTICES
    half_lines: int = 4
    directions: Any = "paper76"
    contact_tolerance: float | None = None
    patch_tolerance: float | None = None
    _mass_matrix: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        self.edges = check_integer(self.edges, "edges", minimum=3, maximum=MAX_EDGES)
        self.surface = Representation.parse(self.surface, "surface")
        self.half_lines = check_integer(self.half_lines, "half_lines", minimum=0, maximum=MAX_HALF_LINES)
        size = self.object.shape.size
        if self.contact_tolerance is None:
            self.contact_tolerance = CONTACT_RTOL * size
        self.contact_tolerance = check_number(self.contact_tolerance, "contact_tolerance", minimum=0.0, strict=True)
        if self.contact_tolerance > 0.01 * size:
            raise GrasplessError(
                f"Expected a contact tolerance of at most 1 % of the object's size ({0.01 * size:.3g} m), got "
                f"{self.contact_tolerance:g}",
                "contact_tolerance",
            )
        if self.patch_tolerance is None:
            self.patch_tolerance = PATCH_RTOL * size
        self.patch_tolerance = check_number(self.patch_tolerance, "patch_tolerance", minimum=0.0)
        unit_directions(self.directions)  # refuse bad directions here, not at the first problem
        self._mass_matrix = mass_matrix(self.object.mass, self.object.inertia)

    # --- geometry -------------------------------------------------------------------------------

    def _collide(self, s1: coal.ShapeBase, t1: coal.Transform3s, s2: coal.ShapeBase, t2: coal.Transform3s,
                 margin: float) -> coal.CollisionResult:
        request = coal.CollisionRequest()
        request.security_margin = margin
        result = coal.CollisionResult()
        coal.collide(s1, t1, s2, t2, request, result)
        return result

    def supports(self, object_pose: Any) -> list[Support]:
        """The support polygon (or edge, or vertex) on each environment body the object touches.

        Raises when the object overlaps a body by more than the contact tolerance.
        """
        pose = check_pose(object_pose, "pose")
        tf = to_coal(pose)
        shape = self.object.shape.geometry
        out = []
        for index, (name, body, body_tf, friction) in enumerate(self.environment.bodies()):
            result = self._collide(body, body_tf, shape, tf, self.contact_tolerance)
            if not result.isCollision():
                continue
            depth = -min(result.getContact(k).penetration_depth for k in range(result.numContacts()))
            if depth > self.contact_tolerance:
                raise GrasplessError(
                    f"Expected the object to touch {name!r}, not to overlap it: it is {depth:.3g} m inside", "pose"
                )
            rotation = np.asarray(pose.rotation)
            # coal's normal between two polytopes is GJK/EPA-accurate (~1e-5 rad), and the patch is cut
            # along it: snap it to a face normal of either body first, then ask for the patch.
            inward = -self.object.shape.facet_normals @ rotation.T
            faces = np.vstack([inward, self.environment.face_normals(index)])
            snapped = coal.CollisionResult()
            facet = None
            for k in range(result.numContacts()):
                c = result.getContact(k)
                normal = np.asarray(c.normal, dtype=float) / np.linalg.norm(c.normal)
                best = int(np.argmax(faces @ normal))
                if faces[best] @ normal > np.cos(NORMAL_SNAP):
                    normal = faces[best]
                    facet = best if best < len(inward) else None
                snapped.addContact(coal.Contact(body, shape, c.b1, c.b2, c.pos, normal, c.penetration_depth))
            # The tolerance must go through the constructor: setting the attribute has no effect.
            request = coal.ContactPatchRequest(1, 6, self.patch_tolerance)
            patches = coal.ContactPatchResult(request)
            coal.computeContactPatch(body, body_tf, shape, tf, snapped, request, patches)
            for k in range(patches.numContactPatches()):
                patch = patches.getContactPatch(k)
                world = np.array([patch.getPoint(i) for i in range(patch.size())])
                points = (world - np.asarray(pose.translation)) @ rotation
                normal = rotation.T @ np.asarray(patch.getNormal(), dtype=float)
                normal /= np.linalg.norm(normal)
                if facet is not None:  # the object's own face: put the points exactly on its plane
                    f, d = self.object.shape.facet_normals[facet], self.object.shape.facet_offsets[facet]
                    points = points - np.outer(points @ f + d, f)
                out.append(Support(name, self._polygon(points, normal), normal, friction))
        return out

    def _polygon(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """Patch points as a vertex, a segment or a convex polygon in order, in the plane of the patch.

        Corners within ``POLYGON_RTOL`` of the object's size of their neighbours' chord are
        dropped: coal cuts near-aligned faces into polygons with slivers that make the LPs
        degenerate, and such a corner changes the support by less than that.
        """
        tol = max(self.contact_tolerance, POLYGON_RTOL * self.object.shape.size)
        centre = points.mean(axis=0)
        t1, t2 = tangent_basis(normal)
        uv = np.column_stack([(points - centre) @ t1, (points - centre) @ t2])
        if len(uv) == 1 or np.abs(uv).max() <= tol:
            return centre[None]
        _, s, vt = np.linalg.svd(uv - uv.mean(axis=0))
        if len(uv) > 2 and s[1] > tol:
            uv = _simplify(uv[ConvexHull(uv).vertices], tol)
        if len(uv) == 2 or s[1] <= tol:
            along = uv @ vt[0]
            uv = uv[[np.argmin(along), np.argmax(along)]]
        return centre + uv[:, :1] * t1 + uv[:, 1:] * t2

    def object_collisions(self, object_pose: Any) -> list[Collision]:
        """Environment bodies the object overlaps (by more than the contact tolerance)."""
        return self.collisions("object", self.object.shape.geometry, object_pose)

    def collisions(self, name: str, geometry: coal.ShapeBase, placement: Any, *, table: bool = True) -> list[Collision]:
        """Environment bodies (the table too unless ``table`` is False) that ``geometry`` at
        ``placement`` (``world_T_geometry``) overlaps by more than the contact tolerance."""
        tf = to_coal(check_pose(placement, "pose"))
        out = []
        for body_name, body, body_tf, _ in self.environment.bodies():
            if body_name == "table" and not table:
                continue
            depth = self._overlap(geometry, tf, body, body_tf)
            if depth > self.contact_tolerance:
                out.append(Collision(name, body_name, depth))
        return out

    def finger_collisions(self, object_pose: Any, finger: Finger, q: Any) -> list[Collision]:
        """Finger links overlapping the object or the environment (the tip's own link may overlap the
        object by the finger's ``tip_allowance``)."""
        tf = to_coal(check_pose(object_pose, "pose"))
        out = []
        for geometry, placement in finger.geometry_placements(q):
            link_tf = to_coal(placement)
            allowance = finger.tip_allowance if finger.is_tip_geometry(geometry) else 0.0
            others = [("object", self.object.shape.geometry, tf, allowance)]
            others += [(name, body, body_tf, 0.0) for name, body, body_tf, _ in self.environment.bodies()]
            for name, body, body_tf, allowed in others:
                depth = self._overlap(geometry.geometry, link_tf, body, body_tf)
                if depth > self.contact_tolerance + allowed:
                    out.append(Collision(f"{finger.name}:{geometry.name}", name, depth))
        return out

    def distances(self, object_pose: Any) -> dict[str, float]:
        """Signed distance [m] from the object to each environment body (negative: overlap)."""
        tf = to_coal(check_pose(object_pose, "pose"))
        out = {}
        for name, body, body_tf, _ in self.environment.bodies():
            result = coal.DistanceResult()
            coal.distance(self.object.shape.geometry, tf, body, body_tf, coal.DistanceRequest(), result)
            out[name] = float(result.min_distance)
        return out

    def _overlap(self, s1: coal.ShapeBase, t1: coal.Transform3s, s2: coal.ShapeBase, t2: coal.Transform3s) -> float:
        result = self._collide(s1, t1, s2, t2, 0.0)
        if not result.isCollision():
            return 0.0
        return max(0.0, -min(result.getContact(k).penetration_depth for k in range(result.numContacts())))

    # --- the stability problem --------------------------------------------------------------------

    def known_wrench(self, object_pose: Any) -> np.ndarray:
        """Gravity on the object, [m Rᵀ g; 0] [N, N·m], object frame at the COM."""
        rotation = np.asarray(check_pose(object_pose, "pose").rotation)
        return np.concatenate([self.object.mass * rotation.T @ self.environment.gravity, np.zeros(3)])

    def contacts(self, object_pose: Any, fingers: Any = (), twist: Any = None) -> Problem:
        """The complete stability problem of the object at ``object_pose`` (``world_T_object``).

        ``fingers``: :class:`FingerContact` s; ``twist``: the object's velocity [v (m/s), ω (rad/s)]
        relative to the fixed environment, object frame at the COM (zero: at rest). Fingers stick
        to the object; the environment contacts slide according to the twist.
        """
        pose = check_pose(object_pose, "pose")
        twist = np.zeros(6) if twist is None else check_vector(twist, "twist", 6)
        fingers = list(fingers)
        labels_contacts: list[str] = []
        labels_surfaces: list[str] = []
        contacts: list[PointContact] = []
        surfaces: list[SurfaceContact] = []
        supports = self.supports(pose)
        if not supports and not fingers:
            nearest = min(self.distances(pose).items(), key=lambda kv: kv[1], default=None)
            where = f": the nearest body is {nearest[0]!r}, {nearest[1]:.3g} m away" if nearest else ""
            raise GrasplessError(f"Expected the object to touch something at this pose, got no contact{where}", "pose")
        for s in supports:
            try:
                if len(s.points_in_object) == 1:
                    contacts.append(PointContact(ContactKind.ENVIRONMENT, s.points_in_object[0], s.normal_in_object,
                                                 s.friction, self.edges))
                    labels_contacts.append(s.body)
                else:
                    surfaces.append(SurfaceContact(ContactKind.ENVIRONMENT, s.points_in_object, s.normal_in_object,
                                                   s.friction, self.edges, self.surface, self.half_lines))
                    labels_surfaces.append(s.body)
            except GrasplessError as exc:  # a degenerate patch
                raise GrasplessError(f"{exc.message} (support on {s.body!r})", "pose") from None
        for i, f in enumerate(fingers):
            if not isinstance(f, FingerContact):
                raise GrasplessError(f"Expected a FingerContact, got {type(f).__name__}", f"fingers[{i}]")
            try:
                contacts.append(self._finger_contact(f, pose))
            except GrasplessError as exc:
                raise exc.within(f"fingers[{i}]") from None
            labels_contacts.append(f"fingers[{i}]")
        try:
            return Problem(self._mass_matrix, self.known_wrench(pose), tuple(contacts), tuple(surfaces), twist,
                           self.directions)
        except GrasplessError as exc:
            raise _relabel(exc, {"contacts": labels_contacts, "surfaces": labels_surfaces}) from None

    def finger_configuration(self, object_pose: Any, f: FingerContact) -> np.ndarray | None:
        """The joint configuration of a finger contact at this object pose (``None``: a pusher point)."""
        return f.configuration(object_pose, self.contact_normal(f))

    def contact_normal(self, f: FingerContact) -> np.ndarray:
        """The normal into the object at a finger's contact (checked against the object's faces)."""
        return self.object.shape.surface_normal(f.p_in_object, f.normal, self.contact_tolerance, "contact")

    def _finger_contact(self, f: FingerContact, pose: pin.SE3) -> PointContact:
        normal = self.contact_normal(f)
        edges = f.edges or self.edges
        if f.control == "position":
            if f.finger is not None:
                f.configuration(pose, normal)  # an unreachable contact is an error, not a silent pusher point
            return PointContact(ContactKind.POSITION_FINGER, f.p_in_object, normal, f.friction, edges)
        q = f.configuration(pose, normal)
        offset = np.asarray(pose.rotation) @ (f.finger.tip_radius * normal)  # tip centre -> touching point
        jacobian = f.finger.jacobian(q, pose, offset)
        torque = f.torque if f.torque is not None else jacobian.T @ f.force
        return PointContact(ContactKind.FORCE_FINGER, f.p_in_object, normal, f.friction, edges,
                            jacobian=jacobian, torque=torque)


def _simplify(polygon: np.ndarray, tol: float) -> np.ndarray:
    """Drop corners closer than ``tol`` to the chord of their neighbours (until none is), keeping 3."""
    poly = polygon
    while len(poly) > 3:
        prev, nxt = np.roll(poly, 1, axis=0), np.roll(poly, -1, axis=0)
        chord = nxt - prev
        length = np.maximum(np.linalg.norm(chord, axis=1), 1e-300)
        offset = np.abs(chord[:, 0] * (poly - prev)[:, 1] - chord[:, 1] * (poly - prev)[:, 0]) / length
        k = int(np.argmin(offset))
        if offset[k] > tol:
            break
        poly = np.delete(poly, k, axis=0)
    return poly


def _relabel(exc: GrasplessError, labels: dict[str, list[str]]) -> GrasplessError:
    """Name the scene body behind a problem field such as ``surfaces[0]`` (e.g. the table).

    Such an error says that the twist breaks that contact, so it is reported on ``twist``.
    """
    field_name = exc.field or ""
    for key, names in labels.items():
        for i, name in enumerate(names):
            prefix = f"{key}[{i}]"
            if field_name == prefix or field_name.startswith((prefix + " ", prefix + ".")):
                where = name if name.startswith("fingers") else f"the contact with {name!r}"
                return GrasplessError(f"{exc.message} ({where})", "twist", exc.source)
    return exc
