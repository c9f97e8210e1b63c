"""The margin model: what the OMPL plugin asks of a model of the object's motions, and the run
context that one planning run changes.

A *margin model* is fixed once built (its z tables, its geometry); what a planning run changes
lives in a :class:`RunContext` that the search (and a user's own set-up) passes to the model's
queries: the z floor motions must keep, the current planner run's deadline, the command's end
and a budget of work units. The protocol, in the order a planner meets it:

- ``space(bounds=None) -> ob.CompoundStateSpace``: ``compound(planar, Discrete)`` within the
  scenario's bounds [m] (or ``bounds``). The models check whole motions themselves (the motion
  validator asks :meth:`MarginModel.check`), sampling them at one ``resolution`` [m] (the
  scenario's ``collision_step``: no point of the object, a pusher or a finger moves more than
  that between two checked poses), so OMPL's own interpolating validator is not used;
- ``state(space, values, keep) -> ob.State`` and ``values(state) -> (x, y, angle, discrete)``;
- ``endpoints() -> Endpoints``: the candidate start and goal state values, the goal region's
  threshold and what to say when none is valid;
- ``state_valid(state)``, ``state_margin(state)`` (for :class:`planner.plugin.checkers.StabilityValidityChecker`);
- ``check(a, b, run) -> (valid, margin, MotionCost)`` on state values: valid when collision-free
  and ``margin`` may be used under ``run`` (:meth:`RunContext.admits`); ``motion_margin(s1, s2)``
  and ``motion_terms(s1, s2)`` on OMPL states (for the objectives);
- ``sample(a, b)``: the poses of the motion from ``a`` to ``b`` at the model's ``resolution``;
- ``cost_bound(s1, s2)``, ``levels()`` (the distinct z a motion can have, sorted),
  ``exact_levels`` (whether those are every z), ``min_margin``;
- for the search's refinements, optional with the defaults of :class:`MarginModel`:
  ``lift(states, run)`` (raise a path to ``run.threshold``), ``lift_level(floor)``,
  ``written_free(states, run)`` (the path holds at the plan file's denser poses) and
  ``written_reserve`` (the share of the time kept for that);
- ``segments(states, run)``: the plan's parts of a path, for the plan file (:mod:`planner.plans`).

:class:`MarginModel` holds the shared part; ``planner.PushModel``, ``planner.LiveStabilityModel``
and ``planner.ModeModel`` derive from it. A user's own model derives from it too and gives the
abstract methods.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from ompl import base as ob

import stability
from stability import Problem, Result

from planner.plugin.cost import MotionCost

#: Distance of one discrete step in the planner's metric, times the object's size.
DISCRETE_WEIGHT = 10.0


@dataclass
class RunContext:
    """What one planning run changes (the search's Data beside the model's Model).

    ``threshold``: motions whose margin is below it are not valid (the bottleneck search raises
    it); ``deadline``: past it the motion validator refuses every motion (the current planner
    run's end), in the run's unit (:meth:`now`); ``end`` [s, perf_counter]: past it the models
    refuse motions they have not evaluated yet (the command's end: the checks between planner
    runs poll no clock); ``budget``: the most work units the run may spend (None: no cap), where
    one unit is a motion check (counted in ``checks``), a motion cost an objective computes (in
    ``costs``) or a planner iteration (a poll of OMPL's termination condition, in ``polls``).

    With a budget the run is *counted*: its deadlines are in work units, not seconds, so a seeded
    run makes the same choices on any machine and under any load.
    """

    threshold: float = 0.0
    deadline: float | None = None
    end: float | None = None
    budget: int | None = None
    checks: int = 0
    costs: int = 0
    polls: int = 0

    @property
    def counted(self) -> bool:
        """Whether the run's deadlines are in work units (it has a budget) rather than seconds."""
        return self.budget is not None

    @property
    def work(self) -> int:
        """The work units spent: motion checks, motion costs and planner iterations."""
        return self.checks + self.costs + self.polls

    def now(self) -> float:
        """The run's clock: :attr:`work` when :attr:`counted`, else ``time.perf_counter()`` [s]."""
        return self.work if self.counted else time.perf_counter()

    def spent(self) -> bool:
        """Whether the budget is spent (False without one)."""
        return self.budget is not None and self.work >= self.budget

    def admits(self, margin: float, min_margin: float) -> bool:
        """Whether a motion of z ``margin`` may be used: z >= ``min_margin``, > 0 and >= the threshold."""
        return margin >= min_margin and margin > 0 and margin >= self.threshold

    def bound(self, min_margin: float) -> float:
        """The least margin :meth:`admits` (with ``min_margin``), as a number: max(threshold, min_margin, 0)."""
        return max(self.threshold, min_margin, 0.0)

    def ended(self) -> bool:
        """Whether the command's ``end`` has passed (False without one)."""
        return self.end is not None and time.perf_counter() > self.end

    def refuses(self) -> bool:
        """Whether the motion validator refuses every motion now: past the ``deadline``, or the
        ``budget`` spent."""
        return (self.deadline is not None and self.now() > self.deadline) or self.spent()


@dataclass(frozen=True)
class Endpoints:
    """A model's start and goal: candidate state values (x, y, angle, discrete) of each, the goal
    region's ``threshold`` (a distance in the space's metric) and the messages for a start or a
    goal of which no candidate is valid (``start_error``, ``goal_error``)."""

    starts: list[tuple]
    goals: list[tuple]
    threshold: float
    start_error: str
    goal_error: str


class MarginModel:
    """The margin-model protocol's shared part: states, spaces, the validity rule and the search's
    optional refinements (see the module). Subclasses give ``space``, ``endpoints``, ``check``,
    ``state_valid``, ``state_margin``, ``motion_margin``, ``motion_terms``, ``cost_bound``,
    ``levels``, ``min_margin``, ``sample`` and ``segments``.
    """

    #: The least z any motion must keep (a scenario's ``min_margin``).
    min_margin: float = 0.0
    #: ``levels()`` are every z a motion can have (a certified bottleneck then is the best).
    exact_levels: bool = True
    #: The share of a search's time kept for :meth:`written_free` (live models evaluate z there).
    written_reserve: float = 0.0
    #: Whether the object can be pushed onto terrain: planning then starts from the z table's path.
    terrain: bool = False
    checks: int = 0  # motion validity requests
    evaluations: int = 0  # motions evaluated (cache misses)

    @staticmethod
    def values(state) -> tuple[float, float, float, int]:
        """(x, y, angle, discrete) copied out of ``state``, an OMPL ``compound(SE2, Discrete)``
        state (states are temporary views)."""
        se2 = state[0]
        return se2.getX(), se2.getY(), se2.getYaw(), int(state[1].value)

    @staticmethod
    def state(space, values: tuple, keep: list | None = None):
        """A new state of ``space`` (a ``compound(SE2 or Dubins, Discrete)``) at ``values``
        ``(x, y, angle [rad], discrete)``, appended to ``keep`` when given (OMPL states must outlive
        what uses them)."""
        s = space.allocState()
        s[0].setXY(float(values[0]), float(values[1]))
        s[0].setYaw(wrap_yaw(float(values[2])))
        s[1].value = int(values[3])
        if keep is not None:
            keep.append(s)
        return s

    def margin_ok(self, margin: float, run: RunContext) -> bool:
        """Whether a motion of z ``margin`` may be used under ``run`` (:meth:`RunContext.admits` with
        the model's ``min_margin``)."""
        return run.admits(margin, self.min_margin)

    def motion_valid(self, s1, s2, run: RunContext) -> bool:
        """Whether the motion from OMPL state ``s1`` to ``s2`` is valid under ``run`` (:meth:`check`);
        counted in ``checks`` and in the run's."""
        self.checks += 1
        run.checks += 1
        return self.check(self.values(s1), self.values(s2), run)[0]

    def check(self, a: tuple, b: tuple, run: RunContext) -> tuple[bool, float, MotionCost]:
        """(valid, margin, cost terms) of the motion from ``a`` to ``b``, state values
        (x, y, angle, discrete) as :meth:`values` gives them, under ``run``."""
        raise NotImplementedError

    def lift(self, states: list[tuple], run: RunContext) -> list[tuple] | None:
        """``states`` raised to ``run``'s threshold by the model's own means, or None (default: none)."""
        return None

    def lift_level(self, floor: float) -> float | None:
        """The least threshold whose paths :meth:`lift` may raise to ``floor`` (default: None)."""
        return None

    def written_free(self, states: list[tuple], run: RunContext) -> bool:
        """Whether the path ``states`` holds at the plan file's poses under ``run`` (default: True)."""
        return True


def wrap_yaw(angle: float) -> float:
    """``angle`` [rad] in [-π, π): OMPL's SO2 bounds refuse +π itself (``math.remainder`` gives
    +π for odd multiples of π: a goal facing -x was then "invalid bounds" and skipped)."""
    wrapped = math.remainder(angle, 2 * math.pi)
    return -math.pi if wrapped >= math.pi else wrapped


def discrete_space(planar, bounds, count: int, size: float) -> ob.CompoundStateSpace:
    """``compound(planar, Discrete(count))``: the ``planar`` space (an ``SE2StateSpace`` or a
    ``DubinsStateSpace``) bounded by ``bounds`` [[x_min, x_max], [y_min, y_max]] [m], and ``count``
    discrete values (placements or holds), one step weighing :data:`DISCRETE_WEIGHT` times
    ``size`` [m], the object's.

    OMPL needs a discrete range of positive extent: with one value, index 1 exists but is never valid.
    """
    limits = ob.RealVectorBounds(2)
    for axis in range(2):
        limits.setLow(axis, float(bounds[axis][0]))
        limits.setHigh(axis, float(bounds[axis][1]))
    planar.setBounds(limits)
    space = ob.CompoundStateSpace()
    space.addSubspace(planar, 1.0)
    space.addSubspace(ob.DiscreteStateSpace(0, max(count - 1, 1)), DISCRETE_WEIGHT * size)
    return space


def margin_of(result: Result) -> float:
    """z of ``result`` as a number for comparisons: an infeasible motion is -inf (never chosen,
    never valid)."""
    return result.z if result.feasible else -math.inf


#: What a scenario's ``[measure] objective`` plans on: the sampled z, or the stability radius r*,
#: and its name in the plans' outputs.
MEASURE_OBJECTIVES = ("z", "radius")
MEASURE_LABELS = {"z": "z", "radius": "r*"}
#: Relative tolerance of r* when planning on it.
RADIUS_TOL = 1e-6


def measure_margin(problem: Problem, objective: str = "z") -> float:
    """The margin a planner compares for ``problem``: with ``objective`` ``"z"``, z of the problem's
    directions, or with ``"radius"``, the certified lower bound of r* over every direction
    (:func:`stability.radius`, to :data:`RADIUS_TOL`); -inf when infeasible."""
    if objective == "radius":
        r = stability.radius(problem, tol=RADIUS_TOL)
        return r.lo if r.feasible else -math.inf
    return margin_of(stability.evaluate(problem))

