"""Plan files: :func:`plan_text` writes one (checked), :func:`read_plan` reads one (checked), and
:func:`check_plan` is the one check of both, the writer's and the viewer's: every field the viewer
reads, every number within the limits of docs/formats/plan.md (:data:`MAX_POSITION`,
:data:`MAX_REACH`, ``stability.validation.MAX_MAGNITUDE``), so that the page's float32 and
float16 hold it."""

from __future__ import annotations

import json
import math
from typing import Any

from stability import GrasplessError
from stability.documents import read_text
from stability.validation import MAX_MAGNITUDE

#: The modes of a plan file's segments.
MODES = ("push", "tumble", "pivot")
#: Farthest position [m] of a pose (the object's, a finger base's) from the origin: the page holds poses in float32.
MAX_POSITION = 1e6
#: Farthest contact or pusher point [m] from the COM, and finger base from the object: the page holds
#: contact points and finger links in float16 in the object's frame (largest 65504).
MAX_REACH = 1e4


def plan_text(data: dict[str, Any]) -> str:
    """The plan file's text of the plan dict ``data`` (``to_dict()`` of a plan): checked by
    :func:`check_plan` (a :class:`GrasplessError` names the field beyond the limits), then JSON,
    indented by one, with a final newline."""
    check_plan(data)
    return json.dumps(data, indent=1) + "\n"


def read_plan(path: str) -> dict[str, Any]:
    """The plan file ``path`` (JSON) as a dict, checked by :func:`check_plan`; errors name the file."""
    text = read_text(path, "the plan file")
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GrasplessError(f"Expected a JSON plan file, got invalid JSON ({exc.msg}, line {exc.lineno})",
                             None, path) from None
    except (ValueError, RecursionError) as exc:  # integers beyond Python's 4300 digits, nesting too deep
        raise GrasplessError(f"Expected a JSON plan file, got one Python cannot read ({str(exc)[:80]})",
                             None, path) from None
    check_plan(plan, path)
    return plan


def check_plan(data: Any, source: str | None = None) -> None:
    """Check every field of the plan file's contents ``data`` that the viewer reads (the error names
    the field and the file ``source``): the segments with their poses, z, pusher or fingers, forces
    and weakest pose; a pivot's phases, finger bases and joint angles at every pose; the rests.
    Every number within the limits of docs/formats/plan.md (:data:`MAX_POSITION`,
    :data:`MAX_REACH`, ``MAX_MAGNITUDE``), so that the page's float32 and float16 hold it. A plan
    without segments (not solved) passes: the viewer refuses it, having nothing to show."""
    check = _Checker(source)
    plan = check.table(data, None)
    if plan.get("min_z", None) is not None:
        check.z(plan["min_z"], "min_z")
    for i, r in enumerate(check.items(plan.get("rests", []), "rests")):
        r = check.table(r, f"rests[{i}]")
        check.pose(r.get("pose"), f"rests[{i}].pose")
        check.z(r.get("z"), f"rests[{i}].z")
        check.forces(r.get("forces"), f"rests[{i}].forces")
    for i, s in enumerate(check.items(plan.get("segments"), "segments")):
        _check_segment(check, check.table(s, f"segments[{i}]"), f"segments[{i}]")


class _Checker:
    """The checks of one plan file's values, each failing with a :class:`GrasplessError` that
    names the field and the file ``source``."""

    def __init__(self, source: str | None) -> None:
        self.source = source

    def fail(self, message: str, field: str | None) -> None:
        raise GrasplessError(message, field, self.source)

    def table(self, value: Any, field: str | None) -> dict:
        if not isinstance(value, dict):
            self.fail(f"Expected a table, got {_kind(value)}", field)
        return value

    def items(self, value: Any, field: str, count: int | None = None) -> list:
        if not isinstance(value, list) or (count is not None and len(value) != count):
            self.fail(f"Expected a list{'' if count is None else f' of {count}'}, got "
                      f"{_kind(value) if not isinstance(value, list) else f'{len(value)} items'}", field)
        return value

    def vector(self, value: Any, field: str, size: int, limit: float = MAX_MAGNITUDE) -> None:
        if not (isinstance(value, list) and len(value) == size and all(_finite(v) for v in value)):
            self.fail(f"Expected {size} finite numbers", field)
        if max(abs(v) for v in value) > limit:
            self.fail(f"Expected {size} numbers of magnitude at most {limit:g}, got {max(abs(v) for v in value):.3g}",
                      field)

    def pose(self, value: Any, field: str) -> None:
        """[x, y, z] within MAX_POSITION and a unit quaternion (to 1e-3)."""
        self.vector(value, field, 7, MAX_POSITION)
        norm = math.sqrt(sum(v * v for v in value[3:]))
        if abs(norm - 1.0) > 1e-3:
            self.fail(f"Expected a pose [x, y, z, qx, qy, qz, qw] with a unit quaternion, got one of norm {norm:.3g}",
                      field)

    def z(self, value: Any, field: str) -> None:
        if not (value is None or value in ("inf", "-inf") or _finite(value)):
            self.fail('Expected a z: a number, "inf", "-inf" or null', field)
        if _finite(value) and abs(value) > MAX_MAGNITUDE:  # the page holds z in float32
            self.fail(f'Expected a z of magnitude at most {MAX_MAGNITUDE:g} (or "inf", "-inf", null), '
                      f'got {abs(value):.3g}', field)

    def text(self, value: Any, field: str) -> None:
        if not isinstance(value, str):
            self.fail(f"Expected a string, got {_kind(value)}", field)

    def index(self, value: Any, field: str, first: int, count: int, what: str) -> None:
        if not (isinstance(value, int) and not isinstance(value, bool) and first <= value < count):
            self.fail(f"Expected {what} in {first} .. {count - 1}", field)

    def forces(self, value: Any, field: str) -> None:
        if value is None:
            return
        for j, c in enumerate(self.items(self.table(value, field).get("contacts"), f"{field}.contacts")):
            c = self.table(c, f"{field}.contacts[{j}]")
            points = self.items(c.get("points_in_object"), f"{field}.contacts[{j}].points_in_object")
            pushes = self.items(c.get("forces_in_object"), f"{field}.contacts[{j}].forces_in_object", len(points))
            for k, (p, f) in enumerate(zip(points, pushes)):
                self.vector(p, f"{field}.contacts[{j}].points_in_object[{k}]", 3, MAX_REACH)  # [m] from the COM
                self.vector(f, f"{field}.contacts[{j}].forces_in_object[{k}]", 3)


def _check_segment(check: _Checker, s: dict, field: str) -> None:
    """One segment: its mode, poses, z (and ``pose_z``), forces at each pose, weakest pose and the
    fields of its mode."""
    if s.get("mode") not in MODES:
        check.fail(f"Expected one of {', '.join(map(repr, MODES))}", f"{field}.mode")
    poses = check.items(s.get("poses"), f"{field}.poses")
    if not poses:
        check.fail("Expected a non-empty list of poses", f"{field}.poses")
    for k, p in enumerate(poses):
        check.pose(p, f"{field}.poses[{k}]")
    check.z(s.get("z"), f"{field}.z")
    if "pose_z" in s:
        for k, v in enumerate(check.items(s["pose_z"], f"{field}.pose_z", len(poses))):
            check.z(v, f"{field}.pose_z[{k}]")
    for k, f in enumerate(check.items(s.get("forces", [None] * len(poses)), f"{field}.forces", len(poses))):
        check.forces(f, f"{field}.forces[{k}]")
    if s.get("weakest") is not None:
        w = check.table(s["weakest"], f"{field}.weakest")
        check.index(w.get("pose"), f"{field}.weakest.pose", 0, len(poses), "a pose index")
        check.z(w.get("z"), f"{field}.weakest.z")
        if w.get("limiting_disturbance_in_object") is not None:
            check.vector(w["limiting_disturbance_in_object"], f"{field}.weakest.limiting_disturbance_in_object", 6)
    if s["mode"] == "push":
        _check_push(check, s, field)
    elif s["mode"] == "tumble":
        _check_tumble(check, s, field)
    else:
        _check_pivot(check, s, field, len(poses))


def _check_push(check: _Checker, s: dict, field: str) -> None:
    """A push's kind and pusher: its placement, points and normal."""
    pusher = check.table(s.get("pusher"), f"{field}.pusher")
    for k, p in enumerate(check.items(pusher.get("points_in_object"), f"{field}.pusher.points_in_object")):
        check.vector(p, f"{field}.pusher.points_in_object[{k}]", 3, MAX_REACH)
    check.vector(pusher.get("normal_in_object"), f"{field}.pusher.normal_in_object", 3)
    check.text(s.get("kind"), f"{field}.kind")
    check.text(pusher.get("placement"), f"{field}.pusher.placement")


def _check_tumble(check: _Checker, s: dict, field: str) -> None:
    """A tumble's faces and its fingers' points."""
    support = check.table(s.get("support"), f"{field}.support")
    fingers = check.items(s.get("fingers"), f"{field}.fingers")
    check.text(support.get("from_face"), f"{field}.support.from_face")
    check.text(support.get("to_face"), f"{field}.support.to_face")
    for j, f in enumerate(fingers):
        check.vector(check.table(f, f"{field}.fingers[{j}]").get("p_in_object"), f"{field}.fingers[{j}].p_in_object",
                     3, MAX_REACH)


def _check_pivot(check: _Checker, s: dict, field: str, count: int) -> None:
    """A pivot's face, its phases (in order, their finger bases within :data:`MAX_REACH` of the
    object at every pose of the phase) and its fingers' robots and joint angles at each of the
    ``count`` poses."""
    from robots.loaders import ROBOTS, finger_visuals

    support = check.table(s.get("support"), f"{field}.support")
    fingers = check.items(s.get("fingers"), f"{field}.fingers")
    check.text(support.get("face"), f"{field}.support.face")
    if not fingers:
        check.fail("Expected the pivot's fingers", f"{field}.fingers")
    phases = check.items(s.get("phases"), f"{field}.phases")
    if not phases:
        check.fail("Expected the pivot's phases (their finger bases)", f"{field}.phases")
    starts: list[int] = []
    for k, phase in enumerate(phases):
        phase = check.table(phase, f"{field}.phases[{k}]")
        start, first = phase.get("first_pose"), starts[-1] if starts else 0
        if not (isinstance(start, int) and not isinstance(start, bool) and first <= start < count
                and (k > 0 or start == 0)):
            check.fail(f"Expected the index of the phase's first pose, in order, in {first} .. {count - 1}",
                       f"{field}.phases[{k}].first_pose")
        starts.append(start)
        for j, base in enumerate(check.items(phase.get("finger_bases"), f"{field}.phases[{k}].finger_bases",
                                             len(fingers))):
            check.pose(base, f"{field}.phases[{k}].finger_bases[{j}]")
    poses = s["poses"]
    for k, (start, end) in enumerate(zip(starts, starts[1:] + [count])):
        for j, base in enumerate(phases[k]["finger_bases"]):
            # The links go to the page in the object's frame: base to object plus the arm (all joints revolute).
            far = max((math.dist(base[:3], p[:3]) for p in poses[start:end]), default=0.0)
            if far > MAX_REACH:
                check.fail(f"Expected a finger base within {MAX_REACH:g} m of the object at every pose of its phase, "
                           f"got {far:.3g} m", f"{field}.phases[{k}].finger_bases[{j}]")
    for j, f in enumerate(fingers):
        f = check.table(f, f"{field}.fingers[{j}]")
        robot = f.get("robot")
        if not isinstance(robot, str) or robot not in ROBOTS:
            check.fail(f"Unknown robot; expected one of {', '.join(sorted(ROBOTS))}", f"{field}.fingers[{j}].robot")
        q = f.get("q")
        if not isinstance(q, list) or len(q) != count:
            check.fail(f"Expected the finger's joint angles at each of the {count} poses, got "
                       f"{'none' if not isinstance(q, list) else len(q)}", f"{field}.fingers[{j}].q")
        dof = finger_visuals(robot)[0].nq
        for k, angles in enumerate(q):
            check.vector(angles, f"{field}.fingers[{j}].q[{k}]", dof)


def _kind(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _finite(value: Any) -> bool:
    """A finite number (a JSON integer too large for a float is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= 1e300 if isinstance(value, int) else math.isfinite(value)


__all__ = ["MAX_POSITION", "MAX_REACH", "MODES", "check_plan", "plan_text", "read_plan"]
