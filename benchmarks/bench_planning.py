"""Push planning per OMPL planner: success, time to first solution, final min z, length and turning, motion checks per second.

Run from the repo root::

    .venv/bin/python benchmarks/bench_planning.py            # 6 planners x 5 seeds x 10 s (about 6 minutes)
    .venv/bin/python benchmarks/bench_planning.py --quick    # smoke run

Prints a table and writes ``benchmarks/results/planning.json`` and ``planning.png``. The motion
check throughput is measured directly on uncached random motions of ``push_around_wall`` (the
stability of each push segment from the model's z table, the collisions densely along it), and
against evaluating z with the fast engine for every segment of every motion (what a planner
would pay without the table), in the same process. Last, the live model's targets on
``push_up_ramp`` (live states and motion checks in planning per second,
:func:`bench_live_model.measure`; all four live scenarios: ``bench_live_model.py``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import stability  # noqa: E402
from bench_live_model import measure as measure_live  # noqa: E402
from bench_stability import cpu_name  # noqa: E402
from planner import load_scenario, plan  # noqa: E402
from planner.models.push import KINDS, PushModel

PLANNERS = ["RRTstar", "InformedRRTstar", "SORRTstar", "BITstar", "RRTConnect", "RRT"]
SCENARIO = ROOT / "examples" / "scenarios" / "push_around_wall.toml"


def random_motions(model: PushModel, n: int, rng: np.random.Generator) -> list[tuple[tuple, tuple]]:
    """Pairs of states (x, y, heading, placement) about one turning radius apart, in the bounds."""
    b = model.scenario.bounds
    out = []
    for _ in range(n):
        p = int(rng.integers(len(model.scenario.placements)))
        x, y = rng.uniform(b[0, 0], b[0, 1]), rng.uniform(b[1, 0], b[1, 1])
        h = rng.uniform(-math.pi, math.pi)
        step = rng.uniform(0.5, 2.0) * model.radius
        a = (x, y, h, p)
        goal = (x + step * math.cos(h + rng.normal(0, 0.5)), y + step * math.sin(h + rng.normal(0, 0.5)),
                h + rng.normal(0, 1.0), p)
        out.append((a, goal))
    return out


def throughput(model: PushModel, n: int, rng: np.random.Generator) -> dict:
    """Motion checks per second with the z table, and with z evaluated per segment."""
    motions = random_motions(model, n, rng)
    model._cache.clear()
    start = time.perf_counter()
    valid = 0
    for a, b in motions:
        m = model.motion(a, b)
        valid += m.margin >= model.scenario.min_margin and model.motion_is_free(m)
    table_s = (time.perf_counter() - start) / n
    sample = motions[: max(3, n // 50)]
    engine = stability.FastEngine()
    start = time.perf_counter()
    for a, b in sample:  # the same motions, with every segment's z evaluated (warm engine)
        m = model.motion(a, b)
        placement = model.scenario.placements[m.placement]
        for seg in m.segments:
            engine.evaluate(model.problem(placement, model.twist(placement, seg.kind)))
        model.motion_is_free(m)
    direct_s = (time.perf_counter() - start) / len(sample)
    return {"motions": n, "valid": int(valid), "table_s_per_check": table_s, "checks_per_s": 1.0 / table_s,
            "direct_s_per_check": direct_s, "direct_checks_per_s": 1.0 / direct_s, "speedup": direct_s / table_s}


def run_planners(names: list[str], seeds: list[int], limit: float) -> list[dict]:
    scenario = load_scenario(SCENARIO)
    start = time.perf_counter()
    model = PushModel(scenario)
    build_s = time.perf_counter() - start
    print(f"  z table of {len(scenario.placements)} placements x {len(KINDS)} kinds built in {build_s:.1f} s; "
          f"turning radius {model.radius:.3f} m")
    rows = []
    for name in names:
        runs = [plan(scenario, planner=name, seed=s, model=model, time_limit=limit) for s in seeds]
        solved = [r for r in runs if r.solved]
        row = {
            "planner": name,
            "optimizing": runs[0].optimizing,
            "runs": len(runs),
            "success_rate": len(solved) / len(runs),
            "first_solution_s_median": statistics.median(r.first_solution_s for r in solved) if solved else None,
            "min_z": [r.min_z if r.solved else None for r in runs],
            "min_z_mean": statistics.mean(r.min_z for r in solved) if solved else None,
            "certified": sum(bool(r.search.certified) for r in solved),
            "length_m_median": statistics.median(r.terms.length for r in solved) if solved else None,
            "turning_rad_median": statistics.median(r.terms.turning for r in solved) if solved else None,
            "replacements_median": statistics.median(r.terms.replacements for r in solved) if solved else None,
            "planning_time_s_mean": statistics.mean(r.planning_time_s for r in runs),
            "motion_checks_per_s": sum(r.motion_checks for r in runs) / sum(r.planning_time_s for r in runs),
            "motion_evaluations_per_s": sum(r.motion_evaluations for r in runs) / sum(r.planning_time_s for r in runs),
        }
        rows.append(row)
        first = row["first_solution_s_median"]
        print(f"  {name:<16} {'opt' if row['optimizing'] else 'feas':>4}  solved {len(solved)}/{len(runs)}  "
              f"first {first if first is None else round(first, 3)} s  "
              f"min z mean {row['min_z_mean'] if row['min_z_mean'] is None else round(row['min_z_mean'], 4)} "
              f"(certified {row['certified']})  length {row['length_m_median']} m  "
              f"turning {row['turning_rad_median']} rad  re-placements {row['replacements_median']}  "
              f"checks/s {row['motion_checks_per_s']:.0f}  motion costs/s {row['motion_evaluations_per_s']:.0f}")
    return rows, model, build_s


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4))
    names = [r["planner"] for r in rows]
    for k, r in enumerate(rows):
        values = [z for z in r["min_z"] if z is not None]
        left.scatter([k] * len(values), values, color="tab:blue" if r["optimizing"] else "tab:gray", zorder=3)
        if values:
            left.hlines(statistics.mean(values), k - 0.3, k + 0.3, color="k")
    left.set_xticks(range(len(names)), names, rotation=30)
    left.set_ylabel("final min z of the plan")
    left.set_title("push_around_wall: min z per run (bar: mean)")
    firsts = [r["first_solution_s_median"] or 0.0 for r in rows]
    right.bar(range(len(names)), firsts, color=["tab:blue" if r["optimizing"] else "tab:gray" for r in rows])
    right.set_xticks(range(len(names)), names, rotation=30)
    right.set_yscale("log")
    right.set_ylabel("median time to first solution [s]")
    right.set_title("blue: optimizing, grey: feasibility only")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two planners, one seed, 1 s")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    names = ["RRTstar", "RRTConnect"] if args.quick else PLANNERS
    seeds = [1] if args.quick else [1, 2, 3, 4, 5]
    limit = 1.0 if args.quick else 10.0
    print(f"Planners on push_around_wall ({len(seeds)} seeds, {limit:g} s each):")
    rows, model, build_s = run_planners(names, seeds, limit)
    print("Motion checks (stability + collision), uncached random motions:")
    speed = throughput(model, 200 if args.quick else 5000, np.random.default_rng(7))
    print(f"  with the z table: {speed['checks_per_s']:.0f} checks/s; evaluating z per segment: "
          f"{speed['direct_checks_per_s']:.1f} checks/s ({speed['speedup']:.0f}x); {speed['valid']} of "
          f"{speed['motions']} valid")
    print("Live stability on push_up_ramp (targets: 2,000 states/s, 200 motion checks/s in planning):")
    live = measure_live("push_up_ramp", *((60, 10, [1], 2.0) if args.quick else (400, 100, [1, 2, 3, 4, 5], 10.0)))
    print(f"  {live['states_per_s']:.0f} live states/s; {live['motion_checks_per_s_planning']:.0f} motion checks/s in "
          f"planning ({live['motion_checks_per_s_live']:.1f}/s on uncached random motions); solved "
          f"{sum(p['solved'] for p in live['plans'])}/{len(live['plans'])}")
    args.out.mkdir(parents=True, exist_ok=True)
    result = {
        "machine": {"arch": platform.machine(), "cpu": cpu_name(), "python": platform.python_version(),
                    "cores": os.cpu_count()},
        "quick": args.quick,
        "scenario": str(SCENARIO.relative_to(ROOT)),
        "z_table_build_s": build_s,
        "turning_radius_m": model.radius,
        "planners": rows,
        "motion_checks": speed,
        "live_push_up_ramp": live,
    }
    (args.out / "planning.json").write_text(json.dumps(result, indent=2) + "\n")
    plot(rows, args.out / "planning.png")
    print(f"wrote {args.out / 'planning.json'} and {args.out / 'planning.png'}")
    sys.stdout.flush()
    os._exit(0)  # skip the interpreter teardown, where nanobind lists OMPL objects Python still holds


if __name__ == "__main__":
    main()
