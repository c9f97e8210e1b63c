"""OMPL's validity checker and motion validator over a margin model (:mod:`planner.plugin.model`)."""

from __future__ import annotations

import time

from ompl import base as ob

from planner.plugin.model import MarginModel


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
