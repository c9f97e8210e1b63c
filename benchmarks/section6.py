"""The paper's Section 6 table, reproduced: z of each example by the fast path and by the brute
force, next to the value Maeda & Arai print, and the one-point / two-point push sweep.

Run from the repo root (about 20 seconds)::

    .venv/bin/python benchmarks/section6.py

Prints the table and writes ``benchmarks/results/section6.json`` and
``benchmarks/results/one_vs_two_point_push.png`` (the sweep of ``examples/sweeps``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import stability  # noqa: E402
from bench_stability import cpu_name  # noqa: E402
from planner.outputs.figures import plot_sweep
from robots.sweep import load_sweep, run_sweep  # noqa: E402

PAPER = ROOT / "examples" / "paper"
OUT = ROOT / "benchmarks" / "results"
#: (file, what it is, the value the paper prints)
EXAMPLES = [
    ("stationary", "stationary on the table", 1.3),
    ("one_point_push", "one-point push at (1, 0, 0)", 0.0),
    ("two_point_push", "two-point push at (1, ±½, 0)", 0.23),
    ("rotation_cor_vertices_boundary", "rotation, COR + 4 vertices + 4 boundary points", 1.2),
    ("rotation_cor_vertices", "rotation, COR + 4 vertices", 1.1),
    ("rotation_vertices", "rotation, 4 vertices", 0.7),
]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", type=Path, default=OUT)
    out = parser.parse_args().out
    rows = []
    print("| example | paper | graspless (fast) | brute force | \\|Δz\\| | fast [ms] | brute force [ms] |")
    print("| --- | --- | --- | --- | --- | --- | --- |")
    for name, what, paper in EXAMPLES:
        problem = stability.load_problem(PAPER / f"{name}.json")
        start = time.perf_counter()
        fast = stability.FastEngine().evaluate(problem)
        t_fast = time.perf_counter() - start
        start = time.perf_counter()
        brute = stability.evaluate(problem, method="brute_force")
        t_brute = time.perf_counter() - start
        rows.append({"example": name, "paper": paper, "z": fast.z, "z_brute_force": brute.z,
                     "abs_diff": abs(fast.z - brute.z), "fast_s": t_fast, "brute_force_s": t_brute})
        print(f"| {what} (`{name}.json`) | {paper:g} | {fast.z:.4f} | {brute.z:.4f} | {abs(fast.z - brute.z):.0e} | "
              f"{t_fast * 1e3:.1f} | {t_brute * 1e3:.0f} |", flush=True)
    sweep = load_sweep(ROOT / "examples" / "sweeps" / "one_vs_two_point_push.toml")
    table = run_sweep(sweep, workers=1)
    names = list(sweep.axes[0].values)
    straight = sweep.axes[1].labels.index(0.0)
    one, two = (table.z[names.index(n)] for n in ("one_point", "two_point"))
    angles = sweep.axes[1].labels
    feasible_one = [d for d, ok in zip(angles, table.feasible[names.index("one_point")]) if ok]
    feasible_two = [d for d, ok in zip(angles, table.feasible[names.index("two_point")]) if ok]
    positive_two = [d for d, z in zip(angles, two) if z > 0]
    print(f"\nsweep over the push direction ({angles[0]:g} to {angles[-1]:g} deg): one point: z = {one[straight]:.4f} "
          f"straight, feasible only at {feasible_one} deg; two points: z = {two[straight]:.4f} straight, feasible "
          f"from {min(feasible_two):g} to {max(feasible_two):g} deg, z > 0 at {len(positive_two)} of those "
          f"{len(feasible_two)} angles")
    out.mkdir(parents=True, exist_ok=True)
    plot_sweep(table, out / "one_vs_two_point_push.png")
    machine = f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    (out / "section6.json").write_text(json.dumps({
        "machine": machine, "examples": rows,
        "sweep": {"one_point_straight": float(one[straight]), "one_point_feasible_deg": feasible_one,
                  "two_point_straight": float(two[straight]), "two_point_feasible_deg": feasible_two,
                  "two_point_positive_deg": positive_two}}, indent=1) + "\n")
    print(f"machine: {machine}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
