"""Planning a push with OMPL: the space, the start and goal states, the planner run, the plan."""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from ompl import base as ob

from robots.poses import pose_vector

from planner.geometry.planar import wrap
from planner.models.push import PushModel, push_model
from planner.plugin.cost import MotionCost, ObjectiveSettings, check_strategy
from planner.plugin.planners import OPTIMIZING
from planner.plans.forces import forces_field, limiting_field, memoized, weakest_index
from planner.plugin.problem import Endpoints, fill_problem, planning_space, start_run
from planner.plugin.search import SearchResult, search
from planner.scenarios.push import Scenario


@dataclass
class PlanSegment:
    """One constant-twist push of the plan."""

    kind: str  # "S", "L" or "R"
    placement: int
    z: float
    length: float  # [m]
    twist: np.ndarray  # object frame at the COM, unit push speed
    poses: np.ndarray  # (k, 3) x, y, yaw
    replaced: bool  # the pusher was moved to this placement at rest first
    pose_z: np.ndarray | None = None  # (k,) z at each pose (live models; None: z is the segment's everywhere)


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
    segments: list[PlanSegment] = field(default_factory=list)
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
        """The plan file: the run, the objective and its cost, the rests and the segments with
        their poses, forces and weakest pose."""
        sc = self.scenario

        def pose7(p):
            return [round(v, 9) for v in pose_vector(self.model.pose3(*map(float, p)))]

        forces, rest_forces, weakest = self._forces()
        segments = []
        for s, f, w in zip(self.segments, forces, weakest):
            placement = sc.placements[s.placement]
            segments.append({
                "mode": "push",
                "kind": {"S": "straight", "L": "left", "R": "right"}[s.kind],
                "z": z_field(s.z),
                "length_m": round(s.length, 9),
                "pusher": {"placement": placement.name, "type": placement.kind,
                           "points_in_object": placement.points_in_object.round(9).tolist(),
                           "normal_in_object": placement.normal_in_object.round(9).tolist(),
                           "replaced_at_rest_before": s.replaced},
                "twist_in_object": s.twist.round(12).tolist(),
                "poses": [pose7(p) for p in s.poses],
                **({} if s.pose_z is None else {"pose_z": [z_field(float(z)) for z in s.pose_z]}),
                "forces": f,
                "weakest": w,
            })
        return {
            **run_fields(sc.source, self.solved, self.planner, self.optimizing, self.seed, self.planning_time_s,
                         self.first_solution_s, self.min_z, sc.min_margin, self.final_pose(), sc.goal),
            **plan_summary(self.search, self.terms, sc.objective),
            "measure": sc.measure,  # what the segments' z, min_z and rest_z are: "z" or "radius" (r*)
            "pieces": sc.scene.pieces.value,  # how each ray was measured: "union", "admissible" or "rigid"
            "exact": self.exact,
            "turning_radius_m": self.model.radius,
            "rest_z": z_field(self.model.z_rest),
            "rests": [{"pose": pose7(p), "z": z_field(z), "forces": f} for (p, z), f in zip(self.rests, rest_forces)],
            "motion_checks": self.motion_checks,
            "motion_evaluations": self.motion_evaluations,
            "segments": segments,
        }


    def _forces(self) -> tuple[list[list], list, list[dict]]:
        """Per segment the nominal forces at each written pose and its weakest pose (index, z and the
        limiting disturbance there); the forces at each rest. Computed once per plan."""
        if "_forces_memo" not in self.__dict__:
            model = self.model
            forces, limiting = memoized(forces_field), memoized(limiting_field)
            per_segment, weakest = [], []
            for s in self.segments:
                problems = [model.pose_problem(x, y, yaw, s.placement, s.kind) for x, y, yaw in s.poses.tolist()]
                k = weakest_index(s.pose_z)
                per_segment.append([forces(p) for p in problems])
                weakest.append({"pose": k, "z": z_field(float(s.pose_z[k]) if s.pose_z is not None else s.z),
                                "limiting_disturbance_in_object": limiting(problems[k]) if problems else None})
            rests = [forces(model.pose_problem(*map(float, p), -1, None)) for p, _ in self.rests]
            self.__dict__["_forces_memo"] = per_segment, rests, weakest
        return self.__dict__["_forces_memo"]


def z_field(z: float) -> float | str | None:
    """``z`` for JSON: a number, ``"inf"`` / ``"-inf"``, or None (NaN: not evaluated)."""
    if math.isnan(z):
        return None
    return "inf" if math.isinf(z) and z > 0 else ("-inf" if math.isinf(z) else float(z))


def plan(scenario: Scenario, *, planner: str | None = None, time_limit: float | None = None,
         seed: int | None = None, model: PushModel | None = None, progress: bool = False,
         strategy: str | None = None) -> Plan:
    """Plan the push of ``scenario``: the best bottleneck z, then the cheapest motion keeping it
    (:mod:`planner.plugin.search`).

    ``planner``, ``time_limit`` [s], ``seed`` and ``strategy`` (``[objective] strategy``) override
    the scenario's. OMPL's random generator is seeded before any planner exists. ``model`` reuses
    a :class:`PushModel` of the same scenario (its z table takes seconds to build). ``progress``
    shows the search's progress bar.
    """
    name = scenario.planner if planner is None else planner
    limit = scenario.time if time_limit is None else float(time_limit)
    seed = scenario.seed if seed is None else int(seed)
    settings = objective_of(scenario.objective, strategy)
    start_run(limit, seed, name)
    model = push_model(scenario) if model is None else model
    seeds, started = [], time.perf_counter()
    if getattr(model, "terrain", False):
        seeds = _warm_start(scenario, name, WARM_SHARE * limit, seed)
    warm_s = time.perf_counter() - started
    space, si = push_space(scenario, model)
    pdef = ob.ProblemDefinition(si)
    keep: list = []  # OMPL states must outlive the problem definition
    ends = push_problem(pdef, space, si, scenario, model, keep)
    checks0, evals0 = model.checks, model.evaluations
    found = search(si, space, pdef, ends, model, settings, name, limit - (time.perf_counter() - started),
                   scenario.range, progress, seeds)
    solved = found.states is not None
    result = Plan(scenario, model, solved, solved, name, name in OPTIMIZING, time.perf_counter() - started, seed,
                  first_solution_s=warm_s + found.first_solution_s,
                  motion_checks=model.checks - checks0, motion_evaluations=model.evaluations - evals0, search=found)
    try:
        if solved:
            _fill_plan(result, model, found.states)
    finally:
        model.threshold = 0.0
    return result


#: The share of a live plan's time that plans the same scenario on the z table first (:func:`_warm_start`).
WARM_SHARE = 0.25


def _warm_start(scenario: Scenario, name: str, budget: float, seed: int) -> list[list[tuple]]:
    """The z table's plan of the scenario (its obstacles, terrain included, only collisions; a
    fraction of a millisecond per motion check against tens live), as a first candidate path for
    a live model on terrain: it keeps clear of every obstacle, so the live model checks it
    quickly, on open ground. The live search evaluates it like its own paths; nothing of its z
    is reused."""
    warm = plan(dataclasses.replace(scenario, stability="table"), planner=name, time_limit=budget, seed=seed)
    return [warm.search.states] if warm.solved else []


def objective_of(settings: ObjectiveSettings, strategy: str | None) -> ObjectiveSettings:
    """The scenario's objective settings ``settings`` with ``strategy`` (if given, and checked) in
    place of its own."""
    if strategy is None:
        return settings
    return dataclasses.replace(settings, strategy=check_strategy(strategy, "strategy"))


def plan_summary(found: SearchResult | None, terms: MotionCost, settings: ObjectiveSettings) -> dict[str, Any]:
    """The plan file's fields about the objective: the settings ``settings`` (with the strategy
    the search ``found`` used), the bottleneck search (None when ``found`` is None) and the cost
    terms ``terms``."""
    return {
        "objective": settings.to_dict() | ({"strategy": found.strategy} if found is not None else {}),
        "bottleneck": None if found is None else found.bottleneck_dict(),
        "cost": terms.to_dict(settings),
    }


def push_space(scenario: Scenario, model: PushModel) -> tuple:
    """(Dubins SE2 x placement) space and its space information with the push checkers of
    ``model`` (its turning radius), within ``scenario``'s bounds.

    A placement change weighs like a long push, so that trees grow from each start placement and
    re-place only where that pays (a robot re-places at rest, slowly).
    """
    return planning_space(ob.DubinsStateSpace(model.radius), scenario, len(scenario.placements), model)


def push_problem(pdef, space, si, scenario: Scenario, model: PushModel, keep: list) -> Endpoints:
    """Fill ``pdef``: every valid start state of ``scenario`` (one per pusher placement), the goal
    states within the scenario's tolerances, and the stability objective of ``model``. ``space``
    and ``si`` are from :func:`push_space`; ``keep`` holds the OMPL states."""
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


def run_fields(source: str | None, solved: bool, planner: str, optimizing: bool, seed: int, planning_time_s: float,
               first_solution_s: float, min_z: float, min_margin: float, end, goal: np.ndarray) -> dict[str, Any]:
    """The plan file's fields about the run, and the final pose's error ``end`` (x, y, yaw) vs the goal.

    Args:
        source: the scenario file, or None
        solved: whether a path was found
        planner: the planner's name
        optimizing: whether the planner optimizes the objective
        seed: the random seed used
        planning_time_s: the planning time [s]
        first_solution_s: when the first solution existed [s] (nan: never)
        min_z: the plan's minimum z (nan without a path)
        min_margin: the scenario's least z
        end: the final pose (x [m], y [m], yaw [rad]), or None without a path
        goal: the goal pose (x [m], y [m], yaw [rad])
    """
    return {
        "scenario": source,
        "solved": solved,
        "planner": planner,
        "optimizing": optimizing,
        "seed": seed,
        "planning_time_s": round(planning_time_s, 6),
        "first_solution_s": None if math.isnan(first_solution_s) else round(first_solution_s, 6),
        "min_z": z_field(min_z),
        "min_margin": min_margin,
        "final_pose_error": None if end is None else {
            "position_m": float(np.hypot(*(end[:2] - goal[:2]))),
            "yaw_rad": float(abs(wrap(end[2] - goal[2]))),
        },
    }


def _fill_plan(result: Plan, model: PushModel, states: list[tuple]) -> None:
    step = model.written_step
    for a, b in zip(states, states[1:]):
        motion = model.motion(a, b)
        placement = model.scenario.placements[motion.placement]
        if motion.replaced:
            x, y, h, p = a
            result.rests.append((np.array([x, y, model.yaw(h, p)]), model.replacement_margin(motion)))
        poses = model.poses(motion, step)
        profiles = model.pose_margins(motion, poses) or [None] * len(poses)
        for k, (segment, samples, z, profile) in enumerate(zip(motion.segments, poses,
                                                                model.segment_margins(motion, poses), profiles)):
            result.segments.append(PlanSegment(segment.kind, motion.placement, z, segment.length,
                                               model.twist(placement, segment.kind), samples, motion.replaced and k == 0,
                                               profile))
