"""``graspless view PLAN.json -o PLAN.html [--scenario FILE]``: a plan in 3D, one self-contained
HTML file (:mod:`planner.outputs.viewer`)."""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path
from typing import Any

from stability import GrasplessError
from stability.problem_file import read_document

from planner.cli.files import check_distinct, check_output, write_files

MODES = ("push", "tumble", "pivot")


def run(args: argparse.Namespace) -> int:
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
    """The push scenario of a push or a mode scenario file (a mode scenario's ``base``)."""
    from planner.scenarios.modes import is_mode_scenario, load_mode_scenario
    from planner.scenarios.push import load_scenario

    document = read_document(source)
    if is_mode_scenario(document):
        return load_mode_scenario(document, name=source).base
    return load_scenario(document, name=source)


def page(plan: dict, scenario, title: str, source: str | None = None) -> str:
    """The viewer page of a checked plan dict, errors naming ``source`` (the plan file)."""
    from planner.outputs.viewer import viewer_html

    try:
        return viewer_html(plan, scenario, title)
    except GrasplessError as exc:
        raise exc.within(source=source) from None


def _read_plan(path: str) -> dict[str, Any]:
    """A plan file (JSON), checked where the viewer reads it: segments with their poses, a pivot's
    joint angles at every pose."""
    try:
        text = Path(path).read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GrasplessError("No such plan file", None, path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise GrasplessError(f"Cannot read the plan file: {exc}", None, path) from None
    try:
        plan = json.loads(text)
    except json.JSONDecodeError as exc:
        raise GrasplessError(f"Expected a JSON plan file, got invalid JSON ({exc.msg}, line {exc.lineno})",
                             None, path) from None
    check_plan(plan, path)
    return plan


def check_plan(plan: Any, source: str | None = None) -> None:
    """What the viewer needs of a plan file (the error names the field and the file)."""

    def fail(message: str, field: str) -> None:
        raise GrasplessError(message, field, source)

    if not isinstance(plan, dict):
        fail(f"Expected a plan (a JSON object), got {type(plan).__name__}", None)
    segments = plan.get("segments")
    if not isinstance(segments, list) or not segments:
        fail("Expected a non-empty list of segments (was the plan solved?)", "segments")
    for i, s in enumerate(segments):
        field = f"segments[{i}]"
        if not isinstance(s, dict) or s.get("mode") not in MODES:
            fail(f"Expected a segment with mode one of {', '.join(map(repr, MODES))}", f"{field}.mode")
        poses = s.get("poses")
        if not isinstance(poses, list) or not poses:
            fail("Expected a non-empty list of poses", f"{field}.poses")
        for k, p in enumerate(poses):
            if not (isinstance(p, list) and len(p) == 7 and all(_finite(v) for v in p)):
                fail("Expected a pose [x, y, z, qx, qy, qz, qw] of 7 finite numbers", f"{field}.poses[{k}]")
        if s["mode"] == "push" and not isinstance(s.get("pusher"), dict):
            fail("Expected the push's pusher (points_in_object, normal_in_object)", f"{field}.pusher")
        if s["mode"] == "pivot":
            fingers = s.get("fingers")
            if not isinstance(fingers, list) or not fingers:
                fail("Expected the pivot's fingers", f"{field}.fingers")
            for j, f in enumerate(fingers):
                q = f.get("q") if isinstance(f, dict) else None
                if not isinstance(q, list) or len(q) != len(poses):
                    fail(f"Expected the finger's joint angles at each of the {len(poses)} poses, got "
                         f"{'none' if not isinstance(q, list) else len(q)}", f"{field}.fingers[{j}].q")
            if not isinstance(s.get("phases"), list) or not s["phases"]:
                fail("Expected the pivot's phases (finger bases)", f"{field}.phases")


def _finite(value: Any) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
