"""Push planning: the object slides on the table, pushed by a pusher that sticks to one side face.

The motions are those of OMPL's Dubins state space over the push heading: straight pushes and
arcs of the turning radius ρ, forward only (a pusher cannot pull). In the object frame each
segment is a constant twist (the pusher's direction, and ω = 0 or ±1/ρ), so its sliding
velocities and its centre of rotation are constant and one evaluation of z covers it: z is
computed once per (pusher placement, segment kind) when the model is built, exactly, with the
bottom face in rotation about the segment's COR (Section 4.2). A state is (x, y, heading) of
the COM and the placement index; the object's yaw is the heading minus the placement's push
direction. Changing the placement happens at rest, where the object alone must have z > 0.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin
from ompl import base as ob

import robots
from robots import ContactRequest, Leaving
from stability import ContactKind, PointContact, Problem, Representation, SurfaceContact
from stability.cache import BoundedCache
from stability.errors import GrasplessError

from planner.geometry import dubins
from planner.geometry.planar import se3
from planner.plugin.cost import MotionCost
from planner.models import weave
from planner.models.collisions import CollisionChecker
from planner.plugin.model import Endpoints, MarginModel, RunContext, discrete_space, measure_margin
from planner.scenarios.push import Placement, Scenario

KINDS = ("S", "L", "R")
#: Collision checks one motion may need at most (longer motions are refused, not sampled).
MAX_SAMPLES = 100_000
#: Pose samples per collision_step in plan files, at least (dense enough to replay).
POSES_PER_STEP = 2
#: Motions (and motion margins) kept per model (an exact cache: emptied when full).
MOTION_CACHE = 500_000
#: Turning radii tried by the "auto" choice, times the object's size.
AUTO_RADII = (0.5, 1.0, 2.0, 4.0, 8.0, 16.0)


@dataclass(frozen=True)
class Motion:
    """A motion between two planner states: an optional pusher re-placement at rest, then the
    Dubins segments pushed with the second state's placement."""

    start: np.ndarray  # (x, y, heading) [m, m, rad] the push starts from
    placement: int
    segments: tuple[dubins.Segment, ...]
    replaced: bool  # the pusher moved to this placement at rest before pushing
    margin: float  # min z along it (and at rest if replaced)
    terms: MotionCost  # its motion-cost terms


@dataclass
class PlanSegment:
    """One constant-twist push of a plan."""

    kind: str  # "S", "L" or "R"
    placement: int
    z: float
    length: float  # [m]
    twist: np.ndarray  # object frame at the COM, unit push speed
    poses: np.ndarray  # (k, 3) x, y, yaw
    replaced: bool  # the pusher was moved to this placement at rest first
    pose_z: np.ndarray | None = None  # (k,) z at each pose (live models; None: z is the segment's everywhere)


@dataclass(frozen=True)
class Rest:
    """A re-placement of the pusher at rest at ``pose`` (x, y, yaw) [m, m, rad], of z ``z``."""

    pose: np.ndarray
    z: float
    kind: str = "rest"


@dataclass(eq=False)
class PushModel(MarginModel):
    """z of every push segment kind per placement, collision checks, and the motion semantics.

    A margin model (:mod:`planner.plugin.model`) for OMPL states of
    ``compound(Dubins(ρ), Discrete(placements))``.
    """

    scenario: Scenario
    radius: float = field(init=False)
    z_rest: float = field(init=False)  # the object alone, at rest
    z_hold: np.ndarray = field(init=False)  # (P,) at rest with the pusher in contact
    z_push: np.ndarray = field(init=False)  # (P, 3) per placement and kind S, L, R
    evaluations: int = 0  # Dubins solves for motions not seen before (cache misses)
    checks: int = 0  # motion validity requests

    def __post_init__(self) -> None:
        sc = self.scenario
        self._pose0 = pin.SE3(np.eye(3), np.array([0.0, 0.0, sc.rest_height]))
        # z is evaluated on the table alone: obstacles are for collisions, wherever they stand.
        table = sc.environment.table
        table_only = robots.Environment(robots.Table(table.friction, table.height), (), sc.environment.gravity)
        self._table_scene = dataclasses.replace(sc.scene, environment=table_only)
        self._support = self._table_scene.contacts(self._pose0)  # the bottom face: no pusher, at rest
        self.z_rest = measure_margin(self._support, sc.measure)
        if not self.z_rest > 0:
            raise GrasplessError(
                f"Expected an object stable at rest on the table (z > 0), got {z_text(self.z_rest)}: pushing it "
                f"cannot start",
                "start",
            )
        self.z_hold = np.array([measure_margin(self.problem(p, np.zeros(6)), sc.measure) for p in sc.placements])
        self.z_push = np.full((len(sc.placements), 3), -math.inf)
        for p, placement in enumerate(sc.placements):  # straight pushes do not depend on the radius
            self.z_push[p, 0] = measure_margin(self.problem(placement, self.twist(placement, "S", 1.0)), sc.measure)
        if sc.turning_radius is not None:
            self.radius = sc.turning_radius
            self._fill_turns(self.radius, range(len(sc.placements)))
        else:
            self.radius = self._auto_radius()
        #: Placements from which some push keeps z >= the margin; the others are never entered.
        self.usable = self.z_push.max(axis=1) >= max(sc.min_margin, 1e-12)
        self._offsets = [placement.heading_offset for placement in sc.placements]
        # Farthest point of the object or the pusher from the COM [m].
        pusher = np.vstack([p.points_in_object for p in sc.placements])
        self._reach = float(max(np.linalg.norm(sc.object.shape.vertices[:, :2], axis=1).max(),
                                np.linalg.norm(pusher[:, :2], axis=1).max() + 2 * sc.pusher_radius))
        #: z per segment kind ("S", "L", "R") of each placement.
        self.z_by_kind = [dict(zip(KINDS, map(float, row))) for row in self.z_push]
        self._margins: BoundedCache[float] = BoundedCache(MOTION_CACHE)
        self._collision = CollisionChecker(sc)
        self._cache: BoundedCache[Motion] = BoundedCache(MOTION_CACHE)
        self._problems: dict[tuple, Problem] = {}  # (placement, kind) -> the table's problem

    # --- stability ----------------------------------------------------------------------------------

    def twist(self, placement: Placement, kind: str, radius: float | None = None) -> np.ndarray:
        """The object's twist [v (m/s), ω (rad/s)] at unit push speed, object frame at the COM, pushed
        with ``placement`` along a segment of ``kind`` ("S", "L", "R") of turning radius ``radius``
        [m] (default: the model's)."""
        radius = self.radius if radius is None else radius
        v = np.array([placement.normal_in_object[0], placement.normal_in_object[1], 0.0])
        v /= np.linalg.norm(v)
        return np.concatenate([v, [0.0, 0.0, dubins.TURN[kind] / radius]])

    def problem(self, placement: Placement, twist: np.ndarray, pose: pin.SE3 | None = None,
                supports: list | None = None) -> Problem:
        """The stability problem of pushing with ``placement`` at ``twist`` (pusher sticking): on
        the table alone at the model's rest pose, or (``pose``: ``world_T_object``) in the whole
        scene there, every body the object touches a sliding contact (``supports``: the scene's
        supports at that pose, if known)."""
        sc = self.scenario
        pusher = self._pusher_contacts(placement)
        if pose is None:
            return self._table_scene.contacts(self._pose0, twist=twist, request=ContactRequest(extra=pusher))
        request = ContactRequest(Leaving.DROP, pusher, follow=True, supports=supports)
        return sc.scene.contacts(pose, twist=twist, request=request)

    def _pusher_contacts(self, placement: Placement) -> tuple:
        """The pusher's contacts of ``placement`` (sticking: points, or a line), built once per
        placement: problems built from the same contact objects share their resolved layout."""
        memo = self.__dict__.setdefault("_pushers", {})
        hit = memo.get(id(placement))
        if hit is None or hit[0] is not placement:
            sc = self.scenario
            if placement.kind == "line":
                contacts = (SurfaceContact(ContactKind.POSITION_FINGER, placement.points_in_object,
                                           placement.normal_in_object, sc.pusher_friction, sc.pusher_edges,
                                           Representation.VERTICES),)
            else:
                contacts = tuple(PointContact(ContactKind.POSITION_FINGER, p, placement.normal_in_object,
                                              sc.pusher_friction, sc.pusher_edges)
                                 for p in placement.points_in_object)
            hit = memo[id(placement)] = (placement, contacts)  # the placement held: its id stays its own
        return hit[1]

    def pose_problem(self, x: float, y: float, yaw: float, placement: int, kind: str | None) -> Problem | None:
        """The stability problem at a written pose (``x`` [m], ``y`` [m], ``yaw`` [rad]) of a push with
        ``placement`` along a segment of ``kind`` (None: held at rest): on the flat table the same
        problem everywhere (the object frame's), built once per (placement, kind). ``placement`` -1:
        the object alone at rest (a re-placement)."""
        key = (placement, kind)
        memo = self._problems
        if key not in memo:
            if placement < 0:
                memo[key] = self._support
            else:
                p = self.scenario.placements[placement]
                memo[key] = self.problem(p, np.zeros(6) if kind is None else self.twist(p, kind))
        return memo[key]

    def _fill_turns(self, radius: float, placements) -> None:
        sc = self.scenario
        for p in placements:
            for k, kind in ((1, "L"), (2, "R")):
                twist = self.twist(sc.placements[p], kind, radius)
                self.z_push[p, k] = measure_margin(self.problem(sc.placements[p], twist), sc.measure)

    def _auto_radius(self) -> float:
        """The smallest radius (of :data:`AUTO_RADII` times the size) at which some placement pushes
        straight and turns both ways with z >= the margin. Placements whose straight push is below
        the margin are never used, so their turns are not evaluated (z = -inf)."""
        sc = self.scenario
        margin = max(sc.min_margin, 1e-12)
        straight = np.flatnonzero(self.z_push[:, 0] >= margin)
        if not straight.size:
            raise GrasplessError(
                f"Expected a pusher placement whose straight push has z >= min_margin = {sc.min_margin:g}, got none "
                f"(best: {z_text(float(self.z_push[:, 0].max()))})",
                "pusher.placements",
            )
        for factor in AUTO_RADII:
            radius = factor * sc.object.shape.size
            self._fill_turns(radius, straight)
            if np.any(self.z_push[straight, 1:].min(axis=1) >= margin):
                return radius
        return radius  # even the largest radius turns no placement: only straight pushes are valid

    # --- states and motions ---------------------------------------------------------------------------

    def pose3(self, x: float, y: float, yaw: float) -> pin.SE3 | None:
        """``world_T_object`` of the object at (``x`` [m], ``y`` [m], ``yaw`` [rad]): on its bottom face
        on the table."""
        return se3((x, y, yaw), self.scenario.rest_height)

    def yaw(self, heading: float, placement: int) -> float:
        """The object's yaw [rad] for the push ``heading`` [rad] with placement index ``placement``: the
        heading minus the placement's offset."""
        return heading - self.scenario.placements[placement].heading_offset

    def heading(self, yaw: float, placement: int) -> float:
        """The push heading [rad] of the object at ``yaw`` [rad] with placement index ``placement``: the
        yaw plus the placement's offset (the inverse of :meth:`yaw`)."""
        return yaw + self.scenario.placements[placement].heading_offset

    def motion(self, a: tuple[float, float, float, int], b: tuple[float, float, float, int],
               bound: float = 0.0) -> Motion:
        """The motion from state ``a`` to state ``b`` ((x, y, heading, placement) each), cached;
        ``bound`` (the least margin a valid motion has) lets a model stop evaluating below it (the
        table's margins are exact whatever it is)."""
        key = (*a, *b)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        return self._cache.put(key, self._motion(a, b, bound))

    def known(self, a: tuple, b: tuple, bound: float = 0.0) -> bool:
        """Whether :meth:`motion` from state ``a`` to ``b`` under ``bound`` is answered from its cache."""
        return (*a, *b) in self._cache

    def _motion(self, a: tuple, b: tuple, bound: float) -> Motion:
        """:meth:`motion`, not cached: the Dubins segments and their margin (:meth:`_margin`)."""
        self.evaluations += 1
        x, y, h, p = a
        q = b[3]
        start = (x, y, h - self._offsets[p] + self._offsets[q])
        segments = tuple(dubins.shortest_path(start, b, self.radius))
        replaced = p != q
        turning = sum(seg.length for seg in segments if seg.kind != "S") / self.radius
        terms = MotionCost(sum(seg.length for seg in segments), turning, int(replaced))
        motion = Motion(np.array(start), q, segments, replaced, 0.0, terms)
        return dataclasses.replace(motion, margin=float(self._margin(motion, bound)))

    def pose_margins(self, motion: Motion, poses: list[np.ndarray]) -> list[np.ndarray] | None:
        """z at each written pose of ``motion`` (``poses``: one (k, 3) array per segment): None, each
        segment's z is its kind's, whatever the pose."""
        return None

    def segment_margins(self, motion: Motion, poses: list[np.ndarray]) -> list[float]:
        """z of each segment of ``motion`` as a plan file gives it (``poses``: the written (x, y, yaw)
        per segment): the table's value of its kind."""
        return [float(self.z_push[motion.placement, KINDS.index(s.kind)]) for s in motion.segments]

    def replacement_margin(self, motion: Motion) -> float:
        """z at rest where the pusher is re-placed before ``motion``."""
        return self.z_rest

    def _margin(self, motion: Motion, bound: float) -> float:
        """min z along a motion: its segment kinds' z from the table (and z at rest if re-placed),
        whatever ``bound``."""
        margin = min((self.z_push[motion.placement, KINDS.index(s.kind)] for s in motion.segments), default=math.inf)
        return min(margin, self.z_rest) if motion.replaced else margin

    def poses(self, motion: Motion, step: float | None = None) -> list[np.ndarray]:
        """(x, y, yaw) of the object along each segment of ``motion``, no point of the object or the pusher
        moving more than ``step`` [m] between two (on an arc a point at distance r from the COM
        moves (1 + r/ρ) times as far as the COM)."""
        step = self.resolution if step is None else step
        offset = self.scenario.placements[motion.placement].heading_offset
        arc_step = step / (1.0 + self._reach / self.radius)
        samples = dubins.sample(motion.start, list(motion.segments), self.radius, step, arc_step)
        return [poses - [0, 0, offset] for poses in samples]

    def motion_is_free(self, motion: Motion, step: float | None = None) -> bool:
        """Whether ``motion`` is collision-free (object and pusher vs obstacles) and inside the bounds, densely along it
        (no point moving more than ``step`` [m], default ``collision_step``, between two checks).

        A motion that would need more than :data:`MAX_SAMPLES` collision checks is refused.
        """
        step = self.resolution if step is None else step
        length = sum(s.length for s in motion.segments)
        if length / (step / (1.0 + self._reach / self.radius)) > MAX_SAMPLES:
            return False
        poses = self.poses(motion, step)
        return not poses or self._poses_free(motion, poses)

    def _poses_free(self, motion: Motion, poses: list[np.ndarray]) -> bool:
        """:meth:`motion_is_free` of the sampled poses (one (k, 3) array per segment)."""
        return self._collision.free(np.vstack(poses), self.scenario.placements[motion.placement])

    def lift(self, states: list[tuple], run: RunContext) -> list[tuple] | None:
        """``states`` with every straight push below ``run``'s threshold replaced by a weave of arcs
        (:func:`planner.models.weave.lift`)."""
        return weave.lift(self, states, run)

    def lift_level(self, floor: float) -> float | None:
        """The least threshold whose paths :meth:`lift` may raise to ``floor``
        (:func:`planner.models.weave.lift_level`)."""
        return weave.lift_level(self, floor)

    @property
    def resolution(self) -> float:
        """[m] the most any point of the object or the pusher moves between two checked poses: the
        scenario's ``collision_step``."""
        return self.scenario.collision_step

    @property
    def written_step(self) -> float:
        """[m] between the poses a plan file gets: :data:`POSES_PER_STEP` per :attr:`resolution`."""
        return self.resolution / POSES_PER_STEP

    def written_free(self, states: list[tuple], run: RunContext) -> bool:
        """Whether the path ``states`` ((x, y, heading, placement) tuples) is collision-free at the
        poses a plan file gets (:attr:`written_step` apart, denser than the planner's checks): a
        motion grazing an obstacle can overlap it between two checks. ``run`` gives the bound of
        the motions' margins."""
        bound = run.bound(self.min_margin)
        return all(self.motion_is_free(self.motion(a, b, bound), self.written_step) for a, b in zip(states, states[1:]))

    # --- the margin-model protocol (OMPL states) -------------------------------------------------------

    def state_valid(self, state) -> bool:
        """Whether the OMPL state ``state`` (x, y, heading, placement) may be on a path: a usable
        placement whose hold keeps z > 0, the object and the pusher free (:meth:`pose_free`)."""
        x, y, h, p = self.values(state)
        if p >= len(self.scenario.placements):  # the padding index of a one-placement space
            return False
        return bool(self.usable[p] and self.z_hold[p] > 0 and self.pose_free(x, y, self.yaw(h, p), p))

    def pose_free(self, x: float, y: float, yaw: float, placement: int) -> bool:
        """Whether the object at (``x`` [m], ``y`` [m], ``yaw`` [rad]) and the pusher of ``placement``
        (an index) are collision-free and inside the bounds."""
        return self._collision.free(np.array([[x, y, yaw]]), self.scenario.placements[placement])

    def state_margin(self, state) -> float:
        """z of the OMPL state ``state`` held at rest by its placement's pusher (:attr:`z_hold`,
        whatever the pose); -inf for the padding placement index."""
        p = int(state[1].value)
        return float(self.z_hold[p]) if p < len(self.z_hold) else -math.inf

    def motion_margin(self, s1, s2, run: RunContext) -> float:
        """The margin of the motion from OMPL state ``s1`` to ``s2`` from its Dubins word alone (the
        planner asks this most often; the table's margins do not depend on ``run``); -inf for the
        padding placement index."""
        a, b = self.values(s1), self.values(s2)
        x, y, h, p = a
        q = b[3]
        if max(p, q) >= len(self._offsets):
            return -math.inf
        key = (*a, *b)
        hit = self._margins.get(key)
        if hit is None:
            self.evaluations += 1
            word, *lengths = dubins.shortest_word((x, y, h - self._offsets[p] + self._offsets[q]), b, self.radius)
            z = self.z_by_kind[q]
            hit = min((z[k] for k, length in zip(word, lengths) if length > dubins.MIN_LENGTH), default=math.inf)
            if p != q:
                hit = min(hit, self.z_rest)
            self._margins.put(key, hit)
        return hit

    def check(self, a: tuple, b: tuple, run: RunContext) -> tuple[bool, float, MotionCost]:
        """(valid, margin, cost terms) of the motion from ``a`` to ``b``, (x, y, heading, placement)
        tuples each: valid with a margin that may be used under ``run`` (:meth:`margin_ok`) and
        collision-free; past the run's ``end`` only motions evaluated before are answered."""
        if max(a[3], b[3]) >= len(self.scenario.placements):
            return False, -math.inf, MotionCost(math.inf)
        bound = run.bound(self.min_margin)
        if run.end is not None and run.ended() and not self.known(a, b, bound):
            return False, -math.inf, MotionCost(math.inf)
        motion = self.motion(a, b, bound)  # collisions are checked only for a margin that may be used
        return self.margin_ok(motion.margin, run) and self.motion_is_free(motion), motion.margin, motion.terms

    @property
    def min_margin(self) -> float:
        """The least z any motion must keep: the scenario's ``min_margin``."""
        return self.scenario.min_margin

    def space(self, bounds=None):
        """``compound(Dubins(ρ), Discrete(placements))`` within the scenario's bounds (or ``bounds``,
        [[x_min, x_max], [y_min, y_max]] [m]).

        A placement change weighs like a long push, so that trees grow from each start placement and
        re-place only where that pays (a robot re-places at rest, slowly).
        """
        sc = self.scenario
        return discrete_space(ob.DubinsStateSpace(self.radius), sc.bounds if bounds is None else bounds,
                              len(sc.placements), sc.object.shape.size)

    def endpoints(self) -> Endpoints:
        """The scenario's start and goal at the push heading of every placement; the goal threshold
        enforces both tolerances: a Dubins distance d from a state to a goal state bounds the
        position error by d and the heading error by d / ρ."""
        sc = self.scenario
        places = range(len(sc.placements))
        return Endpoints(
            [(*sc.start[:2], self.heading(sc.start[2], p), p) for p in places],
            [(*sc.goal[:2], self.heading(sc.goal[2], p), p) for p in places],
            min(sc.position_tolerance, self.radius * sc.yaw_tolerance),
            "Expected a start pose where the object is collision-free and stable with some pusher placement, got none",
            "Expected a goal pose where the object is collision-free with some pusher placement "
            "(is it inside an obstacle or out of the bounds?)")

    def sample(self, a: tuple, b: tuple) -> list[pin.SE3 | None]:
        """``world_T_object`` along the motion from state ``a`` to ``b`` at the model's
        :attr:`resolution` (:meth:`poses`; None where the object does not rest)."""
        return [self.pose3(x, y, yaw) for poses in self.poses(self.motion(a, b)) for x, y, yaw in poses.tolist()]

    def segments(self, states: list[tuple], run: RunContext) -> list[PlanSegment | Rest]:
        """The plan's parts along the path ``states`` under ``run`` (its threshold, as the search left
        it): a :class:`Rest` where the pusher is re-placed, then one :class:`PlanSegment` per Dubins
        segment, with its poses :attr:`written_step` apart and (live models) z at each."""
        out: list[PlanSegment | Rest] = []
        bound = run.bound(self.min_margin)
        for a, b in zip(states, states[1:]):
            motion = self.motion(a, b, bound)
            placement = self.scenario.placements[motion.placement]
            if motion.replaced:
                x, y, h, p = a
                out.append(Rest(np.array([x, y, self.yaw(h, p)]), self.replacement_margin(motion)))
            poses = self.poses(motion, self.written_step)
            profiles = self.pose_margins(motion, poses) or [None] * len(poses)
            margins = self.segment_margins(motion, poses)
            for k, (segment, samples, z, profile) in enumerate(zip(motion.segments, poses, margins, profiles)):
                out.append(PlanSegment(segment.kind, motion.placement, z, segment.length,
                                       self.twist(placement, segment.kind), samples, motion.replaced and k == 0,
                                       profile))
        return out

    # --- the bottleneck search and the motion cost ---------------------------------------------------

    def levels(self) -> list[float]:
        """The distinct z a motion can have (sorted): the usable placements' push z and z at rest,
        those at least min_margin and positive. A path's min z is one of them."""
        return distinct_levels(self.push_values(), [self.z_rest], self.scenario.min_margin)

    def push_values(self) -> list[float]:
        """z of every push (placement and kind) of the usable placements."""
        return [float(z) for p in np.flatnonzero(self.usable) for z in self.z_push[p]]

    def motion_terms(self, s1, s2, run: RunContext) -> MotionCost:
        """The motion-cost terms of the motion from ``s1`` to ``s2`` (OMPL states) under ``run``."""
        a, b = self.values(s1), self.values(s2)
        if max(a[3], b[3]) >= len(self._offsets):
            return MotionCost(math.inf)
        return self.motion(a, b, run.bound(self.min_margin)).terms

    def cost_bound(self, s1, s2) -> float:
        """A lower bound [m] of the length of a motion from OMPL state ``s1`` to ``s2``: the COM's
        straight-line distance."""
        return math.hypot(s2[0].getX() - s1[0].getX(), s2[0].getY() - s1[0].getY())


#: Levels closer than this (relative) are one: the left and right arcs of a symmetric placement
#: differ in their last digits.
LEVEL_RTOL = 1e-9


def distinct_levels(moving: list[float], resting: list[float], min_margin: float) -> list[float]:
    """The sorted distinct values a path's min z can take: those of the moving parts ``moving``
    (pushes, tumbles, pivots) and of the rests ``resting`` at most the largest moving one (a path
    moves), all at least
    ``min_margin``, positive and finite; values within :data:`LEVEL_RTOL` merged to the smallest (a
    threshold at a level then admits every motion of it)."""
    floor = max(min_margin, 1e-12)
    moving = [z for z in moving if z < math.inf]  # z = inf (every disturbance resisted) is left to the paths
    top = max((z for z in moving if z >= floor), default=-math.inf)
    out: list[float] = []
    for z in sorted(z for z in [*moving, *resting] if floor <= z <= top):
        if not out or z > out[-1] * (1 + LEVEL_RTOL):
            out.append(z)
    return out


def z_text(z: float) -> str:
    """``z`` as text for messages: ``"z = 0.2642"``, or ``"infeasible (no equilibrium)"`` for -inf."""
    return "infeasible (no equilibrium)" if z == -math.inf else f"z = {z:.4g}"
