"""The ``graspless`` command line.

``graspless z FILE... [--json]`` evaluates the stability measure of problem files and of scene
files (an ``[object]`` table: the problem is built through coal and Pinocchio). Invalid input
exits with status 2 and one line on stderr naming the file and the field; nothing else is
written, since every file is read and checked before any result is printed.
"""

from __future__ import annotations

import argparse
import contextlib
import hashlib
import json
import math
import os
import shutil
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from tqdm import tqdm

import stability
from robots.scene_keys import is_scene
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
    z.add_argument("--max-pieces", type=int, default=stability.MAX_PIECES, metavar="N",
                   help=f"refuse a problem with more candidate pieces of A (default: {stability.MAX_PIECES})")
    z.add_argument(
        "--method", choices=sorted(stability.METHODS), default="fast", help="LP backend (default: fast)"
    )
    p = sub.add_parser("plan", help="plan a push that maximizes the minimum z (scenario file, TOML)")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml or .json)")
    p.add_argument("--planner", help="OMPL planner (default: the scenario's), e.g. RRTstar, BITstar, RRTConnect")
    p.add_argument("--time", type=float, help="planning time [s] (default: the scenario's)")
    p.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    p.add_argument("--strategy", help="bottleneck (default), lexicographic or length (default: the scenario's)")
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
        from robots.scene_file import load_scene  # coal and Pinocchio: only for scenes

        return load_scene(data, name=path).problem()
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=path) from None


def command_z(args: argparse.Namespace) -> int:
    if args.max_pieces < 1:
        raise GrasplessError(f"Expected at least 1 piece, got {args.max_pieces}", "--max-pieces")
    problems = [load(path) for path in args.files]
    rows = []
    for path, problem in tqdm(
        list(zip(args.files, problems)), desc="z", unit="file", disable=None if len(problems) > 1 else True, leave=False
    ):
        start = time.perf_counter()
        try:
            # JSON lists every z_i, so compute them all exactly; the table needs only z.
            result = stability.evaluate(problem, method=args.method, per_direction=args.json,
                                        max_pieces=args.max_pieces, progress=len(problems) == 1)
        except GrasplessError as exc:
            raise exc.within(source=path) from None
        rows.append((path, result, time.perf_counter() - start))
    for path, problem in zip(args.files, problems):
        if problem.merged_points:
            print(f"graspless: note: {path}: merged {problem.merged_points} duplicate contact point"
                  f"{'s' if problem.merged_points > 1 else ''} (same place, cone and motion as an earlier one)",
                  file=sys.stderr)
    if args.json:
        for (path, result, seconds), problem in zip(rows, problems):
            print(json.dumps({"file": path, **result.to_dict(), "merged_points": problem.merged_points,
                              "time_s": round(seconds, 6)}))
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


#: Bytes of one file name, at most, where the filesystem does not say (``os.pathconf``).
NAME_MAX = 255


@dataclass(frozen=True)
class Output:
    """An output file, checked before any work: the user's path, the option that named it, and
    the temporary in the same folder that it is written to first (then renamed into place)."""

    path: Path
    option: str

    @property
    def temporary(self) -> Path:
        name = f".{self.path.name}.{os.getpid()}.tmp"
        if len(os.fsencode(name)) > _name_max(self.path.parent):  # a long name: a short, distinct temporary
            digest = hashlib.sha1(os.fsencode(self.path.name)).hexdigest()[:16]
            name = f".graspless-{digest}.{os.getpid()}.tmp"
        return self.path.parent / name

    def error(self, message: str) -> GrasplessError:
        return GrasplessError(message, self.option, str(self.path))

    def write_error(self, exc: OSError) -> GrasplessError:
        """A write that failed, named by the user's path (never the temporary's)."""
        return self.error(f"cannot write the file: {exc.strerror or exc}")


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder if os.path.isdir(folder) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        return NAME_MAX


def _check_output(value: str | None, option: str, suffixes: tuple[str, ...] | None = None,
                  what: str = "a picture") -> Output | None:
    """Refuse an output path before any work, not after: an empty path, a name too long, a folder,
    a missing folder, a bad suffix, a folder that cannot be written to (a temporary is created and
    removed there: this also catches read-only filesystems, /proc and paths too long)."""
    if value is None:
        return None
    output = _output_path(value, option)
    if suffixes is not None and output.path.suffix.lower() not in suffixes:
        raise output.error(f"Expected {what} file ending in {', '.join(suffixes)}, got {output.path.name!r}")
    _probe(output.temporary, output)
    return output


def _output_path(value: str, option: str, folder: bool = False, parent: bool = True) -> Output:
    """``value`` as an :class:`Output`, refused when empty, with a name too long, or when it
    cannot become a file (``folder``: a folder) in an existing folder (``parent``: checked).
    Nothing is created."""
    if not value:
        raise GrasplessError(f"Expected a {'folder' if folder else 'file'} path, got an empty one", option)
    output = Output(Path(value), option)
    limit = _name_max(output.path.parent)
    for part in output.path.parts:
        size = len(os.fsencode(part))
        if size > limit:
            shown = part if len(part) <= 40 else f"{part[:20]}...{part[-12:]}"
            raise output.error(f"Expected file and folder names of at most {limit} bytes, got {size} ({shown!r})")
    if not folder and os.path.isdir(value):
        raise output.error("cannot write there: it is a folder")
    if folder and os.path.lexists(value) and not os.path.isdir(value):
        raise output.error("Expected a folder, got a file" if os.path.exists(value) else
                           f"cannot write there: it is a link to {os.readlink(value)!r}, which does not exist")
    if parent and not os.path.isdir(output.path.parent):
        where = "parent folder" if folder else "folder"
        raise output.error(f"cannot write there: the {where} does not exist"
                           if not os.path.lexists(output.path.parent) else
                           f"cannot write there: {str(output.path.parent)!r} is not a folder")
    return output


def _probe(temporary: Path, output: Output) -> None:
    """Create and remove ``temporary`` (a file in the output's folder): the folder can be written."""
    try:
        os.close(os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        os.unlink(temporary)
    except FileExistsError:  # a temporary of an earlier process of this pid: the write replaces it
        pass
    except OSError as exc:
        raise output.error(f"cannot create a file in {str(temporary.parent)!r}: {exc.strerror or exc}") from None


def _check_distinct(outputs: Sequence[Output | None], inputs: Sequence[tuple[str, str]]) -> None:
    """Refuse, before any work, an output that is one of the ``inputs`` ((what, path), e.g.
    ("scenario file", path)) or the same file as another output: same path, also through
    relative paths, symbolic links and hard links."""
    outputs = [o for o in outputs if o is not None]
    for k, output in enumerate(outputs):
        for what, path in inputs:
            if _same_file(output.path, Path(path)):
                raise output.error(f"cannot write there: it is an input, the {what} {path}")
        for other in outputs[:k]:
            if _same_file(output.path, other.path):
                raise output.error(f"cannot write there: {other.option} names the same file ({other.path})")


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a loop of links: compare what exists
        pass
    try:
        return os.path.samefile(a, b)  # hard links (both must exist)
    except (OSError, ValueError):
        return False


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
    output, picture = _plan_outputs(args)
    try:
        if sys.stderr.isatty():  # progress for people; logs and pipes get the one result line only
            print(f"building the z table of {len(scenario.placements)} pusher placements ...", file=sys.stderr)
        model = PushModel(scenario)
        result = plan(scenario, planner=args.planner, time_limit=args.time, seed=args.seed, model=model,
                      progress=True, strategy=args.strategy)
    except GrasplessError as exc:
        raise exc.within(source=args.scenario) from None
    data = result.to_dict()
    _write(data, output, picture, lambda tmp, fmt: plot_plan(result, tmp, fmt))
    status = "solved" if result.solved else "NOT solved"
    first = data["first_solution_s"]
    print(f"{args.scenario}: {status} by {result.planner} in {result.planning_time_s:.2f} s "
          f"(first solution {'-' if first is None else f'{first:.3f}'} s), "
          f"min z = {_format_z(result.min_z)}{_summary(data)}, {len(result.segments)} segments, "
          f"{result.motion_checks} motion checks")
    return 0 if result.solved else 1


def _summary(data: dict) -> str:
    """`` (bottleneck certified), 10.0 m pushed, 0.0 rad turned`` for the result line."""
    b, c = data["bottleneck"], data["cost"]
    if not data["solved"] or b is None:
        return ""
    return (f" ({'certified best' if b['certified'] else 'best found'} bottleneck), {c['length_m']:.3g} m moved, "
            f"{c['turning_rad']:.3g} rad turned, {c['replacements']} re-placements")


def _check_run(args: argparse.Namespace) -> None:
    from .cost import check_strategy
    from .scenario import check_seed

    if args.seed is not None:
        check_seed(args.seed, "--seed")
    if getattr(args, "strategy", None) is not None:  # plan has --strategy, bench does not
        check_strategy(args.strategy, "--strategy")
    if args.time is not None and not (args.time > 0 and math.isfinite(args.time)):
        raise GrasplessError(f"Expected a positive, finite time [s], got {args.time:g}", "--time")


def _plan_modes(args: argparse.Namespace, document: dict) -> int:
    from .mode_plan import plan_modes
    from .modes import ModeModel, load_mode_scenario
    from .plot import plot_mode_plan

    ms = load_mode_scenario(document, name=args.scenario)
    _check_run(args)
    output, picture = _plan_outputs(args)
    try:
        if sys.stderr.isatty():
            print(f"building the z tables of modes {', '.join(ms.modes)} on every face ...", file=sys.stderr)
        model = ModeModel(ms, progress=True)
        result = plan_modes(ms, planner=args.planner, time_limit=args.time, seed=args.seed, model=model, progress=True,
                            strategy=args.strategy)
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
          f"min z = {_format_z(result.min_z)}{_summary(data)}, modes " + ", ".join(f"{m} x{n}" for m, n in counts.items()))
    return 0 if result.solved else 1


def _plan_outputs(args: argparse.Namespace) -> tuple[Output | None, Output | None]:
    """``--output`` and ``--plot`` of ``plan``, checked before any work (also against each other
    and the scenario file)."""
    output = _check_output(args.output, "--output")
    picture = _check_output(args.plot, "--plot", PLOT_FORMATS)
    _check_distinct([output, picture], [("scenario file", args.scenario)])
    return output, picture


def _write(data: dict, output: Output | None, picture: Output | None, draw) -> None:
    """The plan file and its picture, renamed into place only when both exist."""
    _write_files([(output, lambda tmp: tmp.write_text(json.dumps(data, indent=1) + "\n")),
                  (picture, lambda tmp: draw(tmp, picture.path.suffix.lower()[1:]))])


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

    document = read_document(args.sweep)
    sweep = load_sweep(document, name=args.sweep)
    _check_workers(args)
    output = _check_output(args.output, "--output", TABLE_FORMATS, "a table")
    picture = _check_output(args.plot, "--plot", PLOT_FORMATS)
    inputs = [("sweep file", args.sweep)]
    if isinstance(document.get("scene"), str):  # the base scene's file (a path relative to the sweep file)
        inputs.append(("scene file", str(Path(args.sweep).parent / document["scene"])))
    _check_distinct([output, picture], inputs)
    if picture is not None:
        try:
            check_sweep_plot(sweep.shape)
        except GrasplessError as exc:
            raise exc.within(source=args.sweep) from None
    if output is not None and output.path.suffix.lower() == ".parquet":
        try:
            import pyarrow.parquet  # noqa: F401
        except ImportError:
            raise GrasplessError("writing Parquet needs pyarrow: pip install pyarrow", "--output") from None
    with _dask_field():
        table = run_sweep(sweep, workers=args.workers, dask=args.dask, progress=True)
    _write_files([(output, lambda tmp: table.write(tmp, output.path.suffix.lower()[1:])),
                  (picture, lambda tmp: plot_sweep(table, tmp, picture.path.suffix.lower()[1:]))])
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
    out = _check_folder(args.out, "--out")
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
    results = [_output_path(str(out / name), "--out", parent=False)  # refused when a folder, or its name too long
               for name in [DATABASE, *(f"{t.name}{suffix}" for t in tasks for suffix in (".log", "_min_z.png"))]]
    _check_distinct(results, [("scenario file", t.source) for t in tasks])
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
    it fails (a folder made here is removed again). Errors name ``out``, never the staging folder."""
    made = not os.path.lexists(out)
    stage = out / f".staging-{os.getpid()}"

    def shown(path) -> str:  # the user's name of a path in the staging folder
        path = Path(os.fsdecode(path)) if path is not None else out
        return str(out / path.relative_to(stage)) if path == stage or stage in path.parents else str(path)

    try:
        out.mkdir(exist_ok=True)
        shutil.rmtree(stage, ignore_errors=True)
        stage.mkdir()
        yield stage
        for name in names:
            os.replace(stage / name, out / name)
    except OSError as exc:
        raise GrasplessError(f"cannot write the results: {exc.strerror or exc}", "--out",
                             shown(exc.filename)) from None
    except GrasplessError as exc:  # e.g. the database, named by its file in the staging folder
        raise GrasplessError(exc.message, exc.field or "--out", shown(exc.source)) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if made:
            with contextlib.suppress(OSError):  # removed only when empty; gone or never made: nothing to do
                out.rmdir()


def _check_folder(value: str, option: str) -> Path:
    """Refuse, before any work, an output folder that cannot be made or written to: it is a file
    or a link to nothing, its parent is missing, or a folder or file made there (and removed at
    once) fails: /proc, read-only filesystems, names too long."""
    output = _output_path(value, option, folder=True)
    if os.path.isdir(value):
        _probe(output.path / f".graspless-probe.{os.getpid()}.tmp", output)
    else:
        try:
            os.mkdir(value)
            os.rmdir(value)
        except OSError as exc:
            raise output.error(f"cannot create the folder: {exc.strerror or exc}") from None
    return output.path


def _write_files(files: list[tuple[Output | None, Any]]) -> None:
    """``write(temporary path)`` for every (output, write) whose output is given; all are renamed
    into place only when all exist, so that a failure leaves no half output. Errors name the
    user's path (and option), never the temporary."""
    files = [(o, w) for o, w in files if o is not None]
    current = None
    try:
        for current, write in files:
            write(current.temporary)
        for current, _ in files:
            os.replace(current.temporary, current.path)
    except OSError as exc:
        raise current.write_error(exc) from None
    finally:
        for output, _ in files:
            with contextlib.suppress(OSError):
                output.temporary.unlink(missing_ok=True)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI; returns the exit status (0 success, 1 no plan found, 2 invalid input, 130
    interrupted by Ctrl-C)."""
    try:
        args = _parser().parse_args(argv)
        commands = {"z": command_z, "plan": command_plan, "bench": command_bench, "sweep": command_sweep}
        return commands[args.command](args)
    except GrasplessError as exc:
        print(f"graspless: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: temporaries are removed on the way out, no output is left half written
        clear = "\r\x1b[K" if sys.stderr.isatty() else ""  # a progress bar of a killed child process
        print(f"{clear}graspless: interrupted", file=sys.stderr)
        return 130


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
