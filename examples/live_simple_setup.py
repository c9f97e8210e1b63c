"""The live stability model in a plain OMPL ``SimpleSetup`` written by hand.

The box of ``examples/scenarios/push_along_wall.toml`` is pushed 1 m along a wall it touches:
z is evaluated at every sampled pose of every motion in the whole scene, so the wall is a sliding
contact of the measure (z 1.3222 along it, 1.1672 on the open table). At the wall only straight
pushes are valid (an arc would drive one end of the touching face into the wall), so a tree
planner reaches the goal by extending straight towards it: RRT with a goal bias does, and the
motions it tries otherwise fail at their first pose. Run from the repo root::

    .venv/bin/python examples/live_simple_setup.py
"""

from __future__ import annotations

import math

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou

from planner import (LiveStabilityModel, StabilityMotionValidator, StabilityObjective, StabilityValidityChecker,
                     load_scenario)

SCENARIO = "examples/scenarios/push_along_wall.toml"


def main(seed: int = 1, time_limit: float = 10.0) -> tuple[bool, float, list[tuple]]:
    """Plan with RRT; (solved, min z of the path, its states (x, y, heading, placement))."""
    scenario = load_scenario(SCENARIO)
    model = LiveStabilityModel(scenario)  # z table for the turning radius, then z live at each pose

    # Dubins (x, y, push heading) x the pusher placement: the space of planner.PushModel's states.
    dubins = ob.DubinsStateSpace(model.radius)
    bounds = ob.RealVectorBounds(2)
    for axis, (low, high) in enumerate(scenario.bounds):
        bounds.setLow(axis, float(low))
        bounds.setHigh(axis, float(high))
    dubins.setBounds(bounds)
    space = ob.CompoundStateSpace()
    space.addSubspace(dubins, 1.0)
    space.addSubspace(ob.DiscreteStateSpace(0, max(len(scenario.placements) - 1, 1)), 1.0)

    ou.setLogLevel(ou.LOG_WARN)
    ou.RNG.setSeed(seed)  # before any planner or sampler exists
    setup = og.SimpleSetup(space)
    si = setup.getSpaceInformation()
    checker = StabilityValidityChecker(si, model)  # collision-free and z > 0 at rest, live
    validator = StabilityMotionValidator(si, model)  # collision-free and z >= min_margin at every pose
    setup.setStateValidityChecker(checker)
    si.setMotionValidator(validator)

    def state(x: float, y: float, yaw: float):
        s = space.allocState()
        s[0].setXY(x, y)
        s[0].setYaw(math.remainder(model.heading(yaw, 0), 2 * math.pi))
        s[1].value = 0
        return s

    start, goal = state(*scenario.start), state(*scenario.goal)
    setup.setStartAndGoalStates(start, goal, scenario.position_tolerance)
    objective = StabilityObjective(si, model)  # the max-min z, reported for a feasibility planner
    setup.setOptimizationObjective(objective)
    planner = og.RRT(si)
    planner.setRange(0.25)  # [m] per extension
    planner.setGoalBias(0.2)
    setup.setPlanner(planner)
    solved = bool(setup.solve(time_limit)) and setup.haveExactSolutionPath()
    states: list[tuple] = []
    if solved:
        path = setup.getSolutionPath()
        states = [model.values(path.getState(i)) for i in range(path.getStateCount())]
    min_z = min((model.check(a, b)[1] for a, b in zip(states, states[1:])), default=math.nan)
    return solved, min_z, states


if __name__ == "__main__":
    solved, min_z, states = main()
    print(f"solved: {solved}, {len(states)} states, min z along the path {min_z:.4f}")
