"""The stability radius r*: Section 6's values, the sampled z against N, the time per tolerance,
and how plans change when they plan on r* instead of the sampled z.

    .venv/bin/python benchmarks/bench_radius.py [--quick]

Prints the tables of the README's "The stability radius r*" and writes radius.json and
radius_vs_n.png (radius_quick.json, radius_vs_n_quick.png with --quick) to benchmarks/results/.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import stability  # noqa: E402
from bench_stability import cpu_name  # noqa: E402
from stability.directions import MAX_SPHERE  # noqa: E402

EXAMPLES = {  # the paper's Table 1 / Section 6 values
    "stationary": 1.3,
    "one_point_push": 0.0,
    "two_point_push": 0.23,
    "rotation_vertices": 0.7,
    "rotation_cor_vertices": 1.1,
    "rotation_cor_vertices_boundary": 1.2,
}
PLAN_SCENARIOS = ["paper_push", "push_around_wall", "narrow_gap"]


def with_directions(problem: stability.Problem, directions) -> stability.Problem:
    return dataclasses.replace(problem, directions=directions)


def unit_rows(n: int, seed: int = 0) -> np.ndarray:
    u = np.random.default_rng(seed).normal(size=(n, 6))
    return u / np.linalg.norm(u, axis=1, keepdims=True)


def section6(sphere_ns: list[int]) -> list[dict]:
    rows = []
    for name, paper in EXAMPLES.items():
        problem = stability.load_problem(ROOT / "examples" / "paper" / f"{name}.json")
        row = {"example": name, "paper": paper, "paper76": stability.evaluate(problem).z}
        for n in sphere_ns:
            row[f"sphere{n}"] = stability.evaluate(with_directions(problem, {"sphere": n})).z
        for tol in (1e-3, 1e-6, 1e-9):
            r = stability.radius(problem, tol=tol)
            row[f"tol{tol:g}"] = {"lo": r.lo, "hi": r.hi, "certified": r.certified, "regions": r.regions,
                                  "time_s": r.time_s, "formulation": r.formulation}
        rows.append(row)
    return rows


def convergence(ns: list[int], sphere_ns: list[int]) -> dict:
    """z against N: the library's {"sphere": N} (circumscribed) and the minimum over N random unit directions."""
    out = {}
    for name in EXAMPLES:
        problem = stability.load_problem(ROOT / "examples" / "paper" / f"{name}.json")
        r = stability.radius(problem, tol=1e-9)
        unit = [float(stability.evaluate(with_directions(problem, unit_rows(n)), per_direction=True)
                      .direction_values.min()) for n in ns]
        sphere = [stability.evaluate(with_directions(problem, {"sphere": n})).z for n in sphere_ns]
        out[name] = {"r_star": r.lo, "unit": unit, "sphere": sphere}
    return out


def plot(conv: dict, ns: list[int], sphere_ns: list[int], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 3, figsize=(13, 7), sharex=True)
    for ax, (name, c) in zip(axes.flat, conv.items()):
        ax.semilogx(ns, c["unit"], "o-", label="min over N random unit directions (upper bound)")
        ax.semilogx(sphere_ns, c["sphere"], "s--", label='z with {"sphere": N} (circumscribed)')
        ax.axhline(c["r_star"], color="k", lw=1.2, label=f"r* = {c['r_star']:.6f} (certified)")
        ax.set_title(name)
        ax.set_xlabel("N directions")
        ax.set_ylabel("z")
        ax.grid(True, which="both", alpha=0.3)
    axes.flat[0].legend(fontsize=7, loc="best")
    fig.suptitle("Sampled z converges to the stability radius r* as the directions grow")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def plans(scenarios: list[str], seeds: list[int], limit: float) -> list[dict]:
    from planner import load_scenario, plan
    from planner.models.build import push_model

    rows = []
    for name in scenarios:
        base = load_scenario(ROOT / "examples" / "scenarios" / f"{name}.toml")
        for objective in ("z", "radius"):
            sc = dataclasses.replace(base, measure=objective)
            started = time.perf_counter()
            model = push_model(sc)
            build = time.perf_counter() - started
            for seed in seeds:
                result = plan(sc, model=model, seed=seed, time_limit=limit)
                cost = result.to_dict()["cost"]
                rows.append({"scenario": name, "objective": objective, "seed": seed, "solved": result.solved,
                             "min": result.min_z if result.solved else None, "length_m": cost["length_m"],
                             "turning_rad": cost["turning_rad"], "replacements": cost["replacements"],
                             "build_s": build})
    return rows


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer directions, one short plan of paper_push")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    sphere_ns = [100, 1000] if args.quick else [100, 1000, MAX_SPHERE]
    ns = [100, 1000] if args.quick else [100, 1000, 10_000]
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    rows = section6(sphere_ns)
    print("\nexample | paper | paper76 | " + " | ".join(f"sphere {n}" for n in sphere_ns) + " | r* lo | r* hi")
    for row in rows:
        r = row["tol1e-09"]
        print(f"{row['example']} | {row['paper']} | {row['paper76']:.4f} | "
              + " | ".join(f"{row[f'sphere{n}']:.4f}" for n in sphere_ns) + f" | {r['lo']:.10f} | {r['hi']:.10f}")
    print("\nexample | formulation | " + " | ".join(f"tol {t}: time, regions, certified" for t in ("1e-3", "1e-6", "1e-9")))
    for row in rows:
        cells = [row[f"tol{t:g}"] for t in (1e-3, 1e-6, 1e-9)]
        print(f"{row['example']} | {cells[0]['formulation']} | " + " | ".join(
            f"{c['time_s'] * 1e3:.0f} ms, {c['regions']}, {'yes' if c['certified'] else 'no'}" for c in cells))
    conv = convergence(ns, sphere_ns)
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if args.quick else ""
    picture = args.out / f"radius_vs_n{suffix}.png"
    plot(conv, ns, sphere_ns, picture)
    seeds = [1] if args.quick else [1, 2, 3]
    limit = 2.0 if args.quick else 5.0
    plan_rows = plans(PLAN_SCENARIOS[:1] if args.quick else PLAN_SCENARIOS, seeds, limit)
    print(f"\nplans ({len(seeds)} seeds x {limit:g} s): scenario | objective | seed | min (z or r*) | length m | "
          "turning rad | re-placements | tables built s")
    for r in plan_rows:
        m = "-" if r["min"] is None else f"{r['min']:.4f}"
        print(f"{r['scenario']} | {r['objective']} | {r['seed']} | {m} | {r['length_m']:.2f} | "
              f"{r['turning_rad']:.2f} | {r['replacements']} | {r['build_s']:.2f}")
    table = args.out / f"radius{suffix}.json"
    table.write_text(json.dumps({"section6": rows, "convergence": conv, "ns": ns, "sphere_ns": sphere_ns,
                                 "plans": plan_rows}, indent=1, default=float))
    print(f"\nwrote {table} and {picture}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
