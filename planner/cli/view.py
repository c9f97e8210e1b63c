"""``graspless view PLAN.json -o PLAN.html [--scenario FILE]``: a plan in 3D, one self-contained
HTML file (:mod:`planner.outputs.viewer`)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from stability import GrasplessError
from stability.problem_file import read_document, read_text
from stability.validation import MAX_MAGNITUDE

from planner.cli.files import check_distinct, check_output, write_files

MODES = ("push", "tumble", "pivot")
#: Farthest position [m] of a pose (the object's, a finger base's) from the origin: the page holds poses in float32.
MAX_POSITION = 1e6
#: Farthest contact or pusher point [m] from the COM, and finger base from the object: the page holds
#: contact points and finger links in float16 in the object's frame (largest 65504).
MAX_REACH = 1e4


def run(args: argparse.Namespace) -> int:
    """Run ``graspless view`` on the parsed ``args``: read and check the plan file, load its
    scenario (``--scenario`` or the one the plan names) and write the HTML page; returns 0."""
    output = check_output(args.output, "--output", (".html",), "an HTML")
    plan = _read_plan(args.plan)
    source = args.scenario if args.scenario is not None else plan.get("scenario")
    if not isinstance(source, str) or not source:
        raise GrasplessError("Expected the plan's scenario file: the plan names none, give --scenario FILE",
                             "scenario", args.plan)
    if args.scenario is None and not Path(source).is_file():
        raise GrasplessError(f"Expected the plan's scenario file {source!r}, got no such file (give --scenario FILE)",
                             "scenario", args.plan)
    check_distinct([output], [("plan file", args.plan), ("scenario file", source)])
    scenario = load_any_scenario(source)
    html = page(plan, scenario, Path(source).stem, args.plan)
    write_files([(output, lambda tmp: tmp.write_text(html, encoding="utf-8"))])
    print(f"{args.plan}: {len(plan['segments'])} segments, {sum(len(s['poses']) for s in plan['segments'])} poses "
          f"-> {args.output} ({len(html.encode()) / 1e6:.2f} MB)")
    return 0


def load_any_scenario(source: str):
    """The push scenario of the push or mode scenario file ``source`` (a mode scenario's ``base``)."""
    from planner.scenarios.modes import is_mode_scenario, load_mode_scenario
    from planner.scenarios.push import load_scenario

    document = read_document(source)
    if is_mode_scenario(document):
        return load_mode_scenario(document, name=source).base
    return load_scenario(document, name=source)


def page(plan: dict, scenario, title: str, source: str | None = None) -> str:
    """The viewer page of the checked plan dict ``plan`` on the push ``scenario``, titled
    ``title``; errors name ``source`` (the plan file)."""
    from planner.outputs.viewer import viewer_html

    try:
        return viewer_html(plan, scenario, title)
    except GrasplessError as exc:
        raise exc.within(source=source) from None


def _read_plan(path: str) -> dict[str, Any]:
    """A plan file (JSON), checked where the viewer reads it: segments with their poses, a pivot's
    joint angles at every pose."""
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


def check_plan(plan: Any, source: str | None = None) -> None:
    """Check every field of the plan file's contents ``plan`` that the viewer reads (the error names
    the field and the file ``source``): the segments with their poses, z, pusher or fingers, forces
    and weakest pose; a pivot's phases, finger bases and joint angles at every pose; the rests.
    Every number within the limits of docs/formats/plan.md (``MAX_POSITION``, ``MAX_REACH``,
    ``MAX_MAGNITUDE``), so that the page's float32 and float16 hold it."""

    def fail(message: str, field: str | None) -> None:
        raise GrasplessError(message, field, source)

    def table(value: Any, field: str) -> dict:
        if not isinstance(value, dict):
            fail(f"Expected a table, got {_kind(value)}", field)
        return value

    def items(value: Any, field: str, count: int | None = None) -> list:
        if not isinstance(value, list) or (count is not None and len(value) != count):
            fail(f"Expected a list{'' if count is None else f' of {count}'}, got "
                 f"{_kind(value) if not isinstance(value, list) else f'{len(value)} items'}", field)
        return value

    def vector(value: Any, field: str, size: int, limit: float = MAX_MAGNITUDE) -> None:
        if not (isinstance(value, list) and len(value) == size and all(_finite(v) for v in value)):
            fail(f"Expected {size} finite numbers", field)
        if max(abs(v) for v in value) > limit:
            fail(f"Expected {size} numbers of magnitude at most {limit:g}, got {max(abs(v) for v in value):.3g}", field)

    def pose(value: Any, field: str) -> None:
        """[x, y, z] within MAX_POSITION and a unit quaternion (to 1e-3)."""
        vector(value, field, 7, MAX_POSITION)
        norm = math.sqrt(sum(v * v for v in value[3:]))
        if abs(norm - 1.0) > 1e-3:
            fail(f"Expected a pose [x, y, z, qx, qy, qz, qw] with a unit quaternion, got one of norm {norm:.3g}", field)

    def z(value: Any, field: str) -> None:
        if not (value is None or value in ("inf", "-inf") or _finite(value)):
            fail('Expected a z: a number, "inf", "-inf" or null', field)
        if _finite(value) and abs(value) > MAX_MAGNITUDE:  # the page holds z in float32
            fail(f'Expected a z of magnitude at most {MAX_MAGNITUDE:g} (or "inf", "-inf", null), got {abs(value):.3g}',
                 field)

    def text(value: Any, field: str) -> None:
        if not isinstance(value, str):
            fail(f"Expected a string, got {_kind(value)}", field)

    def forces(value: Any, field: str) -> None:
        if value is None:
            return
        for j, c in enumerate(items(table(value, field).get("contacts"), f"{field}.contacts")):
            c = table(c, f"{field}.contacts[{j}]")
            points = items(c.get("points_in_object"), f"{field}.contacts[{j}].points_in_object")
            pushes = items(c.get("forces_in_object"), f"{field}.contacts[{j}].forces_in_object", len(points))
            for k, (p, f) in enumerate(zip(points, pushes)):
                vector(p, f"{field}.contacts[{j}].points_in_object[{k}]", 3, MAX_REACH)  # [m] from the COM
                vector(f, f"{field}.contacts[{j}].forces_in_object[{k}]", 3)

    plan = table(plan, None)
    if plan.get("min_z", None) is not None:
        z(plan["min_z"], "min_z")
    for i, r in enumerate(items(plan.get("rests", []), "rests")):
        r = table(r, f"rests[{i}]")
        pose(r.get("pose"), f"rests[{i}].pose")
        z(r.get("z"), f"rests[{i}].z")
        forces(r.get("forces"), f"rests[{i}].forces")
    segments = items(plan.get("segments"), "segments")
    if not segments:
        fail("Expected a non-empty list of segments (was the plan solved?)", "segments")
    for i, s in enumerate(segments):
        field = f"segments[{i}]"
        s = table(s, field)
        if s.get("mode") not in MODES:
            fail(f"Expected one of {', '.join(map(repr, MODES))}", f"{field}.mode")
        poses = items(s.get("poses"), f"{field}.poses")
        if not poses:
            fail("Expected a non-empty list of poses", f"{field}.poses")
        for k, p in enumerate(poses):
            pose(p, f"{field}.poses[{k}]")
        z(s.get("z"), f"{field}.z")
        if "pose_z" in s:
            for k, v in enumerate(items(s["pose_z"], f"{field}.pose_z", len(poses))):
                z(v, f"{field}.pose_z[{k}]")
        for k, f in enumerate(items(s.get("forces", [None] * len(poses)), f"{field}.forces", len(poses))):
            forces(f, f"{field}.forces[{k}]")
        if s.get("weakest") is not None:
            w = table(s["weakest"], f"{field}.weakest")
            if not (isinstance(w.get("pose"), int) and not isinstance(w["pose"], bool) and 0 <= w["pose"] < len(poses)):
                fail(f"Expected a pose index in 0 .. {len(poses) - 1}", f"{field}.weakest.pose")
            z(w.get("z"), f"{field}.weakest.z")
            if w.get("limiting_disturbance_in_object") is not None:
                vector(w["limiting_disturbance_in_object"], f"{field}.weakest.limiting_disturbance_in_object", 6)
        _check_mode(s, field, len(poses), fail, table, items, vector, pose, text)


def _check_mode(s: dict, field: str, count: int, fail, table, items, vector, pose, text) -> None:
    """The fields of one segment's mode: a push's pusher, a tumble's fingers and faces, a pivot's
    phases, finger bases and joint angles (as many as the robot's joints, at each pose)."""
    from robots.loaders import ROBOTS, finger_visuals

    if s["mode"] == "push":
        pusher = table(s.get("pusher"), f"{field}.pusher")
        points = items(pusher.get("points_in_object"), f"{field}.pusher.points_in_object")
        for k, p in enumerate(points):
            vector(p, f"{field}.pusher.points_in_object[{k}]", 3, MAX_REACH)
        vector(pusher.get("normal_in_object"), f"{field}.pusher.normal_in_object", 3)
        text(s.get("kind"), f"{field}.kind")
        text(pusher.get("placement"), f"{field}.pusher.placement")
        return
    support = table(s.get("support"), f"{field}.support")
    fingers = items(s.get("fingers"), f"{field}.fingers")
    if s["mode"] == "tumble":
        text(support.get("from_face"), f"{field}.support.from_face")
        text(support.get("to_face"), f"{field}.support.to_face")
        for j, f in enumerate(fingers):
            vector(table(f, f"{field}.fingers[{j}]").get("p_in_object"), f"{field}.fingers[{j}].p_in_object", 3,
                   MAX_REACH)
        return
    text(support.get("face"), f"{field}.support.face")
    if not fingers:
        fail("Expected the pivot's fingers", f"{field}.fingers")
    phases = items(s.get("phases"), f"{field}.phases")
    if not phases:
        fail("Expected the pivot's phases (their finger bases)", f"{field}.phases")
    starts = []
    for k, phase in enumerate(phases):
        phase = table(phase, f"{field}.phases[{k}]")
        start, first = phase.get("first_pose"), starts[-1] if starts else 0
        if not (isinstance(start, int) and not isinstance(start, bool) and first <= start < count
                and (k > 0 or start == 0)):
            fail(f"Expected the index of the phase's first pose, in order, in {first} .. {count - 1}",
                                 f"{field}.phases[{k}].first_pose")
        starts.append(start)
        for j, base in enumerate(items(phase.get("finger_bases"), f"{field}.phases[{k}].finger_bases", len(fingers))):
            pose(base, f"{field}.phases[{k}].finger_bases[{j}]")
    poses = s["poses"]
    for k, (start, end) in enumerate(zip(starts, starts[1:] + [count])):
        for j, base in enumerate(phases[k]["finger_bases"]):
            # The links go to the page in the object's frame: base to object plus the arm (all joints revolute).
            far = max((math.dist(base[:3], p[:3]) for p in poses[start:end]), default=0.0)
            if far > MAX_REACH:
                fail(f"Expected a finger base within {MAX_REACH:g} m of the object at every pose of its phase, "
                     f"got {far:.3g} m", f"{field}.phases[{k}].finger_bases[{j}]")
    for j, f in enumerate(fingers):
        f = table(f, f"{field}.fingers[{j}]")
        robot = f.get("robot")
        if not isinstance(robot, str) or robot not in ROBOTS:
            fail(f"Unknown robot; expected one of {', '.join(sorted(ROBOTS))}", f"{field}.fingers[{j}].robot")
        q = f.get("q")
        if not isinstance(q, list) or len(q) != count:
            fail(f"Expected the finger's joint angles at each of the {count} poses, got "
                                 f"{'none' if not isinstance(q, list) else len(q)}", f"{field}.fingers[{j}].q")
        dof = finger_visuals(robot)[0].nq
        for k, angles in enumerate(q):
            vector(angles, f"{field}.fingers[{j}].q[{k}]", dof)


def _kind(value: Any) -> str:
    return "null" if value is None else type(value).__name__


def _finite(value: Any) -> bool:
    """A finite number (a JSON integer too large for a float is not)."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return False
    return abs(value) <= 1e300 if isinstance(value, int) else math.isfinite(value)
