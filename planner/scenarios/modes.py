"""Multi-mode scenario files: a push scenario with ``modes``, ``[tumble]`` and ``[pivot]`` tables,
and ``face`` in ``[start]`` and ``[goal]``."""

from __future__ import annotations

import copy
import dataclasses
import math
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

import robots
from robots.scene_file import expect_table, load_document, nested
from stability.errors import GrasplessError
from stability.documents import check_keys
from stability.validation import check_integer, check_number, check_vector, shown

from planner.geometry import faces as fc
from planner.scenarios.push import Scenario, check_rests, read_scenario


MODES = ("push", "tumble", "pivot")


MODE_KEYS = frozenset({"modes", "tumble", "pivot"})
TUMBLE_KEYS = {"friction", "samples"}
PIVOT_KEYS = {"tilt", "max_turn", "samples", "fingers"}
PIVOT_FINGER_KEYS = {"robot", "face", "height", "base", "control", "force", "friction", "q0"}


@dataclass(frozen=True)
class PivotFinger:
    """One holding finger, relative to the pivot edge.

    ``face`` is ``"back"`` (the side face opposite the tilt: it stops the object falling back)
    or ``"front"`` (the side face above the edge); ``height`` the contact's height as a fraction
    of the object's height at rest (0 < h < 1), centred along the edge; ``base_in_hold`` [m] the
    base position in the hold frame; ``force`` [N] the pressing force of a force-controlled
    finger along the face's inward normal.
    """

    robot: str
    face: str
    height: float
    base_in_hold: np.ndarray
    control: str = "position"
    force: float = 0.0
    friction: float = 0.5
    q0: np.ndarray | None = None  # IK start: picks the branch (e.g. the elbow away from the object)


@dataclass(frozen=True, eq=False)
class ModeScenario:
    """A multi-mode scenario: the push scenario of the start face plus the faces and the modes."""

    base: Scenario
    pusher: dict  # the [pusher] table, to place pushers on every face
    modes: tuple[str, ...]
    start_face: fc.Face
    goal_face: fc.Face
    tumble_friction: float
    tumble_samples: int
    pivot_fingers: tuple[PivotFinger, ...]
    pivot_tilt: float  # [rad]
    pivot_max_turn: float  # [rad]
    pivot_samples: int

    @property
    def source(self) -> str | None:
        """The scenario file's name (its base's ``source``; None: read from a dict without a name)."""
        return self.base.source


def is_mode_scenario(data: dict) -> bool:
    """Whether the document ``data`` (a file's top-level mapping) is a multi-mode scenario: it has
    ``modes``."""
    return isinstance(data, dict) and "modes" in data


def load_mode_scenario(source: str | PathLike | dict, *, name: str | None = None) -> ModeScenario:
    """Read a multi-mode scenario (a push scenario with ``modes``, optional ``[tumble]`` and
    ``[pivot]`` tables, and ``face`` in ``[start]`` and ``[goal]``) from ``source``: a file's path
    (TOML or JSON) or its top-level mapping; ``name`` is the file that errors name for a mapping."""
    return load_document(source, _mode_scenario, name)


def base_scenario(scenario: Scenario | ModeScenario) -> Scenario:
    """The push scenario of ``scenario``: itself, or a mode scenario's ``base`` (the object, the
    environment, the bounds, start and goal)."""
    return scenario.base if isinstance(scenario, ModeScenario) else scenario


def load_any_scenario(source: str | PathLike | dict, *, name: str | None = None) -> Scenario | ModeScenario:
    """Read a push or a multi-mode scenario (:func:`is_mode_scenario` tells them apart) from
    ``source``: a file's path (TOML or JSON) or its top-level mapping; ``name`` is the file that
    errors name for a mapping."""
    return load_document(source, _any_scenario, name)


def _any_scenario(data: dict, source: str | None) -> Scenario | ModeScenario:
    return _mode_scenario(data, source) if is_mode_scenario(data) else read_scenario(data, source)


def _mode_scenario(data: dict, source: str | None) -> ModeScenario:
    data = copy.deepcopy(data)
    faces_wanted = {}
    for key in ("start", "goal"):
        table = expect_table(data.get(key, {}), key)
        faces_wanted[key] = table.pop("face", "-z")
    base = read_scenario(data, source, MODE_KEYS, rests=False)
    shape = base.object.shape
    start_face = fc.find_face(shape, faces_wanted["start"], "start.face")
    goal_face = fc.find_face(shape, faces_wanted["goal"], "goal.face")
    if base.stability == "live":
        for field, pose, face in (("start", base.start, start_face), ("goal", base.goal, goal_face)):
            check_rests(dataclasses.replace(base.scene, object=fc.face_object(base.object, face)), {field: pose})
    modes = data["modes"]
    if not isinstance(modes, list) or not modes or any(m not in MODES for m in modes) or len(set(modes)) != len(modes):
        raise GrasplessError(
            f"Expected a list of distinct modes out of {', '.join(map(repr, MODES))}, got {shown(modes)}", "modes")
    tumble = expect_table(data.get("tumble", {}), "tumble")
    nested(lambda t: check_keys(t, TUMBLE_KEYS), tumble, "tumble")
    pivot = expect_table(data.get("pivot", {}), "pivot")
    nested(lambda t: check_keys(t, PIVOT_KEYS), pivot, "pivot")
    fingers = _pivot_fingers(pivot) if "pivot" in modes else ()
    tilt, max_turn = _pivot_angles(pivot)
    return ModeScenario(
        base=dataclasses.replace(base, source=source),
        pusher=dict(data["pusher"]),
        modes=tuple(modes),
        start_face=start_face,
        goal_face=goal_face,
        tumble_friction=check_number(tumble.get("friction", data["pusher"].get("friction", 0.5)), "tumble.friction",
                                     minimum=0.0),
        tumble_samples=check_integer(tumble.get("samples", 13), "tumble.samples", minimum=3, maximum=1000),
        pivot_fingers=fingers,
        pivot_tilt=tilt,
        pivot_max_turn=max_turn,
        pivot_samples=check_integer(pivot.get("samples", 9), "pivot.samples", minimum=2, maximum=1000),
    )


def _pivot_fingers(pivot: dict) -> tuple[PivotFinger, ...]:
    """The two holding fingers of the ``[pivot]`` table ``pivot``, checked."""
    items = pivot.get("fingers")
    if not isinstance(items, list) or len(items) != 2:
        raise GrasplessError("Expected two [[pivot.fingers]] tables (the fingers that hold a pivot)",
                             "pivot.fingers")
    return tuple(check_pivot_finger(expect_table(f, f"pivot.fingers[{i}]"), f"pivot.fingers[{i}]")
                 for i, f in enumerate(items))


def _pivot_angles(pivot: dict) -> tuple[float, float]:
    """The tilt [rad] and the largest turn [rad] of the ``[pivot]`` table ``pivot``, checked."""
    tilt = check_number(pivot.get("tilt", 0.15), "pivot.tilt", minimum=0.0, strict=True)
    if not tilt < math.pi / 2:
        raise GrasplessError(f"Expected a tilt below pi/2 rad, got {tilt:g}", "pivot.tilt")
    max_turn = check_number(pivot.get("max_turn", 0.4), "pivot.max_turn", minimum=0.0, strict=True)
    if not max_turn <= math.pi / 2:
        raise GrasplessError(f"Expected a largest turn of at most pi/2 rad, got {max_turn:g}", "pivot.max_turn")
    return tilt, max_turn


def check_pivot_finger(data: dict[str, Any], field: str) -> PivotFinger:
    """The :class:`PivotFinger` of the ``[[pivot.fingers]]`` table ``data``,
    checked; errors name its keys under ``field`` (e.g. ``"pivot.fingers[0]"``)."""
    check_keys(data, PIVOT_FINGER_KEYS)
    for key in ("robot", "face", "base"):
        if key not in data:
            raise GrasplessError("Missing required field", f"{field}.{key}")
    robot = data["robot"]
    if not isinstance(robot, str) or robot not in robots.ROBOTS:
        raise GrasplessError(f"Unknown robot {shown(robot)}; known: {', '.join(robots.ROBOTS)}", f"{field}.robot")
    face = data["face"]
    if face not in ("back", "front"):
        raise GrasplessError(f"Expected 'back' or 'front', got {face!r}", f"{field}.face")
    control = data.get("control", "position")
    if control not in ("position", "force"):
        raise GrasplessError(f"Expected 'position' or 'force', got {control!r}", f"{field}.control")
    height = check_number(data.get("height", 0.8), f"{field}.height", minimum=0.0, strict=True)
    if not height < 1:
        raise GrasplessError(f"Expected a height fraction in (0, 1), got {height:g}", f"{field}.height")
    force = check_number(data.get("force", 0.0), f"{field}.force", minimum=0.0)
    if control == "force" and force == 0:
        raise GrasplessError("Expected a positive pressing force [N] for a force-controlled finger", f"{field}.force")
    q0 = data.get("q0")
    if q0 is not None:
        q0 = robots.load_finger(robot).check_configuration(q0, f"{field}.q0")
    return PivotFinger(robot, face, height, check_vector(data["base"], f"{field}.base", 3), control, force,
                       check_number(data.get("friction", 0.5), f"{field}.friction", minimum=0.0), q0)
