"""Scenes (:class:`Scene`): the object, its environment and the options that turn the contacts at a
pose into a stability problem.

:meth:`Scene.contacts` turns an object pose and finger contacts into a complete
:class:`stability.Problem`: the support polygons between the object and the environment come
from coal's contact patches (face, edge or vertex contact, overhangs clipped), expressed in the
object frame at the COM, with gravity in the object frame and the object's mass matrix.

The parts live in their own modules, each importing only those before it:
:mod:`robots.environment` (table, patches, obstacles), :mod:`robots.polygons` (support polygons
from patch points), :mod:`robots.live` (the scene's coal requests and memos),
:mod:`robots.supports` (the supports at a pose), :mod:`robots.finger_contact` (finger contacts)
and :mod:`robots.contacts` (from supports and fingers to the problem's contacts).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np

from stability import Pieces, PointContact, Problem, Representation, SurfaceContact, evaluate, mass_matrix
from stability.contacts import MAX_EDGES, MAX_HALF_LINES
from stability.directions import unit_directions
from stability.errors import GrasplessError
from stability.validation import check_integer, check_number

from .contacts import (PLAIN, ContactRequest, Leaving, check_twist, followed_twist, is_leaving, is_made, relabel,
                       support_contact)
from .environment import Collision, Environment, overlap
from .finger import Finger
from .finger_contact import FingerContact, finger_point, inward_normal
from .live import LiveScene
from .poses import check_pose, to_coal
from .shapes import RigidObject
from .supports import Support, find_supports, patch_supports
from .terrain import Rest, RestPose, TooManyCorners, settle

#: Default gap up to which two bodies count as touching (and overlap beyond which is a collision),
#: times the object's size: 1e-6 m for a 1 m object, in any unit of length.
CONTACT_RTOL = 1e-6
#: Default coal ``patch_tolerance``, times the object's size: how far a slightly tilted face may lift
#: and still count as a face (about 1e-4 rad of tilt).
PATCH_RTOL = 1e-4


@dataclass(eq=False)
class Scene:
    """The object and its environment, with the options that turn contacts into a stability problem.

    ``object`` is the manipulated object (frame at its COM); ``environment`` the table, the
    obstacles and gravity.

    ``edges`` is the number of edges of every polyhedral friction cone (unless a finger says
    otherwise). ``surface`` and ``half_lines`` say how support polygons are represented:
    ``"vertices"`` (no rotation about the normal) or ``"rotation"`` (Section 4.2, with
    ``half_lines`` half-lines from the COR). ``directions`` are the disturbance directions:
    ``"paper76"``, ``{"sphere": N}`` or an explicit (N, 6) list. ``pieces`` is how each ray is
    measured against the pieces of A: ``"union"`` (the default), ``"admissible"`` or ``"rigid"``
    (:class:`stability.Pieces`), given to every problem.

    ``contact_tolerance`` is the gap [m] still counted as touching; overlap beyond it is a
    collision (> 0, at most 1 % of the object's size; default: 1e-6 of the object's size).
    ``patch_tolerance`` is coal's patch tolerance [m]: a face lifted by less than this still
    counts as a face (default: 1e-4 of the object's size).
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
    #: The scene's Data (Pinocchio's split: this is the Model): made on first use, not pickled.
    _live_data: LiveScene | None = field(init=False, repr=False, default=None)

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
        state["_live_data"] = None  # coal objects: rebuilt on first use
        return state

    def _live(self) -> LiveScene:
        """The scene data of the live chain (coal requests and results, the object's facets, the
        bodies, the memos), rebuilt if the object, the environment or a tolerance was replaced."""
        live = self._live_data
        if (live is None or live.object is not self.object or live.environment is not self.environment
                or live.contact_tolerance != self.contact_tolerance or live.patch_tolerance != self.patch_tolerance):
            live = self._live_data = LiveScene(self.object, self.environment, self.contact_tolerance,
                                               self.patch_tolerance)
        return live

    # --- geometry -------------------------------------------------------------------------------

    def supports(self, object_pose: Any) -> list[Support]:
        """The support polygon (or edge, or vertex) on each environment body the object touches at
        ``object_pose`` (``world_T_object``).

        Raises when the object overlaps a body by more than the contact tolerance.
        """
        return [Support(s.body, s.points_in_object.copy(), s.normal_in_object, s.friction)
                for s in find_supports(self._live(), check_pose(object_pose, "pose"))]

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
        found = settle(live.settler(face), float(x), float(y), float(yaw))
        if found.sole_body is None:
            return found
        name, _, _, friction = live.bodies[found.sole_body][:4]
        k = live.bottom if face is None else face
        rotation, translation = np.asarray(found.pose.rotation), np.asarray(found.pose.translation)
        corners, inward = live.face_polygon(k)
        if name == "table" and live.friction_patches:
            try:
                supports = patch_supports(live, corners, inward, rotation, translation, friction)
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
            depth = overlap(geometry, tf, body, body_tf)
            if depth > self.contact_tolerance:
                out.append(Collision(name, body_name, depth))
        return out

    def obstacle_collisions(self) -> list[Collision]:
        """Pairs of obstacles overlapping by more than the contact tolerance (the later one first)."""
        out = []
        bodies = [(o.name, o.shape.geometry, to_coal(o.pose)) for o in self.environment.obstacles]
        for j, (name, geometry, tf) in enumerate(bodies):
            for other, other_geometry, other_tf in bodies[:j]:
                depth = overlap(geometry, tf, other_geometry, other_tf)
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
                depth = overlap(geometry.geometry, link_tf, body, body_tf)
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

    # --- the stability problem --------------------------------------------------------------------

    def known_wrench(self, object_pose: Any) -> np.ndarray:
        """Gravity on the object at ``object_pose`` (``world_T_object``, rotation R), [m Rᵀ g; 0]
        [N, N·m], object frame at the COM."""
        return self._known_wrench(np.asarray(check_pose(object_pose, "pose").rotation))

    def _known_wrench(self, rotation: np.ndarray) -> np.ndarray:
        """:meth:`known_wrench` of a rotation matrix; the last one's kept (a push along a line keeps it)."""
        key = (rotation.tobytes(), self.object.mass, self.environment.gravity.tobytes())
        live = self._live()
        memo = live.wrench
        if memo is None or memo[0] != key:
            # + 0.0: no -0.0 (yaws in different quadrants give the same wrench, bit for bit)
            wrench = np.concatenate([self.object.mass * rotation.T @ self.environment.gravity + 0.0, np.zeros(3)])
            memo = live.wrench = (key, wrench)
        return memo[1].copy()

    def contacts(self, object_pose: Any, fingers: Any = (), twist: Any = None,
                 request: ContactRequest = PLAIN) -> Problem:
        """The complete stability problem of the object at ``object_pose`` (``world_T_object``).

        ``fingers``: the :class:`FingerContact` objects; ``twist``: the object's velocity [v (m/s), ω (rad/s)]
        relative to the fixed environment, object frame at the COM (zero: at rest). Fingers stick
        to the object; the environment contacts slide according to the twist. ``request`` (a
        :class:`robots.ContactRequest`) says the rest: a support whose every point the twist moves
        away from its body (a box pushed off a wall it touches) is refused (``Leaving.REFUSE``, the
        default: the twist is probably wrong) or left out (``Leaving.DROP``: the contact breaks at
        once, as in a planner's motion, and so is an edge or a vertex the twist moves into: a
        contact being made, it carries no force yet); a face the twist moves into is refused either
        way. Its ``extra`` contacts are added as they are; with ``follow`` the twist is the least
        change of ``twist`` that keeps every support from below (normal within MAX_SUPPORT_TILT of
        up) sliding on it, as a pushed object follows the terrain (it pitches across the foot of a
        ramp), walls keeping the rules above; its ``supports`` are :meth:`supports` at this pose, if
        the caller has them (not computed again).

        The pose and the twist are checked here, once; what depends only on the scene (coal
        requests, facets, the point contacts of pusher points and position fingers, the contacts of
        support polygons seen before bit for bit) is reused from earlier calls.
        """
        pose = check_pose(object_pose, "pose")
        twist = np.zeros(6) if twist is None else check_twist(twist)
        if not isinstance(request, ContactRequest):
            raise GrasplessError(f"Expected a robots.ContactRequest, got {type(request).__name__}", "request")
        fingers, extra = list(fingers), request.extra
        live = self._live()
        labels_contacts: list[str] = []
        labels_surfaces: list[str] = []
        contacts: list[PointContact] = []
        surfaces: list[SurfaceContact] = []
        supports = find_supports(live, pose) if request.supports is None else list(request.supports)
        if request.follow and twist.any():
            twist = followed_twist(supports, twist, np.asarray(pose.rotation), live.radius)
        if request.leaving is Leaving.DROP and twist.any():
            supports = [s for s in supports
                        if not is_leaving(s, twist, live.radius) and not is_made(s, twist, live.radius)]
        if not supports and not fingers and not extra:
            nearest = min(self.distances(pose).items(), key=lambda kv: kv[1], default=None)
            where = f": the nearest body is {nearest[0]!r}, {nearest[1]:.3g} m away" if nearest else ""
            raise GrasplessError(f"Expected the object to touch something at this pose, got no contact{where}", "pose")
        for s in supports:
            try:
                contact = support_contact(live, s, self.edges, self.surface, self.half_lines)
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
                contacts.append(finger_point(f, pose, rotation, live, self.edges))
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
            raise relabel(exc, {"contacts": labels_contacts, "surfaces": labels_surfaces}) from None

    def finger_configuration(self, object_pose: Any, f: FingerContact) -> np.ndarray | None:
        """The joint configuration of finger contact ``f`` with the object at ``object_pose``
        (``world_T_object``); ``None``: a pusher point."""
        return f.configuration(object_pose, inward_normal(f, self._live()))

    def contact_normal(self, f: FingerContact) -> np.ndarray:
        """The unit normal into the object (object frame) at the contact of finger contact ``f``
        (checked against the object's faces)."""
        return inward_normal(f, self._live()).copy()
