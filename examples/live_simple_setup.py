"""The live stability model in a plain OMPL ``SimpleSetup`` written by hand.

The box of ``examples/scenarios/push_along_wall.toml`` is pushed 1 m along a wall it touches:
z is evaluated at every sampled pose of every motion in the whole scene, so the wall is a sliding
contact of the measure (z 1.3222 along it, 1.1672 on the open table). At the wall only straight
pushes are valid (an arc would drive one end of the touching face into the wall), so a tree
planner reaches the goal by extending straight towards it: RRT with a goal bias does, and the
motions it tries otherwise fail at their first pose. The model owns its space, its states and
its endpoints; the run context holds what a run changes (here nothing: z >= min_margin). Run
from the repo root::

    .venv/bin/python examples/live_simple_setup.py
"""

from __future__ import annotations

import math

from ompl import geometric as og
from ompl import util as ou

from planner import (LiveStabilityModel, RunContext, StabilityMotionValidator, StabilityObjective,
                     StabilityValidityChecker, load_scenario)

SCENARIO = "examples/scenarios/push_along_wall.toml"


def main(seed: int = 1, time_limit: float = 10.0) -> tuple[bool, float, list[tuple]]:
    """Plan with RRT for ``time_limit`` [s] after seeding OMPL with ``seed``; (solved, min z of the
    path, its states (x, y, heading, placement))."""
    model = LiveStabilityModel(load_scenario(SCENARIO))  # z table for the turning radius, then z live
    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(seed)  # before any planner or sampler exists
    setup = og.SimpleSetup(space := model.space())  # Dubins (x, y, push heading) x the pusher placement
    si, run, ends = setup.getSpaceInformation(), RunContext(), model.endpoints()
    setup.setStateValidityChecker(StabilityValidityChecker(si, model))  # free, z > 0 at rest (live)
    si.setMotionValidator(StabilityMotionValidator(si, model, run))  # free, z >= min_margin at every pose
    setup.setOptimizationObjective(StabilityObjective(si, model, run))  # the max-min z, reported
    setup.setStartAndGoalStates(model.state(space, ends.starts[0]), model.state(space, ends.goals[0]), ends.threshold)
    setup.setPlanner(planner := og.RRT(si))
    planner.setRange(0.25)  # [m] per extension
    planner.setGoalBias(0.2)
    solved = bool(setup.solve(time_limit)) and setup.haveExactSolutionPath()
    path = setup.getSolutionPath() if solved else None
    states = [model.values(path.getState(i)) for i in range(path.getStateCount())] if solved else []
    min_z = min((model.check(a, b, run)[1] for a, b in zip(states, states[1:])), default=math.nan)
    return solved, min_z, states


if __name__ == "__main__":
    solved, min_z, states = main()
    print(f"solved: {solved}, {len(states)} states, min z along the path {min_z:.4f}")
