"""The plan search: the best bottleneck z first, then the cheapest motion that keeps it.

z of a scenario takes finitely many values (its tables: :meth:`levels` of the margin model), so
the largest minimum z at which a path exists is found by bisection over the sorted distinct
values, each tried with a feasibility planner (RRTConnect) whose motion validator refuses
motions below the value. A path found at a value may have a larger minimum: the search jumps
to it. The bottleneck is *certified* when a path exists at the largest value the model has.

Then, with motions restricted to ``z >= (1 - z_tolerance) · bottleneck``, the scenario's planner
minimizes the motion cost (:class:`planner.plugin.objective.MotionCostObjective`), and OMPL's
``PathSimplifier`` removes vertices of its path and of the bottleneck path (each accepted only if
it lowers the cost); the cheapest is the plan.

The other strategies: ``"lexicographic"`` optimizes :class:`planner.plugin.objective.LexicographicObjective`
directly with the scenario's planner; ``"length"`` minimizes the length alone, z only at least
``min_margin`` (the reference of the benchmarks' length ratio).

The search never writes into the model: what it changes (the threshold, each planner run's
deadline) lives in its :class:`planner.plugin.model.RunContext`, passed to every model query.

**Timed or counted.** Every allowance of the search (a trial's, a restart's, the reserve kept for
the cost phase) is a share of its :class:`Clock`'s limit. Without a budget the limit is the time
[s]; with one (``RunContext.budget``) it is that many *work units*: motion checks, motion costs
and planner iterations (polls of OMPL's termination condition), and the deadlines of the planner runs and of
the simplifier are counted in the same units. A seeded counted search then takes the same
decisions, hence the same path, on any machine and under any load; a time limit given beside the
budget only caps it (and a run that hits the cap is no longer reproducible).
"""

from __future__ import annotations

import contextlib
import math
import signal
import threading
import time
from dataclasses import dataclass, field, replace
from typing import Any

from ompl import base as ob
from ompl import geometric as og
from ompl import util as ou
from tqdm import tqdm

from stability.result import z_to_json

from planner.plugin.cost import MotionCost, ObjectiveSettings, path_cost
from planner.plugin.loops import unloop
from planner.plugin.model import MarginModel, RunContext
from planner.plugin.objective import LexicographicObjective, MotionCostObjective, StabilityObjective
from planner.plugin.planners import OPTIMIZING, make_planner
from planner.plugin.problem import Problem, path_states

#: Fractions of the limit: a bisection run's first budget (doubled each round), the most the first
#: RRTConnect run may take, and the least left for the cost once the bisection stops.
TRIAL_BUDGET, FIRST_SHARE, COST_RESERVE = 0.01, 0.1, 0.35
#: The share of the limit that each run of the feasibility phase's other planner (the scenario's,
#: with the length objective, to its first path) may take before RRTConnect is tried again.
FEASIBLE_SHARE = 0.3
#: A first run that found no path is run again while more than this share of the time is left.
RETRY_SHARE = 0.02
#: PathSimplifier.simplify rounds on a path, and [s] each may take at most (timed searches) or the
#: share of the budget (counted searches).
SIMPLIFY_ROUNDS, SIMPLIFY_TIME, SIMPLIFY_SHARE = 3, 0.1, 0.01
#: [s] after a run's end at which its motion checks start refusing (see StabilityMotionValidator);
#: counted runs refuse exactly at their end.
DEADLINE_GRACE = 0.05
#: [s] a search runs before its progress bar appears (short runs print nothing).
PROGRESS_DELAY_S = 2.0
#: The share of the cost phase that the scenario's optimizing planner gets; RRTConnect restarts,
#: each simplified, get the rest.
PLANNER_SHARE = 0.4
#: The most time one RRTConnect restart of the cost phase may take, as a fraction of the time
#: limit (at least a few times the search's first path): its connect loop on a Dubins space can
#: spin until the run's deadline without a path (see StabilityMotionValidator).
RESTART_SHARE = 0.05


@dataclass(frozen=True)
class SearchRequest:
    """What a search is asked (the request beside the model, as coal's request structs).

    ``planner``: the planner that optimizes the cost (or the lexicographic objective);
    ``settings``: the ``[objective]`` table (its ``strategy`` picks the search); ``time_limit``
    [s]: the whole search's time (with a budget in the run context: only a cap on it, may be inf);
    ``reach``: the longest motion a tree planner adds (its
    ``setRange``, in the space's metric; None: OMPL's default); ``progress``: show a progress bar;
    ``seeds``: paths (state tuples) tried like the direct motions before any planner runs (a warm
    start. The run context (threshold, deadline, the command's end, the budget of motion checks)
    is the problem's (:class:`planner.plugin.problem.Problem`).
    """

    planner: str
    settings: ObjectiveSettings
    time_limit: float
    reach: float | None = None
    progress: bool = False
    seeds: tuple = ()


@dataclass(frozen=True)
class Trial:
    """One feasibility run of the bottleneck search."""

    threshold: float  # motions below it were refused
    found: bool
    path_min_z: float | None  # the path's own minimum (>= threshold)
    time_s: float  # [s]
    spent: float = 0.0  # in the clock's unit: [s] (timed) or work units (counted)
    counted: bool = False

    def to_dict(self) -> dict[str, Any]:
        """The trial as an entry of the plan file's ``bottleneck.thresholds_tried`` (``work``: its
        work units, in a counted search)."""
        out = {"threshold": self.threshold, "found": self.found, "path_min_z": self.path_min_z,
               "time_s": round(self.time_s, 6)}
        if self.counted:
            out["work"] = int(self.spent)
        return out


@dataclass
class SearchResult:
    """What :func:`search` found: the path as (x, y, angle, discrete) tuples, and how."""

    strategy: str
    states: list[tuple] | None = None
    min_z: float = math.nan
    terms: MotionCost | None = None
    floor: float = math.nan  # the z every motion of the path keeps (the model's threshold for it)
    levels: list[float] = field(default_factory=list)
    trials: list[Trial] = field(default_factory=list)
    bottleneck: float = math.nan  # the best min z the search found a path at
    certified: bool = False  # a path exists at the model's largest z
    first_solution_s: float = math.nan  # [s] from the start of the search
    first_solution_at: float = math.nan  # the same in the clock's unit (work units when counted)
    elapsed_s: float = 0.0
    candidates: dict[str, float] = field(default_factory=dict)  # source -> cost of its simplified path
    restarts: int = 0  # RRTConnect runs of the cost phase
    run: RunContext = field(default_factory=RunContext)  # its threshold left at ``floor``: the path's motions

    def bottleneck_dict(self) -> dict[str, Any]:
        """The plan file's ``bottleneck``: the strategy, the bottleneck z and whether it is certified,
        the model's largest z and number of levels, the floor, the trials, the candidates' costs and
        the restarts (z as numbers, ``"inf"``, or None when not known)."""
        top = self.levels[-1] if self.levels else None
        return {"strategy": self.strategy, "z": z_to_json(self.bottleneck), "certified": self.certified,
                "largest_model_z": z_to_json(top), "levels": len(self.levels), "floor": z_to_json(self.floor),
                "thresholds_tried": [t.to_dict() for t in self.trials],
                "candidate_costs": {k: round(v, 9) for k, v in self.candidates.items()},
                "restarts": self.restarts}


class Clock:
    """The search's allowance, progress bar and Ctrl-C flag, shared by its planner runs.

    Timed (``run`` has no budget): ``limit`` [s] of wall time from the clock's creation. Counted:
    the limit is what is left of ``run``'s budget, in work units (``run.work``: motion checks,
    motion costs and planner iterations), and ``limit`` [s] only caps the wall time (inf: no cap). ``name`` labels
    the progress bar (the planner's name); ``progress`` shows it, on a terminal, for runs longer
    than :data:`PROGRESS_DELAY_S`.
    """

    def __init__(self, limit: float, name: str, progress: bool, run: RunContext | None = None):
        self.run = RunContext() if run is None else run
        self.counted = self.run.counted
        self.cap = limit  # [s] of wall time
        self.started = time.perf_counter()
        self.start_work = self.run.work
        self.limit = float(self.run.budget - self.start_work) if self.counted else limit
        self.bar = tqdm(total=int(self.limit) if self.counted else round(limit, 1), desc=f"plan {name}",
                        unit=" checks" if self.counted else "s", disable=None if progress else True, leave=False,
                        delay=PROGRESS_DELAY_S)
        self.progress = progress
        self.interrupted = [False]
        self._shown = -1

    def wall(self) -> float:
        """[s] since the clock's creation."""
        return time.perf_counter() - self.started

    def elapsed(self) -> float:
        """What the search spent since the clock's creation, in its unit: [s] or work units."""
        return self.run.work - self.start_work if self.counted else self.wall()

    def remaining(self) -> float:
        """What is left until the limit, in the clock's unit (negative past it)."""
        return self.limit - self.elapsed()

    def capped(self) -> bool:
        """Whether the wall time reached its cap (a timed search: its limit)."""
        return self.wall() >= self.cap

    def deadline_of(self, budget: float) -> float:
        """When, since the start and in the clock's unit, a run of ``budget`` starting now ends."""
        return min(self.elapsed() + max(budget, 0.0), self.limit)

    def deadline(self, budget: float) -> float:
        """The run context's deadline (its :meth:`RunContext.now` unit) of a run of ``budget``
        starting now: past it the motion validator refuses every motion."""
        if self.counted:
            return self.start_work + self.deadline_of(budget)
        return self.started + self.deadline_of(budget) + DEADLINE_GRACE

    def first(self, out: SearchResult) -> None:
        """Note the search's first path in ``out`` (its time [s] and the clock's), once."""
        if math.isnan(out.first_solution_s):
            out.first_solution_s, out.first_solution_at = self.wall(), self.elapsed()

    def condition(self, budget: float, poll=None) -> ob.PlannerTerminationCondition:
        """Stop after ``budget`` (the clock's unit) of this run, at the limit, at the wall-time cap,
        on Ctrl-C, or once the run's budget is spent; ``poll``, when given, is called with no
        argument at each check (the main thread: OMPL polls between iterations), and a true answer
        stops the run too. A counted run counts each check as one work unit."""
        end = self.deadline_of(budget)
        run, counted = self.run, self.counted

        def done() -> bool:
            if counted:
                run.polls += 1
            if self.interrupted[0] or run.spent() or self.capped():
                return True
            elapsed = self.elapsed()
            if poll is not None and poll():
                return True
            if self.progress:
                self._show(elapsed)
            return elapsed >= end

        return ob.PlannerTerminationCondition(done)

    def _show(self, elapsed: float) -> None:
        """Move the progress bar to ``elapsed`` (the clock's unit): ten times a second at most, and
        only once the search has run :data:`PROGRESS_DELAY_S`."""
        wall = self.wall()
        tenth = int(wall * 10)
        if wall < PROGRESS_DELAY_S or tenth == self._shown:
            return
        self._shown = tenth
        self.bar.n = int(min(elapsed, self.limit)) if self.counted else round(min(elapsed, self.limit), 1)
        self.bar.refresh()


def search(model: MarginModel, problem: Problem, request: SearchRequest) -> SearchResult:
    """Search the plan of ``problem`` (:func:`planner.plugin.problem.problem` of the margin model
    ``model``) as ``request`` asks, under the problem's run context.

    The result's ``run`` is that run context, its threshold left at the result's ``floor``: the
    caller reads the motions of the path under it.
    """
    clock = Clock(request.time_limit, request.planner, request.progress, problem.run)
    try:
        with stop_on_sigint(clock.interrupted):
            runner = _Runner(model, problem, clock, request)
            strategy = {"bottleneck": _bottleneck, "lexicographic": _lexicographic}.get(request.settings.strategy,
                                                                                          _length)
            result = strategy(runner, request.settings, request.planner)
    finally:
        clock.bar.close()
    result.elapsed_s = clock.wall()
    result.run = runner.run_context
    return result


class _Runner:
    """Planner runs on one problem definition, and paths evaluated and simplified on the model."""

    def __init__(self, model: MarginModel, problem: Problem, clock: Clock, request: SearchRequest):
        self.si, self.space, self.pdef = problem.si, problem.space, problem.pdef
        self.model, self.reach, self.clock = model, request.reach, clock
        self.run_context: RunContext = problem.run  # what the checkers answer under (the search's Data)
        self.keep: list = []  # OMPL states of the paths built here
        # Python objectives that OMPL objects point to: C++ holds no reference to a Python object,
        # and one freed under a simplifier or a problem definition crashed a later solve().
        self.alive: list = []
        self.starts, self.goals, self.goal = problem.starts, problem.goals, problem.region
        self.pairs = [[a, b] for a in self.starts for b in self.goals]  # the one-motion paths
        self.seeds: list[list[tuple]] = [list(states) for states in request.seeds]  # warm starts

    def stopped(self) -> bool:
        """Whether the search must stop: Ctrl-C, the run's budget spent, or the wall-time cap reached."""
        return self.clock.interrupted[0] or self.run_context.spent() or self.clock.capped()

    @property
    def threshold(self) -> float:
        """The run context's threshold: motions below it are refused."""
        return self.run_context.threshold

    @threshold.setter
    def threshold(self, value: float) -> None:
        self.run_context.threshold = value

    def run(self, name: str, objective, budget: float, poll=None) -> list[tuple] | None:
        """Run planner ``name`` for ``budget`` (the clock's unit) with ``objective``: its exact path, or
        None; ``poll()`` is called at each of the planner's checks once it has a path (a true answer
        stops the run)."""
        self.pdef.clearSolutionPaths()
        self.alive.append(objective)
        self.pdef.setOptimizationObjective(objective)
        planner, _ = make_planner(self.si, name)
        if self.reach is not None and hasattr(planner, "setRange"):
            planner.setRange(self.reach)
        planner.setProblemDefinition(self.pdef)
        planner.setup()
        best = getattr(planner, "bestCost", None)  # optimizing planners: infinite until a first path
        infinite = objective.infiniteCost().value()
        check = None
        if poll is not None and best is not None:
            def check() -> bool:
                return best().value() != infinite and bool(poll())
        condition = self.clock.condition(max(budget, 0.0), check)
        self.run_context.deadline = self.clock.deadline(budget)
        try:
            planner.solve(condition)
        finally:
            self.run_context.deadline = None
        states = None
        if self.pdef.hasExactSolution():
            if poll is not None:
                poll()  # feasibility planners: their path is their first
            states = path_states(self.model, self.pdef.getSolutionPath())
        planner.clear()
        self.pdef.clearSolutionPaths()
        return states

    def direct(self) -> list[tuple[list[tuple], float]]:
        """The one-motion paths from a start state to a goal state, and the seed paths, that are
        valid (under the model's threshold), with their margins: checked before any planner runs,
        as they are often the best plan."""
        checked = [([a, b], self.check(a, b)) for a in self.starts for b in self.goals]
        out = [(path, margin) for path, (valid, margin, _) in checked if valid]
        for states in self.seeds:
            valid, margin, _ = self.evaluate(states)
            if valid:
                out.append((states, margin))
        return out

    def lifted(self, paths: list[list[tuple] | None]) -> list[tuple[list[tuple], float]]:
        """The paths lifted to the run's threshold by the model's ``lift`` (push models: straights
        below it replaced by weaves of arcs), those valid, with their margins."""
        out = []
        for states in paths:
            lifted = self.model.lift(states, self.run_context) if states is not None else None
            if lifted is not None:
                valid, z, _ = self.evaluate(lifted)
                if valid:
                    out.append((lifted, z))
        return out

    def check(self, a: tuple, b: tuple) -> tuple[bool, float, MotionCost]:
        """The model's check of the motion from ``a`` to ``b`` under the run, one work unit."""
        self.run_context.checks += 1
        return self.model.check(a, b, self.run_context)

    def evaluate(self, states: list[tuple]) -> tuple[bool, float, MotionCost]:
        """(every motion valid under the run's threshold, min z, cost terms) of a path."""
        margins, terms, valid = [], [], True
        for a, b in zip(states, states[1:]):
            ok, margin, t = self.check(a, b)
            valid &= ok
            margins.append(margin)
            terms.append(t)
        return valid, min(margins, default=math.inf), path_cost(terms)

    def simplify(self, states: list[tuple], settings: ObjectiveSettings) -> tuple[list[tuple], tuple]:
        """``states`` simplified by OMPL's PathSimplifier with the cost objective (vertex removal,
        shortcuts), then its loops cut (:func:`planner.plugin.loops.unloop`), each step kept only if
        every motion stays valid and the cost drops; with its
        :meth:`evaluate` (collision checks are not cached: each path is checked once). Each
        simplification stops after :data:`SIMPLIFY_TIME` (timed) or :data:`SIMPLIFY_SHARE` of the
        budget (counted)."""
        best, evaluation = states, self.evaluate(states)
        best_cost = settings.total(evaluation[2])
        objective = MotionCostObjective(self.si, self.model, settings, self.run_context)
        simplifier = og.PathSimplifier(self.si, self.goal, objective)
        self.alive += [objective, simplifier]
        for _ in range(SIMPLIFY_ROUNDS):
            if len(best) <= 2:
                break
            path = og.PathGeometric(self.si)
            for values in best:
                path.append(self._state(values))
            ou.setLogLevel(ou.LOG_ERROR)  # "may slightly touch an invalid region": every motion is re-checked below
            try:
                simplifier.simplify(path, self.clock.condition(self._simplify_allowance()))
            finally:
                ou.setLogLevel(ou.LOG_WARN)
            shorter = path_states(self.model, path)
            found = self.evaluate(shorter)
            cost = settings.total(found[2])
            self.keep.clear()
            if not (found[0] and cost < best_cost - 1e-12):
                break
            best, best_cost, evaluation = shorter, cost, found
        for refine in (self._unloop, self._ends):
            better = None if self.stopped() else refine(best)
            if better is not None:
                found = self.evaluate(better)
                if found[0] and settings.total(found[2]) < best_cost - 1e-12:
                    best, best_cost, evaluation = better, settings.total(found[2]), found
        return best, evaluation

    def _unloop(self, states: list[tuple]) -> list[tuple] | None:
        """``states`` with its loops cut (:func:`planner.plugin.loops.unloop`), or None."""
        return unloop(states, self._interpolate, self.check)

    def _ends(self, states: list[tuple]) -> list[tuple] | None:
        """``states`` beginning at the start state, and ending at the goal state, whose discrete value
        (a placement, a hold) is that of the state next to it, where the path's own end differs: a
        plan may start and end with any placement, so a re-placement at either end is needless when
        the motion holds without it. None when neither end changes."""
        out = list(states)
        if len(out) >= 2:
            first = next((s for s in self.starts if s[3] == out[1][3] and s[:2] == out[0][:2]), None)
            if out[0][3] != out[1][3] and first is not None:
                out[0] = first
            last = next((s for s in self.goals if s[3] == out[-2][3] and s[:2] == out[-1][:2]), None)
            if out[-1][3] != out[-2][3] and last is not None:
                out[-1] = last
        return None if out == list(states) else out

    def _interpolate(self, a: tuple, b: tuple, t: float) -> tuple:
        """The state values at fraction ``t`` of the space's interpolation from ``a`` to ``b``."""
        out = self._state(a)
        self.space.interpolate(self._state(a), self._state(b), t, out)
        values = self.model.values(out)
        self.keep.clear()
        return values

    def _simplify_allowance(self) -> float:
        """What one simplification may take, in the clock's unit."""
        return SIMPLIFY_SHARE * self.clock.limit if self.clock.counted else SIMPLIFY_TIME

    def _state(self, values: tuple):
        return self.model.state(self.space, values, self.keep)


def _bottleneck(runner: _Runner, settings: ObjectiveSettings, name: str) -> SearchResult:
    """The best bottleneck by bisection over the model's levels (see the module), then the cost."""
    model, clock = runner.model, runner.clock
    levels = model.levels()
    out = SearchResult("bottleneck", levels=levels)
    if not levels:
        return out
    limit = clock.limit
    bisection = _Bisection(runner, out, levels, settings)
    # The feasibility phase: RRTConnect first (within FIRST_SHARE; the same seed replays it), then,
    # while no path is found, the scenario's planner with the length objective to its first path
    # (what the length strategy would run) and RRTConnect again, in turns.
    lo = bisection.trial(0, FIRST_SHARE * limit)
    while lo is None and clock.remaining() > RETRY_SHARE * limit and not runner.stopped():
        if name in OPTIMIZING:
            lo = bisection.feasible(name, min(FEASIBLE_SHARE * limit, clock.remaining()))
        if lo is None and not runner.stopped():
            lo = bisection.trial(0, min(FEASIBLE_SHARE * limit, clock.remaining()))
    if lo is None:
        runner.threshold = 0.0
        return out
    top = len(levels) - 1
    # A trial gets at least a few times what the first path took (mode motions cost more to check).
    budget, hi = max(TRIAL_BUDGET * limit, 4 * out.trials[-1].spent), top
    while lo < top and clock.remaining() > COST_RESERVE * limit and not runner.stopped():
        if lo >= hi:  # every level above lo failed at this budget: a new round, from the top
            budget, hi = 2 * budget, top
        # The top first where it certifies the bottleneck; a live model's levels are only the flat
        # table's (its z takes others), so plain bisection there: the top is rarely reached.
        k = hi if hi == top and model.exact_levels else (lo + hi + 1) // 2
        found = bisection.trial(k, min(budget, clock.remaining() - COST_RESERVE * limit))
        if found is None and name in OPTIMIZING and clock.remaining() > COST_RESERVE * limit:
            found = bisection.feasible(name, min(budget, clock.remaining() - COST_RESERVE * limit), k)
        if found is not None:
            lo = max(found, k)
        else:
            hi = k - 1
    out.certified = _certified(model, out.bottleneck, levels)
    out.floor = settings.floor(out.bottleneck, model.min_margin)
    return _optimize(runner, settings, name, out, {"bottleneck path": bisection.best}, bisection.paths)


class _Bisection:
    """The feasibility trials of the bottleneck search: ``best`` the path of the largest min z found,
    ``paths`` (min z, states, terms) of every trial's path."""

    def __init__(self, runner: _Runner, out: SearchResult, levels: list[float], settings: ObjectiveSettings):
        self.runner, self.out, self.levels, self.settings = runner, out, levels, settings
        self.best: list[tuple] | None = None
        self.paths: list[tuple[float, list[tuple], MotionCost]] = []

    def trial(self, k: int, budget: float) -> int | None:
        """Try ``levels[k]`` for ``budget`` (the clock's unit): the index of the found path's own min z,
        or None."""
        runner, clock = self.runner, self.runner.clock
        runner.threshold = self.levels[k]
        started, wall = clock.elapsed(), clock.wall()
        direct = runner.direct() or runner.lifted([self.best, *runner.pairs])
        states = max(direct, key=lambda item: item[1])[0] if direct else \
            runner.run("RRTConnect", StabilityObjective(runner.si, runner.model, runner.run_context), budget)
        return self._record(k, states, started, wall)

    def feasible(self, name: str, budget: float, k: int = 0) -> int | None:
        """Run the optimizing planner ``name`` at ``levels[k]`` with the length objective (the length
        strategy's, under the model's lift level where it has one, its path then lifted) until its
        first path, for at most ``budget``: as :meth:`trial`. RRT*'s one tree reaches narrow
        passages (a corridor's turn) where RRTConnect's two trees, joined by Dubins curves, fail."""
        runner, clock, level = self.runner, self.runner.clock, self.levels[k]
        started, wall = clock.elapsed(), clock.wall()
        relax = runner.model.lift_level(level)
        runner.threshold = level if relax is None else relax
        objective = MotionCostObjective(runner.si, runner.model, length_only(self.settings), runner.run_context)
        states = runner.run(name, objective, budget, lambda: True)  # stop at the first path
        runner.threshold = level
        if states is not None and relax is not None:
            lifted = runner.lifted([runner.simplify(states, self.settings)[0]])
            states = lifted[0][0] if lifted else None
        return self._record(k, states, started, wall)

    def _record(self, k: int, states: list[tuple] | None, started: float, wall: float) -> int | None:
        """Note the trial of ``levels[k]`` begun at ``started`` (the clock's unit) and ``wall`` [s]
        that gave the path ``states`` (or None): the index of its own min z, or None."""
        runner, out, levels, clock = self.runner, self.out, self.levels, self.runner.clock
        found = None
        z = None
        if states is not None:
            valid, z, terms = runner.evaluate(states)
            if valid:  # always, unless the planner returned a motion the validator never saw
                found = max(j for j, level in enumerate(levels) if level <= z * (1 + 1e-12))
                clock.first(out)
                self.paths.append((z, states, terms))
                if self.best is None or z > out.bottleneck:
                    self.best, out.bottleneck = states, z
        out.trials.append(Trial(levels[k], found is not None, z if found is not None else None,
                                clock.wall() - wall, clock.elapsed() - started, clock.counted))
        return found


def _certified(model: MarginModel, z: float, levels: list[float]) -> bool:
    """A path at the model's largest level, where its levels are every z a motion can have (a live
    model's z can take others: it certifies nothing)."""
    return bool(levels) and model.exact_levels and z >= levels[-1]


def _optimize(runner: _Runner, settings: ObjectiveSettings, name: str, out: SearchResult,
              candidates: dict[str, list[tuple] | None],
              earlier: list[tuple[float, list[tuple], MotionCost]] = ()) -> SearchResult:
    """Minimize the motion cost with every motion at ``out.floor`` or above, until the time is up:
    the scenario's planner with the cost objective (optimizing planners), then RRTConnect restarts;
    their paths and ``candidates``, each simplified; the cheapest is ``out``'s path. ``earlier``:
    (min z, states, cost terms) of paths found before (the bisection's, at lower levels), kept as
    they are, for :func:`_keep_cheapest` to fall back on.

    Restarts, because under a high floor valid motions are sparse (arcs only, say): RRT* and BIT*
    then often find no path at all where RRTConnect's two trees meet within a few milliseconds.
    """
    model, clock = runner.model, runner.clock
    runner.threshold = out.floor
    phase = _CostPhase(runner, settings, out)
    phase.found += [(z, settings.total(terms), states, terms) for z, states, terms in earlier]
    for source, states in candidates.items():
        phase.consider(source, states)
    for states, _ in runner.direct():
        phase.consider("direct motion", states)
    for states, _ in runner.lifted(runner.pairs):
        phase.consider("lifted direct motion", states)
    relax = model.lift_level(out.floor) is not None
    # Time kept for checking the cheapest paths at the plan file's poses (live models evaluate z there).
    reserve = model.written_reserve * clock.limit
    if name in OPTIMIZING and not runner.stopped() and clock.remaining() > reserve:
        phase.run(name, name, (clock.remaining() - reserve) * (PLANNER_SHARE if candidates else 1.0), relax)
    restarts = 0
    while not runner.stopped() and clock.remaining() > reserve:
        restarts += 1
        budget = max(RESTART_SHARE * clock.limit, 4 * out.first_solution_at if out.first_solution_at > 0 else 0.0)
        phase.run("RRTConnect", "RRTConnect restarts", min(budget, clock.remaining() - reserve), relax)
    out.restarts = restarts
    _keep_cheapest(runner, out, phase.found, settings)
    return out


class _CostPhase:
    """The cost phase of :func:`_optimize`: ``found`` (min z, cost, states, terms) of every path
    simplified at the floor."""

    def __init__(self, runner: _Runner, settings: ObjectiveSettings, out: SearchResult):
        self.runner, self.settings, self.out = runner, settings, out
        self.found: list[tuple[float, float, list[tuple], MotionCost]] = []

    def consider(self, source: str, states: list[tuple] | None) -> None:
        """Simplify the path ``states`` (from ``source``) and keep it if valid at the floor; a better
        bottleneck than the bisection's raises the floor."""
        runner, out, settings = self.runner, self.out, self.settings
        if states is None:
            return
        states, (valid, z, terms) = runner.simplify(states, settings)
        if not valid:
            return
        cost = settings.total(terms)
        runner.clock.first(out)
        out.candidates[source] = min(cost, out.candidates.get(source, math.inf))
        self.found.append((z, cost, states, terms))
        if out.strategy == "bottleneck" and z > out.bottleneck:  # a better bottleneck than the bisection's
            out.bottleneck = z
            out.certified = _certified(runner.model, z, out.levels)
            out.floor = runner.threshold = settings.floor(z, runner.model.min_margin)

    def poll(self) -> None:
        """Note the first solution's time."""
        self.runner.clock.first(self.out)

    def run(self, planner: str, source: str, budget: float, relaxed: bool) -> None:
        """One run of ``planner`` for ``budget`` (the clock's unit) under the floor, or (``relaxed``) under the
        model's lift level, its path simplified there and then lifted to the floor; its path is
        considered as from ``source``."""
        runner, out, model = self.runner, self.out, self.runner.model
        level = model.lift_level(out.floor) if relaxed else None
        if level is not None:
            runner.threshold = level
        objective = MotionCostObjective(runner.si, model, self.settings, runner.run_context) \
            if planner in OPTIMIZING else StabilityObjective(runner.si, model, runner.run_context)
        states = runner.run(planner, objective, budget, self.poll)
        if level is None:
            self.consider(source, states)
            return
        if states is not None:
            states = runner.simplify(states, self.settings)[0]
        runner.threshold = out.floor
        for lifted, _ in runner.lifted([states]):
            self.consider(f"{source}, lifted", lifted)


def _keep_cheapest(runner: _Runner, out: SearchResult, found: list[tuple[float, float, list[tuple], MotionCost]],
                   settings: ObjectiveSettings) -> None:
    """``out``'s path: of the ``found`` (min z, cost, states, terms) at ``out.floor`` or above, the
    cheapest also free at the plan file's denser poses (the model's ``written_free`` under the run).

    If none at the floor is (the floor rose to a path that grazes an obstacle between two checks),
    the bottleneck search keeps the path of the largest min z that is, and lowers its bottleneck
    and floor to that path's: a plan found is never thrown away (``settings`` gives the floor)."""
    model, run = runner.model, runner.run_context
    kept = sorted((item for item in found if item[0] >= out.floor), key=lambda item: item[1])
    chosen = next((item for item in kept if model.written_free(item[2], run)), None)
    if chosen is None and out.strategy == "bottleneck":  # those at the floor were all refused above
        below = sorted((item for item in found if item[0] < out.floor), key=lambda item: (-item[0], item[1]))
        chosen = next((item for item in below if model.written_free(item[2], run)), None)
        if chosen is not None:
            out.bottleneck = chosen[0]
            out.certified = _certified(model, chosen[0], out.levels)
            out.floor = settings.floor(chosen[0], model.min_margin)
    if chosen is not None:
        out.min_z, _, out.states, out.terms = chosen
        runner.threshold = out.floor
    if math.isnan(out.bottleneck) and out.states is not None:
        out.bottleneck = out.min_z


def _lexicographic(runner: _Runner, settings: ObjectiveSettings, name: str) -> SearchResult:
    """The lexicographic objective optimized directly by planner ``name``, its path simplified."""
    model = runner.model
    out = SearchResult("lexicographic", levels=model.levels())
    runner.threshold = 0.0
    objective = LexicographicObjective(runner.si, model, settings, runner.run_context)

    states = runner.run(name, objective, runner.clock.remaining(), lambda: runner.clock.first(out))
    if states is None:
        return out
    _, z, _ = runner.evaluate(states)
    out.bottleneck = z
    out.certified = _certified(model, z, out.levels)
    out.floor = settings.floor(z, model.min_margin)
    runner.threshold = out.floor  # simplified as the other strategies' paths
    states, (valid, z, terms) = runner.simplify(states, settings)
    if valid:
        out.states, out.min_z, out.terms = states, z, terms
        out.candidates["planner path"] = settings.total(terms)
    return out


def _length(runner: _Runner, settings: ObjectiveSettings, name: str) -> SearchResult:
    """The shortest path with z >= min_margin: the cost is the length alone."""
    out = SearchResult("length", levels=runner.model.levels())
    out.floor = runner.model.min_margin
    return _optimize(runner, length_only(settings), name, out, {})


def length_only(settings: ObjectiveSettings) -> ObjectiveSettings:
    """``settings`` with every cost term but the length weighed 0."""
    return replace(settings, rotation_weight=0.0, replacement_cost=0.0, tumble_cost=0.0, pivot_phase_cost=0.0)


@contextlib.contextmanager
def stop_on_sigint(flag: list[bool]):
    """Set ``flag[0]`` on SIGINT (Ctrl-C) during the block, and raise KeyboardInterrupt after the
    block has ended normally; ``flag`` (a one-item list) is what the block gets.

    Python runs signal handlers in the main thread between bytecodes, and OMPL's solve() calls
    Python (the termination condition each iteration, the checkers and the objective), so the
    handler runs within milliseconds of the signal (measured: well under 0.1 s). Without this,
    KeyboardInterrupt would be raised inside whichever callback runs and unwind through OMPL's C++
    stack; with it, the termination condition reports "stop", solve() returns normally, and the
    interrupt is raised afterwards. Only the default handler in the main thread is replaced (a
    program's own handler, or planning in a thread, is left alone).
    """
    if threading.current_thread() is not threading.main_thread() or \
            signal.getsignal(signal.SIGINT) is not signal.default_int_handler:
        yield flag
        return

    def handler(signum, frame) -> None:
        flag[0] = True

    previous = signal.signal(signal.SIGINT, handler)
    try:
        yield flag
    finally:
        signal.signal(signal.SIGINT, previous)
    if flag[0]:
        raise KeyboardInterrupt
