"""graspless.planner: OMPL planning that maximizes the minimum stability z along the path.

The plugin for a user's own OMPL set-up (:mod:`planner.objective`)::

    from planner import StabilityObjective, StabilityValidityChecker, StabilityMotionValidator, make_planner

and push planning from scenario files::

    from planner import load_scenario, plan
    result = plan(load_scenario("examples/scenarios/paper_push.toml"))
    result.solved, result.min_z, result.to_dict()
"""

from .objective import (
    FEASIBILITY,
    OPTIMIZING,
    REFUSED,
    StabilityMotionValidator,
    StabilityObjective,
    StabilityValidityChecker,
    make_planner,
)
from .planning import Plan, plan
from .push import PushModel
from .scenario import Placement, Scenario, load_scenario

__all__ = [
    "FEASIBILITY",
    "OPTIMIZING",
    "REFUSED",
    "Placement",
    "Plan",
    "PushModel",
    "Scenario",
    "StabilityMotionValidator",
    "StabilityObjective",
    "StabilityValidityChecker",
    "load_scenario",
    "make_planner",
    "plan",
]
