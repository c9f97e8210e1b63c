"""OMPL spaces and problem definitions over a margin model: ``compound(SE2 or Dubins,
Discrete)`` with the stability checkers, start and goal states, seeding, and path read-outs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import util as ou

from stability.errors import GrasplessError

from planner.plugin.checkers import StabilityMotionValidator, StabilityValidityChecker
from planner.plugin.cost import MotionCost, path_cost
from planner.plugin.objective import StabilityObjective
from planner.plugin.planners import check_planner
from planner.scenarios.push import Scenario, check_seed


#: Distance of one placement index in the planner's metric, times the object's size.
PLACEMENT_WEIGHT = 10.0


@dataclass(frozen=True)
class Endpoints:
    """The start and goal states put into a problem definition, as values (x, y, angle, discrete),
    and the goal region. Read them here: wrappers that ``pdef.getGoal()`` or ``getStartState`` return
    later own their C++ objects, and freeing one crashed the next solve() (measured)."""

    starts: list[tuple]
    goals: list[tuple]
    region: Any  # ob.GoalStates


def fill_problem(pdef, space, si, model, keep: list, *, start: tuple, goal: tuple, threshold: float) -> Endpoints:
    """Fill ``pdef`` with the valid states of ``start`` and ``goal`` (each ``(pose, [(discrete value,
    angle [rad])], the error when none is valid)``), the goal threshold and the stability objective
    of the margin model ``model``.

    ``space`` and ``si`` are the state space and its space information (:func:`planning_space`);
    ``keep`` receives the states, the goal region and the objective (they must outlive ``pdef``);
    ``threshold`` is the goal region's, a distance in the space's metric.
    """
    def states(which: tuple, name: str) -> list:
        pose, entries, error = which
        found = valid_states(space, si, pose, entries, keep)
        if not found:
            raise GrasplessError(error, name)
        return found

    starts = states(start, "start")
    for s in starts:
        pdef.addStartState(s)
    region = ob.GoalStates(si)
    goals = states(goal, "goal")
    for g in goals:
        region.addState(g)
    region.setThreshold(threshold)
    pdef.setGoal(region)
    objective = StabilityObjective(si, model)
    pdef.setOptimizationObjective(objective)
    keep += [region, objective]
    return Endpoints([model.values(s) for s in starts], [model.values(g) for g in goals], region)


def path_min_z(model, path) -> float:
    """The minimum z along the OMPL geometric path ``path``: the least motion margin of its
    motions under the margin model ``model`` (nan without a motion)."""
    states = [path.getState(i) for i in range(path.getStateCount())]
    return min((model.motion_margin(a, b) for a, b in zip(states, states[1:])), default=math.nan)


def path_terms(model, path) -> MotionCost:
    """The motion-cost terms of the OMPL geometric path ``path`` (the margin model ``model``'s
    motions between its states)."""
    states = [path.getState(i) for i in range(path.getStateCount())]
    return path_cost(model.motion_terms(a, b) for a, b in zip(states, states[1:]))


def start_run(limit: float, seed: int, planner: str | None = None) -> None:
    """Check the time limit ``limit`` [s] and seed OMPL's generator with ``seed`` before any
    planner exists (OMPL ignores seed 0, hence + 1); ``planner``, a planner's name, is checked
    too when given (:func:`planner.plugin.planners.check_planner`).

    OMPL warns that re-seeding after the first planner "will not lead to deterministic
    sampling", but the same seed replays the same RRTConnect path in one process (measured):
    the warning is silenced, not the seed.
    """
    if not (limit > 0 and math.isfinite(limit)):
        raise GrasplessError(f"Expected a positive, finite time limit [s], got {limit:g}", "time")
    seed = check_seed(seed, "seed")
    if planner is not None:
        check_planner(planner)  # unknown or refused: say so before any work
    ou.setLogLevel(ou.LOG_NONE)
    ou.RNG.setSeed(seed + 1)
    ou.setLogLevel(ou.LOG_WARN)


def planning_space(se2, scenario: Scenario, n_discrete: int, model) -> tuple:
    """``compound(se2 within the scenario's bounds, Discrete(n_discrete))`` and its space
    information with the stability checkers of ``model`` (a margin model), set up.

    ``se2`` is the planar space (an ``SE2StateSpace`` or a ``DubinsStateSpace``), bounded here by
    ``scenario``'s bounds [m]; ``n_discrete`` the number of discrete values (placements or holds).

    One discrete step weighs :data:`PLACEMENT_WEIGHT` times the object's size. OMPL needs a
    discrete range of positive extent: with one value, index 1 exists but is never valid.
    """
    bounds = ob.RealVectorBounds(2)
    for axis in range(2):
        bounds.setLow(axis, float(scenario.bounds[axis, 0]))
        bounds.setHigh(axis, float(scenario.bounds[axis, 1]))
    se2.setBounds(bounds)
    space = ob.CompoundStateSpace()
    space.addSubspace(se2, 1.0)
    space.addSubspace(ob.DiscreteStateSpace(0, max(n_discrete - 1, 1)), PLACEMENT_WEIGHT * scenario.object.shape.size)
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(StabilityValidityChecker(si, model))
    si.setMotionValidator(StabilityMotionValidator(si, model))
    si.setup()
    return space, si


def valid_states(space, si, pose: np.ndarray, entries: list[tuple[int, float]], keep: list) -> list:
    """The valid OMPL states at the position of ``pose`` (x, y [m], its yaw unused) for each
    (discrete value, angle [rad]) of ``entries``: states of ``space``, checked by ``si``, appended
    to ``keep`` (valid or not)."""
    states = [ompl_state(space, (pose[0], pose[1], angle, value), keep) for value, angle in entries]
    return [s for s in states if si.isValid(s)]


def ompl_state(space, values: tuple, keep: list):
    """A new state of ``space``, a ``compound(SE2 or Dubins, Discrete)``, at ``values``
    ``(x, y, angle [rad], discrete)``, appended to ``keep`` (OMPL states must outlive what uses
    them)."""
    s = space.allocState()
    s[0].setXY(float(values[0]), float(values[1]))
    s[0].setYaw(math.remainder(float(values[2]), 2 * math.pi))  # OMPL refuses angles beyond ±π
    s[1].value = int(values[3])
    keep.append(s)
    return s
