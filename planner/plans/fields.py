"""The plan file's fields that every plan has: the run, the objective and its cost."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from stability.result import z_to_json

from planner.geometry.planar import wrap
from planner.plugin.cost import MotionCost, ObjectiveSettings
from planner.plugin.search import SearchResult


def run_fields(plan, end, goal: np.ndarray) -> dict[str, Any]:
    """The plan file's fields about the run of ``plan`` (a :class:`planner.plans.plan.Plan`): the
    scenario file, whether it was solved, the planner, the seed, the budget (None: a timed run) and
    the work units spent, the times [s], min z, the scenario's
    ``min_margin``, and the error of the final pose ``end`` (x [m], y [m], yaw [rad]; None without a
    path) against ``goal`` (x [m], y [m], yaw [rad])."""
    first = plan.first_solution_s
    return {
        "scenario": plan.base.source,
        "solved": plan.solved,
        "planner": plan.planner,
        "optimizing": plan.optimizing,
        "seed": plan.seed,
        "budget": plan.budget,
        "work": plan.work,
        "warm_start_work": plan.warm_work,
        "planning_time_s": round(plan.planning_time_s, 6),
        "first_solution_s": None if math.isnan(first) else round(first, 6),
        "min_z": z_to_json(plan.min_z),
        "min_margin": plan.base.min_margin,
        "final_pose_error": None if end is None else {
            "position_m": float(np.hypot(*(end[:2] - goal[:2]))),
            "yaw_rad": float(abs(wrap(end[2] - goal[2]))),
        },
    }


def plan_summary(found: SearchResult | None, terms: MotionCost, settings: ObjectiveSettings) -> dict[str, Any]:
    """The plan file's fields about the objective: the settings ``settings`` (with the strategy
    the search ``found`` used), the bottleneck search (None when ``found`` is None) and the cost
    terms ``terms``."""
    return {
        "objective": settings.to_dict() | ({"strategy": found.strategy} if found is not None else {}),
        "bottleneck": None if found is None else found.bottleneck_dict(),
        "cost": terms.to_dict(settings),
    }
