"""``graspless plan SCENARIO [-o PLAN.json] [--plot PLAN.png]``: plan a push or a multi-mode
scenario and write the plan file and its picture."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from stability import GrasplessError
from stability.documents import read_document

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
    from planner.models.build import build_model
    from planner.plans.plan import plan
    from planner.plans.plot import plot_plan
    from planner.scenarios.modes import base_scenario, load_any_scenario

    started = time.perf_counter()  # the time limit covers reading the scenario and its z tables too
    scenario = load_any_scenario(read_document(args.scenario), name=args.scenario)
    check_run(args)
    output, picture, html = _plan_outputs(args)
    base = base_scenario(scenario)
    try:
        if sys.stderr.isatty():  # progress for people; logs and pipes get the one result line only
            print(f"building {_tables(scenario)} ...", file=sys.stderr)
        model = build_model(scenario, progress=True)
        result = plan(scenario, planner=args.planner, time_limit=search_time(args.time, base.time, started),
                      seed=args.seed, model=model, progress=True, strategy=args.strategy,
                      end=end_of(args.time, base.time, started))
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    write_plan(data, output, picture, lambda tmp, fmt: plot_plan(data, scenario, tmp, fmt), html, base,
               args.scenario)
    print(_result_line(args.scenario, result, data))
    return 0 if result.solved else 1


def _tables(scenario) -> str:
    """What is built before planning ``scenario``, for the progress line."""
    from planner.scenarios.modes import ModeScenario

    if isinstance(scenario, ModeScenario):
        return f"the z tables of modes {', '.join(scenario.modes)} on every face"
    return f"the z table of {len(scenario.placements)} pusher placements"


def _result_line(source: str, result, data: dict) -> str:
    """The one line ``graspless plan`` prints about ``result`` (its plan file ``data``) of the
    scenario file ``source``."""
    status = "solved" if result.solved else "NOT solved"
    if result.multimode:
        counts = {m: result.modes().count(m) for m in ("push", "tumble", "pivot")}
        return (f"{source}: {status} by {result.planner} in {result.planning_time_s:.2f} s, "
                f"min z = {format_z(result.min_z)}{_summary(data)}, modes "
                + ", ".join(f"{m} x{n}" for m, n in counts.items()))
    first = data["first_solution_s"]
    return (f"{source}: {status} by {result.planner} in {result.planning_time_s:.2f} s "
            f"(first solution {'-' if first is None else f'{first:.3f}'} s), "
            f"min {MEASURE_LABELS[data['measure']]} = {format_z(result.min_z)}{_summary(data)}, "
            f"{len(result.segments)} segments, {result.motion_checks} motion checks")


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
    """The plan file ``data`` (the plan's ``to_dict()``, checked and written as JSON by
    :func:`planner.plans.plan_file.plan_text`) at ``output``, its picture at ``picture`` (``draw``,
    called as ``draw(path, format)``, writes it, ``format`` ``"png"``, ...) and its 3D page at ``html``
    (:mod:`planner.outputs.viewer`, of the push ``scenario``, a mode scenario's ``base``, titled by
    the stem of the scenario file ``source``); each output None when not asked for, and renamed into
    place only when all exist."""
    from planner.cli.view import page
    from planner.plans.plan_file import plan_text

    try:  # the viewer's checks, before any file is written
        text = plan_text(data)
    except GrasplessError as exc:
        raise exc.within(source=source) from None
    write_files([(output, lambda tmp: tmp.write_text(text)),
                 (picture, lambda tmp: draw(tmp, picture.path.suffix.lower()[1:])),
                 (html, lambda tmp: tmp.write_text(page(data, scenario, Path(source).stem), encoding="utf-8"))])
