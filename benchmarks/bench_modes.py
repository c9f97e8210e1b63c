"""Tumble and pivot planning on the shipped scenarios: z-table build time, and per seed success,
time to the first solution, final min z (and whether the bottleneck is certified), the modes used
and the motion cost's terms (length, turning, re-placements, tumbles, pivot phases).

Run from the repo root::

    .venv/bin/python benchmarks/bench_modes.py            # 3 scenarios x 5 seeds x 10 s (about 4 minutes)
    .venv/bin/python benchmarks/bench_modes.py --quick    # pivot_walk, 1 seed x 10 s

Prints a table and writes ``benchmarks/results/modes.json`` and a picture of each scenario's
seed-1 plan (``<scenario>_plan.png``). Also checks that ``pivot_walk`` with pushing alone has no
way to move the box.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import statistics
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402
from planner.plans.plan import plan
from planner.models.modes import ModeModel
from planner.scenarios.modes import load_mode_scenario
from planner.plans.plot import plot_plan
from stability import GrasplessError  # noqa: E402

SCENARIOS = ROOT / "examples" / "scenarios"


def run(name: str, seeds: list[int], limit: float, out: Path) -> dict:
    ms = load_mode_scenario(SCENARIOS / f"{name}.toml")
    started = time.perf_counter()
    model = ModeModel(ms)
    build = time.perf_counter() - started
    runs = []
    for seed in seeds:
        result = plan(ms, model=model, seed=seed, time_limit=limit)
        modes = result.modes()
        data = result.to_dict()
        runs.append({"seed": seed, "solved": result.solved, "first_solution_s": result.first_solution_s,
                     "min_z": result.min_z, "certified": bool(data["bottleneck"]["certified"]), "cost": data["cost"],
                     "modes": {m: modes.count(m) for m in ("push", "tumble", "pivot")}})
        if seed == seeds[0] and result.solved:
            plot_plan(data, ms, out / f"{name}_plan.png")
    return {"scenario": name, "build_s": build, "holds": len(model.holds), "runs": runs}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="pivot_walk only, one seed, 10 s")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    names, seeds, limit = (["pivot_walk"], [1], 10.0) if args.quick else (
        ["pivot_walk", "flip_then_push", "stand_up_the_ramp"], [1, 2, 3, 4, 5], 10.0)
    rows = [run(name, seeds, limit, args.out) for name in names]
    ms = load_mode_scenario(SCENARIOS / "pivot_walk.toml")
    try:
        ModeModel(dataclasses.replace(ms, modes=("push",)))
        push_only = "a push hold exists"
    except GrasplessError as exc:
        push_only = exc.message.split(" (")[0]
    print(f"pivot_walk with modes = ['push']: {push_only}")
    print("| scenario | z tables | holds | solved | certified | median first solution | min z per seed | "
          "median length [m] | median turning [rad] | re-placements | tumbles | pivot phases | modes (seed 1) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|---|")
    for row in rows:
        runs = row["runs"]
        solved = [r for r in runs if r["solved"]]

        def median(key: str, digits: int = 3) -> str:
            return f"{statistics.median(r['cost'][key] for r in solved):.{digits}g}" if solved else "-"

        first = statistics.median(r["first_solution_s"] for r in solved) if solved else float("nan")
        zs = ", ".join(f"{r['min_z']:.4f}" if r["solved"] else "-" for r in runs)
        modes = ", ".join(f"{m} x{n}" for m, n in runs[0]["modes"].items() if n)
        print(f"| {row['scenario']} | {row['build_s']:.1f} s | {row['holds']} | {len(solved)}/{len(runs)} | "
              f"{sum(r['certified'] for r in solved)}/{len(solved)} | {first:.3f} s | {zs} | {median('length_m')} | "
              f"{median('turning_rad')} | {median('replacements')} | {median('tumbles')} | {median('pivot_phases')} | "
              f"{modes} |")
    result = {"machine": {"arch": platform.machine(), "cpu": cpu_name(), "python": platform.python_version(),
                          "cores": os.cpu_count()},
              "time_limit_s": limit, "push_only_pivot_walk": push_only, "scenarios": rows}
    (args.out / "modes.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"wrote {args.out / 'modes.json'} and the plan pictures")
    return 0 if all(r["solved"] for row in rows for r in row["runs"]) else 1


if __name__ == "__main__":
    sys.exit(main())
