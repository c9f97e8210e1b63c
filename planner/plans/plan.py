"""One plan for every scenario: :func:`plan` plans a push or a multi-mode scenario and returns a
:class:`Plan`, whose :meth:`Plan.to_dict` is the plan file.

The path from a scenario file to the LP (docs/planning.md draws it): the scenario
(:mod:`planner.scenarios`) gives its margin model (:func:`planner.models.build.build_model`: the z
tables, each entry an LP of :func:`stability.evaluate` on the scene's contacts); the model gives its
OMPL problem (:func:`planner.plugin.problem.problem`: space, checkers, endpoints); the search
(:func:`planner.plugin.search.search`) finds the path under a run context; the model turns the path
into the plan's parts (``segments``), and the writers of :mod:`planner.plans.push` and
:mod:`planner.plans.modes` into the plan file.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass, field
from typing import Any

from planner.models.build import build_model
from planner.plans import modes as mode_file
from planner.plans import push as push_file
from planner.plugin.cost import MotionCost, ObjectiveSettings, check_strategy
from planner.plugin.model import MarginModel, RunContext
from planner.plugin.planners import OPTIMIZING
from planner.plugin.problem import problem, start_run
from planner.plugin.search import SearchRequest, SearchResult, search
from planner.scenarios.modes import ModeScenario, base_scenario
from planner.scenarios.push import MAX_TIME_S, Scenario, check_budget

#: The share of a live plan's time that plans the same scenario on the z table first (:func:`_warm_start`).
WARM_SHARE = 0.25
#: A counted live plan's warm start on the z table gets this many times the live budget, apart from
#: it: a table motion check costs about 30 µs against 1 to 50 ms live (measured), so a share of the
#: live budget would leave it too few to find a path around the terrain.
WARM_BUDGET_FACTOR = 4


@dataclass
class Plan:
    """The result of :func:`plan` of a push or a multi-mode scenario; :meth:`to_dict` is the plan file.

    ``scenario`` is what was planned (a :class:`planner.scenarios.push.Scenario` or a
    :class:`planner.scenarios.modes.ModeScenario`), ``model`` its margin model, ``parts`` the
    model's parts of the path in order (``model.segments``: push segments and rests, or rests,
    pushes, tumbles and pivots), ``terms`` the path's motion-cost terms and ``search`` how it was
    found; the times are [s].
    """

    scenario: Scenario | ModeScenario
    model: MarginModel
    solved: bool
    planner: str
    optimizing: bool
    seed: int
    planning_time_s: float = 0.0
    first_solution_s: float = math.nan  # [s] when the first exact solution existed
    motion_checks: int = 0
    motion_evaluations: int = 0
    search: SearchResult | None = None
    budget: int | None = None  # the work units the plan could spend (None: timed)
    work: int = 0  # work units the search spent (motion checks, motion costs, planner iterations)
    warm_work: int = 0  # work units of the z table's warm start (live plans on terrain)
    parts: list = field(default_factory=list)
    terms: MotionCost = MotionCost()
    _file: dict | None = field(default=None, init=False, repr=False)  # the plan file, built once

    @property
    def base(self) -> Scenario:
        """The push scenario: the scenario itself, or a mode scenario's ``base``."""
        return base_scenario(self.scenario)

    @property
    def multimode(self) -> bool:
        """Whether this is a multi-mode plan (push, tumble, pivot)."""
        return isinstance(self.scenario, ModeScenario)

    @property
    def exact(self) -> bool:
        """Whether the path reaches the goal region (every plan found does)."""
        return self.solved

    @property
    def min_z(self) -> float:
        """The minimum z over every part of the plan, rests included (nan without a path)."""
        return min((p.z for p in self.parts), default=math.nan)

    @property
    def segments(self) -> list:
        """The moving parts: push segments, tumbles and pivot motions."""
        return [p for p in self.parts if p.kind != "rest"]

    @property
    def rests(self) -> list:
        """The rests: where the pusher is re-placed, or the object rests before and after a tumble."""
        return [p for p in self.parts if p.kind == "rest"]

    def final_pose(self):
        """The last written pose (x, y, yaw) [m, m, rad] of a push plan's object (None without a
        path); a multi-mode plan's final pose error is in its plan file (``final_pose_error``)."""
        if self.multimode or not self.segments:
            return None
        return self.segments[-1].poses[-1]

    def modes(self) -> list[str]:
        """The mode of each moving part in order: ``"push"``, ``"tumble"`` or ``"pivot"``."""
        return [p.kind if self.multimode else "push" for p in self.segments]

    def to_dict(self) -> dict[str, Any]:
        """The plan file (built once per plan: the forces at every pose take a while; a copy each call)."""
        if self._file is None:
            self._file = mode_file.plan_file(self) if self.multimode else push_file.plan_file(self)
        return copy.deepcopy(self._file)


def plan(scenario: Scenario | ModeScenario, *, planner: str | None = None, time_limit: float | None = None,
         seed: int | None = None, model: MarginModel | None = None, progress: bool = False,
         strategy: str | None = None, end: float | None = None, budget: int | None = None) -> Plan:
    """Plan ``scenario`` (push or multi-mode): the best bottleneck z, then the cheapest motion keeping
    it (:mod:`planner.plugin.search`).

    ``planner``, ``time_limit`` [s], ``budget``, ``seed`` and ``strategy`` (``[objective] strategy``)
    override the scenario's. OMPL's random generator is seeded before any planner exists.

    With a ``budget`` (here or the scenario's ``budget``) the search is *counted*: it may spend that
    many work units (motion checks, motion costs and planner iterations) and the same seed gives the
    same plan on any machine; ``time_limit``, when given, only caps the wall time (the scenario's
    ``time`` is not used). Without one, the search runs for ``time_limit`` (else the scenario's ``time``) [s].

    ``model`` reuses the scenario's margin model (its z tables take seconds to build); ``progress``
    shows progress bars; ``end`` [s, perf_counter] is the command's end, past which motions not
    evaluated yet are refused.
    """
    base = base_scenario(scenario)
    name = base.planner if planner is None else planner
    budget = base.budget if budget is None else check_budget(budget, "budget")
    if budget is None:
        limit = base.time if time_limit is None else float(time_limit)
    else:
        limit = MAX_TIME_S if time_limit is None else float(time_limit)
    seed = base.seed if seed is None else int(seed)
    settings = objective_of(base.objective, strategy)
    start_run(limit, seed, name)
    model = build_model(scenario, progress) if model is None else model
    started = time.perf_counter()
    warm_budget = None if budget is None else WARM_BUDGET_FACTOR * budget
    seeds, warm_work = _warm_start(base, name, WARM_SHARE * limit, seed, warm_budget) if model.terrain else ([], 0)
    warm_s = time.perf_counter() - started
    run = RunContext(end=end, budget=budget)
    found_problem = problem(model, run)
    checks0, evals0 = model.checks, model.evaluations
    request = SearchRequest(name, settings, limit - (time.perf_counter() - started), base.range, progress,
                            tuple(seeds))
    found = search(model, found_problem, request)
    solved = found.states is not None
    result = Plan(scenario, model, solved, name, name in OPTIMIZING, seed, time.perf_counter() - started,
                  warm_s + found.first_solution_s, model.checks - checks0, model.evaluations - evals0, found,
                  budget=budget, work=found.run.work, warm_work=warm_work)
    if solved:
        result.parts = model.segments(found.states, found.run)
        result.terms = found.terms if result.multimode else push_file.push_terms(result.parts)
    return result


def _warm_start(scenario: Scenario, name: str, limit: float, seed: int,
                budget: int | None) -> tuple[list[list[tuple]], int]:
    """The z table's plan of ``scenario`` (its obstacles, terrain included, only collisions; a
    fraction of a millisecond per motion check against tens live), as a first candidate path for
    a live model on terrain, and the work units it spent: it keeps clear of every obstacle, so
    the live model checks it quickly, on open ground. The live search evaluates it like its own
    paths; nothing of its z is reused. ``name`` is the planner, ``limit`` [s] its time (its cap
    with a ``budget`` of work units), ``seed`` OMPL's seed."""
    warm = plan(dataclasses.replace(scenario, stability="table", budget=None), planner=name, time_limit=limit,
                seed=seed, budget=budget)
    return ([warm.search.states] if warm.solved else []), warm.work


def objective_of(settings: ObjectiveSettings, strategy: str | None) -> ObjectiveSettings:
    """The scenario's objective settings ``settings`` with ``strategy`` (if given, and checked) in
    place of its own."""
    if strategy is None:
        return settings
    return dataclasses.replace(settings, strategy=check_strategy(strategy, "strategy"))
