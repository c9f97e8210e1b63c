"""Plan quality per scenario and search strategy: min z, length, turning, re-placements, tumbles,
pivot phases, time to the first solution, and the length against the shortest path found when
the length alone is optimized (z only >= min_margin).

Run from the repo root::

    .venv/bin/python benchmarks/bench_plans.py            # 5 scenarios x 3 strategies x 5 seeds x 10 s (~13 min)
    .venv/bin/python benchmarks/bench_plans.py --quick    # 2 scenarios, 1 seed, 2 s

Strategies (``[objective] strategy``): ``bottleneck`` (the default: bisection over the model's z
levels with RRTConnect, then the motion cost under the bottleneck), ``lexicographic`` (one OMPL
objective, RRT*), ``length`` (the reference: length only). Prints a table of medians and writes
``benchmarks/results/plans.json``.
"""

from __future__ import annotations

import argparse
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
from planner import build_model, load_any_scenario, plan  # noqa: E402

SCENARIOS = ["paper_push", "push_around_wall", "flip_then_push", "pivot_walk", "narrow_gap"]
STRATEGIES = ["bottleneck", "lexicographic", "length"]


def runner(name: str):
    """(plan function, model) of a shipped scenario."""
    scenario = load_any_scenario(ROOT / "examples" / "scenarios" / f"{name}.toml")  # push or multi-mode
    model = build_model(scenario)
    return (lambda **kw: plan(scenario, model=model, **kw)), model


def row(result) -> dict:
    data = result.to_dict()
    cost = data["cost"]
    return {"solved": result.solved, "min_z": result.min_z if result.solved else None,
            "certified": bool(data["bottleneck"] and data["bottleneck"]["certified"]),
            "length_m": cost["length_m"], "turning_rad": cost["turning_rad"], "replacements": cost["replacements"],
            "tumbles": cost["tumbles"], "pivot_phases": cost["pivot_phases"], "cost": cost["total"],
            "first_solution_s": result.first_solution_s}


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1 .. N (default 5)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    scenarios = SCENARIOS[:2] if args.quick else SCENARIOS
    seeds = [1] if args.quick else list(range(1, args.seeds + 1))
    limit = 2.0 if args.quick else 10.0
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    print(f"{len(seeds)} seeds x {limit:g} s per plan, RRTstar as the scenario's planner; medians")
    out = {"seeds": seeds, "time_s": limit, "rows": []}
    header = ("scenario", "strategy", "solved", "min z", "certified", "length m", "x shortest", "turning rad",
              "re-placements", "tumbles", "pivot phases", "first s")
    print(" | ".join(header))
    for name in scenarios:
        started = time.perf_counter()
        run, _ = runner(name)
        build = time.perf_counter() - started
        shortest = None
        per_strategy = {}
        for strategy in reversed(STRATEGIES):  # "length" first: the reference of the ratio
            rows = [row(run(strategy=strategy, seed=s, time_limit=limit)) for s in seeds]
            per_strategy[strategy] = rows
            if strategy == "length":
                shortest = median([r["length_m"] for r in rows if r["solved"]])
        for strategy in STRATEGIES:
            rows = per_strategy[strategy]
            solved = [r for r in rows if r["solved"]]
            m = {k: median([r[k] for r in solved]) for k in ("min_z", "length_m", "turning_rad", "replacements",
                                                              "tumbles", "pivot_phases", "first_solution_s", "cost")}
            ratio = m["length_m"] / shortest if shortest and m["length_m"] is not None else None
            entry = {"scenario": name, "strategy": strategy, "model_build_s": build, "runs": rows,
                     "solved": len(solved), "certified": sum(r["certified"] for r in solved), "median": m,
                     "length_ratio": ratio, "shortest_length_m": shortest}
            out["rows"].append(entry)

            def f(v, digits=4):
                return "-" if v is None else f"{v:.{digits}g}"

            print(" | ".join([name, strategy, f"{len(solved)}/{len(rows)}", f(m["min_z"]),
                              f"{entry['certified']}/{len(solved)}", f(m["length_m"]), f(ratio, 3),
                              f(m["turning_rad"]), f(m["replacements"]), f(m["tumbles"]), f(m["pivot_phases"]),
                              f(m["first_solution_s"], 3)]), flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / ("plans_quick.json" if args.quick else "plans.json")).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
