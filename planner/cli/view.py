"""``graspless view PLAN.json -o PLAN.html [--scenario FILE]``: a plan in 3D, one self-contained
HTML file (:mod:`planner.outputs.viewer`)."""

from __future__ import annotations

import argparse
from pathlib import Path

from stability import GrasplessError
from stability.documents import read_document

from planner.cli.files import check_distinct, check_output, write_files
from planner.plans.plan_file import read_plan


def run(args: argparse.Namespace) -> int:
    """Run ``graspless view`` on the parsed ``args``: read and check the plan file
    (:func:`planner.plans.plan_file.read_plan`; one without segments is refused), load its
    scenario (``--scenario`` or the one the plan names) and write the HTML page; returns 0."""
    output = check_output(args.output, "--output", (".html",), "an HTML")
    plan = read_plan(args.plan)
    if not plan["segments"]:
        raise GrasplessError("Expected a non-empty list of segments (was the plan solved?)", "segments", args.plan)
    source = args.scenario if args.scenario is not None else plan.get("scenario")
    if not isinstance(source, str) or not source:
        raise GrasplessError("Expected the plan's scenario file: the plan names none, give --scenario FILE",
                             "scenario", args.plan)
    if args.scenario is None and not Path(source).is_file():
        raise GrasplessError(f"Expected the plan's scenario file {source!r}, got no such file (give --scenario FILE)",
                             "scenario", args.plan)
    check_distinct([output], [("plan file", args.plan), ("scenario file", source)])
    scenario = viewed_scenario(source)
    html = page(plan, scenario, Path(source).stem, args.plan)
    write_files([(output, lambda tmp: tmp.write_text(html, encoding="utf-8"))])
    print(f"{args.plan}: {len(plan['segments'])} segments, {sum(len(s['poses']) for s in plan['segments'])} poses "
          f"-> {args.output} ({len(html.encode()) / 1e6:.2f} MB)")
    return 0


def viewed_scenario(source: str):
    """The push scenario the page shows of the push or mode scenario file ``source`` (a mode
    scenario's ``base``)."""
    from planner.scenarios.modes import base_scenario, load_any_scenario

    return base_scenario(load_any_scenario(read_document(source), name=source))


def page(plan: dict, scenario, title: str, source: str | None = None, simulated: list | None = None) -> str:
    """The viewer page of the checked plan dict ``plan`` on the push ``scenario``, titled
    ``title``, with the ``simulated`` object as a second track (None: none); errors name
    ``source`` (the plan file)."""
    from planner.outputs.viewer import viewer_html

    try:
        return viewer_html(plan, scenario, title, simulated)
    except GrasplessError as exc:
        raise exc.within(source=source) from None
