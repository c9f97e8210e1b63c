"""OMPL's validity checker and motion validator over a margin model (:mod:`planner.plugin.model`)."""

from __future__ import annotations

from ompl import base as ob

from planner.plugin.model import MarginModel, RunContext


class StabilityValidityChecker(ob.StateValidityChecker):
    """A state is valid when it is collision-free and quasi-statically feasible; clearance = z.

    ``si`` is the space information it checks states of, and ``margin`` the margin model that
    answers (its ``state_valid`` and ``state_margin``).
    """

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel):
        super().__init__(si)
        self.margin = margin

    def isValid(self, s):  # noqa: N802
        """Whether the OMPL state ``s`` is valid (the margin model's ``state_valid``)."""
        return self.margin.state_valid(s)

    def clearance(self, s):
        """z of the OMPL state ``s`` (the margin model's ``state_margin``)."""
        return self.margin.state_margin(s)


class StabilityMotionValidator(ob.MotionValidator):
    """A motion is valid when it is collision-free along it and its z may be used under the run.

    ``si`` is the space information it checks motions of, ``margin`` the margin model that
    answers (its ``motion_valid``) and ``run`` the :class:`planner.plugin.model.RunContext` whose
    threshold, deadline and budget apply (default: a fresh one, no threshold and no limits).
    """

    def __init__(self, si: ob.SpaceInformation, margin: MarginModel, run: RunContext | None = None):
        super().__init__(si)
        self.margin = margin
        self.run = RunContext() if run is None else run

    def checkMotion(self, s1, s2):  # noqa: N802
        """Whether the motion from OMPL state ``s1`` to ``s2`` is valid (the margin model's
        ``motion_valid`` under the run); False for every motion once the run refuses them (its
        deadline passed or its budget spent)."""
        # RRTConnect's connect loop on a Dubins space can advance without end and polls no
        # termination condition in it (measured: a 2 s plan ran 16 min): past the run's deadline
        # every motion is refused, which ends the loop.
        if self.run.refuses():
            return False
        return self.margin.motion_valid(s1, s2, self.run)
