"""The OMPL objectives over a margin model (:mod:`planner.plugin.model`): the max-min stability
objective, the additive motion cost, and both in one lexicographic cost."""

from __future__ import annotations

import math

from ompl import base as ob

from planner.plugin.cost import ObjectiveSettings
from planner.plugin.model import MarginModel, RunContext


class StabilityObjective(ob.OptimizationObjective):
    """Maximize the minimum stability z along the path (a bottleneck objective).

    cost = z, combine = min, larger is better, identity +inf, infinite −inf, and the cost
    threshold +inf so that optimizing planners keep improving instead of stopping at the first
    path. ``motionCost`` is the minimum z along the motion.

    ``si`` is the space information of the problem, ``margin`` the margin model that gives z
    (its ``state_margin`` and ``motion_margin``) and ``run`` the run context it answers under
    (default: a fresh one).
    """

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel, run: RunContext | None = None):
        super().__init__(si)
        self.margin = margin
        self.run = RunContext() if run is None else run
        self.setCostThreshold(ob.Cost(math.inf))

    def stateCost(self, s):  # noqa: N802 (OMPL's names)
        """z of the OMPL state ``s``."""
        return ob.Cost(self.margin.state_margin(s))

    def motionCost(self, s1, s2):  # noqa: N802
        """The minimum z along the motion from OMPL state ``s1`` to ``s2``."""
        self.run.costs += 1
        return ob.Cost(self.margin.motion_margin(s1, s2, self.run))

    def combineCosts(self, c1, c2):  # noqa: N802
        """The smaller of the costs ``c1`` and ``c2`` (the path's minimum z)."""
        return ob.Cost(min(c1.value(), c2.value()))

    def isCostBetterThan(self, c1, c2):  # noqa: N802 (called most: keep it trivial)
        """Whether cost ``c1`` is better than ``c2``: a larger z."""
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
    """Minimize the motion cost [m] (:mod:`planner.plugin.cost`): additive along the path.

    Used under a z floor (the run context's ``threshold``, enforced by the motion validator): what the
    bottleneck search optimizes once the best bottleneck is known. ``motionCostHeuristic`` is the
    model's lower bound of a motion's cost (OMPL's default is 0); the informed samplers want a
    cost-to-go heuristic instead, which Python cannot set (``setCostToGoHeuristic``), so informed
    sampling does nothing here, as OMPL warns.

    ``si`` is the space information of the problem, ``model`` the margin model that gives a
    motion's cost terms and cost bound, ``settings`` the weights (:class:`ObjectiveSettings`) and
    ``run`` the run context the model answers under (default: a fresh one).
    """

    def __init__(self, si: ob.SpaceInformation, model: MarginModel, settings: ObjectiveSettings,
                 run: RunContext | None = None):
        super().__init__(si)
        self.model = model
        self.run = RunContext() if run is None else run
        self.total = settings.total
        self.setCostThreshold(ob.Cost(0.0))  # never satisfied: keep improving until the time is up

    def stateCost(self, s):  # noqa: N802
        """0 for any OMPL state ``s``: only motions cost."""
        return ob.Cost(0.0)

    def motionCost(self, s1, s2):  # noqa: N802
        """The motion cost [m] from OMPL state ``s1`` to ``s2`` (the model's ``motion_terms``, weighted)."""
        self.run.costs += 1
        return ob.Cost(self.total(self.model.motion_terms(s1, s2, self.run)))

    def motionCostHeuristic(self, s1, s2):  # noqa: N802
        """A lower bound [m] of the cost of any motion from OMPL state ``s1`` to ``s2`` (the model's
        ``cost_bound``)."""
        return ob.Cost(self.model.cost_bound(s1, s2))

    def combineCosts(self, c1, c2):  # noqa: N802
        """The sum of the costs ``c1`` and ``c2``."""
        return ob.Cost(c1.value() + c2.value())

    def isCostBetterThan(self, c1, c2):  # noqa: N802
        """Whether cost ``c1`` is better than ``c2``: a smaller cost."""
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

    ``si`` is the space information of the problem, ``model`` the margin model (its ``levels``,
    margins and cost terms), ``settings`` the weights and the ``z_tolerance`` of the classes, and
    ``run`` the run context whose threshold a motion's z must keep (default: none).
    """

    SCALE = 1e9

    def __init__(self, si: ob.SpaceInformation, model: MarginModel, settings: ObjectiveSettings,
                 run: RunContext | None = None):
        super().__init__(si, model, settings, run)
        levels = sorted(model.levels(), reverse=True)
        self.tops: list[float] = []  # each class's largest z, descending
        for z in levels:
            if not self.tops or z < self.tops[-1] * (1.0 - settings.z_tolerance):
                self.tops.append(z)
        self.setCostThreshold(ob.Cost(-math.inf))

    def rank(self, z: float) -> float:
        """The cost's high part of a min z ``z``: 1 + its class (0 is the empty path's), inf when no
        motion may have it."""
        if not self.model.margin_ok(z, self.run):
            return math.inf
        for k in range(len(self.tops) - 1, -1, -1):  # the class of the smallest top >= z
            if self.tops[k] >= z * (1.0 - 1e-12):
                return float(k + 1)
        return 1.0

    def motionCost(self, s1, s2):  # noqa: N802
        """The cost of the motion from OMPL state ``s1`` to ``s2``: :meth:`rank` of its minimum z
        times ``SCALE``, plus its motion cost [m]; inf when the motion may not be used."""
        self.run.costs += 1
        high = self.rank(self.model.motion_margin(s1, s2, self.run))
        if math.isinf(high):
            return ob.Cost(math.inf)
        return ob.Cost(high * self.SCALE + self.total(self.model.motion_terms(s1, s2, self.run)))

    def combineCosts(self, c1, c2):  # noqa: N802
        """The costs ``c1`` and ``c2`` in sequence: the worse class of the two, and the sum of
        their motion costs; inf if either is."""
        a, b = c1.value(), c2.value()
        if math.isinf(a) or math.isinf(b):
            return ob.Cost(math.inf)
        ha, hb = a // self.SCALE, b // self.SCALE
        return ob.Cost(max(ha, hb) * self.SCALE + (a - ha * self.SCALE) + (b - hb * self.SCALE))

    def split(self, cost: float) -> tuple[float, float]:
        """(the class's top z, the motion cost [m]) of ``cost`` (top inf: no motion at all)."""
        if math.isinf(cost):
            return -math.inf, math.inf
        high = cost // self.SCALE
        return (math.inf if high == 0 else self.tops[int(high) - 1]), cost - high * self.SCALE


