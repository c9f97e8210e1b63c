"""``graspless plan SCENARIO [-o PLAN.json] [--plot PLAN.png]``: plan a push or a multi-mode
scenario and write the plan file and its picture."""

from __future__ import annotations

import argparse
import os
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
#: What the command keeps of its time limit T for the plan file, its picture and its page after the
#: search: POST_SHARE · T + POST_S [s], or POST_MODES_S [s] for a multi-mode plan, whose file has
#: the contact forces at every pose (measured: 0.3 to 0.7 s for push plans, 0.8 to 1.4 s for mode plans).
POST_SHARE, POST_S, POST_MODES_S = 0.08, 0.4, 1.2
#: [s] The longest start-up (interpreter, imports) counted in the time limit.
STARTUP_MAX_S = 5.0
def run(args: argparse.Namespace) -> int:
    """Run ``graspless plan`` on the parsed ``args``: plan the push or multi-mode scenario, write
    the plan file, its picture and its 3D page, and print one result line; returns the exit status
    (0 solved, 1 not solved)."""
    from planner.models.build import build_model
    from planner.plans.plan import plan
    from planner.plans.plot import plot_plan
    from planner.scenarios.modes import base_scenario, load_any_scenario

    started = process_started()  # the time limit covers the whole command: start-up, reading, tables, writing
    scenario = load_any_scenario(read_document(args.scenario), name=args.scenario)
    check_run(args)
    output, picture, html = _plan_outputs(args)
    base = base_scenario(scenario)
    budget = base.budget if args.budget is None else args.budget
    limit = base.time if budget is None and args.time is None else args.time  # None: a budget, no cap
    try:
        if sys.stderr.isatty():  # progress for people; logs and pipes get the one result line only
            print(f"building {_tables(scenario)} ...", file=sys.stderr)
        model = build_model(scenario, progress=True)
        post = POST_MODES_S if base is not scenario else POST_S
        result = plan(scenario, planner=args.planner,
                      time_limit=None if limit is None else search_time(limit, started, post),
                      seed=args.seed, model=model, progress=True, strategy=args.strategy, budget=budget,
                      end=None if limit is None else started + limit)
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


def search_time(limit: float, started: float, post: float = POST_S) -> float:
    """[s] left for the search of the command's time limit ``limit`` [s] after the work since
    ``started`` [s, perf_counter], keeping :data:`POST_SHARE` · limit + ``post`` [s] for writing;
    at least :data:`MIN_SEARCH_SHARE` of it."""
    left = limit - (time.perf_counter() - started) - (POST_SHARE * limit + post)
    return max(left, MIN_SEARCH_SHARE * limit)


def process_started() -> float:
    """[s, perf_counter] when this process started (Linux: ``/proc/self/stat``), so that a time limit
    covers the interpreter's start and the imports too; now, elsewhere or when the process is older
    than :data:`STARTUP_MAX_S` (the command was called from a longer-running program)."""
    try:
        ticks = int(Path("/proc/self/stat").read_text().rsplit(")", 1)[1].split()[19])  # field 22: starttime
        uptime = float(Path("/proc/uptime").read_text().split()[0])
        age = uptime - ticks / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError, IndexError):
        return time.perf_counter()
    return time.perf_counter() - (age if 0.0 <= age <= STARTUP_MAX_S else 0.0)


def _summary(data: dict) -> str:
    """`` (bottleneck certified), 10.0 m pushed, 0.0 rad turned (lower bound 0)`` for the result line
    (the least turning of any path between the plan's re-placements: push plans)."""
    b, c = data["bottleneck"], data["cost"]
    if not data["solved"] or b is None:
        return ""
    bound = data.get("turning_lower_bound_rad")
    return (f" ({'certified best' if b['certified'] else 'best found'} bottleneck), {c['length_m']:.3g} m moved, "
            f"{c['turning_rad']:.3g} rad turned{'' if bound is None else f' (lower bound {bound:.3g})'}, "
            f"{c['replacements']} re-placements")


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
