"""The OMPL planners the stability objectives work with, and those refused (with the reason)."""

from __future__ import annotations

from ompl import base as ob
from ompl import geometric as og

from stability.errors import GrasplessError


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
    """The planner called ``name`` on the space information ``si``, and whether it optimizes the
    objective (see :func:`check_planner`)."""
    optimizing = check_planner(name)
    return (OPTIMIZING if optimizing else FEASIBILITY)[name](si), optimizing
