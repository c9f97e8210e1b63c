"""Planning a push with OMPL: the space, the start and goal states, the planner run, the plan."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from ompl import base as ob
from ompl import util as ou

from robots.poses import pose_vector
from stability.errors import GrasplessError

from .faces import wrap
from .cost import MotionCost, ObjectiveSettings, check_strategy, path_cost
from .objective import OPTIMIZING, StabilityMotionValidator, check_planner, StabilityObjective, StabilityValidityChecker
from .push import KINDS, POSES_PER_STEP, PushModel
from .scenario import Scenario, check_seed
from .search import SearchResult, ompl_state, search

#: Distance of one placement index in the planner's metric, times the object's size.
PLACEMENT_WEIGHT = 10.0


@dataclass
class Segment:
    """One constant-twist push of the plan."""

    kind: str  # "S", "L" or "R"
    placement: int
    z: float
    length: float  # [m]
    twist: np.ndarray  # object frame at the COM, unit push speed
    poses: np.ndarray  # (k, 3) x, y, yaw
    replaced: bool  # the pusher was moved to this placement at rest first


@dataclass
class Plan:
    """The result of :func:`plan`; :meth:`to_dict` is the plan file."""

    scenario: Scenario
    model: PushModel
    solved: bool
    exact: bool
    planner: str
    optimizing: bool
    planning_time_s: float
    seed: int
    segments: list[Segment] = field(default_factory=list)
    rests: list[tuple[np.ndarray, float]] = field(default_factory=list)  # (pose, z) where the pusher moved
    first_solution_s: float = math.nan  # [s] when the first exact solution existed
    motion_checks: int = 0
    motion_evaluations: int = 0
    search: SearchResult | None = None  # how the path was found (bottleneck, thresholds, costs)

    @property
    def min_z(self) -> float:
        """The minimum z over every segment and every re-placement at rest (nan without a path)."""
        values = [s.z for s in self.segments] + [z for _, z in self.rests]
        return min(values) if values else math.nan

    def final_pose(self) -> np.ndarray | None:
        """The last written pose (x, y, yaw)."""
        return self.segments[-1].poses[-1] if self.segments else None

    @property
    def terms(self) -> MotionCost:
        """The motion-cost terms of the written plan."""
        length = sum(s.length for s in self.segments)
        turning = sum(s.length * abs(float(s.twist[5])) for s in self.segments)
        return MotionCost(length, turning, sum(s.replaced for s in self.segments))

    def to_dict(self) -> dict[str, Any]:
        sc = self.scenario
        height = sc.rest_height

        def pose7(p):
            return [round(v, 9) for v in pose_vector(pin.SE3(pin.rpy.rpyToMatrix(0, 0, p[2]), np.array([p[0], p[1], height])))]

        segments = []
        for s in self.segments:
            placement = sc.placements[s.placement]
            segments.append({
                "mode": "push",
                "kind": {"S": "straight", "L": "left", "R": "right"}[s.kind],
                "z": _number(s.z),
                "length_m": round(s.length, 9),
                "pusher": {"placement": placement.name, "type": placement.kind,
                           "points_in_object": placement.points_in_object.round(9).tolist(),
                           "normal_in_object": placement.normal_in_object.round(9).tolist(),
                           "replaced_at_rest_before": s.replaced},
                "twist_in_object": s.twist.round(12).tolist(),
                "poses": [pose7(p) for p in s.poses],
            })
        return {
            **run_fields(sc.source, self.solved, self.planner, self.optimizing, self.seed, self.planning_time_s,
                         self.first_solution_s, self.min_z, sc.min_margin, self.final_pose(), sc.goal),
            **plan_summary(self.search, self.terms, sc.objective),
            "exact": self.exact,
            "turning_radius_m": self.model.radius,
            "rest_z": _number(self.model.z_rest),
            "rests": [{"pose": pose7(p), "z": _number(z)} for p, z in self.rests],
            "motion_checks": self.motion_checks,
            "motion_evaluations": self.motion_evaluations,
            "segments": segments,
        }


def _number(z: float) -> float | str | None:
    if math.isnan(z):
        return None
    return "inf" if math.isinf(z) and z > 0 else ("-inf" if math.isinf(z) else float(z))


def plan(scenario: Scenario, *, planner: str | None = None, time_limit: float | None = None,
         seed: int | None = None, model: PushModel | None = None, progress: bool = False,
         strategy: str | None = None) -> Plan:
    """Plan the push of ``scenario``: the best bottleneck z, then the cheapest motion keeping it
    (:mod:`planner.search`).

    ``planner``, ``time_limit`` [s], ``seed`` and ``strategy`` (``[objective] strategy``) override
    the scenario's. OMPL's random generator is seeded before any planner exists. ``model`` reuses
    a :class:`PushModel` of the same scenario (its z table takes seconds to build).
    """
    name = scenario.planner if planner is None else planner
    limit = scenario.time if time_limit is None else float(time_limit)
    seed = scenario.seed if seed is None else int(seed)
    settings = objective_of(scenario.objective, strategy)
    start_run(limit, seed, name)
    model = PushModel(scenario) if model is None else model
    space, si = push_space(scenario, model)
    pdef = ob.ProblemDefinition(si)
    keep: list = []  # OMPL states must outlive the problem definition
    ends = push_problem(pdef, space, si, scenario, model, keep)
    checks0, evals0 = model.checks, model.evaluations
    found = search(si, space, pdef, ends, model, settings, name, limit, scenario.range, progress)
    solved = found.states is not None
    result = Plan(scenario, model, solved, solved, name, name in OPTIMIZING, found.elapsed_s, seed,
                  first_solution_s=found.first_solution_s,
                  motion_checks=model.checks - checks0, motion_evaluations=model.evaluations - evals0, search=found)
    try:
        if solved:
            _fill_plan(result, model, found.states)
    finally:
        model.threshold = 0.0
    return result


def objective_of(settings: ObjectiveSettings, strategy: str | None) -> ObjectiveSettings:
    """The scenario's objective settings with ``strategy`` (if given) in place of its own."""
    if strategy is None:
        return settings
    return dataclasses.replace(settings, strategy=check_strategy(strategy, "strategy"))


def plan_summary(found: SearchResult | None, terms: MotionCost, settings: ObjectiveSettings) -> dict[str, Any]:
    """The plan file's fields about the objective: the bottleneck search and the cost terms."""
    return {
        "objective": settings.to_dict() | ({"strategy": found.strategy} if found is not None else {}),
        "bottleneck": None if found is None else found.bottleneck_dict(),
        "cost": terms.to_dict(settings),
    }


def push_space(scenario: Scenario, model: PushModel) -> tuple:
    """(Dubins SE2 x placement) space and its space information with the push checkers.

    A placement change weighs like a long push, so that trees grow from each start placement and
    re-place only where that pays (a robot re-places at rest, slowly).
    """
    return planning_space(ob.DubinsStateSpace(model.radius), scenario, len(scenario.placements), model)


def push_problem(pdef, space, si, scenario: Scenario, model: PushModel, keep: list) -> Endpoints:
    """Fill ``pdef``: every valid start state (one per pusher placement), the goal states within
    the scenario's tolerances, and the stability objective. ``keep`` holds the OMPL states."""
    places = range(len(scenario.placements))
    # A Dubins distance d from a state to a goal state bounds the position error by d and the
    # heading error by d / ρ, so this threshold enforces both tolerances.
    return fill_problem(pdef, space, si, model, keep,
                        start=(scenario.start, [(p, model.heading(scenario.start[2], p)) for p in places],
                        "Expected a start pose where the object is collision-free and stable with some pusher "
                        "placement, got none"),
                 goal=(scenario.goal, [(p, model.heading(scenario.goal[2], p)) for p in places],
                       "Expected a goal pose where the object is collision-free with some pusher placement "
                       "(is it inside an obstacle or out of the bounds?)"),
                 threshold=min(scenario.position_tolerance, model.radius * scenario.yaw_tolerance))


@dataclass(frozen=True)
class Endpoints:
    """The start and goal states put into a problem definition, as values (x, y, angle, discrete),
    and the goal region. Read them here: wrappers that ``pdef.getGoal()`` or ``getStartState`` return
    later own their C++ objects, and freeing one crashed the next solve() (measured)."""

    starts: list[tuple]
    goals: list[tuple]
    region: Any  # ob.GoalStates


def fill_problem(pdef, space, si, model, keep: list, *, start: tuple, goal: tuple, threshold: float) -> Endpoints:
    """Fill ``pdef`` with the valid states of ``start`` and ``goal`` (each ``(pose, [(discrete value,
    angle [rad])], the error when none is valid)``), the goal threshold and the stability objective
    of the margin model ``model``."""
    def states(which: tuple, name: str) -> list:
        pose, entries, error = which
        found = valid_states(space, si, pose, entries, keep)
        if not found:
            raise GrasplessError(error, name)
        return found

    starts = states(start, "start")
    for s in starts:
        pdef.addStartState(s)
    region = ob.GoalStates(si)
    goals = states(goal, "goal")
    for g in goals:
        region.addState(g)
    region.setThreshold(threshold)
    pdef.setGoal(region)
    objective = StabilityObjective(si, model)
    pdef.setOptimizationObjective(objective)
    keep += [region, objective]
    return Endpoints([model.values(s) for s in starts], [model.values(g) for g in goals], region)

def path_min_z(model, path) -> float:
    """The minimum z along an OMPL geometric path: the least motion margin of its motions."""
    states = [path.getState(i) for i in range(path.getStateCount())]
    return min((model.motion_margin(a, b) for a, b in zip(states, states[1:])), default=math.nan)


def path_terms(model, path) -> MotionCost:
    """The motion-cost terms of an OMPL geometric path (the model's motions between its states)."""
    states = [path.getState(i) for i in range(path.getStateCount())]
    return path_cost(model.motion_terms(a, b) for a, b in zip(states, states[1:]))


def start_run(limit: float, seed: int, planner: str | None = None) -> None:
    """Check the time limit [s] and seed OMPL's generator before any planner exists (OMPL
    ignores seed 0, hence + 1).

    OMPL warns that re-seeding after the first planner "will not lead to deterministic
    sampling", but the same seed replays the same RRTConnect path in one process (measured):
    the warning is silenced, not the seed.
    """
    if not (limit > 0 and math.isfinite(limit)):
        raise GrasplessError(f"Expected a positive, finite time limit [s], got {limit:g}", "time")
    seed = check_seed(seed, "seed")
    if planner is not None:
        check_planner(planner)  # unknown or refused: say so before any work
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(ou.LOG_WARN)


def planning_space(se2, scenario: Scenario, n_discrete: int, model) -> tuple:
    """``compound(se2 within the scenario's bounds, Discrete(n_discrete))`` and its space
    information with the stability checkers of ``model`` (a margin model), set up.

    One discrete step weighs :data:`PLACEMENT_WEIGHT` times the object's size. OMPL needs a
    discrete range of positive extent: with one value, index 1 exists but is never valid.
    """
    bounds = ob.RealVectorBounds(2)
    for axis in range(2):
        bounds.setLow(axis, float(scenario.bounds[axis, 0]))
        bounds.setHigh(axis, float(scenario.bounds[axis, 1]))
    se2.setBounds(bounds)
    space = ob.CompoundStateSpace()
    space.addSubspace(se2, 1.0)
    space.addSubspace(ob.DiscreteStateSpace(0, max(n_discrete - 1, 1)), PLACEMENT_WEIGHT * scenario.object.shape.size)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(StabilityValidityChecker(si, model))
    si.setMotionValidator(StabilityMotionValidator(si, model))
    si.setup()
    return space, si


def valid_states(space, si, pose: np.ndarray, entries: list[tuple[int, float]], keep: list) -> list:
    """The valid OMPL states at the position of ``pose`` for each (discrete value, angle [rad])."""
    states = [ompl_state(space, (pose[0], pose[1], angle, value), keep) for value, angle in entries]
    return [s for s in states if si.isValid(s)]


def run_fields(source: str | None, solved: bool, planner: str, optimizing: bool, seed: int, planning_time_s: float,
               first_solution_s: float, min_z: float, min_margin: float, end, goal: np.ndarray) -> dict[str, Any]:
    """The plan file's fields about the run, and the final pose's error ``end`` (x, y, yaw) vs the goal."""
    return {
        "scenario": source,
        "solved": solved,
        "planner": planner,
        "optimizing": optimizing,
        "seed": seed,
        "planning_time_s": round(planning_time_s, 6),
        "first_solution_s": None if math.isnan(first_solution_s) else round(first_solution_s, 6),
        "min_z": _number(min_z),
        "min_margin": min_margin,
        "final_pose_error": None if end is None else {
            "position_m": float(np.hypot(*(end[:2] - goal[:2]))),
            "yaw_rad": float(abs(wrap(end[2] - goal[2]))),
        },
    }


def _fill_plan(result: Plan, model: PushModel, states: list[tuple]) -> None:
    step = model.scenario.collision_step / POSES_PER_STEP
    for a, b in zip(states, states[1:]):
        motion = model.motion(a, b)
        placement = model.scenario.placements[motion.placement]
        if motion.replaced:
            x, y, h, p = a
            result.rests.append((np.array([x, y, model.yaw(h, p)]), model.z_rest))
        poses = model.poses(motion, step)
        for k, (segment, samples) in enumerate(zip(motion.segments, poses)):
            kind = KINDS.index(segment.kind)
            result.segments.append(Segment(segment.kind, motion.placement, float(model.z_push[motion.placement, kind]),
                                           segment.length, model.twist(placement, segment.kind), samples,
                                           motion.replaced and k == 0))
