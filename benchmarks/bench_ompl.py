"""OMPL planners compared on the shipped scenarios with ``graspless bench`` (ompl.tools.Benchmark).

Run from the repo root::

    .venv/bin/python benchmarks/bench_ompl.py            # 3 scenarios x 4 planners x 10 runs x 3 s (about 7 minutes)
    .venv/bin/python benchmarks/bench_ompl.py --quick    # paper_push, 2 planners x 2 runs x 0.5 s

Writes ``benchmarks/results/ompl/``: one OMPL ``.log`` per scenario, ``benchmark.db`` (load it in
Planner Arena, plannerarena.org), ``<scenario>_min_z.png`` and ``summary.txt`` (the printed table,
with the machine it ran on).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import os
import platform
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402
from planner.cli import main as cli

SCENARIOS = ROOT / "examples" / "scenarios"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one scenario, two planners, two short runs")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results" / "ompl")
    args = parser.parse_args()
    if args.quick:
        names, planners, runs, limit = ["paper_push"], "RRTstar,RRTConnect", 2, 0.5
    else:
        names, planners, runs, limit = (["paper_push", "push_around_wall", "pivot_walk"],
                                        "RRTstar,InformedRRTstar,BITstar,RRTConnect", 10, 3.0)
    args.out.mkdir(parents=True, exist_ok=True)
    argv = ["bench", *(str(SCENARIOS / f"{n}.toml") for n in names), "--planners", planners, "--runs", str(runs),
            "--time", str(limit), "--out", str(args.out)]
    command = "graspless " + " ".join(str(Path(a).relative_to(ROOT)) if a.startswith(str(ROOT)) else a for a in argv)
    print(command, flush=True)
    buffer = io.StringIO()
    with contextlib.redirect_stdout(buffer):
        status = cli(argv)
    text = buffer.getvalue()
    machine = f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    print(text, end="")
    print(f"machine: {machine}")
    if status == 0:
        table = "".join(line for line in text.splitlines(keepends=True) if not line.startswith("wrote to "))
        (args.out / "summary.txt").write_text(f"{command}\n{table}machine: {machine}\n")
    return status


if __name__ == "__main__":
    status = main()
    sys.stdout.flush()
    os._exit(status)  # skip the interpreter's teardown, where nanobind lists the OMPL objects it leaked
