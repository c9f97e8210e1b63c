"""Scenes: the object, the table and obstacles (coal geometry), and the fingers that touch it.

:meth:`Scene.contacts` turns an object pose and finger contacts into a complete
:class:`stability.Problem`: the support polygons between the object and the environment come
from coal's contact patches (face, edge or vertex contact, overhangs clipped), expressed in the
object frame at the COM, with gravity in the object frame and the object's mass matrix.
"""

from __future__ import annotations

import math
import dataclasses
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from stability import (ContactKind, Pieces, PointContact, Problem, Representation, SurfaceContact, evaluate,
                       mass_matrix)
from stability.contacts import MAX_EDGES, MAX_HALF_LINES
from stability.directions import unit_directions
from stability.errors import GrasplessError
from stability.problem import NORMAL_SPEED_RTOL
from stability.validation import (MAX_MAGNITUDE, check_friction, check_integer, check_number, check_unit_direction,
                                  check_vector)

from .finger import Finger
from .poses import check_pose, to_coal
from .shapes import SHAPE_RTOL, RigidObject, Shape
from .terrain import MAX_SUPPORT_TILT, FrictionPatch, Rest, RestPose, Settler, TooManyCorners, face_rotation, \
    polygons_overlap, settle, split_by_patches, support_planes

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


#: [m] Friction patches may share an edge but not overlap by more than this.
PATCH_OVERLAP_TOL = 1e-9
#: Friction patches on one table: a support is cut by each patch its bounding box meets, and the
#: patches are checked pairwise for overlap.
MAX_PATCHES = 100


@dataclass(frozen=True)
class Table:
    """The table: the half-space below the plane z = ``height`` [m] of the world, Coulomb
    coefficient ``friction`` except on its friction ``patches`` (convex, not overlapping)."""

    friction: float
    height: float = 0.0
    patches: tuple[FrictionPatch, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", check_friction(self.friction))
        object.__setattr__(self, "height", check_number(self.height, "height"))
        patches = tuple(self.patches)
        check_patch_count(len(patches))
        names: dict[str, int] = {}
        for j, patch in enumerate(patches):
            if not isinstance(patch, FrictionPatch):
                raise GrasplessError(f"Expected a FrictionPatch, got {type(patch).__name__}", f"patches[{j}]")
            if patch.name in names:
                raise GrasplessError(f"Expected distinct patch names, got {patch.name!r} twice", f"patches[{j}].name")
            names[patch.name] = j
        boxes = np.array([p._box for p in patches]).reshape(-1, 2, 2)
        for j, patch in enumerate(patches):
            # Polygons with disjoint bounding boxes are apart: only the others are tested edge by edge.
            near = np.all(boxes[:j, 0] <= patch._box[1], axis=1) & np.all(patch._box[0] <= boxes[:j, 1], axis=1)
            for i in np.flatnonzero(near).tolist():
                other = patches[i]
                if polygons_overlap(other.polygon_in_world, patch.polygon_in_world, PATCH_OVERLAP_TOL):
                    raise GrasplessError(
                        f"Expected friction patches that do not overlap (a support on both would have two "
                        f"coefficients), got {patch.name!r} overlapping {other.name!r} (patches[{i}])",
                        f"patches[{j}].polygon",
                    )
        object.__setattr__(self, "patches", patches)


def check_patch_count(count: int) -> None:
    """Refuse more than :data:`MAX_PATCHES` friction patches (``count``), on the field ``patches``."""
    if count > MAX_PATCHES:
        raise GrasplessError(f"Expected at most {MAX_PATCHES} friction patches, got {count}", "patches")


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed convex body: its shape, its placement ``world_T_obstacle`` and its friction coefficient."""

    name: str
    shape: Shape
    pose: pin.SE3
    friction: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", check_pose(self.pose, "pose"))
        object.__setattr__(self, "friction", check_friction(self.friction))

    def bounding_box(self) -> np.ndarray:
        """[[x, y, z]_min, [x, y, z]_max] [m] of the obstacle in the world."""
        world = self.shape.vertices @ np.asarray(self.pose.rotation).T + np.asarray(self.pose.translation)
        return np.array([world.min(axis=0), world.max(axis=0)])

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
        object.__setattr__(self, "friction", check_friction(self.friction))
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
        """Where the tip frame goes [m, world] with the object at ``object_pose`` (``world_T_object``):
        the tip sphere's centre, its radius out from the contact point against ``normal`` (the unit
        normal into the object, object frame)."""
        return self._tip_centre(check_pose(object_pose, "object_pose"), normal)

    def _tip_centre(self, pose: pin.SE3, normal: np.ndarray) -> np.ndarray:
        radius = self.finger.tip_radius if self.finger is not None else 0.0
        key = (normal.tobytes(), radius)
        memo = self.__dict__.get("_centre")  # the tip centre in the object frame, for the last normal and radius
        if memo is None or memo[0] != key:
            memo = self.__dict__["_centre"] = (key, self.p_in_object - radius * normal)
        return np.asarray(pose.act(memo[1]))

    def configuration(self, object_pose: Any, normal: np.ndarray) -> np.ndarray | None:
        """The finger's joint configuration (IK) with the object at ``object_pose`` (``world_T_object``)
        and its tip touching the contact point from outside (``normal``: into the object, object
        frame); ``None`` for a pusher point."""
        if self.finger is None:
            return None
        return self._configuration(check_pose(object_pose, "object_pose"), normal).copy()

    def _configuration(self, pose: pin.SE3, normal: np.ndarray) -> np.ndarray:
        """The IK solution for a checked pose (a finger is required); the memo's own array: do not modify it."""
        target = self._tip_centre(pose, normal)
        key = target.tobytes()
        memo = self.__dict__.setdefault("_ik", {})
        q = memo.get(key)
        if q is None:
            try:
                memo.clear()  # one pose at a time is what callers ask
                if np.abs(target).max() <= MAX_MAGNITUDE:
                    q = memo[key] = self.finger._ik(target, self.q0)
                else:  # the checked path refuses it, as before
                    q = memo[key] = self.finger.ik(target, self.q0)
            except GrasplessError as exc:
                raise GrasplessError(exc.message, "contact", exc.source) from None
        return q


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
    pieces:
        How each ray is measured against the pieces of A: ``"union"`` (the default),
        ``"admissible"`` or ``"rigid"`` (:class:`stability.Pieces`), given to every problem.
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
    pieces: Any = Pieces.UNION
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
        self.pieces = Pieces.parse(self.pieces)
        self._mass_matrix = mass_matrix(self.object.mass, self.object.inertia)

    def __getstate__(self) -> dict:
        state = self.__dict__.copy()
        state.pop("_live_data", None)  # coal objects: rebuilt on first use
        return state

    def _live(self) -> _Live:
        """The scene data of the live chain (coal requests and results, the object's facets, the
        bodies, the memos), rebuilt if the object, the environment or a tolerance was replaced."""
        live = self.__dict__.get("_live_data")
        if (live is None or live.object is not self.object or live.environment is not self.environment
                or live.contact_tolerance != self.contact_tolerance or live.patch_tolerance != self.patch_tolerance):
            live = self.__dict__["_live_data"] = _Live(self)
        return live

    # --- geometry -------------------------------------------------------------------------------

    def _collide(self, s1: coal.ShapeBase, t1: coal.Transform3s, s2: coal.ShapeBase, t2: coal.Transform3s,
                 margin: float) -> coal.CollisionResult:
        request = coal.CollisionRequest()
        request.security_margin = margin
        result = coal.CollisionResult()
        coal.collide(s1, t1, s2, t2, request, result)
        return result

    def supports(self, object_pose: Any) -> list[Support]:
        """The support polygon (or edge, or vertex) on each environment body the object touches at
        ``object_pose`` (``world_T_object``).

        Raises when the object overlaps a body by more than the contact tolerance.
        """
        return [Support(s.body, s.points_in_object.copy(), s.normal_in_object, s.friction)
                for s in self._supports(check_pose(object_pose, "pose"), self._live())]

    def _supports(self, pose: pin.SE3, live: _Live) -> list[Support]:
        """:meth:`supports` at a checked pose; the polygons may be the memo's own arrays (do not modify them)."""
        rotation = np.asarray(pose.rotation)
        translation = np.asarray(pose.translation)
        flat = live.flat_on_table(rotation, translation)
        if flat is not None:
            support = Support("table", *live.face_polygon(live.bottom), self.environment.table.friction)
            if not flat:
                return []
            if live.friction_patches:
                return self._patch_supports(support.points_in_object, support.normal_in_object, rotation, translation,
                                            support.friction, live)
            return [support]
        tf = coal.Transform3s(rotation, translation)
        shape = live.geometry
        result, snapped, patches = live.result, live.snapped, live.patches
        inward = None
        out = []
        for name, body, body_tf, friction, faces in live.bodies:
            result.clear()
            coal.collide(body, body_tf, shape, tf, live.request, result)
            if not result.isCollision():
                continue
            contacts = [result.getContact(k) for k in range(result.numContacts())]
            depth = -min(c.penetration_depth for c in contacts)
            if depth > self.contact_tolerance:
                raise GrasplessError(
                    f"Expected the object to touch {name!r}, not to overlap it: it is {depth:.3g} m inside", "pose"
                )
            # coal's normal between two polytopes is GJK/EPA-accurate (~1e-5 rad), and the patch is cut
            # along it: snap it to a face normal of either body first, then ask for the patch.
            if inward is None:
                inward = live.outward_negated @ rotation.T
            faces[: live.facets] = inward  # faces: [the object's inward normals; the body's], a buffer of _Live
            snapped.clear()
            facet = None
            for c in contacts:
                normal = np.asarray(c.normal, dtype=float)
                normal = normal / math.sqrt(normal @ normal)  # np.linalg.norm is sqrt(x.dot(x))
                best = int((faces @ normal).argmax())
                if faces[best] @ normal > live.cos_snap:
                    normal = faces[best]
                    facet = best if best < live.facets else None
                snapped.addContact(coal.Contact(body, shape, c.b1, c.b2, c.pos, normal, c.penetration_depth))
            patches.set(live.patch_request)
            coal.computeContactPatch(body, body_tf, shape, tf, snapped, live.patch_request, patches)
            for k in range(patches.numContactPatches()):
                patch = patches.getContactPatch(k)
                world = np.array([patch.getPoint(i) for i in range(patch.size())])
                points = (world - translation) @ rotation
                normal = rotation.T @ np.asarray(patch.getNormal(), dtype=float)
                normal /= math.sqrt(normal @ normal)
                if facet is not None:  # the object's own face: put the points exactly on its plane
                    f, d = live.facet_normals[facet], live.facet_offsets[facet]
                    # points - np.outer(points @ f + d, f), elementwise in floats (the same roundings)
                    f0, f1, f2 = f.tolist()
                    points = np.array([[x - s * f0, y - s * f1, z - s * f2]
                                       for (x, y, z), s in zip(points.tolist(), (points @ f + d).tolist())])
                polygon = live.polygon(points, normal)
                if facet is not None:  # the object's whole face: its exact corners (the same bits at every pose)
                    polygon, normal = live.canonical(facet, polygon, normal)
                if name == "table" and live.friction_patches:
                    out += self._patch_supports(polygon, normal, rotation, translation, friction, live)
                else:
                    out.append(Support(name, polygon, normal, friction))
        return out

    def _patch_supports(self, polygon: np.ndarray, normal: np.ndarray, rotation: np.ndarray, translation: np.ndarray,
                        friction: float, live: _Live) -> list[Support]:
        """A support on the table cut by its friction patches, each piece with its own μ (body
        ``"table:<patch>"`` inside a patch)."""
        xy = (polygon @ rotation.T + translation)[:, :2]
        low, high = xy.min(axis=0), xy.max(axis=0)
        if not any(np.all(low <= b[1]) and np.all(b[0] <= high) for b in live.friction_patches):
            return [Support("table", polygon, normal, friction)]
        table = self.environment.table
        pieces = split_by_patches(xy, table.patches, friction, live.polygon_tol)
        if len(pieces) == 1:  # wholly on one patch (or on none): the polygon as it was, bit for bit
            _, mu, patch = pieces[0]
            return [Support("table" if patch is None else f"table:{patch}", polygon, normal, mu)]
        out = []
        for piece, mu, patch in pieces:
            world = np.column_stack([piece, np.full(len(piece), table.height)])
            out.append(Support("table" if patch is None else f"table:{patch}", (world - translation) @ rotation,
                               normal, mu))
        return out

    # --- resting on the terrain -------------------------------------------------------------------

    def rest_pose(self, x: float, y: float, yaw: float, face: int | None = None) -> RestPose:
        """Where the object settles with its COM above (``x``, ``y``) [m] at ``yaw`` [rad], face ``face``
        (an index of the object's facets; default: the one facing down in the object frame) flat on
        the table or on an upward face of an obstacle, or tilted across a crease between two
        (:func:`robots.terrain.settle`). ``pose`` is None where no pose rests there without
        overlapping a body."""
        for value, name in ((x, "x"), (y, "y"), (yaw, "yaw")):
            check_number(value, name)
        if face is not None:
            face = check_integer(face, "face", minimum=0, maximum=len(self.object.shape.facet_normals) - 1)
        live = self._live()
        found = settle(live.settler(self, face), float(x), float(y), float(yaw))
        if found.sole_body is None:
            return found
        name, _, _, friction = live.bodies[found.sole_body][:4]
        k = live.bottom if face is None else face
        rotation, translation = np.asarray(found.pose.rotation), np.asarray(found.pose.translation)
        corners, inward = live.face_polygon(k)
        if name == "table" and live.friction_patches:
            try:
                supports = self._patch_supports(corners, inward, rotation, translation, friction, live)
            except TooManyCorners:  # the object rests there; its supports refuse the pose (Scene.supports says why)
                return found
        else:
            supports = [Support(name, corners, inward, friction)]
        return dataclasses.replace(found, supports=tuple(supports))

    def rest(self, x: float, y: float, yaw: float, face: int | None = None) -> Rest:
        """:meth:`rest_pose` and z of the object alone there: ``stable`` is the answer to "does the
        object rest here", with the reason when it does not (no pose, or it tips: z <= 0).

        The COM above (``x``, ``y``) [m] at ``yaw`` [rad], face ``face`` down (an index of the
        object's facets; ``None``: the one facing down in the object frame), as in :meth:`rest_pose`.
        """
        found = self.rest_pose(x, y, yaw, face)
        if found.pose is None:
            return Rest(None, -math.inf, (), found.reason)
        try:
            problem = self.contacts(found.pose)
        except TooManyCorners as exc:
            return Rest(found.pose, -math.inf, found.bodies, f"z cannot be measured there: {exc.message}")
        result = evaluate(problem)
        z = float(result.z) if result.feasible else -math.inf
        reason = "" if z > 0 else (f"the object does not hold on {' and '.join(map(repr, found.bodies))} there "
                                   f"({'no equilibrium' if z == -math.inf else f'z = {z:.3g}'})")
        return Rest(found.pose, z, found.bodies, reason)

    def object_collisions(self, object_pose: Any) -> list[Collision]:
        """Environment bodies the object at ``object_pose`` (``world_T_object``) overlaps (by more than
        the contact tolerance)."""
        return self.collisions("object", self.object.shape.geometry, object_pose)

    def collisions(self, name: str, geometry: coal.ShapeBase, placement: Any, *, table: bool = True) -> list[Collision]:
        """Environment bodies (the table too unless ``table`` is False) that ``geometry`` at
        ``placement`` (``world_T_geometry``) overlaps by more than the contact tolerance, each as a
        :class:`Collision` whose first body is ``name``."""
        tf = to_coal(check_pose(placement, "pose"))
        out = []
        for body_name, body, body_tf, _ in self.environment.bodies():
            if body_name == "table" and not table:
                continue
            depth = self._overlap(geometry, tf, body, body_tf)
            if depth > self.contact_tolerance:
                out.append(Collision(name, body_name, depth))
        return out

    def obstacle_collisions(self) -> list[Collision]:
        """Pairs of obstacles overlapping by more than the contact tolerance (the later one first)."""
        out = []
        bodies = [(o.name, o.shape.geometry, to_coal(o.pose)) for o in self.environment.obstacles]
        for j, (name, geometry, tf) in enumerate(bodies):
            for other, other_geometry, other_tf in bodies[:j]:
                depth = self._overlap(geometry, tf, other_geometry, other_tf)
                if depth > self.contact_tolerance:
                    out.append(Collision(name, other, depth))
        return out

    def finger_collisions(self, object_pose: Any, finger: Finger, q: Any) -> list[Collision]:
        """Links of ``finger`` at joint configuration ``q`` overlapping the object at ``object_pose``
        (``world_T_object``) or the environment (the tip's own link may overlap the object by the
        finger's ``tip_allowance``)."""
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
        """Signed distance [m] from the object at ``object_pose`` (``world_T_object``) to each
        environment body, by body name (negative: overlap)."""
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
        """Gravity on the object at ``object_pose`` (``world_T_object``, rotation R), [m Rᵀ g; 0]
        [N, N·m], object frame at the COM."""
        return self._known_wrench(np.asarray(check_pose(object_pose, "pose").rotation))

    def _known_wrench(self, rotation: np.ndarray) -> np.ndarray:
        """:meth:`known_wrench` of a rotation matrix; the last one's kept (a push along a line keeps it)."""
        key = (rotation.tobytes(), self.object.mass, self.environment.gravity.tobytes())
        memo = self.__dict__.get("_wrench")
        if memo is None or memo[0] != key:
            # + 0.0: no -0.0 (yaws in different quadrants give the same wrench, bit for bit)
            wrench = np.concatenate([self.object.mass * rotation.T @ self.environment.gravity + 0.0, np.zeros(3)])
            memo = self.__dict__["_wrench"] = (key, wrench)
        return memo[1].copy()

    def contacts(self, object_pose: Any, fingers: Any = (), twist: Any = None, *, leaving: str = "refuse",
                 extra: tuple = (), follow: bool = False, supports: list[Support] | None = None) -> Problem:
        """The complete stability problem of the object at ``object_pose`` (``world_T_object``).

        ``fingers``: the :class:`FingerContact` objects; ``twist``: the object's velocity [v (m/s), ω (rad/s)]
        relative to the fixed environment, object frame at the COM (zero: at rest). Fingers stick
        to the object; the environment contacts slide according to the twist. A support whose
        every point the twist moves away from its body (a box pushed off a wall it touches) is
        refused (``leaving`` = ``"refuse"``, the default: the twist is probably wrong) or left out
        (``"drop"``: the contact breaks at once, as in a planner's motion, and so is an edge or a
        vertex the twist moves into: a contact being made, it carries no force yet); a face the
        twist moves into is refused either way. ``extra``: contacts the caller built (stability
        :class:`PointContact` and :class:`SurfaceContact`, object frame: a pusher's points or
        line), added as they are. ``follow``: the twist is the least change of ``twist`` that keeps every
        support from below (normal within MAX_SUPPORT_TILT of up) sliding on it, as a pushed object
        follows the terrain (it pitches across the foot of a ramp); walls keep the rules above.
        ``supports``: :meth:`supports` at this pose, if the caller has them (not computed again).

        The pose and the twist are checked here, once; what depends only on the scene (coal
        requests, facets, the point contacts of pusher points and position fingers, the contacts of
        support polygons seen before bit for bit) is reused from earlier calls.
        """
        pose = check_pose(object_pose, "pose")
        twist = np.zeros(6) if twist is None else _check_twist(twist)
        fingers = list(fingers)
        live = self._live()
        labels_contacts: list[str] = []
        labels_surfaces: list[str] = []
        contacts: list[PointContact] = []
        surfaces: list[SurfaceContact] = []
        supports = self._supports(pose, live) if supports is None else list(supports)
        if leaving not in ("refuse", "drop"):
            raise GrasplessError(f"Expected 'refuse' or 'drop', got {leaving!r}", "leaving")
        if follow and twist.any():
            twist = self._follow(supports, twist, np.asarray(pose.rotation))
        if leaving == "drop" and twist.any():
            supports = [s for s in supports if not self._leaves(s, twist) and not self._made(s, twist)]
        if not supports and not fingers and not extra:
            nearest = min(self.distances(pose).items(), key=lambda kv: kv[1], default=None)
            where = f": the nearest body is {nearest[0]!r}, {nearest[1]:.3g} m away" if nearest else ""
            raise GrasplessError(f"Expected the object to touch something at this pose, got no contact{where}", "pose")
        for s in supports:
            try:
                contact = live.support_contact(s, self.edges, self.surface, self.half_lines)
            except GrasplessError as exc:  # a degenerate patch
                raise GrasplessError(f"{exc.message} (support on {s.body!r})", "pose") from None
            if len(s.points_in_object) == 1:  # a vertex: a point contact
                contacts.append(contact)
                labels_contacts.append(s.body)
            else:
                surfaces.append(contact)
                labels_surfaces.append(s.body)
        rotation = np.asarray(pose.rotation)
        for i, f in enumerate(fingers):
            if not isinstance(f, FingerContact):
                raise GrasplessError(f"Expected a FingerContact, got {type(f).__name__}", f"fingers[{i}]")
            try:
                contacts.append(self._finger_point(f, pose, rotation, live))
            except GrasplessError as exc:
                raise exc.within(f"fingers[{i}]") from None
            labels_contacts.append(f"fingers[{i}]")
        for i, c in enumerate(extra):
            (surfaces if isinstance(c, SurfaceContact) else contacts).append(c)
            (labels_surfaces if isinstance(c, SurfaceContact) else labels_contacts).append(f"extra[{i}]")
        try:
            return Problem(self._mass_matrix, self._known_wrench(rotation), tuple(contacts), tuple(surfaces), twist,
                           self.directions, self.pieces)
        except GrasplessError as exc:
            raise _relabel(exc, {"contacts": labels_contacts, "surfaces": labels_surfaces}) from None

    def _follow(self, supports: list[Support], twist: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """``twist`` changed least (ω weighted by the object's reach) so that no point of a support from
        below moves along its normal (rows [n, p × n] · twist = 0), where it moves some point into
        one (across a ramp's foot); unchanged otherwise (sliding, or leaving a support: it is
        dropped), so a flat table gives the same problem bit for bit."""
        up = math.cos(MAX_SUPPORT_TILT)
        rows = [np.concatenate([s.normal_in_object, np.cross(p, s.normal_in_object)])
                for s in supports if (rotation @ s.normal_in_object)[2] >= up for p in s.points_in_object]
        if not rows:
            return twist
        a = np.array(rows)
        reach = self._live().radius
        scale = self._speed_scale(twist)
        speeds = a @ twist
        if speeds.min() >= -NORMAL_SPEED_RTOL * scale:  # into no support: nothing to follow (leaving is dropped)
            return twist
        weights = np.array([1.0, 1.0, 1.0, reach, reach, reach])
        # Every support kept first; if that blocks the motion, the supports it enters alone: the
        # others then lift off where the motion leaves them (within coal's patch tolerance a face
        # tilted across a ramp's foot is still reported whole, though only its edge stays down).
        for keep in (slice(None), speeds < -NORMAL_SPEED_RTOL * scale):
            change = np.linalg.lstsq(a[keep] / weights, speeds[keep], rcond=None)[0] / weights
            followed = twist - change
            if float(np.linalg.norm(followed[:3]) + np.linalg.norm(followed[3:]) * reach) >= 1e-6 * scale:
                return followed
        raise GrasplessError("Expected a motion the supports allow, got one they block (the object is jammed)", "twist")

    def _made(self, s: Support, twist: np.ndarray) -> bool:
        """Whether support ``s`` is an edge or a vertex that ``twist`` moves into its body: a contact
        being made at this instant (the cube's front edge meeting a ramp's foot), which carries no
        force yet; a face the twist drives into is refused instead (an arc into a wall)."""
        if len(s.points_in_object) > 2:
            return False
        speeds, scale = self._normal_speeds(s, twist)
        return bool(np.any(speeds < -NORMAL_SPEED_RTOL * scale))

    def _leaves(self, s: Support, twist: np.ndarray) -> bool:
        """Whether ``twist`` moves every point of support ``s`` away from its body (normal speeds
        above stability's NORMAL_SPEED_RTOL of the fastest an object point moves)."""
        speeds, scale = self._normal_speeds(s, twist)
        return bool(np.all(speeds > NORMAL_SPEED_RTOL * scale))

    def _normal_speeds(self, s: Support, twist: np.ndarray) -> tuple[np.ndarray, float]:
        """The speeds [m/s] of support ``s``'s points along its normal (positive: away from the body),
        and the fastest an object point moves under ``twist`` (:meth:`_speed_scale`)."""
        speeds = (twist[:3] + np.cross(twist[3:], s.points_in_object)) @ s.normal_in_object
        return speeds, self._speed_scale(twist)

    def _speed_scale(self, twist: np.ndarray) -> float:
        """[m/s] |v| + |ω| times the object's reach: the fastest an object point moves under ``twist``."""
        return float(np.linalg.norm(twist[:3]) + np.linalg.norm(twist[3:]) * self._live().radius)

    def finger_configuration(self, object_pose: Any, f: FingerContact) -> np.ndarray | None:
        """The joint configuration of finger contact ``f`` with the object at ``object_pose``
        (``world_T_object``); ``None``: a pusher point."""
        return f.configuration(object_pose, self._contact_normal(f, self._live()))

    def contact_normal(self, f: FingerContact) -> np.ndarray:
        """The unit normal into the object (object frame) at the contact of finger contact ``f``
        (checked against the object's faces)."""
        return self._contact_normal(f, self._live()).copy()

    def _contact_normal(self, f: FingerContact, live: _Live) -> np.ndarray:
        """:meth:`contact_normal`, computed once per finger contact and scene (the memo's own array)."""
        memo = f.__dict__.get("_normal")
        if memo is not None and memo[0] is live.token:
            return memo[1]
        normal = self.object.shape.surface_normal(f.p_in_object, f.normal, self.contact_tolerance, "contact")
        f.__dict__["_normal"] = (live.token, normal)
        return normal

    def _finger_point(self, f: FingerContact, pose: pin.SE3, rotation: np.ndarray, live: _Live) -> PointContact:
        """The point contact of a finger at a checked pose (``rotation``: its 3 x 3 matrix)."""
        normal = self._contact_normal(f, live)
        edges = f.edges or self.edges
        if f.control == "position":
            if f.finger is not None:
                f._configuration(pose, normal)  # an unreachable contact is an error, not a silent pusher point
            memo = f.__dict__.get("_point")  # the same contact at every pose: built once
            if memo is not None and memo[0] is live.token and memo[1] == edges:
                return memo[2]
            point = PointContact(ContactKind.POSITION_FINGER, f.p_in_object, normal, f.friction, edges)
            f.__dict__["_point"] = (live.token, edges, point)
            return point
        q = f._configuration(pose, normal)
        offset = rotation @ (f.finger.tip_radius * normal)  # tip centre -> touching point
        jacobian = f.finger._jacobian(q, rotation, offset)
        torque = f.torque if f.torque is not None else jacobian.T @ f.force
        return PointContact(ContactKind.FORCE_FINGER, f.p_in_object, normal, f.friction, edges,
                            jacobian=jacobian, torque=torque)


def _check_twist(twist: Any) -> np.ndarray:
    """``check_vector(twist, "twist", 6)``, a float64 array of 6 finite numbers of magnitude at most
    MAX_MAGNITUDE copied without its general path; anything else goes through it (and its errors)."""
    if type(twist) is np.ndarray and twist.dtype == np.float64 and twist.shape == (6,):
        values = twist.tolist()
        if all(abs(v) <= MAX_MAGNITUDE for v in values):  # False for nan; inf exceeds the bound
            return np.array(values)
    return check_vector(twist, "twist", 6)


class _Token:
    """Identifies one :class:`_Live` in the memos kept on finger contacts (picklable, unlike coal objects)."""


#: Entries of each memo of :class:`_Live` (cleared when full).
MEMO_SIZE = 256


class _Live:
    """What :meth:`Scene.contacts` reads on every call and depends only on the scene.

    The coal requests and results are reused (cleared before each use), so a scene is not
    thread-safe (its fingers' Pinocchio data were not either). The memos map the exact bits of
    their input to their output: a hit returns what the computation would.
    """

    def __init__(self, scene: Scene) -> None:
        self.object, self.environment = scene.object, scene.environment
        self.contact_tolerance, self.patch_tolerance = scene.contact_tolerance, scene.patch_tolerance
        self.token = _Token()
        shape = scene.object.shape
        self.geometry = shape.geometry
        self.facet_normals, self.facet_offsets = shape.facet_normals, shape.facet_offsets
        self.outward_negated = -shape.facet_normals
        self.facets = len(shape.facet_normals)
        self.polygon_tol = max(scene.contact_tolerance, POLYGON_RTOL * shape.size)
        env = scene.environment
        # each body's last entry: a buffer for the object's inward normals (set per pose) above the body's
        self.bodies = [(name, body, tf, friction, np.vstack([np.zeros((self.facets, 3)), env.face_normals(i)]))
                       for i, (name, body, tf, friction) in enumerate(env.bodies())]
        self.cos_snap = np.cos(NORMAL_SNAP)
        self.request = coal.CollisionRequest()
        self.request.security_margin = scene.contact_tolerance
        self.result = coal.CollisionResult()
        self.snapped = coal.CollisionResult()
        # The tolerance must go through the constructor: setting the attribute has no effect.
        self.patch_request = coal.ContactPatchRequest(1, 6, scene.patch_tolerance)
        self.patches = coal.ContactPatchResult(self.patch_request)
        self._polygons: dict[tuple, np.ndarray] = {}
        self._contacts: dict[tuple, PointContact | SurfaceContact] = {}
        self._face_polygons: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.bottom = int(np.argmin(shape.facet_normals[:, 2]))
        self.bottom_depth = float(-shape.facet_offsets[self.bottom])  # [m] from the COM to the bottom face
        self.radius = float(np.linalg.norm(shape.vertices, axis=1).max())
        self.obstacle_planes = [o.planes() for o in env.obstacles]
        table = env.table
        self.friction_patches = [] if table is None else [
            (p.polygon_in_world.min(axis=0), p.polygon_in_world.max(axis=0)) for p in table.patches]
        self._settlers: dict[int | None, Settler] = {}

    def face_polygon(self, facet: int) -> tuple[np.ndarray, np.ndarray]:
        """Facet ``facet``'s support polygon when the whole face touches: (corners, inward normal), object
        frame; built on first use (an object of 10,000 vertices has 20,000 facets, few of them touching)."""
        hit = self._face_polygons.get(facet)
        if hit is None:
            shape = self.object.shape
            n, d = shape.facet_normals[facet], shape.facet_offsets[facet]
            corners = shape.vertices[np.abs(shape.vertices @ n + d) <= SHAPE_RTOL * shape.size]  # as merged
            polygon, inward = _polygon(corners, -n, self.polygon_tol), -n
            polygon.setflags(write=False)  # shared by every pose's supports (and RestPose.supports)
            inward.setflags(write=False)
            hit = self._face_polygons[facet] = (polygon, inward)
        return hit

    def canonical(self, facet: int, polygon: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A support on the object's face ``facet``: the face's own corners and normal when the polygon
        is the whole face (every corner within the polygon tolerance of one of the face's), else as given."""
        corners, inward = self.face_polygon(facet)
        if len(polygon) != len(corners):
            return polygon, normal
        gaps = np.linalg.norm(polygon[:, None, :] - corners[None, :, :], axis=2)
        if gaps.min(axis=1).max() <= self.polygon_tol and gaps.min(axis=0).max() <= self.polygon_tol:
            return corners, inward
        return polygon, normal

    def flat_on_table(self, rotation: np.ndarray, translation: np.ndarray) -> bool | None:
        """Whether the object stands on its bottom face on the table (True: touching; False: above it,
        not touching) with no obstacle within its reach, so that the table supports it by that whole
        face and coal need not be asked; None where it cannot tell so quickly (ask coal)."""
        table = self.environment.table
        if table is None or rotation[2, 2] < 1.0 - 1e-15 or self.facet_normals[self.bottom, 2] > -1.0 + 1e-15:
            return None
        for normals, offsets in self.obstacle_planes:
            if (normals @ translation + offsets).max() <= self.radius + self.contact_tolerance:
                return None  # a face plane of the obstacle does not keep the object's sphere out
        gap = translation[2] - self.bottom_depth - table.height
        if gap < -self.contact_tolerance:
            return None  # overlapping: coal says by how much
        return gap <= self.contact_tolerance

    def settler(self, scene: Scene, face: int | None) -> Settler:
        """The data of :func:`robots.terrain.settle` for face ``face`` down (built once per face)."""
        hit = self._settlers.get(face)
        if hit is None:
            env, shape = self.environment, self.object.shape
            k = int(np.argmin(shape.facet_normals[:, 2])) if face is None else face
            bodies = env.bodies()
            table = env.table

            def overlap(rotation: np.ndarray, centre: np.ndarray, body: int) -> float:
                _, geometry, tf, _ = bodies[body]
                return scene._overlap(self.geometry, coal.Transform3s(rotation, centre), geometry, tf)

            hit = self._settlers[face] = Settler(
                planes=support_planes(bodies, list(env.obstacles), None if table is None else table.height),
                vertices=shape.vertices,
                face_rotation=face_rotation(shape.facet_normals[k]),
                face_distance=float(-shape.facet_offsets[k]),
                body_planes=([None] if table is not None else []) + [o.planes() for o in env.obstacles],
                table_height=None if table is None else table.height,
                tolerance=self.contact_tolerance,
                overlap=overlap,
                names=[b[0] for b in bodies],
                body_boxes=([None] if table is not None else []) + [o.bounding_box() for o in env.obstacles],
            )
        return hit

    def polygon(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """:func:`_polygon` of these patch points, memoized on their bits."""
        key = (points.shape[0], points.tobytes(), normal.tobytes())
        hit = self._polygons.get(key)
        if hit is None:
            hit = _polygon(points, normal, self.polygon_tol)
            if len(self._polygons) >= MEMO_SIZE:
                self._polygons.clear()
            self._polygons[key] = hit
        return hit

    def support_contact(self, s: Support, edges: int, surface: Representation,
                        half_lines: int) -> PointContact | SurfaceContact:
        """The environment contact of a support (a point for a vertex, else a surface), memoized on its bits."""
        points = s.points_in_object
        key = (points.shape[0], points.tobytes(), s.normal_in_object.tobytes(), s.friction, edges, surface,
               half_lines)
        hit = self._contacts.get(key)
        if hit is None:
            if len(points) == 1:
                hit = PointContact(ContactKind.ENVIRONMENT, points[0], s.normal_in_object, s.friction, edges)
            else:
                hit = SurfaceContact(ContactKind.ENVIRONMENT, points, s.normal_in_object, s.friction, edges, surface,
                                     half_lines)
            if len(self._contacts) >= MEMO_SIZE:
                self._contacts.clear()
            self._contacts[key] = hit
        return hit


def _polygon(points: np.ndarray, normal: np.ndarray, tol: float) -> np.ndarray:
    """Patch points as a vertex, a segment or a convex polygon in order, in the plane of the patch.

    Corners within ``POLYGON_RTOL`` of the object's size of their neighbours' chord are
    dropped: coal cuts near-aligned faces into polygons with slivers that make the LPs
    degenerate, and such a corner changes the support by less than that (``tol`` [m]: the larger
    of it and the contact tolerance).
    """
    if len(points) == 2:
        return _segment(points, normal, tol)
    centre = points.mean(axis=0)
    t1, t2 = _tangent_basis(normal)
    uv = np.column_stack([(points - centre) @ t1, (points - centre) @ t2])
    if len(uv) == 1 or np.abs(uv).max() <= tol:
        return centre[None]
    if _clearly_wide(uv, tol):  # the SVD's s[1] > tol for sure, and its vectors are not needed
        uv = _simplify(uv[ConvexHull(uv).vertices], tol)
        return centre + uv[:, :1] * t1 + uv[:, 1:] * t2
    _, s, vt = np.linalg.svd(uv - uv.mean(axis=0))
    if len(uv) > 2 and s[1] > tol:
        uv = _simplify(uv[ConvexHull(uv).vertices], tol)
    if len(uv) == 2 or s[1] <= tol:
        along = uv @ vt[0]
        uv = uv[[np.argmin(along), np.argmax(along)]]
    return centre + uv[:, :1] * t1 + uv[:, 1:] * t2


def _clearly_wide(uv: np.ndarray, tol: float) -> bool:
    """True when the second singular value of the centred points (m x 2, m >= 3) is at least about
    twice ``tol``, far beyond the rounding of either way of computing it; False means: ask the SVD.

    The smaller eigenvalue of the 2 x 2 Gram matrix [[a, b], [b, c]] has an absolute error of a
    few ε (a + c); it is trusted only when above 4 tol² and well above that error.
    """
    rows = uv.tolist()
    count = len(rows)
    mu = sum(r[0] for r in rows) / count
    mv = sum(r[1] for r in rows) / count
    a = b = c = 0.0
    for u, v in rows:
        du, dv = u - mu, v - mv
        a, b, c = a + du * du, b + du * dv, c + dv * dv
    smallest = ((a + c) - math.sqrt((a - c) ** 2 + 4.0 * b * b)) / 2.0
    return smallest > 4.0 * tol * tol and smallest > 1e-10 * (a + c)


def _tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`stability.friction.tangent_basis`, bit for bit, in a tenth of its time here.

    ``axis @ normal`` of a unit axis is that entry of the normal exactly, and the cross product is
    elementwise, so both are plain floats; only the norm's dot product goes through numpy (BLAS
    may round a dot product differently from a sum of products).
    """
    n0, n1, n2 = normal.tolist()
    if abs(n0) > 0.9:  # axis ŷ: axis - (axis @ n) n
        t = [0.0 - n1 * n0, 1.0 - n1 * n1, 0.0 - n1 * n2]
    else:  # axis x̂
        t = [1.0 - n0 * n0, 0.0 - n0 * n1, 0.0 - n0 * n2]
    t1 = np.array(t)
    t1 /= math.sqrt(t1 @ t1)
    a0, a1, a2 = t1.tolist()
    return t1, np.array([n1 * a2 - n2 * a1, n2 * a0 - n0 * a2, n0 * a1 - n1 * a0])


def _segment(points: np.ndarray, normal: np.ndarray, tol: float) -> np.ndarray:
    """:func:`_polygon` of 2 patch points (an edge on the table), bit for bit: the elementwise steps in
    plain floats, the products (``@``, which BLAS may round differently) and the SVD through numpy."""
    (a0, a1, a2), (b0, b1, b2) = points.tolist()
    c0, c1, c2 = (a0 + b0) / 2, (a1 + b1) / 2, (a2 + b2) / 2  # points.mean(axis=0)
    t1, t2 = _tangent_basis(normal)
    rel = np.array([[a0 - c0, a1 - c1, a2 - c2], [b0 - c0, b1 - c1, b2 - c2]])
    (u0, u1), (v0, v1) = (rel @ t1).tolist(), (rel @ t2).tolist()
    if max(abs(u0), abs(u1), abs(v0), abs(v1)) <= tol:
        return np.array([[c0, c1, c2]])
    mu, mv = (u0 + u1) / 2, (v0 + v1) / 2
    _, _, vt = np.linalg.svd(np.array([[u0 - mu, v0 - mv], [u1 - mu, v1 - mv]]))
    w0, w1 = vt[0].tolist()
    # argmin and argmax of uv @ vt[0]: the two ends are at least tol apart along it, so rounding cannot swap them
    first = 0 if u0 * w0 + v0 * w1 <= u1 * w0 + v1 * w1 else 1
    (p0, p1, p2), (q0, q1, q2) = t1.tolist(), t2.tolist()
    ends = ((u0, v0), (u1, v1)) if first == 0 else ((u1, v1), (u0, v0))
    return np.array([[c0 + u * p0 + v * q0, c1 + u * p1 + v * q1, c2 + u * p2 + v * q2] for u, v in ends])


def _simplify(polygon: np.ndarray, tol: float) -> np.ndarray:
    """Drop corners closer than ``tol`` to the chord of their neighbours (until none is), keeping 3.

    In plain floats, bit for bit what the numpy form (np.roll, np.linalg.norm(chord, axis=1), ...)
    gives: every step is elementwise, and a norm over 2 entries is ``sqrt(x² + y²)`` either way.
    """
    poly = polygon.tolist()
    if len(poly) <= 3:
        return polygon
    dropped = False
    while len(poly) > 3:
        best, k = math.inf, -1
        count = len(poly)
        for i in range(count):
            (ax, ay), (px, py), (bx, by) = poly[i - 1], poly[i], poly[(i + 1) % count]
            cx, cy = bx - ax, by - ay
            offset = abs(cx * (py - ay) - cy * (px - ax)) / max(math.sqrt(cx * cx + cy * cy), 1e-300)
            if k < 0 or offset < best:  # the first smallest, as np.argmin
                best, k = offset, i
        if best > tol:
            break
        del poly[k]
        dropped = True
    return np.array(poly) if dropped else polygon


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
