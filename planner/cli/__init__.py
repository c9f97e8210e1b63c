"""The ``graspless`` command line, one module per command: :mod:`.z`, :mod:`.plan`, :mod:`.sweep`,
:mod:`.bench`, :mod:`.view`, :mod:`.simulate` (imported when their command runs: ``graspless z`` on
problem files loads neither OMPL, coal nor Pinocchio); output files in :mod:`.files`, shared options in :mod:`.options`.

Invalid input exits with status 2 and one line on stderr naming the file and the field; nothing
is written, since every input and output is checked before any work.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
from collections.abc import Sequence

import stability
from stability import GrasplessError

from planner.cli.options import batch_options


class _Parser(argparse.ArgumentParser):
    """An argument parser whose usage errors are one line and exit 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        raise GrasplessError(f"{message} (see '{self.prog} --help')")


def _parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="graspless", description="Stability measure and planning for graspless manipulation.")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    _add_z(sub)
    p = sub.add_parser("plan", help="plan a push that maximizes the minimum z (scenario file, TOML)")
    p.add_argument("scenario", metavar="SCENARIO", help="scenario file (.toml or .json)")
    p.add_argument("--planner", help="OMPL planner (default: the scenario's), e.g. RRTstar, BITstar, RRTConnect")
    p.add_argument("--time", type=float, help="time of the whole command [s] (default: the scenario's); with a "
                   "budget, only a cap")
    p.add_argument("--budget", type=int, help="search work units (motion checks, motion costs, planner iterations): "
                   "the same plan on any machine (default: the scenario's, else timed)")
    p.add_argument("--seed", type=int, help="random seed (default: the scenario's)")
    p.add_argument("--strategy", help="bottleneck (default), lexicographic or length (default: the scenario's)")
    p.add_argument("-o", "--output", metavar="PLAN.json", help="write the plan as JSON")
    p.add_argument("--plot", metavar="PLAN.png", help="write a picture of the plan")
    p.add_argument("--html", metavar="PLAN.html", help="write the plan in 3D: a self-contained HTML page")
    v = sub.add_parser("view", help="a plan in 3D: one self-contained HTML page (works offline, opened from disk)")
    v.add_argument("plan", metavar="PLAN.json", help="plan file written by graspless plan -o")
    v.add_argument("-o", "--output", required=True, metavar="PLAN.html", help="the HTML page to write")
    v.add_argument("--scenario", metavar="FILE", help="the plan's scenario file (default: the one the plan names)")
    b = sub.add_parser("bench", help="benchmark OMPL planners on scenarios (OMPL logs, Planner Arena database, plots)")
    b.add_argument("scenarios", nargs="+", metavar="SCENARIO", help="scenario files (.toml or .json)")
    b.add_argument("--planners", required=True, help="comma-separated OMPL planners, e.g. RRTstar,BITstar,RRTConnect")
    b.add_argument("--runs", type=int, default=10, help="runs per planner and scenario (default: 10)")
    b.add_argument("--time", type=float, default=5.0, help="time per run [s] (default: 5)")
    b.add_argument("--seed", type=int, help="random seed (default: each scenario's)")
    b.add_argument("--out", required=True, metavar="DIR", help="folder for the .log files, benchmark.db and plots")
    batch_options(b, workers=1)
    w = sub.add_parser("sweep", help="z over a grid of parameters of a scene (sweep file, TOML)")
    w.add_argument("sweep", metavar="SWEEP", help="sweep file (.toml or .json)")
    w.add_argument("-o", "--output", metavar="TABLE.csv", help="write the table (.csv or .parquet)")
    w.add_argument("--plot", metavar="SWEEP.png", help="write a heatmap of z")
    batch_options(w, workers=0)
    from planner.cli.simulate import add_parser

    add_parser(sub)
    return parser


def _add_z(sub: argparse._SubParsersAction) -> None:
    """The ``z`` command's parser, added to the subcommands ``sub``."""
    z = sub.add_parser("z", help="evaluate the stability measure z of problem or scene files (JSON or TOML)")
    z.add_argument("files", nargs="+", metavar="FILE", help="problem or scene files (.json or .toml)")
    z.add_argument("--json", action="store_true", help="print one JSON object per file instead of a table")
    z.add_argument("--max-pieces", type=int, default=stability.MAX_PIECES, metavar="N",
                   help=f"refuse a problem with more candidate pieces of A (default: {stability.MAX_PIECES})")
    z.add_argument(
        "--method", choices=sorted(stability.METHODS), default="fast", help="LP backend (default: fast)"
    )
    z.add_argument("--pieces", metavar="RULE",
                   help="how each ray is measured: union, admissible or rigid (default: each file's, union unless "
                        "it says otherwise)")
    z.add_argument("--radius", action="store_true",
                   help="also the stability radius r* over every direction, with certified bounds (stability.radius)")
    z.add_argument("--tol", type=float, default=1e-6, help="relative tolerance of --radius (default: 1e-6)")
    z.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="time limit of --radius per file [s] (default: 60): then its bounds, uncertified")


def main(argv: Sequence[str] | None = None) -> int:
    """Run the CLI on the arguments ``argv`` (default: ``sys.argv[1:]``); returns the exit status
    (0 success, 1 no plan found, 2 invalid input, 130 interrupted by Ctrl-C)."""
    if sys.stderr is not None:
        return _main(argv)
    # Started with stderr closed: print(file=None) would put the commands' messages (and tqdm's
    # bars) into stdout, among the results. They go nowhere instead.
    with open(os.devnull, "w") as sink:
        sys.stderr = sink
        try:
            return _main(argv)
        finally:
            sys.stderr = None


def _say(line: str) -> None:
    """``line`` on stderr, and nowhere when it is closed or cannot be written (the exit status says it)."""
    if sys.stderr is None:
        return
    with contextlib.suppress(OSError, ValueError):
        print(line, file=sys.stderr, flush=True)


def _main(argv: Sequence[str] | None) -> int:
    """:func:`main` with a stderr (maybe a sink)."""
    try:
        args = _parser().parse_args(argv)
        if sys.stdout is None:  # started with stdout closed: the results would go nowhere
            raise GrasplessError("standard output is closed: run with it open, or redirected (> FILE)")
        status = importlib.import_module(f"planner.cli.{args.command}").run(args)
        sys.stdout.flush()  # here, where a full disk or a closed pipe is one line, not at exit
        return status
    except GrasplessError as exc:
        _say(f"graspless: error: {exc}")
        return 2
    except OSError as exc:  # the commands' own files are checked and named: this is stdout
        if sys.stdout is not None and not _stdout_failed(exc):
            raise
        _say(f"graspless: error: cannot write to standard output: {exc.strerror or exc}")
        return 2
    except KeyboardInterrupt:  # Ctrl-C: temporaries are removed on the way out, no output is left half written
        clear = ""
        with contextlib.suppress(OSError, ValueError):  # a closed stderr: no bar to clear
            clear = "\r\x1b[K" if sys.stderr.isatty() else ""  # a progress bar of a killed child process
        _say(f"{clear}graspless: interrupted")
        return 130


def _stdout_failed(exc: OSError) -> bool:
    """Whether ``exc`` came from standard output: it still cannot be flushed, or the error names
    no file (every other file is named by its command). Its unwritten rest is then dropped, so
    that the exit does not fail on it again."""
    try:
        sys.stdout.flush()
        if exc.filename is not None:
            return False
    except OSError:
        pass
    with contextlib.suppress(OSError, ValueError):
        sys.stdout = open(os.devnull, "w")  # noqa: SIM115 - open until the process ends
    return True


def entry() -> None:
    """The console script: like :func:`main`, but ends the process without the interpreter's
    teardown, where nanobind reports the OMPL objects that Python subclasses keep alive (harmless
    noise on stderr after the one-line result)."""
    status = main()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(OSError, ValueError, AttributeError):  # a full or closed stream: said already
            stream.flush()
    os._exit(status)


if __name__ == "__main__":
    entry()
