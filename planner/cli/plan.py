"""``graspless plan SCENARIO [-o PLAN.json] [--plot PLAN.png]``: plan a push or a multi-mode
scenario and write the plan file and its picture."""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from stability import GrasplessError
from stability.problem_file import read_document

from planner.plugin.model import MEASURE_LABELS
from planner.cli.files import PLOT_FORMATS, Output, check_distinct, check_output, write_files
from planner.cli.options import check_run
from planner.cli.z import format_z

#: The search's least share of the time limit, when reading the scenario and building its z tables took it all.
MIN_SEARCH_SHARE = 0.1
#: Past this many times the time limit, plus END_SLACK_S [s], motions not evaluated yet are refused: the
#: checks before and between the planner runs (every start placement against every goal one) poll no clock.
END_FACTOR, END_SLACK_S = 2.0, 1.0


def run(args: argparse.Namespace) -> int:
    """Run ``graspless plan`` on the parsed ``args``: plan the push or multi-mode scenario, write
    the plan file, its picture and its 3D page, and print one result line; returns the exit status
    (0 solved, 1 not solved)."""
    from planner.scenarios.modes import is_mode_scenario
    from planner.plans.push import plan
    from planner.plans.plot import plot_plan
    from planner.models.push import push_model
    from planner.scenarios.push import load_scenario

    started = time.perf_counter()  # the time limit covers reading the scenario and its z tables too
    document = read_document(args.scenario)
    if is_mode_scenario(document):
        return _plan_modes(args, document, time.perf_counter() - started)
    scenario = load_scenario(document, name=args.scenario)
    check_run(args)
    output, picture, html = _plan_outputs(args)
    try:
        if sys.stderr.isatty():  # progress for people; logs and pipes get the one result line only
            print(f"building the z table of {len(scenario.placements)} pusher placements ...", file=sys.stderr)
        model = push_model(scenario)
        model.end = end_of(args.time, scenario.time, started)
        result = plan(scenario, planner=args.planner, time_limit=search_time(args.time, scenario.time, started),
                      seed=args.seed, model=model, progress=True, strategy=args.strategy)
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    write_plan(data, output, picture, lambda tmp, fmt: plot_plan(result, tmp, fmt), html, scenario, args.scenario)
    status = "solved" if result.solved else "NOT solved"
    first = data["first_solution_s"]
    print(f"{args.scenario}: {status} by {result.planner} in {result.planning_time_s:.2f} s "
          f"(first solution {'-' if first is None else f'{first:.3f}'} s), "
          f"min {MEASURE_LABELS[data['measure']]} = {format_z(result.min_z)}{_summary(data)}, "
          f"{len(result.segments)} segments, "
          f"{result.motion_checks} motion checks")
    return 0 if result.solved else 1


def search_time(option: float | None, scenario_time: float, started: float) -> float:
    """[s] left for the search of the time limit (``--time`` ``option``, else the scenario's
    ``scenario_time``) after the work since ``started`` (``time.perf_counter()``), at least
    :data:`MIN_SEARCH_SHARE` of it."""
    limit = scenario_time if option is None else option
    return max(limit - (time.perf_counter() - started), MIN_SEARCH_SHARE * limit)


def end_of(option: float | None, scenario_time: float, started: float) -> float:
    """[s, perf_counter] past which the model refuses motions it has not evaluated: :data:`END_FACTOR`
    times the time limit (``option`` or ``scenario_time``, as in :func:`search_time`) and
    :data:`END_SLACK_S` after ``started``."""
    return started + END_FACTOR * (scenario_time if option is None else option) + END_SLACK_S


def _summary(data: dict) -> str:
    """`` (bottleneck certified), 10.0 m pushed, 0.0 rad turned`` for the result line."""
    b, c = data["bottleneck"], data["cost"]
    if not data["solved"] or b is None:
        return ""
    return (f" ({'certified best' if b['certified'] else 'best found'} bottleneck), {c['length_m']:.3g} m moved, "
            f"{c['turning_rad']:.3g} rad turned, {c['replacements']} re-placements")


def _plan_modes(args: argparse.Namespace, document: dict, read_s: float) -> int:
    from planner.plans.modes import plan_modes
    from planner.models.modes import ModeModel
    from planner.scenarios.modes import load_mode_scenario
    from planner.plans.plot import obstacle_corners, plot_mode_plan

    started = time.perf_counter() - read_s  # reading the file counts, these imports do not
    ms = load_mode_scenario(document, name=args.scenario)
    check_run(args)
    output, picture, html = _plan_outputs(args)
    try:
        if sys.stderr.isatty():
            print(f"building the z tables of modes {', '.join(ms.modes)} on every face ...", file=sys.stderr)
        model = ModeModel(ms, progress=True)
        model.end = end_of(args.time, ms.base.time, started)
        result = plan_modes(ms, planner=args.planner, time_limit=search_time(args.time, ms.base.time, started),
                            seed=args.seed, model=model, progress=True, strategy=args.strategy)
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    obstacles = obstacle_corners(ms.base.environment)
    write_plan(data, output, picture,
               lambda tmp, fmt: plot_mode_plan(data, ms.base.object.shape.vertices, tmp, fmt, obstacles),
               html, ms.base, args.scenario)
    status = "solved" if result.solved else "NOT solved"
    counts = {m: result.modes().count(m) for m in ("push", "tumble", "pivot")}
    print(f"{args.scenario}: {status} by {result.planner} in {result.planning_time_s:.2f} s, "
          f"min z = {format_z(result.min_z)}{_summary(data)}, modes " + ", ".join(f"{m} x{n}" for m, n in counts.items()))
    return 0 if result.solved else 1


def _plan_outputs(args: argparse.Namespace) -> tuple[Output | None, Output | None, Output | None]:
    """``--output``, ``--plot`` and ``--html`` of ``plan``, checked before any work (also against
    each other and the scenario file)."""
    output = check_output(args.output, "--output")
    picture = check_output(args.plot, "--plot", PLOT_FORMATS)
    html = check_output(args.html, "--html", (".html",), "an HTML")
    check_distinct([output, picture, html], [("scenario file", args.scenario)])
    return output, picture, html


def write_plan(data: dict, output: Output | None, picture: Output | None, draw, html: Output | None = None,
               scenario=None, source: str | None = None) -> None:
    """The plan file, its picture and its 3D page (:mod:`planner.outputs.viewer`), renamed into place
    only when all exist.

    Args:
        data: the plan as a dict (``to_dict()`` of the result), written as JSON
        output: the plan file (``--output``), or None
        picture: the picture (``--plot``), or None
        draw: ``draw(path, format)`` writes the picture to ``path`` in ``format`` (``"png"``, ...)
        html: the 3D page (``--html``), or None
        scenario: the push scenario the page shows (a mode scenario's ``base``)
        source: the scenario file, whose stem titles the page (needed with ``html``)
    """
    from planner.cli.view import page

    write_files([(output, lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n")),
                  (picture, lambda tmp: draw(tmp, picture.path.suffix.lower()[1:])),
                  (html, lambda tmp: tmp.write_text(page(data, scenario, Path(source).stem), encoding="utf-8"))])
