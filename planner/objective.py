"""The OMPL plugin: a max-min stability objective, validity and motion checkers, planner choice.

Usable with a user's own OMPL set-up: give them a *margin model*, any object with

- ``state_margin(state) -> float``: z of a state (its clearance),
- ``motion_margin(s1, s2) -> float``: the minimum z along the motion from ``s1`` to ``s2``,
- ``state_valid(state) -> bool`` and ``motion_valid(s1, s2) -> bool`` (for the checkers).

``planner.PushModel`` is the margin model of push planning.
"""

from __future__ import annotations

import math
from typing import Protocol

from ompl import base as ob
from ompl import geometric as og

from stability.errors import GrasplessError


class MarginModel(Protocol):
    def state_margin(self, state) -> float: ...

    def motion_margin(self, s1, s2) -> float: ...

    def state_valid(self, state) -> bool: ...

    def motion_valid(self, s1, s2) -> bool: ...


class StabilityObjective(ob.OptimizationObjective):
    """Maximize the minimum stability z along the path (a bottleneck objective).

    cost = z, combine = min, larger is better, identity +inf, infinite −inf, and the cost
    threshold +inf so that optimizing planners keep improving instead of stopping at the first
    path. ``motionCost`` is the minimum z along the motion.
    """

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel):
        super().__init__(si)
        self.margin = margin
        self.setCostThreshold(ob.Cost(math.inf))

    def stateCost(self, s):  # noqa: N802 (OMPL's names)
        return ob.Cost(self.margin.state_margin(s))

    def motionCost(self, s1, s2):  # noqa: N802
        return ob.Cost(self.margin.motion_margin(s1, s2))

    def combineCosts(self, c1, c2):  # noqa: N802
        return ob.Cost(min(c1.value(), c2.value()))

    def isCostBetterThan(self, c1, c2):  # noqa: N802 (called most: keep it trivial)
        return c1.value() > c2.value()

    def isSymmetric(self):  # noqa: N802
        # A push from a to b is not the push from b to a. OMPL's default asks the state space, and
        # a Dubins space answers "symmetric": RRT* then reused the cost of b -> a for a -> b when
        # rewiring and reported paths at a z they do not have.
        return False

    def identityCost(self):  # noqa: N802
        return ob.Cost(math.inf)

    def infiniteCost(self):  # noqa: N802
        return ob.Cost(-math.inf)


class StabilityValidityChecker(ob.StateValidityChecker):
    """A state is valid when it is collision-free and quasi-statically feasible; clearance = z."""

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel):
        super().__init__(si)
        self.margin = margin

    def isValid(self, s):  # noqa: N802
        return self.margin.state_valid(s)

    def clearance(self, s):
        return self.margin.state_margin(s)


class StabilityMotionValidator(ob.MotionValidator):
    """A motion is valid when it is collision-free along it and z >= the minimum margin along it."""

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel):
        super().__init__(si)
        self.margin = margin

    def checkMotion(self, s1, s2):  # noqa: N802
        return self.margin.motion_valid(s1, s2)


#: Geometric planners measured to honour a Python bottleneck objective (../shared/notes).
OPTIMIZING = {"RRTstar": og.RRTstar, "InformedRRTstar": og.InformedRRTstar, "SORRTstar": og.SORRTstar,
              "BITstar": og.BITstar}
#: Planners that only look for a feasible path (the objective is reported, not optimized).
FEASIBILITY = {"RRTConnect": og.RRTConnect, "RRT": og.RRT}
#: Planners refused, with the reason.
REFUSED = {
    "PRM": "deadlocks with a Python objective (a worker thread calls Python while solve() holds the GIL)",
    "PRMstar": "deadlocks with a Python objective (a worker thread calls Python while solve() holds the GIL)",
    "LazyPRM": "deadlocks with a Python objective (roadmap planners call it from a worker thread)",
    "LazyPRMstar": "deadlocks with a Python objective (roadmap planners call it from a worker thread)",
    "SPARS": "deadlocks with a Python objective (roadmap planners call it from a worker thread)",
    "SPARStwo": "deadlocks with a Python objective (roadmap planners call it from a worker thread)",
    "FMT": "uses the motion cost as a distance, so a max-min objective makes it plan badly or fail",
    "BFMT": "uses the motion cost as a distance, so a max-min objective makes it plan badly or fail",
    "AORRTC": "optimizes path length only and ignores the objective",
}


def make_planner(si: ob.SpaceInformation, name: str) -> tuple[ob.Planner, bool]:
    """The planner called ``name`` and whether it optimizes the objective.

    Raises a :class:`GrasplessError` naming the reason for planners that deadlock with or ignore
    a Python objective, and listing the choices for unknown names.
    """
    if name in REFUSED:
        raise GrasplessError(f"Planner {name!r} cannot be used with the stability objective: it {REFUSED[name]}",
                             "planner")
    if name in OPTIMIZING:
        return OPTIMIZING[name](si), True
    if name in FEASIBILITY:
        return FEASIBILITY[name](si), False
    choices = ", ".join(sorted([*OPTIMIZING, *FEASIBILITY]))
    raise GrasplessError(f"Unknown planner {name!r}; expected one of {choices}", "planner")
