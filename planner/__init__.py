"""graspless.planner: OMPL planning that maximizes the minimum stability z along the path.

The plugin for a user's own OMPL set-up (:mod:`planner.objective`)::

    from planner import StabilityObjective, StabilityValidityChecker, StabilityMotionValidator, make_planner

and push planning from scenario files::

    from planner import load_scenario, plan
    result = plan(load_scenario("examples/scenarios/paper_push.toml"))
    result.solved, result.min_z, result.to_dict()

The names are imported on first use (OMPL, Pinocchio and coal take about a second), so that the
console script can answer Ctrl-C during that second with one line.
"""

from __future__ import annotations

import importlib
import os
import sys

_EXPORTS = {
    "FEASIBILITY": "objective",
    "OPTIMIZING": "objective",
    "REFUSED": "objective",
    "StabilityMotionValidator": "objective",
    "StabilityObjective": "objective",
    "StabilityValidityChecker": "objective",
    "make_planner": "objective",
    "Plan": "planning",
    "plan": "planning",
    "PushModel": "push",
    "Placement": "scenario",
    "Scenario": "scenario",
    "load_scenario": "scenario",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'planner' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])


def entry() -> None:
    """The ``graspless`` console script: :func:`planner.cli.entry`, with Ctrl-C during its imports
    answered like Ctrl-C during its work (one line, exit 130)."""
    try:
        from .cli import entry as run
    except KeyboardInterrupt:
        print("graspless: interrupted", file=sys.stderr)
        os._exit(130)
    run()
