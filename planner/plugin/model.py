"""The margin model: what the OMPL plugin asks of a model of the object's motions.

A *margin model* has

- ``state_margin(state) -> float``: z of a state (its clearance),
- ``motion_margin(s1, s2) -> float``: the minimum z along the motion from ``s1`` to ``s2``,
- ``state_valid(state) -> bool`` and ``motion_valid(s1, s2) -> bool`` (for the checkers);

and, for the motion-cost objectives and the bottleneck search (:mod:`planner.plugin.search`),

- ``check(a, b) -> (valid, margin, MotionCost)`` on state values (x, y, angle, discrete),
- ``motion_terms(s1, s2) -> MotionCost``: the motion's length, turning, re-placements, ...,
- ``cost_bound(s1, s2) -> float``: a lower bound of any motion's cost between the two states,
- ``levels() -> list[float]``: the distinct z a motion can have, sorted,
- ``threshold``: motions with a smaller margin are not valid (the search sets it), and
  ``deadline``: past it the motion validator refuses every motion.

:class:`MarginModel` holds what the models share; ``planner.PushModel`` and
``planner.models.modes.ModeModel`` derive from it. The checkers and objectives only call the
methods, so any object that has them works in a hand-written OMPL set-up.
"""

from __future__ import annotations

import math

import stability
from stability import Problem, Result

from planner.plugin.cost import MotionCost


class MarginModel:
    """The margin-model protocol's shared part: the threshold, the deadline, the validity rule.

    Subclasses give ``check``, ``state_valid``, ``state_margin``, ``motion_margin``,
    ``motion_terms``, ``cost_bound``, ``levels`` and ``min_margin``.
    """

    #: Motions are valid only with a margin at least this (and min_margin): the bottleneck search sets it.
    threshold: float = 0.0
    #: [s, perf_counter] after which the motion validator refuses every motion (set per planner run).
    deadline: float | None = None
    #: The least z any motion must keep (a scenario's ``min_margin``).
    min_margin: float = 0.0
    checks: int = 0  # motion validity requests
    #: ``levels()`` are every z a motion can have (a certified bottleneck then is the best).
    exact_levels: bool = True

    @staticmethod
    def values(state) -> tuple[float, float, float, int]:
        """(x, y, angle, discrete) copied out of ``state``, an OMPL ``compound(SE2, Discrete)``
        state (states are temporary views)."""
        se2 = state[0]
        return se2.getX(), se2.getY(), se2.getYaw(), int(state[1].value)

    def margin_ok(self, margin: float) -> bool:
        """Whether a motion of z ``margin`` may be used: z >= min_margin, > 0 and >= the threshold."""
        return margin >= self.min_margin and margin > 0 and margin >= self.threshold

    def motion_valid(self, s1, s2) -> bool:
        """Whether the motion from OMPL state ``s1`` to ``s2`` is valid (:meth:`check`); counted in
        ``checks``."""
        self.checks += 1
        return self.check(self.values(s1), self.values(s2))[0]

    def check(self, a: tuple, b: tuple) -> tuple[bool, float, MotionCost]:
        """(valid, margin, cost terms) of the motion from ``a`` to ``b``, state values
        (x, y, angle, discrete) as :meth:`values` gives them."""
        raise NotImplementedError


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
