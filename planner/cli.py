"""The ``graspless`` command line.

``graspless z FILE... [--json]`` evaluates the stability measure of problem files and of scene
files (an ``[object]`` table: the problem is built through coal and Pinocchio). Invalid input
exits with status 2 and one line on stderr naming the file and the field; nothing else is
written, since every file is read and checked before any result is printed.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

import robots
import stability
from robots.scene_file import is_scene
from stability import GrasplessError
from stability.problem_file import problem_from_dict, read_document


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise GrasplessError(f"{message} (see '{self.prog} --help')")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="graspless", description="Stability measure and planning for graspless manipulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    z = sub.add_parser("z", help="evaluate the stability measure z of problem or scene files (JSON or TOML)")
    z.add_argument("files", nargs="+", metavar="FILE", help="problem or scene files (.json or .toml)")
    z.add_argument("--json", action="store_true", help="print one JSON object per file instead of a table")
    z.add_argument(
        "--method", choices=sorted(stability.METHODS), default="fast", help="LP backend (default: fast)"
    )
    p = sub.add_parser("plan", help="plan a push that maximizes the minimum z (scenario file, TOML)")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml or .json)")
    p.add_argument("--planner", help="OMPL planner (default: the scenario's), e.g. RRTstar, BITstar, RRTConnect")
    p.add_argument("--time", type=float, help="planning time [s] (default: the scenario's)")
    p.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    p.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan as JSON")
    p.add_argument("--plot", metavar="PLAN.png", help="write a picture of the plan")
    b = sub.add_parser("bench", help="benchmark OMPL planners on scenarios (OMPL logs, Planner Arena database, plots)")
    b.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files (.toml or .json)")
    b.add_argument("--planners", required=True, help="comma-separated OMPL planners, e.g. RRTstar,BITstar,RRTConnect")
    b.add_argument("--runs", type=int, default=10, help="runs per planner and scenario (default: 10)")
    b.add_argument("--time", type=float, default=5.0, help="time per run [s] (default: 5)")
    b.add_argument("--seed", type=int, help="random seed (default: each scenario's)")
    b.add_argument("--out", required=True, metavar="DIR", help="folder for the .log files, benchmark.db and plots")
    _batch_options(b, workers=1)
    w = sub.add_parser("sweep", help="z over a grid of parameters of a scene (sweep file, TOML)")
    w.add_argument("sweep", metavar="SWEEP", help="sweep file (.toml or .json)")
    w.add_argument("-o", "--output", metavar="TABLE.csv", help="write the table (.csv or .parquet)")
    w.add_argument("--plot", metavar="SWEEP.png", help="write a heatmap of z")
    _batch_options(w, workers=0)
    return parser


def _batch_options(parser: argparse.ArgumentParser, workers: int) -> None:
    default = "one per CPU" if workers == 0 else str(workers)
    parser.add_argument("--workers", type=int, default=workers,
                        help=f"local processes (default: {default}; 0: one per CPU)")
    parser.add_argument("--dask", metavar="ADDRESS",
                        help="run on an existing Dask cluster instead, e.g. tcp://127.0.0.1:8786")


def _format_z(z: float) -> str:
    if math.isnan(z):
        return "-"
    return "inf" if math.isinf(z) else f"{z:.4f}"


def load(path: str) -> stability.Problem:
    """The problem of a problem file, or of a scene file built through its geometry."""
    data = read_document(path)
    if is_scene(data):
        return robots.load_scene(data, name=path).problem()
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=path) from None


def command_z(args: argparse.Namespace) -> int:
    problems = [load(path) for path in args.files]
    rows = []
    for path, problem in tqdm(
        list(zip(args.files, problems)), desc="z", unit="file", disable=None if len(problems) > 1 else True, leave=False
    ):
        start = time.perf_counter()
        # JSON lists every z_i, so compute them all exactly; the table needs only z.
        result = stability.evaluate(problem, method=args.method, per_direction=args.json)
        rows.append((path, result, time.perf_counter() - start))
    if args.json:
        for path, result, seconds in rows:
            print(json.dumps({"file": path, **result.to_dict(), "time_s": round(seconds, 6)}))
        return 0
    width = max(len("file"), *(len(p) for p, _, _ in rows))
    header = f"{'file':<{width}}  {'feasible':>8}  {'z':>8}  {'pieces':>9}  {'points':>6}  {'internal':>8}  {'time':>8}"
    print(header)
    print("-" * len(header))
    for path, r, seconds in rows:
        pieces = f"{len(r.pieces)}/{r.candidate_pieces}"
        internal = "yes" if r.internal_force_unbounded else "no"
        feasible = "yes" if r.feasible else "no"
        print(
            f"{path:<{width}}  {feasible:>8}  {_format_z(r.z):>8}  {pieces:>9}  {len(r.points):>6}  "
            f"{internal:>8}  {seconds * 1e3:>6.1f}ms"
        )
    return 0


#: Failed sweep points listed on stderr, at most.
MAX_FAILURE_LINES = 10
#: Picture formats ``--plot`` writes (by the file's suffix).
PLOT_FORMATS = (".png", ".pdf", ".svg")


def _temporary(path: Path) -> Path:
    return path.with_name(f".{path.name}.{os.getpid()}.tmp")


def _check_output(value: str | None, suffixes: tuple[str, ...] | None = None, what: str = "a picture") -> Path | None:
    """Refuse an output path before planning, not after: missing folder, a folder, a bad suffix."""
    if value is None:
        return None
    path = Path(value)
    if path.is_dir():
        raise GrasplessError("cannot write there: it is a folder", source=value)
    if not path.parent.is_dir():
        raise GrasplessError("cannot write there: the folder does not exist", source=value)
    if suffixes is not None and path.suffix.lower() not in suffixes:
        raise GrasplessError(f"Expected {what} file ending in {', '.join(suffixes)}, got {path.name!r}",
                             source=value)
    return path


def command_plan(args: argparse.Namespace) -> int:
    from .modes import is_mode_scenario
    from .planning import plan
    from .plot import plot_plan
    from .push import PushModel
    from .scenario import load_scenario

    document = read_document(args.scenario)
    if is_mode_scenario(document):
        return _plan_modes(args, document)
    scenario = load_scenario(document, name=args.scenario)
    _check_run(args)
    output = _check_output(args.output)
    picture = _check_output(args.plot, PLOT_FORMATS)
    try:
        if sys.stderr.isatty():  # progress for people; logs and pipes get the one result line only
            print(f"building the z table of {len(scenario.placements)} pusher placements ...", file=sys.stderr)
        model = PushModel(scenario)
        result = plan(scenario, planner=args.planner, time_limit=args.time, seed=args.seed, model=model,
                      progress=True)
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    _write(data, output, picture, lambda tmp, fmt: plot_plan(result, tmp, fmt))
    status = "solved" if result.solved else "NOT solved"
    first = data["first_solution_s"]
    print(f"{args.scenario}: {status} by {result.planner} in {result.planning_time_s:.2f} s "
          f"(first solution {'-' if first is None else f'{first:.3f}'} s), "
          f"min z = {_format_z(result.min_z)}, {len(result.segments)} segments, "
          f"{result.motion_checks} motion checks")
    return 0 if result.solved else 1


def _check_run(args: argparse.Namespace) -> None:
    if args.seed is not None and not 0 <= args.seed < 2**31 - 1:
        raise GrasplessError(f"Expected a seed in 0 .. 2^31 - 2, got {args.seed}", "--seed")
    if args.time is not None and not (args.time > 0 and math.isfinite(args.time)):
        raise GrasplessError(f"Expected a positive, finite time [s], got {args.time:g}", "--time")


def _plan_modes(args: argparse.Namespace, document: dict) -> int:
    from .mode_plan import plan_modes
    from .modes import ModeModel, load_mode_scenario
    from .plot import plot_mode_plan

    ms = load_mode_scenario(document, name=args.scenario)
    _check_run(args)
    output = _check_output(args.output)
    picture = _check_output(args.plot, PLOT_FORMATS)
    try:
        if sys.stderr.isatty():
            print(f"building the z tables of modes {', '.join(ms.modes)} on every face ...", file=sys.stderr)
        model = ModeModel(ms, progress=True)
        result = plan_modes(ms, planner=args.planner, time_limit=args.time, seed=args.seed, model=model, progress=True)
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    obstacles = [o.shape.vertices @ np.asarray(o.pose.rotation).T + np.asarray(o.pose.translation)
                 for o in ms.base.environment.obstacles]
    _write(data, output, picture,
           lambda tmp, fmt: plot_mode_plan(data, ms.base.object.shape.vertices, tmp, fmt, obstacles))
    status = "solved" if result.solved else "NOT solved"
    counts = {m: result.modes().count(m) for m in ("push", "tumble", "pivot")}
    print(f"{args.scenario}: {status} by {result.planner} in {result.planning_time_s:.2f} s, "
          f"min z = {_format_z(result.min_z)}, modes " + ", ".join(f"{m} x{n}" for m, n in counts.items()))
    return 0 if result.solved else 1


def _write(data: dict, output: Path | None, picture: Path | None, draw) -> None:
    """The plan file and its picture, renamed into place only when both exist."""
    _write_files([(output, lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n")),
                  (picture, lambda tmp: draw(tmp, picture.suffix.lower()[1:]))])


@contextlib.contextmanager
def _dask_field():
    """Errors about the Dask cluster name the option they came from."""
    try:
        yield
    except GrasplessError as exc:
        if exc.field == "dask":
            raise GrasplessError(exc.message, "--dask") from None
        raise


def _check_workers(args: argparse.Namespace) -> None:
    if args.workers < 0:
        raise GrasplessError(f"Expected 0 (one per CPU) or more processes, got {args.workers}", "--workers")


def command_sweep(args: argparse.Namespace) -> int:
    from robots.sweep import TABLE_FORMATS, failure_lines, load_sweep, run_sweep

    from .figures import check_sweep_plot, plot_sweep

    sweep = load_sweep(args.sweep)
    _check_workers(args)
    output = _check_output(args.output, TABLE_FORMATS, "a table")
    picture = _check_output(args.plot, PLOT_FORMATS)
    if picture is not None:
        try:
            check_sweep_plot(sweep.shape)
        except GrasplessError as exc:
            raise exc.within(source=args.sweep) from None
    if output is not None and output.suffix.lower() == ".parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise GrasplessError("writing Parquet needs pyarrow: pip install pyarrow", "--output") from None
    with _dask_field():
        table = run_sweep(sweep, workers=args.workers, dask=args.dask, progress=True)
    _write_files([(output, lambda tmp: table.write(tmp, output.suffix.lower()[1:])),
                  (picture, lambda tmp: plot_sweep(table, tmp, picture.suffix.lower()[1:]))])
    lines = failure_lines(table)
    for line in lines[:MAX_FAILURE_LINES]:
        print(f"graspless: sweep point failed: {line}", file=sys.stderr)
    if len(lines) > MAX_FAILURE_LINES:
        print(f"graspless: ... and {len(lines) - MAX_FAILURE_LINES} more failed points (the table's error column "
              f"has each)", file=sys.stderr)
    points = table.z.size
    feasible = int(table.feasible.sum())
    best = ""
    values = np.where(table.feasible, table.z, np.nan)
    if not np.isnan(values).all():
        top = np.nanmax(values)
        ties = np.argwhere(values == top if math.isinf(top) else np.abs(values - top) <= 1e-9 * max(1.0, top))
        label = ", ".join(f"{n}={v}" for n, v in sweep.label(tuple(int(i) for i in ties[0])).items())
        n = len(ties) - 1
        more = "" if not n else f" and {n} more point{'s' if n > 1 else ''} " + ("with z = inf" if math.isinf(top)
                                                                              else "within 1e-9")
        best = f", max z = {_format_z(float(top))} at {label}{more}"
    grid = " x ".join(map(str, sweep.shape))
    print(f"{args.sweep}: {points} points ({grid}) in {table.seconds:.2f} s ({table.ran_on}), {feasible} feasible"
          f"{best}, {len(table.errors)} failed")
    return 1 if table.errors else 0


def command_bench(args: argparse.Namespace) -> int:
    from stability.batch import TaskFailure, run_tasks

    from .bench import DATABASE, BenchTask, bench_experiment, check_planners, experiment_name, format_summary, \
        read_progress, read_summary, write_database
    from .figures import plot_benchmark
    from .modes import is_mode_scenario, load_mode_scenario
    from .scenario import load_scenario

    try:
        planners = check_planners([n.strip() for n in args.planners.split(",") if n.strip()])
    except GrasplessError as exc:
        raise GrasplessError(exc.message, "--planners") from None
    if args.runs < 1:
        raise GrasplessError(f"Expected at least 1 run, got {args.runs}", "--runs")
    _check_run(args)
    _check_workers(args)
    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise GrasplessError("Expected a folder, got a file", source=args.out)
    if not out.parent.is_dir():
        raise GrasplessError("cannot write there: the parent folder does not exist", source=args.out)
    tasks = []
    for path in args.scenarios:
        document = read_document(path)
        scenario = (load_mode_scenario(document, name=path).base if is_mode_scenario(document)
                    else load_scenario(document, name=path))
        name = experiment_name(path)
        if any(t.name == name for t in tasks):
            raise GrasplessError(f"Expected scenario files of distinct names (each names its experiment and "
                                 f"log), got {name!r} twice", source=path)
        seed = scenario.seed if args.seed is None else args.seed
        tasks.append(BenchTask(document, path, name, planners, args.runs, args.time, seed,
                               progress=args.dask is None and args.workers == 1 and sys.stderr.isatty()))
    _check_destinations(out, [DATABASE, *(f"{t.name}{suffix}" for t in tasks for suffix in (".log", "_min_z.png"))])
    with _dask_field():
        outcomes = run_tasks(bench_experiment, tasks, workers=args.workers, dask=args.dask, progress=len(tasks) > 1,
                             desc="bench", unit="scenario")
    done = [o for o in outcomes if not isinstance(o, TaskFailure)]
    for o in outcomes:
        if isinstance(o, TaskFailure):
            task = tasks[o.index]
            runs = f"{task.runs} run{'s' if task.runs > 1 else ''}"
            print(f"graspless: bench failed on {task.source} (planners {','.join(task.planners)}, {runs} of "
                  f"{task.time:g} s, seed {task.seed}): {o.error}", file=sys.stderr)
    if not done:
        return 1
    names = [DATABASE, *(f"{e.name}{suffix}" for e in done for suffix in (".log", "_min_z.png"))]
    with _staging(out, names) as stage:  # logs, database and plots appear in DIR together, or not at all
        logs = [stage / f"{e.name}.log" for e in done]
        for log, e in zip(logs, done):
            log.write_text(e.log)
        write_database(logs, stage / DATABASE)
        for e in done:
            series, finals, limit = read_progress(stage / DATABASE, e.name)
            plot_benchmark(e.name, series, finals, limit, stage / f"{e.name}_min_z.png")
        summary = format_summary(read_summary(stage / DATABASE))
    print(summary)
    print(f"wrote to {out}/: OMPL logs and min z plots of {', '.join(e.name for e in done)}; {DATABASE} for "
          f"Planner Arena")
    return 0 if len(done) == len(tasks) else 1


@contextlib.contextmanager
def _staging(out: Path, names: list[str]):
    """A folder inside ``out`` (made if need be) to write ``names`` into; they are moved into
    ``out`` when the block succeeds (same filesystem: renames), and nothing reaches ``out`` when
    it fails (a folder made here is removed again)."""
    made = not out.exists()
    stage = out / f".staging-{os.getpid()}"
    try:
        out.mkdir(exist_ok=True)
        shutil.rmtree(stage, ignore_errors=True)
        stage.mkdir()
        yield stage
        for name in names:
            os.replace(stage / name, out / name)
    except OSError as exc:
        raise GrasplessError(f"cannot write the file: {exc.strerror or exc}", source=str(exc.filename)) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if made and not any(out.iterdir()):
            out.rmdir()


def _check_destinations(out: Path, names: list[str]) -> None:
    """Refuse, before any work, an output that is a folder (it could not be replaced)."""
    for name in names:
        if (out / name).is_dir():
            raise GrasplessError("cannot write there: it is a folder", source=str(out / name))


def _write_files(files: list[tuple[Path | None, Any]]) -> None:
    """``write(temporary path)`` for every (path, write) whose path is given; all are renamed into
    place only when all exist, so that a failure leaves no half output."""
    files = [(p, w) for p, w in files if p is not None]
    try:
        for path, write in files:
            write(_temporary(path))
        for path, _ in files:
            os.replace(_temporary(path), path)
    except OSError as exc:
        raise GrasplessError(f"cannot write the file: {exc.strerror or exc}", source=str(exc.filename)) from None
    finally:
        for path, _ in files:
            _temporary(path).unlink(missing_ok=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 1 no plan found, 2 invalid input)."""
    try:
        args = _parser().parse_args(argv)
        commands = {"z": command_z, "plan": command_plan, "bench": command_bench, "sweep": command_sweep}
        return commands[args.command](args)
    except GrasplessError as exc:
        print(f"graspless: error: {exc}", file=sys.stderr)
        return 2


def entry() -> None:
    """The console script: like :func:`main`, but ends the process without the interpreter's
    teardown, where nanobind reports the OMPL objects that Python subclasses keep alive (harmless
    noise on stderr after the one-line result)."""
    status = main()
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(status)


if __name__ == "__main__":
    entry()
