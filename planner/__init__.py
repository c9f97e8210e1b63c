"""graspless.planner: OMPL planning that maximizes the minimum stability z along the path.

Its rooms:

- :mod:`planner.plugin`: the OMPL plugin: the margin-model protocol, objectives, checkers,
  planner choice, spaces and problem definitions, the bottleneck search;
- :mod:`planner.models`: motion models (push, tumble, pivot, multi-mode), margin models each;
- :mod:`planner.geometry`: planar poses, Dubins paths, faces of the object;
- :mod:`planner.scenarios`: scenario files (push, multi-mode);
- :mod:`planner.plans`: planning a scenario (one :func:`planner.plan`, one :class:`planner.Plan`),
  plan files and plan pictures;
- :mod:`planner.outputs`: benchmark experiments and figures of sweeps and benchmarks;
- :mod:`planner.cli`: the ``graspless`` command, one module per command.

The plugin for a user's own OMPL set-up (a margin model owns its space and endpoints; what a
user implements for a model of their own is :class:`planner.MarginModel`)::

    from planner import MarginModel, RunContext, StabilityMotionValidator, StabilityObjective, StabilityValidityChecker

and planning from scenario files, push and multi-mode alike::

    from planner import load_any_scenario, plan
    result = plan(load_any_scenario("examples/scenarios/paper_push.toml"))
    result.solved, result.min_z, result.to_dict()

The names are imported on first use (OMPL, Pinocchio and coal take about a second), so that the
console script can answer Ctrl-C during that second with one line.
"""

from __future__ import annotations

import importlib
import os
import sys

_EXPORTS = {
    "FEASIBILITY": "plugin.planners",
    "OPTIMIZING": "plugin.planners",
    "REFUSED": "plugin.planners",
    "make_planner": "plugin.planners",
    "StabilityMotionValidator": "plugin.checkers",
    "StabilityValidityChecker": "plugin.checkers",
    "StabilityObjective": "plugin.objective",
    "MotionCostObjective": "plugin.objective",
    "MarginModel": "plugin.model",
    "RunContext": "plugin.model",
    "Endpoints": "plugin.model",
    "discrete_space": "plugin.model",
    "MotionCost": "plugin.cost",
    "Plan": "plans.plan",
    "plan": "plans.plan",
    "build_model": "models.build",
    "PushModel": "models.push",
    "LiveStabilityModel": "models.live",
    "ModeModel": "models.modes",
    "Placement": "scenarios.push",
    "Scenario": "scenarios.push",
    "load_scenario": "scenarios.push",
    "ModeScenario": "scenarios.modes",
    "load_mode_scenario": "scenarios.modes",
    "load_any_scenario": "scenarios.modes",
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
        from planner.cli import entry as run
    except KeyboardInterrupt:
        print("graspless: interrupted", file=sys.stderr)
        os._exit(130)
    run()
