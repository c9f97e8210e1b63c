"""The OMPL plugin: a max-min stability objective, validity and motion checkers, planner choice.

Usable with a user's own OMPL set-up: give them a *margin model*, any object with

- ``state_margin(state) -> float``: z of a state (its clearance),
- ``motion_margin(s1, s2) -> float``: the minimum z along the motion from ``s1`` to ``s2``,
- ``state_valid(state) -> bool`` and ``motion_valid(s1, s2) -> bool`` (for the checkers).

For the motion-cost objectives and the bottleneck search (:mod:`planner.search`) it also has

- ``motion_terms(s1, s2) -> MotionCost``: the motion's length, turning, re-placements, ...,
- ``cost_bound(s1, s2) -> float``: a lower bound of any motion's cost between the two states,
- ``levels() -> list[float]``: the distinct z a motion can have, sorted,
- ``threshold``: a float attribute; motions with a smaller margin are not valid.

``planner.PushModel`` and ``planner.modes.ModeModel`` are the margin models of push and mode planning.
"""

from __future__ import annotations

import math
import time
from typing import Protocol

from ompl import base as ob
from ompl import geometric as og

from stability.errors import GrasplessError

from .cost import MotionCost, ObjectiveSettings


class MarginModel(Protocol):
    def state_margin(self, state) -> float: ...

    def motion_margin(self, s1, s2) -> float: ...

    def state_valid(self, state) -> bool: ...

    def motion_valid(self, s1, s2) -> bool: ...


class CostModel(MarginModel, Protocol):
    threshold: float

    def motion_terms(self, s1, s2) -> MotionCost: ...

    def cost_bound(self, s1, s2) -> float: ...

    def levels(self) -> list[float]: ...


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


class MotionCostObjective(ob.OptimizationObjective):
    """Minimize the motion cost [m] (:mod:`planner.cost`): additive along the path.

    Used under a z floor (the model's ``threshold``, enforced by the motion validator): what the
    bottleneck search optimizes once the best bottleneck is known. ``motionCostHeuristic`` is the
    model's lower bound of a motion's cost (OMPL's default is 0); the informed samplers want a
    cost-to-go heuristic instead, which Python cannot set (``setCostToGoHeuristic``), so informed
    sampling does nothing here, as OMPL warns.
    """

    def __init__(self, si: ob.SpaceInformation, model: CostModel, settings: ObjectiveSettings):
        super().__init__(si)
        self.model = model
        self.total = settings.total
        self.setCostThreshold(ob.Cost(0.0))  # never satisfied: keep improving until the time is up

    def stateCost(self, s):  # noqa: N802
        return ob.Cost(0.0)

    def motionCost(self, s1, s2):  # noqa: N802
        return ob.Cost(self.total(self.model.motion_terms(s1, s2)))

    def motionCostHeuristic(self, s1, s2):  # noqa: N802
        return ob.Cost(self.model.cost_bound(s1, s2))

    def combineCosts(self, c1, c2):  # noqa: N802
        return ob.Cost(c1.value() + c2.value())

    def isCostBetterThan(self, c1, c2):  # noqa: N802
        return c1.value() < c2.value()

    def isSymmetric(self):  # noqa: N802 (see StabilityObjective)
        return False

    def identityCost(self):  # noqa: N802
        return ob.Cost(0.0)

    def infiniteCost(self):  # noqa: N802
        return ob.Cost(math.inf)


class LexicographicObjective(MotionCostObjective):
    """Maximize the minimum z, then minimize the motion cost, in one OMPL cost.

    z takes the model's finitely many ``levels``; they are grouped from the top into classes whose
    members are within ``z_tolerance`` of the class's largest, and a cost is the double

        (classes − class of the path's min z) · SCALE + motion cost [m]

    so that the order of OMPL's doubles is the lexicographic order (class first, then cost) and
    ``isCostBetterThan`` stays the plain comparison of :class:`MotionCostObjective` (as do its
    identity, infinite cost, heuristic and asymmetry). Motion costs must stay below ``SCALE``.
    """

    SCALE = 1e9

    def __init__(self, si: ob.SpaceInformation, model: CostModel, settings: ObjectiveSettings):
        super().__init__(si, model, settings)
        levels = sorted(model.levels(), reverse=True)
        self.tops: list[float] = []  # each class's largest z, descending
        for z in levels:
            if not self.tops or z < self.tops[-1] * (1.0 - settings.z_tolerance):
                self.tops.append(z)
        self.setCostThreshold(ob.Cost(-math.inf))

    def rank(self, z: float) -> float:
        """The cost's high part of a min z: 1 + its class (0 is the empty path's), inf when no
        motion may have it."""
        if not self.model.margin_ok(z):
            return math.inf
        for k in range(len(self.tops) - 1, -1, -1):  # the class of the smallest top >= z
            if self.tops[k] >= z * (1.0 - 1e-12):
                return float(k + 1)
        return 1.0

    def motionCost(self, s1, s2):  # noqa: N802
        high = self.rank(self.model.motion_margin(s1, s2))
        if math.isinf(high):
            return ob.Cost(math.inf)
        return ob.Cost(high * self.SCALE + self.total(self.model.motion_terms(s1, s2)))

    def combineCosts(self, c1, c2):  # noqa: N802
        a, b = c1.value(), c2.value()
        if math.isinf(a) or math.isinf(b):
            return ob.Cost(math.inf)
        ha, hb = a // self.SCALE, b // self.SCALE
        return ob.Cost(max(ha, hb) * self.SCALE + (a - ha * self.SCALE) + (b - hb * self.SCALE))

    def split(self, cost: float) -> tuple[float, float]:
        """(the class's top z, the motion cost [m]) of a cost (top inf: no motion at all)."""
        if math.isinf(cost):
            return -math.inf, math.inf
        high = cost // self.SCALE
        return (math.inf if high == 0 else self.tops[int(high) - 1]), cost - high * self.SCALE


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
        # RRTConnect's connect loop on a Dubins space can advance without end and polls no
        # termination condition in it (measured: a 2 s plan ran 16 min): past the run's deadline
        # every motion is refused, which ends the loop.
        deadline = getattr(self.margin, "deadline", None)
        if deadline is not None and time.perf_counter() > deadline:
            return False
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


def check_planner(name: str) -> bool:
    """Whether planner ``name`` optimizes the objective.

    Raises a :class:`GrasplessError` naming the reason for planners that deadlock with or ignore
    a Python objective, and listing the choices for unknown names.
    """
    if name in REFUSED:
        raise GrasplessError(f"Planner {name!r} cannot be used with the stability objective: it {REFUSED[name]}",
                             "planner")
    if name in OPTIMIZING:
        return True
    if name in FEASIBILITY:
        return False
    choices = ", ".join(sorted([*OPTIMIZING, *FEASIBILITY]))
    raise GrasplessError(f"Unknown planner {name!r}; expected one of {choices}", "planner")


def make_planner(si: ob.SpaceInformation, name: str) -> tuple[ob.Planner, bool]:
    """The planner called ``name`` and whether it optimizes the objective (see :func:`check_planner`)."""
    optimizing = check_planner(name)
    return (OPTIMIZING if optimizing else FEASIBILITY)[name](si), optimizing
