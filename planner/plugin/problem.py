"""OMPL set-ups over a margin model: its space with the stability checkers, the problem
definition of its endpoints, seeding, and path read-outs."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np
from ompl import base as ob
from ompl import util as ou

from stability.errors import GrasplessError
from stability.validation import shown

from planner.plugin.checkers import StabilityMotionValidator, StabilityValidityChecker
from planner.plugin.cost import MotionCost, path_cost
from planner.plugin.model import MarginModel, RunContext
from planner.plugin.objective import StabilityObjective
from planner.plugin.planners import check_planner

#: The largest seed: OMPL's seeds are 32-bit signed and given seed + 1.
MAX_SEED = 2**31 - 2


@dataclass(frozen=True)
class Problem:
    """An OMPL problem over a margin model: the ``space``, its space information ``si`` with the
    stability checkers under ``run``, the problem definition ``pdef`` with the valid start and
    goal states (their values in ``starts`` and ``goals``; read them here: wrappers that
    ``pdef.getGoal()`` or ``getStartState`` return later own their C++ objects, and freeing one
    crashed the next solve(), measured), the goal ``region``, ``keep``: the OMPL objects that
    must outlive ``pdef``, and ``run``: the run context the checkers answer under."""

    space: Any
    si: Any
    pdef: Any
    starts: list[tuple]
    goals: list[tuple]
    region: Any  # ob.GoalStates
    keep: list
    run: RunContext


def space_information(model: MarginModel, space, run: RunContext) -> ob.SpaceInformation:
    """The space information of ``space`` (``model.space()``) with the stability checkers of
    ``model`` under ``run``, set up."""
    si = ob.SpaceInformation(space)
    si.setStateValidityChecker(StabilityValidityChecker(si, model))
    si.setMotionValidator(StabilityMotionValidator(si, model, run))
    si.setup()
    return si


def problem(model: MarginModel, run: RunContext, bounds=None) -> Problem:
    """The OMPL problem of ``model``: its space (within ``bounds``, default the scenario's), the
    checkers under ``run``, the valid states of its endpoints (:meth:`MarginModel.endpoints`; a
    :class:`GrasplessError` naming ``start`` or ``goal`` when none is valid), the goal threshold
    and the stability objective."""
    space = model.space(bounds)
    si = space_information(model, space, run)
    pdef = ob.ProblemDefinition(si)
    keep: list = []
    starts, goals, region = fill_endpoints(pdef, model, space, si, run, keep)
    return Problem(space, si, pdef, starts, goals, region, keep, run)


def fill_endpoints(pdef, model: MarginModel, space, si, run: RunContext, keep: list) -> tuple[list, list, object]:
    """Fill the problem definition ``pdef`` (of ``si``, the space information of ``space``) with the
    valid states of ``model``'s endpoints, the goal region and threshold and the stability objective
    under ``run``; ``keep`` receives the OMPL objects that must outlive ``pdef``. Returns the start
    and goal state values and the goal region."""
    ends = model.endpoints()
    starts = _valid(model, space, si, ends.starts, keep, ends.start_error, "start")
    for s in starts:
        pdef.addStartState(s)
    region = ob.GoalStates(si)
    goals = _valid(model, space, si, ends.goals, keep, ends.goal_error, "goal")
    for g in goals:
        region.addState(g)
    region.setThreshold(ends.threshold)
    pdef.setGoal(region)
    objective = StabilityObjective(si, model, run)
    pdef.setOptimizationObjective(objective)
    keep += [region, objective]
    return [model.values(s) for s in starts], [model.values(g) for g in goals], region


def _valid(model: MarginModel, space, si, candidates: list[tuple], keep: list, error: str, field: str) -> list:
    """The valid OMPL states of ``candidates`` (state values), all appended to ``keep``; a
    :class:`GrasplessError` ``error`` naming ``field`` when none is valid."""
    states = [model.state(space, values, keep) for values in candidates]
    found = [s for s in states if si.isValid(s)]
    if not found:
        raise GrasplessError(error, field)
    return found


def path_states(model: MarginModel, path) -> list[tuple]:
    """The state values of the OMPL geometric path ``path`` (``model``'s :meth:`MarginModel.values`)."""
    return [model.values(path.getState(i)) for i in range(path.getStateCount())]


def path_min_z(model: MarginModel, path, run: RunContext | None = None) -> float:
    """The minimum z along the OMPL geometric path ``path``: the least motion margin of its
    motions under the margin model ``model`` and ``run`` (default: a fresh one; nan without a motion)."""
    run = RunContext() if run is None else run
    states = [path.getState(i) for i in range(path.getStateCount())]
    return min((model.motion_margin(a, b, run) for a, b in zip(states, states[1:])), default=math.nan)


def path_terms(model: MarginModel, path, run: RunContext | None = None) -> MotionCost:
    """The motion-cost terms of the OMPL geometric path ``path`` (the margin model ``model``'s
    motions between its states, under ``run``, default a fresh one)."""
    run = RunContext() if run is None else run
    states = [path.getState(i) for i in range(path.getStateCount())]
    return path_cost(model.motion_terms(a, b, run) for a, b in zip(states, states[1:]))


def check_seed(value: Any, field: str) -> int:
    """``value`` as a random seed in 0 .. :data:`MAX_SEED` (an integral float too), errors naming
    ``field``: the one rule of a scenario's ``seed``, of ``--seed`` and of the API's ``seed``."""
    integral = (isinstance(value, (int, np.integer)) and not isinstance(value, bool)
                or isinstance(value, float) and value.is_integer())
    if not (integral and 0 <= value <= MAX_SEED):
        raise GrasplessError(f"Expected a seed in 0 .. 2^31 - 2, got {shown(value)}", field)
    return int(value)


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
