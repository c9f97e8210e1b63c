"""Live stability: z evaluated at every sampled pose of a push, in the whole scene.

:class:`planner.PushModel` looks z up in a table built before planning: one value per (pusher
placement, segment kind), exact on one flat table where z does not depend on the planar pose.
:class:`LiveStabilityModel` has the same states, motions (Dubins segments), collision checks and
motion costs, but the margin of a motion is the least z over its sampled poses (no point of the
object or the pusher moving more than ``collision_step`` between two, the poses the collision
checks use), each evaluated at that pose from the scene's own contacts (coal): the table and
every obstacle the object touches there, sliding by the segment's twist. A wall the object is
pushed along is then a contact of the measure, not ignored.

The object rests on whatever supports it at each pose (:meth:`robots.Scene.rest_pose`): the table,
ramps, platforms, tilted across the crease at a ramp's foot; the push twist follows the supports
(``ContactRequest(follow=True)``). A pose with no rest is invalid, and so is a motion whose COM
height jumps between two sampled poses by more than the steepest support allows (a step: the object
cannot be pushed up or dropped down it), unless it tips there over a crease of at most
:data:`MAX_TIP_ANGLE` (a ramp's top, a ridge: :meth:`LiveStabilityModel.tips`), its COM at the
balance point on both sides; z at those two poses says whether the pusher holds it there.
Starts and goals are valid wherever the object rests, stable, with the pusher clear (on the table,
a ramp, a platform): the terrain it rests on is its support, not a collision.

Caching is exact only: a z is reused for the same pose (the same floats), placement and segment
kind, or for a bit-identical problem (the same supports in the object frame, gravity in the object
frame, placement and kind: on open flat ground every pose's problem is the same), never for a
merely similar one. Under a threshold (the bottleneck search's, or ``min_margin``) a
motion's poses are evaluated in order and stop at the first below it: that motion is invalid
whatever the rest, and its partial margin (an upper bound) is kept only to answer the same
question again; a lower threshold evaluates it again.
"""

from __future__ import annotations

import dataclasses
import math

import coal
import numpy as np
import pinocchio as pin

import stability
from stability import Problem
from robots import ContactRequest
from robots.contacts import from_below
from robots.polygons import hull_boundary_distance
from robots.terrain import MAX_SUPPORT_TILT, RestPose, climbable
from stability.cache import BoundedCache
from stability.errors import GrasplessError

from planner.geometry import dubins
from planner.models.collisions import inside_bounds
from planner.models.push import Motion, PushModel
from planner.plugin.model import Endpoints, RunContext, margin_of

#: Pose z values kept (an exact cache: cleared when full).
POSE_CACHE = 200_000
#: The share of a plan's time kept for checking the chosen path at its written poses.
WRITTEN_RESERVE = 0.1
#: [m] How close to a change of support (a ridge, a ramp's foot) a motion's samples are refined,
#: and how far from it the two added poses lie.
TRANSITION_TOL, TRANSITION_GAP = 1e-5, 4e-4
#: [rad] The largest turn of the object's rest over a crease that a push may tip it through
#: (:meth:`LiveStabilityModel.tips`): a 20° ramp's top; a steeper one is a fall, not a push.
MAX_TIP_ANGLE = math.radians(20.0)
#: [m] How near (horizontally) the edge of its support region the COM stands at a tip's two rests:
#: the poses either side of a change of support lie :data:`TRANSITION_GAP` off it.
TIP_TOL = 4 * TRANSITION_GAP
#: What supports the object on open ground (:meth:`LiveStabilityModel.open_mask`): the table's plane.
OPEN_BODIES = ("table",)
#: Digits of a support plane's normal in :meth:`LiveStabilityModel.support_key` (planes closer
#: than this are one support; a face's tilt is exact to far fewer bits).
SUPPORT_DIGITS = 9
#: :meth:`LiveStabilityModel.support_key` on open ground: the table's plane, normal up.
OPEN_SUPPORT = (OPEN_BODIES, (0.0, 0.0, 1.0))


class LiveStabilityModel(PushModel):
    """A push margin model whose z is evaluated live at each sampled pose (see the module).

    The z table of :class:`PushModel` is still built: it chooses the ``"auto"`` turning radius and
    gives the bottleneck search its levels (the flat table's values; with obstacles touched along
    a motion, z can take others, and a path's own minimum is exact in any case).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        self._z: BoundedCache[float] = BoundedCache(POSE_CACHE)  # (x, y, yaw, placement, kind) -> z
        # (placement, kind, gravity, supports), bit for bit -> z
        self._by_content: BoundedCache[float] = BoundedCache(POSE_CACHE)
        self._partial: set[tuple] = set()  # motion keys whose margin stopped below a bound
        self.live_evaluations = 0  # z evaluated (misses of both caches)
        self.batched_poses = 0  # of those, evaluated in a kernel call of their layout (_evaluate_layout)
        self.batch_calls = 0  # those kernel calls
        self.pose_evaluations = 0  # poses whose problem was looked at (misses of the pose cache)
        # The table's levels are every z only where no obstacle can touch the object.
        self.exact_levels = not self.scenario.environment.obstacles and not self.scenario.environment.table.patches
        #: The share of the time the search keeps for :meth:`written_free` (z at the plan file's poses).
        self.written_reserve = 0.0 if self.exact_levels else WRITTEN_RESERVE
        self._rests: BoundedCache[RestPose] = BoundedCache(POSE_CACHE)
        sc = self.scenario
        self._supports: BoundedCache[tuple | None] = BoundedCache(POSE_CACHE)  # (x, y, yaw) -> the supports (coal)
        self._sphere = coal.Sphere(max(sc.pusher_radius, 1e-9))
        self._bodies = sc.environment.bodies()
        self._boxes = [None] + [o.bounding_box() for o in sc.environment.obstacles]  # the table first, unbounded
        self._pusher = [p.points_in_object - sc.pusher_radius * p.normal_in_object for p in sc.placements]
        self._slope = math.tan(MAX_SUPPORT_TILT)
        self._cos_tip = math.cos(MAX_TIP_ANGLE)
        self._radius3 = float(np.linalg.norm(sc.object.shape.vertices, axis=1).max())  # [m] COM to farthest point
        self._open_boxes = open_boxes(sc.environment)
        # Whether each placement's pusher spheres clear the table with the object resting on it.
        floor = sc.environment.table.height - sc.scene.contact_tolerance
        self._pusher_clear = [bool((sc.rest_height + points[:, 2]).min() - sc.pusher_radius >= floor)
                              for points in self._pusher]
        self._open_z: dict[tuple, float] = {}  # (placement, kind) -> z on open ground (one problem each)
        #: Whether the object can be pushed onto an obstacle (an upward face reaching down to at most its
        #: own height above the table) with its start and goal both on the table, clear of the
        #: obstacles: the z table's plan, which treats terrain as obstacles, is then a warm start
        #: (planner.plans.push); with an end on terrain the z table has no plan to offer.
        self.terrain = (any(climbable(o, sc.environment.table.height, float(np.ptp(sc.object.shape.vertices[:, 2])))
                            for o in sc.environment.obstacles)
                        and self.table_admits(sc.start) and self.table_admits(sc.goal))

    def levels(self) -> list[float]:
        """The table's levels and, below them, the least admissible z (min_margin, or just above 0):
        live z can lie below every value of the flat table (a push downhill), and the bottleneck
        search must be able to find such a path first."""
        floor = max(self.scenario.min_margin, 1e-12)
        return [floor, *(z for z in super().levels() if z > floor * (1 + 1e-9))]

    def table_admits(self, pose: np.ndarray) -> bool:
        """Whether the z table's model (:class:`PushModel`: the object on the table, every obstacle a
        collision) admits the planar ``pose`` (x [m], y [m], yaw [rad]) with some usable placement."""
        x, y, yaw = map(float, pose)
        return any(self.usable[p] and self.z_hold[p] > 0 and PushModel.pose_free(self, x, y, yaw, p)
                   for p in range(len(self.scenario.placements)))

    def endpoints(self) -> Endpoints:
        """:meth:`PushModel.endpoints`, valid wherever the object rests (on the table or on terrain:
        a ramp, a platform, a step) with z > 0 held there and the pusher clear of every body."""
        ends = super().endpoints()
        where = ("the object rests (on the table or on terrain) stable, with some pusher placement clear of "
                 "every body")
        return dataclasses.replace(
            ends, start_error=f"Expected a start pose where {where}, got none",
            goal_error=f"Expected a goal pose where {where} (is it inside an obstacle, off every support or "
                       f"out of the bounds?)")

    # --- rest poses -----------------------------------------------------------------------------

    def rest(self, x: float, y: float, yaw: float) -> RestPose:
        """Where the object settles with its COM above (``x``, ``y``) [m] at ``yaw`` [rad]
        (:meth:`robots.Scene.rest_pose`), cached exactly."""
        key = (x, y, yaw)
        hit = self._rests.get(key)
        if hit is None:
            hit = self._rests.put(key, self.scenario.scene.rest_pose(x, y, yaw))
        return hit

    def _supports_at(self, x: float, y: float, yaw: float) -> tuple | None:
        """The scene's supports at the settled pose (from the rest where it knows them, else coal),
        cached exactly; None where there is no rest or the object overlaps a body."""
        rest = self.rest(x, y, yaw)
        if rest.pose is None or rest.supports is not None:
            return rest.supports
        key = (x, y, yaw)
        hit = self._supports.get(key, False)
        if hit is False:
            try:
                hit = tuple(self.scenario.scene.supports(rest.pose))
            except GrasplessError:  # overlapping a body: the collision check refuses the pose too
                hit = None
            self._supports.put(key, hit)
        return hit

    def pose3(self, x: float, y: float, yaw: float) -> pin.SE3 | None:
        """The settled pose ``world_T_object`` (:meth:`rest`) with the COM above (``x``, ``y``) [m] at
        ``yaw`` [rad]; None where nothing supports the object there."""
        return self.rest(x, y, yaw).pose

    # --- z at a pose ----------------------------------------------------------------------------

    def pose_z(self, x: float, y: float, yaw: float, placement: int, kind: str | None) -> float:
        """z of the object at (``x`` [m], ``y`` [m], ``yaw`` [rad]), resting where it settles there,
        pushed with ``placement`` (an index) along a segment of ``kind`` ("S", "L", "R"), or held at
        rest by it (``kind`` None), in the whole scene; -inf where infeasible."""
        return self._z_at(x, y, yaw, placement, kind)

    def rest_z(self, x: float, y: float, yaw: float) -> float:
        """z of the object alone at rest at (``x`` [m], ``y`` [m], ``yaw`` [rad]) in the whole scene
        (a re-placement)."""
        return self._z_at(x, y, yaw, -1, None)

    def _z_at(self, x: float, y: float, yaw: float, placement: int, kind: str | None, *,
              known_only: bool = False) -> float | None:
        """:meth:`pose_z` (``placement`` -1: no pusher), cached on the pose and on the problem's
        content; ``known_only``: None instead of running the measure on a problem not seen before."""
        key = (x, y, yaw, placement, kind)
        hit = self._z.get(key)
        if hit is not None:
            return hit
        is_open = self.is_open(x, y)
        if is_open:  # one problem per (placement, kind) on open ground: no rest, no contacts to find
            hit = self._open_z.get((placement, kind))
            if hit is not None:
                return hit
        pose, supports, content = self._content(x, y, yaw, placement, kind)
        if content is None:
            z = -math.inf
        else:
            z = self._by_content.get(content)
            if z is None:
                if known_only:
                    return None
                self.live_evaluations += 1
                z = self._by_content.put(content, self._evaluate(lambda: self._problem(pose, supports,
                                                                                       placement, kind)))
        return self._keep(key, is_open, z)

    def _keep(self, key: tuple, is_open: bool, z: float) -> float:
        """Remember ``z`` at the pose ``key`` (x, y, yaw, placement, kind), on open ground for every pose."""
        if is_open:
            self._open_z[key[3], key[4]] = z
        self.pose_evaluations += 1
        return self._z.put(key, z)

    def _content(self, x: float, y: float, yaw: float, placement: int,
                 kind: str | None) -> tuple[pin.SE3 | None, tuple | None, tuple | None]:
        """The settled pose, its supports and what the problem there is a function of (placement,
        kind, gravity in the object frame, the supports, bit for bit: the same content gives the
        same z); None for each where there is no rest or the object overlaps a body."""
        pose = self.pose3(x, y, yaw)
        if pose is None:
            return None, None, None
        supports = self._supports_at(x, y, yaw)
        if supports is None:
            return pose, None, None
        gravity = np.asarray(pose.rotation).T @ self.scenario.environment.gravity + 0.0  # no -0.0
        return pose, supports, (placement, kind, gravity.tobytes(),
                                tuple((s.points_in_object.tobytes(), s.normal_in_object.tobytes(), s.friction)
                                      for s in supports))

    def _batch_z(self, placement: int, poses: list[tuple]):
        """z at each of ``poses`` ((x, y, yaw, kind), none with a known z) pushed with ``placement``,
        in order (a generator: the caller stops where it likes), cached as :meth:`pose_z` caches
        them. The first pose of a layout not evaluated yet (the same supports in the object frame
        held from below alike, the same segment kind: problems that differ only in the gravity
        wrench) evaluates every pose of that layout in one kernel call
        (:func:`stability.evaluate_batch`)."""
        layouts: list[tuple | None] = []
        contents: list[tuple | None] = []
        members: dict[tuple, list[int]] = {}
        for k, (x, y, yaw, kind) in enumerate(poses):
            pose, supports, content = self._content(x, y, yaw, placement, kind)
            layout = None if content is None else (kind, content[3], from_below(supports, np.asarray(pose.rotation)))
            layouts.append(layout)
            contents.append(content)
            if layout is not None:
                members.setdefault(layout, []).append(k)
        evaluated: dict[tuple, float] = {}  # this call's values by content (the cache may empty meanwhile)
        for k, (x, y, yaw, kind) in enumerate(poses):
            z = self._z_at(x, y, yaw, placement, kind, known_only=True)  # evaluated with its layout, or -inf
            if z is None:
                content = contents[k]
                if content not in evaluated:
                    evaluated.update(self._evaluate_layout(placement, [poses[i] for i in members[layouts[k]]]))
                key = (x, y, yaw, placement, kind)
                z = self._keep(key, self.is_open(x, y), self._by_content.put(content, evaluated[content]))
            yield z

    def _evaluate_layout(self, placement: int, poses: list[tuple]) -> dict[tuple, float]:
        """z of every pose of ``poses`` ((x, y, yaw, kind), one layout: see :meth:`_batch_z`) whose
        content is not cached, in one kernel call: {content: z}, also put in the content cache."""
        x, y, yaw, kind = poses[0]
        pose, supports, _ = self._content(x, y, yaw, placement, kind)
        rests = {}
        for x, y, yaw, _ in poses:  # each gravity once, in order
            at, _, content = self._content(x, y, yaw, placement, kind)
            if self._by_content.get(content) is None:
                rests.setdefault(content, at)
        if not rests:
            return {}
        try:
            problem = self._problem(pose, supports, placement, kind)
            scene = self.scenario.scene
            result = stability.evaluate_batch(problem, np.array([scene.known_wrench(at) for at in rests.values()]))
        except GrasplessError as exc:  # the supports and the twist refuse it (or the measure, past its cap)
            self._refused(exc)
            values = [-math.inf] * len(rests)
        else:
            values = np.where(result.feasible, result.z, -math.inf).tolist()
            self.batched_poses += len(rests)
            self.batch_calls += 1
        self.live_evaluations += len(rests)
        out = dict(zip(rests, values))
        for content, z in out.items():
            self._by_content.put(content, z)
        return out

    def pose_problem(self, x: float, y: float, yaw: float, placement: int, kind: str | None) -> Problem | None:
        """The problem :meth:`pose_z` evaluates at the pose (``x`` [m], ``y`` [m], ``yaw`` [rad]) in the
        whole scene, pushed with ``placement`` along a segment of ``kind`` (None: held at rest;
        ``placement`` -1: the object alone at rest); None where there is none: no rest, the object
        overlapping a body, or the scene refusing the motion there."""
        pose, supports = self.pose3(x, y, yaw), self._supports_at(x, y, yaw)
        if pose is None or supports is None:
            return None
        try:
            return self._problem(pose, supports, placement, kind)
        except GrasplessError:
            return None

    def _problem(self, pose: pin.SE3, supports: tuple, placement: int, kind: str | None) -> Problem:
        """The problem at a settled pose with the scene's supports there: the object alone
        (``placement`` -1) or pushed along a segment of ``kind`` (None: held at rest)."""
        if placement < 0:
            return self.scenario.scene.contacts(pose, request=ContactRequest(supports=supports))
        p = self.scenario.placements[placement]
        return self.problem(p, np.zeros(6) if kind is None else self.twist(p, kind), pose, supports)

    @staticmethod
    def _evaluate(problem) -> float:
        """z of ``problem()``; -inf where the scene refuses the pose or the motion there: the object
        overlaps a body (the collision check refuses it too), or the twist moves part of a touching
        face into its body (an arc along a wall: one end of the face would enter it). Supports the
        twist leaves entirely are left out (the box pushed off a wall)."""
        try:
            return margin_of(stability.evaluate(problem()))
        except GrasplessError as exc:
            LiveStabilityModel._refused(exc)
            return -math.inf

    @staticmethod
    def _refused(exc: GrasplessError) -> None:
        """Re-raise ``exc`` unless it is the scene refusing the pose or the motion there (see
        :meth:`_evaluate`)."""
        if not (exc.field == "pose" or exc.field.startswith(("surfaces", "contacts", "twist"))):
            raise exc

    # --- motions -------------------------------------------------------------------------------

    def known(self, a: tuple, b: tuple, bound: float = 0.0) -> bool:
        """Whether :meth:`motion` from state ``a`` to ``b`` under ``bound`` is answered from its cache
        (a partial margin only below the bound it stopped at)."""
        key = (*a, *b)
        hit = self._cache.get(key)
        return hit is not None and (key not in self._partial or hit.margin < bound)

    def motion(self, a: tuple, b: tuple, bound: float = 0.0) -> Motion:
        """The motion from state ``a`` to ``b``, its margin evaluated until a pose below ``bound``
        (the least margin a valid motion has: below it the motion is invalid whatever the rest),
        cached with that partial margin for the same question."""
        key = (*a, *b)
        hit = self._cache.get(key)
        if hit is not None and (key not in self._partial or hit.margin < bound):
            return hit
        self._partial.discard(key)
        motion = self._motion(a, b, bound)
        if len(self._cache) >= self._cache.size and key not in self._cache:
            self._partial.clear()  # the cache is emptied by this put
        if motion.margin < bound:  # _margin stopped at its first pose below the bound
            self._partial.add(key)
        return self._cache.put(key, motion)

    def poses(self, motion: Motion, step: float | None = None) -> list[np.ndarray]:
        """:meth:`PushModel.poses` of ``motion`` (no point moving more than ``step`` [m] between two,
        default ``collision_step``), and where the support changes between two of them (onto a ramp,
        over a ridge) the last pose before the change and the first after it, found by bisection
        along the segment (:data:`TRANSITION_TOL`, :data:`TRANSITION_GAP`): a box tipping over a
        ridge has z -> 0 there, between any two samples."""
        samples = super().poses(motion, step)
        if not samples or self.open_ground(np.vstack(samples)):
            return samples
        offset = self.scenario.placements[motion.placement].heading_offset
        out = []
        for segment, poses in zip(motion.segments, samples):
            lengths = np.linspace(0.0, segment.length, len(poses))
            start = poses[0] + [0.0, 0.0, offset]  # the segment's start as (x, y, heading)
            bodies = [OPEN_SUPPORT if is_open else self.support_key(x, y, yaw)
                      for (x, y, yaw), is_open in zip(poses.tolist(), self.open_mask(poses).tolist())]
            extra = []
            for k in np.flatnonzero([a != b for a, b in zip(bodies, bodies[1:])]):
                lo, hi = float(lengths[k]), float(lengths[k + 1])
                while hi - lo > TRANSITION_TOL:
                    mid = 0.5 * (lo + hi)
                    x, y, h = dubins.advance(start, segment.kind, mid, self.radius).tolist()
                    if self.support_key(x, y, h - offset) == bodies[k]:
                        lo = mid
                    else:
                        hi = mid
                # Just off the change, where coal's supports are those of either side (at it, a face
                # tilted by less than the patch tolerance still counts as a face).
                extra += [max(lo - TRANSITION_GAP, float(lengths[k])), min(hi + TRANSITION_GAP, float(lengths[k + 1]))]
            if extra:
                at = np.sort(np.concatenate([lengths, extra]))
                poses = dubins.advance(start, segment.kind, at, self.radius) - [0.0, 0.0, offset]
            out.append(poses)
        return out

    def support_key(self, x: float, y: float, yaw: float) -> tuple:
        """What the object rests on at (``x`` [m], ``y`` [m], ``yaw`` [rad]), as :meth:`poses` compares
        it to find a change of support: the support planes' bodies, and on one plane its normal
        (the object's z axis, resting on its bottom face), so that the two faces of one body (a
        ridge's top, a prism's sides) are two supports; () where there is no rest."""
        rest = self.rest(x, y, yaw)
        if rest.pose is None:
            return ()
        if len(rest.bodies) != 1:
            return rest.bodies
        return rest.bodies, tuple(np.round(np.asarray(rest.pose.rotation)[:, 2], SUPPORT_DIGITS).tolist())

    def open_mask(self, poses: np.ndarray) -> np.ndarray:
        """Which of ``poses`` (k x 3: x, y, yaw) are on open flat table: no obstacle and no friction patch
        within the object's (and the pusher's) reach. There the object rests on its bottom face at
        the table's height and every pose of one placement and segment kind has the same stability
        problem, bit for bit (the table's whole face, gravity (0, 0, -g) in the object frame, the
        same twist): one z covers them, and only the bounds can refuse them."""
        return open_mask(self._open_boxes, poses[:, :2], self._reach + 2 * self.scenario.scene.contact_tolerance)

    def open_ground(self, poses: np.ndarray) -> bool:
        """Whether every pose of ``poses`` (k x 3) is on open flat table (:meth:`open_mask`; False for
        none)."""
        return bool(len(poses)) and bool(self.open_mask(poses).all())

    def is_open(self, x: float, y: float) -> bool:
        """:meth:`open_mask` of one pose, its COM at (``x``, ``y``) [m] (the yaw does not matter)."""
        reach = self._reach + 2 * self.scenario.scene.contact_tolerance
        return not any(low[0] - reach < x < high[0] + reach and low[1] - reach < y < high[1] + reach
                       for low, high in self._open_boxes)

    def _margin(self, motion: Motion, bound: float) -> float:
        """The least live z over the motion's sampled poses (and at rest at its start if the
        pusher is re-placed there), stopping at the first pose below ``bound``; on open ground
        (:meth:`open_ground`) one pose per segment is all it takes."""
        margin = math.inf
        if motion.replaced:
            margin = self.replacement_margin(motion)
        samples = PushModel.poses(self, motion)
        margin = self._least_z(motion, [self._one_open(poses) for poses in samples], margin, bound)
        if margin >= bound and samples and not self.open_ground(np.vstack(samples)):
            # valid at the samples: the poses at changes of support too
            margin = self._least_z(motion, [self._one_open(poses) for poses in self.poses(motion)], margin, bound)
        return margin

    def _one_open(self, poses: np.ndarray) -> np.ndarray:
        """A segment's poses with only the first of those on open ground (:meth:`open_mask`): they
        all have its z."""
        drop = self.open_mask(poses)
        drop[np.argmax(drop)] = False
        return poses[~drop]

    def _least_z(self, motion: Motion, samples: list[np.ndarray], margin: float, bound: float) -> float:
        """min(margin, z over the poses of ``samples``), stopping below ``bound``. The poses whose z
        is known come first (a problem seen before): a motion across ground seen below the bound
        fails without running the measure on the poses that lead there."""
        unknown = []
        for segment, poses in zip(motion.segments, samples):
            for x, y, yaw in poses.tolist():
                if margin < bound:
                    return margin
                z = self._z_at(x, y, yaw, motion.placement, segment.kind, known_only=True)
                if z is None:
                    unknown.append((x, y, yaw, segment.kind))
                else:
                    margin = min(margin, z)
        if margin < bound or not unknown:
            return margin
        # Every unknown pose at once: their rests and supports are known by now, and the poses of
        # one layout share a kernel call. The margin is the one of evaluating them in turn and
        # stopping at the first below the bound; the values past it are kept (exact, cached).
        for z in self._batch_z(motion.placement, unknown):
            if margin < bound:
                return margin
            margin = min(margin, z)
        return margin

    def pose_margins(self, motion: Motion, poses: list[np.ndarray]) -> list[np.ndarray]:
        """Live z at each written pose of ``motion``: ``poses`` the (x, y, yaw) of each segment, one
        (k, 3) array per segment (denser than the checked ones)."""
        return [np.array([self.pose_z(x, y, yaw, motion.placement, s.kind) for x, y, yaw in p.tolist()])
                for s, p in zip(motion.segments, poses)]

    def segment_margins(self, motion: Motion, poses: list[np.ndarray]) -> list[float]:
        """The least live z over each segment's written poses: ``poses`` one (k, 3) array of (x, y,
        yaw) per segment of ``motion`` (inf for a segment with none)."""
        return [float(z.min()) if len(z) else math.inf for z in self.pose_margins(motion, poses)]

    def replacement_margin(self, motion: Motion) -> float:
        x, y, h = motion.start
        return self.rest_z(float(x), float(y), float(self.yaw(h, motion.placement)))

    def motion_margin(self, s1, s2, run: RunContext) -> float:
        """The margin of the motion from OMPL state ``s1`` to ``s2`` under ``run`` (live, evaluated
        until a pose below the run's bound; see :meth:`_margin`); -inf for the padding placement index."""
        a, b = self.values(s1), self.values(s2)
        if max(a[3], b[3]) >= len(self._offsets):
            return -math.inf
        return self.motion(a, b, run.bound(self.min_margin)).margin

    # --- collisions -----------------------------------------------------------------------------

    def pose_free(self, x: float, y: float, yaw: float, placement: int) -> bool:
        """Whether the object at (``x`` [m], ``y`` [m], ``yaw`` [rad]) with the pusher of ``placement``
        (an index) is free: inside the bounds, the object at rest there (its rest overlaps no body)
        and the pusher's spheres clear of every body."""
        if not inside_bounds(self.scenario.bounds, np.array([[x, y, yaw]])):
            return False
        if self.is_open(x, y):  # on the table, nothing in reach
            return self._pusher_clear[placement]
        pose = self.pose3(x, y, yaw)
        return pose is not None and self._pusher_free(pose, placement)

    def _pusher_free(self, pose: pin.SE3, placement: int) -> bool:
        tolerance = self.scenario.scene.contact_tolerance
        request, eye = coal.CollisionRequest(), np.eye(3)
        reach = self.scenario.pusher_radius + 2 * tolerance
        for p in self._pusher[placement]:
            centre = np.asarray(pose.act(p))
            tf = coal.Transform3s(eye, centre)
            for (_, body, body_tf, _), box in zip(self._bodies, self._boxes):
                if box is not None and (np.any(centre < box[0] - reach) or np.any(centre > box[1] + reach)):
                    continue
                result = coal.CollisionResult()
                coal.collide(self._sphere, tf, body, body_tf, request, result)
                if result.isCollision() and -min(result.getContact(k).penetration_depth
                                                 for k in range(result.numContacts())) > tolerance:
                    return False
        return True

    def _poses_free(self, motion: Motion, poses: list[np.ndarray]) -> bool:
        """Every sampled pose free (:meth:`pose_free`), and between two the COM's height changing by at
        most tan(MAX_SUPPORT_TILT) times how far any object point moved (else the rest jumped: a step),
        unless the object tips there over a crease it rests on (:meth:`tips`: over a ramp's top, a
        ridge, a low step's edge), and its tilt changing by at most :data:`MAX_TIP_ANGLE` (over a
        ridge's top the height need not jump: a steeper turn there is a fall too)."""
        every = np.vstack(poses)
        if not inside_bounds(self.scenario.bounds, every):
            return False
        mask = self.open_mask(every)
        if mask.any() and not self._pusher_clear[motion.placement]:
            return False
        if mask.all():  # resting on the table, nothing in reach: the bounds and the pusher alone
            return True
        tolerance = 10 * self.scenario.scene.contact_tolerance
        previous = None
        for (x, y, yaw), is_open in zip(every.tolist(), mask.tolist()):
            if is_open:
                height, up = self.scenario.rest_height, np.array([0.0, 0.0, 1.0])
            else:
                pose = self.pose3(x, y, yaw)
                if pose is None or not self._pusher_free(pose, motion.placement):
                    return False
                height, up = float(pose.translation[2]), np.asarray(pose.rotation)[:, 2]
            if previous is not None:
                moved = math.hypot(x - previous[0], y - previous[1]) + self._reach * abs(yaw - previous[2])
                if (abs(height - previous[3]) > self._slope * moved + tolerance
                        and (is_open or previous[4] or not self.tips(previous[:3], (x, y, yaw)))):
                    return False
                if float(up @ previous[5]) < self._cos_tip:  # tilted by more than a tip between two poses
                    return False
            previous = (x, y, yaw, height, is_open, up)
        return True

    def tips(self, a: tuple[float, float, float], b: tuple[float, float, float]) -> bool:
        """Whether the object tips over a crease between the nearby poses ``a`` and ``b`` ((x [m], y [m],
        yaw [rad]) each, the COM's height jumping between their rests): at both rests its COM stands
        within :data:`TIP_TOL` (horizontally) of the edge of its support region (the balance point
        over the crease: a ramp's top, a ridge, a low step's edge), the rests' orientations differ by at
        most :data:`MAX_TIP_ANGLE`, and the COM's height by at most what turning the object by that
        angle about a point of it moves it. Gravity turns it about the crease, held by the pusher
        (whose z at both rests the margin weighs); a rest that jumps with its COM well inside its
        support (pushed into a step, or up onto it) is not a tip."""
        rests = [self.pose3(*a), self.pose3(*b)]
        if rests[0] is None or rests[1] is None:
            return False
        for (x, y, yaw), pose in zip((a, b), rests):
            supports = self._supports_at(x, y, yaw)
            if not supports:
                return False
            rotation, com = np.asarray(pose.rotation), np.asarray(pose.translation)
            world = np.vstack([np.asarray(s.points_in_object).reshape(-1, 3) for s in supports]) @ rotation.T + com
            if hull_boundary_distance(world[:, :2], com[:2]) > TIP_TOL:
                return False
        turn = np.asarray(rests[0].rotation).T @ np.asarray(rests[1].rotation)
        angle = math.acos(min(1.0, max(-1.0, 0.5 * (float(np.trace(turn)) - 1.0))))
        drop = abs(float(rests[1].translation[2] - rests[0].translation[2]))
        return angle <= MAX_TIP_ANGLE and drop <= self._radius3 * angle + 10 * self.scenario.scene.contact_tolerance

    def lift(self, states: list[tuple], run: RunContext) -> list[tuple] | None:
        """:meth:`PushModel.lift` of ``states`` under ``run`` on the flat table alone, else None.
        Weaves are the flat table's answer to straights weaker than arcs; with obstacles or patches a
        live z is not its kind's table value, so there is nothing to lift by."""
        return super().lift(states, run) if self.exact_levels else None

    def lift_level(self, floor: float) -> float | None:
        """:meth:`PushModel.lift_level` of ``floor`` on the flat table alone, else None."""
        return super().lift_level(floor) if self.exact_levels else None

    def written_free(self, states: list[tuple], run: RunContext) -> bool:
        """Whether the path ``states`` ((x, y, heading, placement) tuples) is collision-free at the
        poses a plan file gets (see :meth:`PushModel.written_free`), and
        every written pose's live z at least ``run``'s bound: the plan holds where it is written,
        not only where it was checked (a pose between two checks can be a tipping point)."""
        if not super().written_free(states, run):
            return False
        bound = run.bound(self.min_margin)
        for a, b in zip(states, states[1:]):
            motion = self.motion(a, b, bound)
            if motion.margin < bound or not self.written_poses_hold(motion, bound):
                return False
        return True

    def written_poses_hold(self, motion: Motion, bound: float) -> bool:
        """Whether live z is at least ``bound`` at every pose a plan file writes of ``motion``
        (:attr:`PushModel.written_step` apart)."""
        return all(z.min(initial=math.inf) >= bound
                   for z in self.pose_margins(motion, self.poses(motion, self.written_step)))

    # --- states ---------------------------------------------------------------------------------

    def state_valid(self, state) -> bool:
        """Whether the OMPL state ``state`` (x, y, heading, placement) may be on a path: a usable
        placement, the pose free (:meth:`pose_free`) and the live z held at rest there positive."""
        x, y, h, p = self.values(state)
        if p >= len(self.scenario.placements):
            return False
        yaw = self.yaw(h, p)
        return bool(self.usable[p] and self.pose_free(x, y, yaw, p) and self.pose_z(x, y, yaw, p, None) > 0)

    def state_margin(self, state) -> float:
        """Live z of the OMPL state ``state`` held at rest by its placement's pusher (:meth:`pose_z`,
        ``kind`` None); -inf for the padding placement index."""
        x, y, h, p = self.values(state)
        if p >= len(self.scenario.placements):
            return -math.inf
        return self.pose_z(x, y, self.yaw(h, p), p, None)


def open_boxes(environment) -> list[tuple[np.ndarray, np.ndarray]]:
    """The x, y bounding boxes [m] of what in ``environment`` makes ground not open: its obstacles and
    its table's friction patches, as (low, high) pairs in the world frame."""
    boxes = [o.bounding_box() for o in environment.obstacles]
    return [(box[0, :2], box[1, :2]) for box in boxes] + [
        (p.polygon_in_world.min(axis=0), p.polygon_in_world.max(axis=0)) for p in environment.table.patches]


def open_mask(boxes: list[tuple[np.ndarray, np.ndarray]], xy: np.ndarray, reach: float) -> np.ndarray:
    """Which points ``xy`` (k x 2) [m] lie outside every box of ``boxes`` (:func:`open_boxes`) grown
    by ``reach`` [m] on each side."""
    mask = np.ones(len(xy), dtype=bool)
    for low, high in boxes:
        mask &= ~np.all((xy > low - reach) & (xy < high + reach), axis=1)
    return mask
