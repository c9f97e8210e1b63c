"""``graspless bench SCENARIO... --planners A,B --out DIR``: OMPL benchmarks of planners on
scenarios (OMPL logs, the Planner Arena database, plots of min z against time)."""

from __future__ import annotations

import argparse
import sys

from stability import GrasplessError
from stability.documents import read_document

from planner.cli.files import check_distinct, check_folder, output_path, staging
from planner.cli.options import check_run, check_workers, dask_field

#: Most runs per planner and scenario (10,000 runs of 5 s are already three days).
MAX_RUNS = 10_000


def run(args: argparse.Namespace) -> int:
    """Run ``graspless bench`` on the parsed ``args``: check every input and output, benchmark
    each scenario (locally or on Dask), then write the logs, the database and the plots into
    ``--out`` together; returns the exit status (0 all done, 1 some or all scenarios failed)."""
    from stability.batch import TaskFailure, run_tasks

    from planner.outputs.bench import (DATABASE, bench_experiment, format_summary, read_progress, read_summary,
                                       write_database)
    from planner.outputs.figures import plot_benchmark

    planners = _check_options(args)
    out = check_folder(args.out, "--out")
    tasks = _tasks(args, planners)
    results = [output_path(str(out / name), "--out", parent=False)  # refused when a folder, or its name too long
               for name in [DATABASE, *(f"{t.name}{suffix}" for t in tasks for suffix in (".log", "_min_z.png"))]]
    check_distinct(results, [("scenario file", t.source) for t in tasks])
    with dask_field():
        outcomes = run_tasks(bench_experiment, tasks, workers=args.workers, dask=args.dask, progress=len(tasks) > 1,
                             desc="bench", unit="scenario")
    done = [o for o in outcomes if not isinstance(o, TaskFailure)]
    _report_failures([o for o in outcomes if isinstance(o, TaskFailure)], tasks)
    if not done:
        return 1
    names = [DATABASE, *(f"{e.name}{suffix}" for e in done for suffix in (".log", "_min_z.png"))]
    with staging(out, names) as stage:  # logs, database and plots appear in DIR together, or not at all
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


def _check_options(args: argparse.Namespace) -> tuple[str, ...]:
    """The planners of ``args``, after checking them, the runs and the run and worker options."""
    from planner.outputs.bench import check_planners

    try:
        planners = check_planners([n.strip() for n in args.planners.split(",") if n.strip()])
    except GrasplessError as exc:
        raise GrasplessError(exc.message, "--planners") from None
    if not 1 <= args.runs <= MAX_RUNS:
        raise GrasplessError(f"Expected 1 to {MAX_RUNS} runs, got {args.runs}", "--runs")
    check_run(args)
    check_workers(args)
    return planners


def _tasks(args: argparse.Namespace, planners: tuple[str, ...]) -> list:
    """One :class:`~planner.outputs.bench.BenchTask` per scenario file of ``args``, each read and checked."""
    from planner.outputs.bench import BenchTask, experiment_name
    from planner.scenarios.modes import is_mode_scenario, load_mode_scenario
    from planner.scenarios.push import load_scenario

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
    return tasks


def _report_failures(failures: list, tasks: list) -> None:
    """One stderr line per failed experiment of ``failures``, with its task's settings."""
    for o in failures:
        task = tasks[o.index]
        runs = f"{task.runs} run{'s' if task.runs > 1 else ''}"
        print(f"graspless: bench failed on {task.source} (planners {','.join(task.planners)}, {runs} of "
              f"{task.time:g} s, seed {task.seed}): {o.error}", file=sys.stderr)
