"""Options shared by several commands: the run options of plan and bench, and the batch
options (local workers or a Dask cluster) of sweep and bench."""

from __future__ import annotations

import argparse
import contextlib
import math

from stability import GrasplessError


def batch_options(parser: argparse.ArgumentParser, workers: int) -> None:
    """Add the batch options ``--workers`` and ``--dask`` to the command's ``parser``; ``workers``
    is the default number of local processes (0: one per CPU)."""
    default = "one per CPU" if workers == 0 else str(workers)
    parser.add_argument("--workers", type=int, default=workers,
                        help=f"local processes (default: {default}; 0: one per CPU)")
    parser.add_argument("--dask", metavar="ADDRESS",
                        help="run on an existing Dask cluster instead, e.g. tcp://127.0.0.1:8786")


def check_run(args: argparse.Namespace) -> None:
    """Check the run options of the parsed ``args`` (``--seed``, ``--planner`` and ``--strategy``
    if the command has them, ``--time`` [s], ``--budget``) that were given, before any table is built; raises
    :class:`~stability.GrasplessError` naming the option."""
    from planner.plugin.cost import check_strategy
    from planner.plugin.planners import check_planner
    from planner.plugin.problem import check_seed
    from planner.scenarios.push import check_budget, check_time

    if isinstance(getattr(args, "planner", None), str):  # plan has --planner, bench --planners
        try:
            check_planner(args.planner)
        except GrasplessError as exc:
            raise GrasplessError(exc.message, "--planner") from None
    if args.seed is not None:
        check_seed(args.seed, "--seed")
    if getattr(args, "strategy", None) is not None:  # plan has --strategy, bench does not
        check_strategy(args.strategy, "--strategy")
    if args.time is not None and not (args.time > 0 and math.isfinite(args.time)):
        raise GrasplessError(f"Expected a positive, finite time [s], got {args.time:g}", "--time")
    if args.time is not None:
        check_time(args.time, "--time")
    if getattr(args, "budget", None) is not None:  # plan has --budget
        check_budget(args.budget, "--budget")


@contextlib.contextmanager
def dask_field():
    """Errors about the Dask cluster name the option they came from."""
    try:
        yield
    except GrasplessError as exc:
        if exc.field == "dask":
            raise GrasplessError(exc.message, "--dask") from None
        raise


def check_workers(args: argparse.Namespace) -> None:
    """Check the ``--workers`` option of the parsed ``args``: 0 (one per CPU) or more."""
    if args.workers < 0:
        raise GrasplessError(f"Expected 0 (one per CPU) or more processes, got {args.workers}", "--workers")
