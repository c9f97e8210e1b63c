"""``graspless sweep SWEEP [-o TABLE.csv] [--plot SWEEP.png]``: z over a grid of parameters of a scene."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

from stability import GrasplessError
from stability.documents import read_document

from planner.cli.files import PLOT_FORMATS, check_distinct, check_output, write_files
from planner.cli.options import check_workers, dask_field
from planner.cli.z import format_z


#: Failed sweep points listed on stderr, at most.
MAX_FAILURE_LINES = 10


def run(args: argparse.Namespace) -> int:
    """Run ``graspless sweep`` on the parsed ``args``: check the sweep file and the outputs, compute
    z at every point of the grid, write the table and the heatmap, and print one summary line;
    returns the exit status (0 no point failed, 1 some failed)."""
    from robots.sweep import TABLE_FORMATS, failure_lines, load_sweep, run_sweep

    from planner.outputs.figures import check_sweep_plot, plot_sweep

    document = read_document(args.sweep)
    sweep = load_sweep(document, name=args.sweep)
    check_workers(args)
    output = check_output(args.output, "--output", TABLE_FORMATS, "a table")
    picture = check_output(args.plot, "--plot", PLOT_FORMATS)
    inputs = [("sweep file", args.sweep)]
    if isinstance(document.get("scene"), str):  # the base scene's file (a path relative to the sweep file)
        inputs.append(("scene file", str(Path(args.sweep).parent / document["scene"])))
    check_distinct([output, picture], inputs)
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
    with dask_field():
        table = run_sweep(sweep, workers=args.workers, dask=args.dask, progress=True)
    write_files([(output, lambda tmp: table.write(tmp, output.path.suffix.lower()[1:])),
                  (picture, lambda tmp: plot_sweep(table, tmp, picture.path.suffix.lower()[1:]))])
    _print_failures(failure_lines(table))
    grid = " x ".join(map(str, sweep.shape))
    print(f"{args.sweep}: {table.z.size} points ({grid}) in {table.seconds:.2f} s ({table.ran_on}), "
          f"{int(table.feasible.sum())} feasible{_best(sweep, table)}, {len(table.errors)} failed")
    return 1 if table.errors else 0


def _print_failures(lines: list[str]) -> None:
    """The first :data:`MAX_FAILURE_LINES` of the failed points' ``lines`` on stderr, and how many more."""
    for line in lines[:MAX_FAILURE_LINES]:
        print(f"graspless: sweep point failed: {line}", file=sys.stderr)
    if len(lines) > MAX_FAILURE_LINES:
        print(f"graspless: ... and {len(lines) - MAX_FAILURE_LINES} more failed points (the table's error column "
              f"has each)", file=sys.stderr)


def _best(sweep, table) -> str:
    """The summary's ", max z = ... at ..." of the best feasible point and its ties ("" when none is feasible)."""
    values = np.where(table.feasible, table.z, np.nan)
    if np.isnan(values).all():
        return ""
    top = np.nanmax(values)
    ties = np.argwhere(values == top if math.isinf(top) else np.abs(values - top) <= 1e-9 * max(1.0, top))
    label = ", ".join(f"{n}={v}" for n, v in sweep.label(tuple(int(i) for i in ties[0])).items())
    n = len(ties) - 1
    more = "" if not n else f" and {n} more point{'s' if n > 1 else ''} " + ("with z = inf" if math.isinf(top)
                                                                          else "within 1e-9")
    return f", max z = {format_z(float(top))} at {label}{more}"
