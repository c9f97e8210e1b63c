"""The plan file of a push plan: its run, objective and cost, the rests where the pusher is
re-placed, and the push segments with their poses, forces and weakest pose."""

from __future__ import annotations

from typing import Any

from robots.poses import pose7
from stability.result import z_to_json

from planner.geometry.turning import plan_legs, plan_turning_bound
from planner.models.push import PlanSegment, Rest
from planner.plans.fields import plan_summary, run_fields
from planner.plans.forces import forces_field, limiting_field, memoized, weakest_index
from planner.plugin.cost import MotionCost

KIND_NAMES = {"S": "straight", "L": "left", "R": "right"}


def push_terms(parts: list[PlanSegment | Rest]) -> MotionCost:
    """The motion-cost terms of a push plan's ``parts``: the length and turning [m, rad] of its
    segments and its re-placements."""
    segments = [p for p in parts if isinstance(p, PlanSegment)]
    length = sum(s.length for s in segments)
    turning = sum(s.length * abs(float(s.twist[5])) for s in segments)
    return MotionCost(length, turning, sum(s.replaced for s in segments))


def plan_file(plan) -> dict[str, Any]:
    """The plan file of the push ``plan`` (a :class:`planner.plans.plan.Plan`): the run, the objective
    and its cost, the rests and the segments with their poses, forces and weakest pose."""
    sc, model = plan.scenario, plan.model
    segments, rests = plan.segments, plan.rests

    def pose(p) -> list[float]:
        return pose7(model.pose3(*map(float, p)))

    forces, limiting = memoized(forces_field), memoized(limiting_field)
    written = [_segment(model, s, pose, forces, limiting) for s in segments]
    return {
        **run_fields(plan, segments[-1].poses[-1] if segments else None, sc.goal),
        **plan_summary(plan.search, plan.terms, sc.objective),
        "measure": sc.measure,  # what the segments' z, min_z and rest_z are: "z" or "radius" (r*)
        "pieces": sc.scene.pieces.value,  # how each ray was measured: "union", "admissible" or "rigid"
        "exact": plan.exact,
        "turning_radius_m": model.radius,
        # no path can turn less between the plan's re-placements (planner.geometry.turning)
        "turning_lower_bound_rad": round(plan_turning_bound(sc, plan_legs(sc, segments)), 9) if segments else None,
        "rest_z": z_to_json(model.z_rest),
        "rests": [{"pose": pose(r.pose), "z": z_to_json(r.z),
                   "forces": forces(model.pose_problem(*map(float, r.pose), -1, None))} for r in rests],
        "motion_checks": plan.motion_checks,
        "motion_evaluations": plan.motion_evaluations,
        "segments": written,
    }


def _segment(model, s: PlanSegment, pose, forces, limiting) -> dict[str, Any]:
    """One push segment of the plan file: its kind, z, length, pusher, twist, poses (``pose`` writes
    one), nominal ``forces`` at each and its weakest pose with the ``limiting`` disturbance there."""
    placement = model.scenario.placements[s.placement]
    problems = [model.pose_problem(x, y, yaw, s.placement, s.kind) for x, y, yaw in s.poses.tolist()]
    k = weakest_index(s.pose_z)
    return {
        "mode": "push",
        "kind": KIND_NAMES[s.kind],
        "z": z_to_json(s.z),
        "length_m": round(s.length, 9),
        "pusher": {"placement": placement.name, "type": placement.kind,
                   "points_in_object": placement.points_in_object.round(9).tolist(),
                   "normal_in_object": placement.normal_in_object.round(9).tolist(),
                   "replaced_at_rest_before": s.replaced},
        "twist_in_object": s.twist.round(12).tolist(),
        "poses": [pose(p) for p in s.poses],
        **({} if s.pose_z is None else {"pose_z": [z_to_json(float(z)) for z in s.pose_z]}),
        "forces": [forces(p) for p in problems],
        "weakest": {"pose": k, "z": z_to_json(float(s.pose_z[k]) if s.pose_z is not None else s.z),
                    "limiting_disturbance_in_object": limiting(problems[k]) if problems else None},
    }
