"""The margin model of a scenario: the z table, live z, or the multi-mode model."""

from __future__ import annotations

from planner.models.live import LiveStabilityModel
from planner.models.modes import ModeModel
from planner.models.push import PushModel
from planner.plugin.model import MarginModel
from planner.scenarios.modes import ModeScenario
from planner.scenarios.push import Scenario


def push_model(scenario: Scenario) -> PushModel:
    """The margin model of the push ``scenario``: the z table (``[planning] stability = "table"``)
    or live z (``"live"``, :class:`planner.models.live.LiveStabilityModel`)."""
    return LiveStabilityModel(scenario) if scenario.stability == "live" else PushModel(scenario)


def build_model(scenario: Scenario | ModeScenario, progress: bool = False) -> MarginModel:
    """The margin model of a push or a multi-mode ``scenario`` (:func:`push_model`, or
    :class:`planner.models.modes.ModeModel`, whose z tables show a progress bar with ``progress``)."""
    if isinstance(scenario, ModeScenario):
        return ModeModel(scenario, progress)
    return push_model(scenario)
