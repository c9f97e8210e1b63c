"""The motion cost of a plan: pushed length, turning, re-placements, tumbles and pivot phases.

Plans maximize the minimum z first (the bottleneck); among paths whose minimum is within the
scenario's ``z_tolerance`` of the best, they minimize

    cost = length [m] + rotation_weight [m/rad] · turning [rad]
           + replacement_cost · re-placements + tumble_cost · tumbles + pivot_phase_cost · pivot phases [m]

The weights are the ``[objective]`` table of a scenario (:class:`ObjectiveSettings`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

from stability.errors import GrasplessError
from stability.documents import check_keys
from stability.validation import check_number, shown

#: How a plan is searched: the bottleneck search then the motion cost (default), one
#: lexicographic objective optimized directly, or the motion cost alone with z >= min_margin.
STRATEGIES = ("bottleneck", "lexicographic", "length")
OBJECTIVE_KEYS = {"strategy", "z_tolerance", "rotation_weight", "replacement_cost", "tumble_cost", "pivot_phase_cost"}
#: Defaults of the weights, times the object's size [m] (rotation_weight: [m/rad] per metre of size).
DEFAULT_WEIGHTS = {"rotation_weight": 1.0, "replacement_cost": 2.0, "tumble_cost": 5.0, "pivot_phase_cost": 0.2}


@dataclass(frozen=True)
class MotionCost:
    """The motion-cost terms of a motion or a path (they add up along a path)."""

    length: float = 0.0  # [m] pushed (COM path) or walked by pivoting
    turning: float = 0.0  # [rad] |rotation| of the object about the vertical, summed
    replacements: int = 0  # pusher or hold changes at rest
    tumbles: int = 0
    pivot_phases: int = 0  # tilts and turns of pivot motions

    def __add__(self, other: MotionCost) -> MotionCost:
        return MotionCost(self.length + other.length, self.turning + other.turning,
                          self.replacements + other.replacements, self.tumbles + other.tumbles,
                          self.pivot_phases + other.pivot_phases)

    def to_dict(self, settings: ObjectiveSettings) -> dict[str, Any]:
        """The plan file's ``cost``: the terms, and their ``total`` [m] weighted by ``settings``."""
        return {"length_m": round(float(self.length), 9), "turning_rad": round(float(self.turning), 9),
                "replacements": self.replacements, "tumbles": self.tumbles, "pivot_phases": self.pivot_phases,
                "total": round(float(settings.total(self)), 9)}


def path_cost(terms) -> MotionCost:
    """The sum of ``terms``, an iterable of :class:`MotionCost` (a zero cost when it is empty)."""
    out = MotionCost()
    for t in terms:
        out = out + t
    return out


@dataclass(frozen=True)
class ObjectiveSettings:
    """The ``[objective]`` table of a scenario: the search strategy, the z tolerance and the weights."""

    strategy: str = "bottleneck"
    z_tolerance: float = 1e-6  # relative: paths with min z >= (1 - z_tolerance) · best tie on z
    rotation_weight: float = 1.0  # [m/rad]
    replacement_cost: float = 2.0  # [m] per pusher (or hold) re-placement at rest
    tumble_cost: float = 5.0  # [m] per tumble
    pivot_phase_cost: float = 0.2  # [m] per pivot phase (tilt or turn)

    def total(self, c: MotionCost) -> float:
        """The cost [m] of the terms ``c``."""
        return (c.length + self.rotation_weight * c.turning + self.replacement_cost * c.replacements
                + self.tumble_cost * c.tumbles + self.pivot_phase_cost * c.pivot_phases)

    def floor(self, best: float, min_margin: float) -> float:
        """The z a motion must keep once the best bottleneck ``best`` is known: ``best`` less the
        relative ``z_tolerance``, and at least ``min_margin`` (the scenario's)."""
        if math.isinf(best):
            return max(min_margin, 0.0) if best < 0 else math.inf
        return max(min_margin, best * (1.0 - self.z_tolerance))

    def to_dict(self) -> dict[str, Any]:
        """The plan file's ``objective``: the strategy, the z tolerance and the weights [m]."""
        return {"strategy": self.strategy, "z_tolerance": self.z_tolerance, "rotation_weight_m_per_rad":
                self.rotation_weight, "replacement_cost_m": self.replacement_cost, "tumble_cost_m": self.tumble_cost,
                "pivot_phase_cost_m": self.pivot_phase_cost}


def check_strategy(value: Any, field: str) -> str:
    """``value`` if it is one of :data:`STRATEGIES`, else a :class:`GrasplessError` on ``field``."""
    if value not in STRATEGIES:
        raise GrasplessError(f"Expected one of {', '.join(map(repr, STRATEGIES))}, got {shown(value)}", field)
    return value


def objective_settings(table: dict, size: float) -> ObjectiveSettings:
    """The checked ``[objective]`` table ``table``; weights default to :data:`DEFAULT_WEIGHTS` ×
    ``size`` [m] (the object's size)."""
    check_keys(table, OBJECTIVE_KEYS)
    strategy = check_strategy(table.get("strategy", "bottleneck"), "strategy")
    tolerance = check_number(table.get("z_tolerance", 1e-6), "z_tolerance", minimum=0.0)
    if not tolerance < 1:
        raise GrasplessError(f"Expected a relative tolerance in [0, 1), got {tolerance:g}", "z_tolerance")
    weights = {key: check_number(table.get(key, factor * size), key, minimum=0.0)
               for key, factor in DEFAULT_WEIGHTS.items()}
    return ObjectiveSettings(strategy, tolerance, **weights)
