"""Push-planning scenarios (TOML): the object, the table and obstacles, the pusher and its
placements, start and goal poses on the table, the minimum margin and the planner settings.

See ``examples/scenarios/paper_push.toml`` for every key with its unit.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np

from robots import Environment, RigidObject, Scene
from robots.scene_file import (document_header, environment_from_dict, expect_table, load_document, nested,
                               object_from_dict)
from stability.contacts import MAX_EDGES
from stability.errors import GrasplessError
from stability.documents import check_keys
from stability.validation import check_integer, check_number, check_vector, shown

from planner.plugin.cost import ObjectiveSettings, objective_settings
from planner.plugin.model import MEASURE_OBJECTIVES
from planner.plugin.problem import check_seed

TOP_KEYS = {"description", "planner", "time", "budget", "seed", "min_margin", "object", "environment", "pusher", "start",
            "goal", "planning", "measure", "objective"}
PUSHER_KEYS = {"type", "friction", "spacing", "height", "radius", "placements", "edges"}
PUSHER_TYPES = ("one_point", "two_point", "line")
POSE_KEYS = {"x", "y", "yaw"}
GOAL_KEYS = POSE_KEYS | {"position_tolerance", "yaw_tolerance"}
PLANNING_KEYS = {"bounds", "turning_radius", "collision_step", "range", "stability"}
BOUNDS_KEYS = {"x", "y"}
PLACEMENT_KEYS = {"face", "offset", "spacing"}
#: How z is found while planning: the z table (exact on one flat table) or live at each sampled pose.
STABILITY_MODELS = ("table", "live")
MEASURE_KEYS = {"half_lines", "edges", "directions", "pieces", "objective"}
#: Horizontal side faces: ``|n_z|`` below this.
VERTICAL_TOL = 1e-9
#: [s] Longest planning time a scenario or ``--time`` may ask for: a day (a plan that needs more is
#: a scenario to change, and a typo of 1e300 must not run for ever).
MAX_TIME_S = 86_400.0
#: Pusher placements: the z table evaluates up to 14 problems per placement before planning, and the
#: search checks every start placement against every goal placement before any planner runs.
MAX_PLACEMENTS = 16
#: The largest search budget (motion checks and planner iterations) a scenario or ``--budget`` may ask for.
MAX_BUDGET = 10**9


def check_budget(value: Any, field: str) -> int:
    """``value`` as a search budget: an integer of work units (motion checks and planner iterations),
    1 .. :data:`MAX_BUDGET`; errors name ``field``."""
    return check_integer(value, field, minimum=1, maximum=MAX_BUDGET)


def check_time(value: Any, field: str) -> float:
    """``value`` as a planning time [s]: positive, at most :data:`MAX_TIME_S`; errors name ``field``."""
    seconds = check_number(value, field, minimum=0.0, strict=True)
    if seconds > MAX_TIME_S:
        raise GrasplessError(f"Expected a planning time of at most {MAX_TIME_S:g} s (a day), got {seconds:g}", field)
    return seconds


@dataclass(frozen=True)
class Placement:
    """Where the pusher touches the object: on one side face, in the object frame at the COM.

    ``points_in_object`` [m] are the pusher points (one, two, or the two ends of a line contact);
    ``normal_in_object`` is the face's inward normal, the direction the pusher pushes.
    """

    name: str
    kind: str
    points_in_object: np.ndarray
    normal_in_object: np.ndarray

    @property
    def heading_offset(self) -> float:
        """Angle [rad] of the push direction from the object's x axis."""
        return math.atan2(self.normal_in_object[1], self.normal_in_object[0])


@dataclass(frozen=True, eq=False)
class Scenario:
    """A push-planning problem, checked. Poses are ``(x, y, yaw)`` of the object's COM on the table."""

    description: str
    scene: Scene
    pusher_kind: str
    pusher_friction: float
    pusher_radius: float  # [m] collision sphere of each pusher point
    pusher_edges: int
    placements: tuple[Placement, ...]
    start: np.ndarray
    goal: np.ndarray
    position_tolerance: float  # [m]
    yaw_tolerance: float  # [rad]
    bounds: np.ndarray  # [[x_min, x_max], [y_min, y_max]] of the COM [m]
    min_margin: float
    planner: str
    time: float  # [s]
    seed: int
    turning_radius: float | None  # [m]; None: chosen from the stability of the arcs
    collision_step: float  # [m] along a motion between collision checks
    range: float | None = None  # [m] longest motion a tree planner adds; None: OMPL's default
    source: str | None = None
    objective: ObjectiveSettings = ObjectiveSettings()  # the [objective] table
    stability: str = "table"  # "table" (PushModel) or "live" (LiveStabilityModel)
    measure: str = "z"  # what is planned on: "z" (the directions' z) or "radius" (r*, stability.radius)
    budget: int | None = None  # the search's work units (motion checks and planner iterations); None: time only

    @property
    def object(self) -> RigidObject:
        """The object (in the object frame), the scene's."""
        return self.scene.object

    @property
    def environment(self) -> Environment:
        """The table and the obstacles, the scene's."""
        return self.scene.environment

    @property
    def rest_height(self) -> float:
        """z [m] of the COM when the object rests on its bottom face on the table."""
        table = self.environment.table
        return (table.height if table is not None else 0.0) - float(self.object.shape.vertices[:, 2].min())


def load_scenario(source: str | PathLike | dict, *, name: str | None = None) -> Scenario:
    """Read a scenario from ``source``: a file's path (``.toml``, or JSON) or a dict with the same
    keys; ``name`` is the file that errors (and :attr:`Scenario.source`) name for a dict."""
    return load_document(source, read_scenario, name)


def read_scenario(data: dict, source: str | None, extra: frozenset[str] = frozenset(), rests: bool = True) -> Scenario:
    """The checked :class:`Scenario` of a scenario document ``data`` (the file's top-level
    mapping), read from the file ``source`` (None: none; kept as :attr:`Scenario.source`).

    ``extra``: further top-level keys a caller reads itself (the mode scenarios' tables);
    ``rests``: whether to check the live model's rest at the start and the goal (on the object's
    bottom face; a mode scenario checks its own faces)."""
    description = document_header(data, TOP_KEYS | extra, ("object", "environment", "pusher", "start", "goal"))
    obj, measure, scene = _scene(data)
    pusher = expect_table(data["pusher"], "pusher")
    kind, friction, radius, edges, placements = nested(lambda p: pusher_placements(p, obj), pusher, "pusher")
    start = nested(lambda p: _pose(p, POSE_KEYS), expect_table(data["start"], "start"), "start")
    goal_table = expect_table(data["goal"], "goal")
    goal = nested(lambda p: _pose(p, GOAL_KEYS), goal_table, "goal")
    size = obj.shape.size
    position_tolerance, yaw_tolerance = _tolerances(goal_table, size)
    planning = _planning(expect_table(data.get("planning", {}), "planning"), start, goal, size)
    measure_objective = nested(lambda m: _measure_objective(m, planning["stability"], extra), measure, "measure")
    objective = nested(lambda t: objective_settings(t, size), expect_table(data.get("objective", {}), "objective"),
                       "objective")
    scenario = Scenario(
        description=description,
        scene=scene,
        pusher_kind=kind,
        pusher_friction=friction,
        pusher_radius=radius,
        pusher_edges=edges,
        placements=placements,
        start=start,
        goal=goal,
        position_tolerance=position_tolerance,
        yaw_tolerance=yaw_tolerance,
        source=source,
        objective=objective,
        measure=measure_objective,
        **_run_settings(data),
        **planning,
    )
    check_terrain(scenario, rests)
    return scenario


def _scene(data: dict) -> tuple[RigidObject, dict, Scene]:
    """The object, the ``[measure]`` table and the scene of the scenario document ``data``, checked."""
    obj = nested(object_from_dict, expect_table(data["object"], "object"), "object")
    nested(check_prism, obj, "object")
    environment = nested(environment_from_dict, expect_table(data["environment"], "environment"), "environment")
    if environment.table is None:
        raise GrasplessError("Expected a table to push on, got none", "environment.table")
    measure = expect_table(data.get("measure", {}), "measure")
    nested(lambda m: check_keys(m, MEASURE_KEYS), measure, "measure")
    scene = nested(
        lambda m: Scene(obj, environment, edges=m.get("edges", 12), surface="rotation",
                        half_lines=m.get("half_lines", 4), directions=m.get("directions", "paper76"),
                        pieces=m.get("pieces", "union")),
        measure,
        "measure",
    )
    return obj, measure, scene


def _tolerances(goal_table: dict, size: float) -> tuple[float, float]:
    """The goal's position [m] and yaw [rad] tolerances (``size`` [m]: the object's), checked."""
    position_tolerance = nested(
        lambda g: check_number(g.get("position_tolerance", 0.01 * size), "position_tolerance", minimum=0.0, strict=True),
        goal_table, "goal")
    yaw_tolerance = nested(
        lambda g: check_number(g.get("yaw_tolerance", 0.05), "yaw_tolerance", minimum=0.0, strict=True),
        goal_table, "goal")
    return position_tolerance, yaw_tolerance


def _run_settings(data: dict) -> dict[str, Any]:
    """The planner, minimum margin, time [s], budget and seed of the scenario document ``data``, checked in
    that order."""
    planner = data.get("planner", "RRTstar")
    if not isinstance(planner, str):
        raise GrasplessError(f"Expected a planner name, got {type(planner).__name__}", "planner")
    return {"planner": planner, "min_margin": check_number(data.get("min_margin", 0.0), "min_margin", minimum=0.0),
            "time": check_time(data.get("time", 10.0), "time"),
            "budget": None if data.get("budget") is None else check_budget(data["budget"], "budget"),
            "seed": check_seed(data.get("seed", 0), "seed")}


def _measure_objective(measure: dict, stability: str, extra: frozenset[str]) -> str:
    """``[measure] objective``: "z" (the default) or "radius", which only table pushes plan on (r*
    costs 10 to 500 ms per problem: fine for the push tables, not for a state's live z or the
    tumble and pivot tables)."""
    objective = measure.get("objective", "z")
    if objective not in MEASURE_OBJECTIVES:
        raise GrasplessError(f"Expected one of {list(MEASURE_OBJECTIVES)}, got {shown(objective)}", "objective")
    if objective == "radius" and (stability == "live" or extra):
        raise GrasplessError(
            "Expected objective = 'radius' only in a push scenario with stability = 'table': r* takes 10 to 500 ms "
            "per problem, too slow for live z and the tumble and pivot tables", "objective")
    return objective


def _planning(table: dict, start: np.ndarray, goal: np.ndarray, size: float) -> dict[str, Any]:
    """The ``[planning]`` table's Scenario fields (``size`` [m]: the object's, the scale of the checks)."""
    nested(lambda p: check_keys(p, PLANNING_KEYS), table, "planning")
    bounds = nested(lambda p: _bounds(p.get("bounds"), start, goal, size), table, "planning")
    diagonal = float(np.linalg.norm(bounds[:, 1] - bounds[:, 0]))
    turning = table.get("turning_radius", "auto")
    if turning != "auto":
        turning = check_number(turning, "planning.turning_radius", minimum=0.0, strict=True)
        if not 1e-3 * size <= turning <= 10 * diagonal:
            raise GrasplessError(
                f"Expected a turning radius between 1e-3 x the object's size and 10 x the bounds' diagonal "
                f"({1e-3 * size:.3g} .. {10 * diagonal:.3g} m), got {turning:g}",
                "planning.turning_radius",
            )
    else:
        turning = None
    step = check_number(table.get("collision_step", 0.05 * size), "planning.collision_step", minimum=0.0, strict=True)
    if not 1e-3 * size <= step <= size:
        raise GrasplessError(
            f"Expected a collision step between 1e-3 and 1 x the object's size ({1e-3 * size:.3g} .. {size:.3g} m), "
            f"got {step:g}",
            "planning.collision_step",
        )
    stability = table.get("stability", "table")
    if stability not in STABILITY_MODELS:
        raise GrasplessError(f"Expected one of {', '.join(map(repr, STABILITY_MODELS))}, got {shown(stability)}",
                             "planning.stability")
    reach = table.get("range")
    if reach is not None:
        reach = check_number(reach, "planning.range", minimum=0.0, strict=True)
    return {"bounds": bounds, "turning_radius": turning, "collision_step": step, "stability": stability, "range": reach}


def check_terrain(sc: Scenario, rests: bool = True) -> None:
    """Check what the scenario ``sc`` needs of the terrain: friction patches inside the bounds (a z
    table knows one μ: patches need ``stability = "live"``), and for the live model obstacles
    that do not overlap (which surface supports the object would be ambiguous) and (``rests``) a
    stable rest at the start and the goal."""
    patches = sc.environment.table.patches
    if patches and sc.stability != "live":
        raise GrasplessError('Expected [planning] stability = "live" with friction patches (a z table assumes the '
                             "table's one coefficient everywhere)", "environment.table.patches")
    low, high = sc.bounds[:, 0], sc.bounds[:, 1]
    for i, patch in enumerate(patches):
        poly = patch.polygon_in_world
        if np.any(poly < low - 1e-9) or np.any(poly > high + 1e-9):
            raise GrasplessError(
                f"Expected a friction patch on the table inside the planning bounds x {low[0]:g} .. {high[0]:g}, "
                f"y {low[1]:g} .. {high[1]:g} [m], got corners out to {np.round(poly.min(axis=0), 6).tolist()} .. "
                f"{np.round(poly.max(axis=0), 6).tolist()}", f"environment.table.patches[{i}].polygon")
    if sc.stability != "live":
        return
    scene = sc.scene
    names = [o.name for o in sc.environment.obstacles]
    for c in scene.obstacle_collisions():
        raise GrasplessError(
            f"Expected obstacles that do not overlap (which one supports the object there would be ambiguous), got "
            f"{c.first!r} {c.depth:.3g} m inside {c.second!r}", f"environment.obstacles[{names.index(c.first)}]")
    if rests:
        check_rests(scene, {"start": sc.start, "goal": sc.goal})


def check_rests(scene: Scene, poses: dict[str, np.ndarray]) -> None:
    """Check a stable rest of the ``scene``'s object (its bottom face down) at each planar pose
    (x, y, yaw) [m, m, rad] of ``poses``, a dict from the pose's field (``"start"``) to the pose;
    the error names the field."""
    for field, pose in poses.items():
        rest = scene.rest(*map(float, pose))
        if not rest.stable:
            raise GrasplessError(f"Expected the object to rest stably here, got no stable rest: {rest.reason}", field)


def check_prism(obj: RigidObject) -> None:
    """Check that the object ``obj`` can slide on a flat bottom face and be pushed on vertical side
    faces: its faces are horizontal or vertical in the object frame, one of them facing down."""
    normals = obj.shape.facet_normals
    vertical = np.abs(normals[:, 2]) < VERTICAL_TOL
    flat = np.abs(np.abs(normals[:, 2]) - 1) < VERTICAL_TOL
    if not np.all(vertical | flat) or not np.any(normals[:, 2] < -0.5):
        raise GrasplessError(
            "Expected a box or a convex prism standing on its base (faces horizontal or vertical in the object frame)",
            "shape",
        )


def _pose(data: dict, keys: set[str]) -> np.ndarray:
    check_keys(data, keys)
    for key in ("x", "y"):
        if key not in data:
            raise GrasplessError("Missing required field [m]", key)
    return np.array([check_number(data["x"], "x"), check_number(data["y"], "y"),
                     check_number(data.get("yaw", 0.0), "yaw")])


def _bounds(value: Any, start: np.ndarray, goal: np.ndarray, size: float) -> np.ndarray:
    if value is None:  # the box around start and goal, with room to turn
        low = np.minimum(start[:2], goal[:2]) - 3 * size
        high = np.maximum(start[:2], goal[:2]) + 3 * size
        return np.column_stack([low, high])
    table = expect_table(value, "bounds")
    check_keys(table, BOUNDS_KEYS)
    out = []
    for axis in ("x", "y"):
        if axis not in table:
            raise GrasplessError("Missing required field [min, max] [m]", f"bounds.{axis}")
        lo, hi = check_vector(table[axis], f"bounds.{axis}", 2)
        if not lo < hi:
            raise GrasplessError(f"Expected min < max, got [{lo:g}, {hi:g}]", f"bounds.{axis}")
        out.append([lo, hi])
    return np.array(out)


def pusher_placements(data: dict, obj: RigidObject) -> tuple[str, float, float, int, tuple[Placement, ...]]:
    """The ``[pusher]`` table ``data`` of a scenario, checked, for the object ``obj``: the pusher's
    kind, friction coefficient, radius [m], friction-cone edges and its placements on the side
    faces (``"auto"``: centred on each face; errors name the table's keys)."""
    check_keys(data, PUSHER_KEYS)
    kind = data.get("type", "two_point")
    if kind not in PUSHER_TYPES:
        raise GrasplessError(f"Expected one of {', '.join(map(repr, PUSHER_TYPES))}, got {shown(kind)}", "type")
    if "friction" not in data:
        raise GrasplessError("Missing required field (Coulomb coefficient between pusher and object)", "friction")
    friction = check_number(data["friction"], "friction", minimum=0.0)
    size = obj.shape.size
    radius = check_number(data.get("radius", 0.01 * size), "radius", minimum=0.0)
    edges = check_integer(data.get("edges", 12), "edges", minimum=3, maximum=MAX_EDGES)
    zs = obj.shape.vertices[:, 2]
    height = check_number(data.get("height", 0.0), "height")
    if not zs.min() < height < zs.max():
        raise GrasplessError(
            f"Expected a height strictly between the object's bottom and top ({zs.min():g}, {zs.max():g}) [m] in the "
            f"object frame, got {height:g}",
            "height",
        )
    spacing = data.get("spacing", "auto")
    if spacing != "auto":
        spacing = check_number(spacing, "spacing", minimum=0.0, strict=True)
    faces = _side_faces(obj, height)
    wanted = data.get("placements", "auto")
    if wanted == "auto":
        choices, auto = _auto_choices(kind, spacing, faces), True
    else:
        choices, auto = _listed_choices(wanted, kind, spacing, faces), False
    return kind, friction, radius, edges, _fitting_placements(kind, faces, choices, auto)


def _auto_choices(kind: str, spacing: float | str, faces: dict[str, tuple]) -> list[tuple[str, float, float | None]]:
    """The (face, offset, spacing) candidates of ``placements = "auto"``."""
    # Centred on each side face (an off-centre pusher turns the object: z = 0 for a straight
    # push), at two spacings for two points or a line: wider is usually more stable.
    fractions = (None,) if kind == "one_point" else (0.5, 0.75)
    if spacing != "auto" and kind != "one_point":  # a one-point pusher has no spacing (as below)
        fractions = (spacing,)
    return [(label, 0.0, f if spacing != "auto" or f is None else f * width)
            for label, (_, _, _, width) in faces.items() for f in fractions]


def _listed_choices(wanted: Any, kind: str, spacing: float | str,
                    faces: dict[str, tuple]) -> list[tuple[str, float, float | None]]:
    """The (face, offset, spacing) of each listed placement, checked."""
    if not isinstance(wanted, list) or not wanted:
        raise GrasplessError('Expected "auto" or a list of {face = "+x", offset = 0.0, spacing = ...}', "placements")
    if len(wanted) > MAX_PLACEMENTS:
        raise GrasplessError(f"Expected at most {MAX_PLACEMENTS} pusher placements, got {len(wanted)}",
                             "placements")
    choices = []
    for i, item in enumerate(wanted):
        item = expect_table(item, f"placements[{i}]")
        nested(lambda t: check_keys(t, PLACEMENT_KEYS), item, f"placements[{i}]")
        label = item.get("face")
        if not isinstance(label, str) or label not in faces:
            raise GrasplessError(f"Unknown face {shown(label)}; the side faces are {', '.join(faces)}",
                                 f"placements[{i}].face")
        gap = item.get("spacing", spacing)
        gap = 0.5 * faces[label][3] if gap == "auto" else check_number(gap, f"placements[{i}].spacing",
                                                                         minimum=0.0, strict=True)
        choices.append((label, check_number(item.get("offset", 0.0), f"placements[{i}].offset"),
                        None if kind == "one_point" else gap))
    return choices


def _fitting_placements(kind: str, faces: dict[str, tuple], choices: list[tuple[str, float, float | None]],
                        auto: bool) -> tuple[Placement, ...]:
    """The placements of ``choices`` (automatic ones that do not fit dropped), checked: at least one, not too many."""
    placements = []
    for i, (label, offset, gap) in enumerate(choices):
        field = "placements" if auto else f"placements[{i}]"
        placement = _placement(kind, faces[label], label, offset, gap, field, auto)
        if placement is not None:
            placements.append(placement)
    if not placements:
        raise GrasplessError("Expected at least one placement where the pusher fits on a face", "placements")
    if len(placements) > MAX_PLACEMENTS:  # "auto" on many side faces
        raise GrasplessError(
            f"Expected at most {MAX_PLACEMENTS} pusher placements, got {len(placements)} from \"auto\" on "
            f"{len(faces)} side faces: list the placements to use (or give one spacing: one per face)", "placements")
    return tuple(placements)


def _side_faces(obj: RigidObject, height: float) -> dict[str, tuple[np.ndarray, np.ndarray, float, float]]:
    """Vertical faces by label ("+x" ... for a box, "face k" otherwise): (inward normal, point on
    the face at the pusher height, tangent, width [m])."""
    shape = obj.shape
    out = {}
    for k, (n, d) in enumerate(zip(shape.facet_normals, shape.facet_offsets)):
        if abs(n[2]) >= VERTICAL_TOL:
            continue
        on_face = shape.vertices[np.abs(shape.vertices @ n + d) <= 1e-9 * shape.size + 1e-12]
        tangent = np.array([-n[1], n[0], 0.0])
        along = on_face @ tangent
        middle = (along.min() + along.max()) / 2
        point = on_face.mean(axis=0)
        point = point + (middle - point @ tangent) * tangent
        point[2] = height
        label = _face_label(n) if shape.kind == "box" else f"face {k}"
        out[label] = (-n, point, tangent, float(along.max() - along.min()))
    return out


def _face_label(n: np.ndarray) -> str:
    axis = int(np.argmax(np.abs(n)))
    return ("+" if n[axis] > 0 else "-") + "xyz"[axis]


def _placement(kind: str, face: tuple, label: str, offset: float, gap: float | None, field: str,
               auto: bool) -> Placement | None:
    inward, centre, tangent, width = face
    if gap is None:  # one point
        points = [centre + offset * tangent]
        extent = 0.0
        name = f"{label}{offset:+.3f}"
    else:
        points = [centre + (offset - gap / 2) * tangent, centre + (offset + gap / 2) * tangent]
        extent = gap
        name = f"{label}{offset:+.3f}/{gap:.3f}"
    if abs(offset) + extent / 2 > width / 2 * (1 + 1e-9):
        if auto:
            return None  # this automatic candidate does not fit
        raise GrasplessError(
            f"Expected the pusher within face {label!r} (width {width:g} m), got offset {offset:g} with extent {extent:g}",
            field,
        )
    return Placement(name, kind, np.array(points), inward)
