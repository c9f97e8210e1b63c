"""Does a higher z make a plan survive? Plans executed in MuJoCo under random disturbances.

    .venv/bin/python benchmarks/bench_execution.py [--quick] [--engine mujoco|bullet] [--trials N] [--out DIR]
                                                   [--workers W]

For each scenario, the max-min-z plan (strategy "bottleneck") and the length-only plan (strategy
"length"), both planned here on the same budget and seed, are executed ``--trials`` times (default
200) at five disturbance sizes D (multiples of the max-min-z plan's min z), ``--pulses`` 3 per
trial (planner.simulation), in MuJoCo or (``--engine bullet``) PyBullet. First every plan is run at
D = 0 (nominal). Writes execution.json and execution.png (execution_bullet.* for PyBullet;
execution_quick.* with --quick: one scenario, 4 trials, two sizes) to DIR (default
benchmarks/results/) and prints the table of docs/benchmarks.md ("Plans executed in a simulator").
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402

from planner.cli.simulate import settings_for  # noqa: E402
from planner.plans.plan import plan as make_plan  # noqa: E402
from planner.scenarios.modes import load_any_scenario  # noqa: E402
from planner.simulation.experiment import simulate  # noqa: E402
from stability.result import z_from_json  # noqa: E402

#: (scenario, planning budget): the issue's list, where the plans execute at all (see the docs).
SCENARIOS = (("paper_push", 3000), ("push_along_wall", 3000), ("icy_patch", 3000), ("push_around_wall", 3000),
             ("flip_then_push", 3000), ("pivot_walk", 3000))
#: Disturbance sizes as multiples of the max-min-z plan's min z.
LEVELS = (0.5, 1.0, 2.0, 3.0, 4.0)
STRATEGIES = ("bottleneck", "length")


def _plan(name: str, budget: int, strategy: str) -> tuple[dict, object]:
    path = ROOT / "examples" / "scenarios" / f"{name}.toml"
    scenario = load_any_scenario(str(path), name=str(path.relative_to(ROOT)))
    result = make_plan(scenario, budget=budget, strategy=strategy, seed=1)
    return result.to_dict(), scenario


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--trials", type=int, default=200)
    parser.add_argument("--engine", choices=("mujoco", "bullet"), default="mujoco")
    parser.add_argument("--pulses", type=int, default=3)
    parser.add_argument("--workers", type=int, default=0)
    parser.add_argument("--scenarios", help="comma-separated subset of the scenarios")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = parser.parse_args()
    scenarios = SCENARIOS[:1] if args.quick else SCENARIOS
    if args.scenarios:
        scenarios = tuple(s for s in SCENARIOS if s[0] in args.scenarios.split(","))
    levels = (1.0, 4.0) if args.quick else LEVELS
    trials = 4 if args.quick else args.trials
    rows = []
    for name, budget in scenarios:
        plans = {s: _plan(name, 300 if args.quick else budget, s) for s in STRATEGIES}
        reference = z_from_json(plans["bottleneck"][0]["min_z"])
        for strategy, (plan, scenario) in plans.items():
            if not plan["solved"]:
                rows.append({"scenario": name, "strategy": strategy, "solved": False})
                continue
            cost = plan["cost"]
            row = {"scenario": name, "strategy": strategy, "solved": True, "min_z": z_from_json(plan["min_z"]),
                   "length_m": cost["length_m"], "turning_rad": cost["turning_rad"], "tumbles": cost["tumbles"],
                   "segments": len(plan["segments"]), "points": []}
            for level in (0.0, *levels):
                d = level * reference
                settings = settings_for(scenario, d, args.pulses, engine=args.engine)
                started = time.perf_counter()
                summary = simulate(plan, scenario, settings, trials if level else max(2, trials // 10), seed=7,
                                   workers=args.workers, progress=True)
                lo, hi = summary.interval
                row["points"].append({"level": level, "D": d, "trials": summary.trials,
                                      "success_rate": summary.success_rate, "interval_95": [lo, hi],
                                      "failures": {k: v for k, v in summary.failures.items() if v},
                                      "seconds_per_trial": (time.perf_counter() - started) / summary.trials})
                print(f"{name:16s} {strategy:10s} min z {row['min_z']:.3f}  D {d:6.3f}  "
                      f"{summary.success_rate:.3f} [{lo:.3f}, {hi:.3f}]  {row['points'][-1]['failures']}", flush=True)
            rows.append(row)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    stem = "execution_quick" if args.quick else "execution" if args.engine == "mujoco" else "execution_bullet"
    (out / f"{stem}.json").write_text(json.dumps({"cpu": cpu_name(), "python": platform.python_version(),
                                                  "engine": args.engine, "pulses": args.pulses, "trials": trials,
                                                  "rows": rows}, indent=1) + "\n")
    plot(rows, out / f"{stem}.png")


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = sorted({r["scenario"] for r in rows}, key=[s for s, _ in SCENARIOS].index)
    fig, axes = plt.subplots(1, len(names), figsize=(4.2 * len(names), 3.6), squeeze=False)
    for ax, name in zip(axes[0], names):
        for r, colour in zip([r for r in rows if r["scenario"] == name], ("tab:blue", "tab:orange")):
            if not r.get("solved"):
                continue
            pts = r["points"]
            d = [p["D"] for p in pts]
            rate = [p["success_rate"] for p in pts]
            err = [[max(0.0, p["success_rate"] - p["interval_95"][0]) for p in pts],  # >= 0 despite rounding
                   [max(0.0, p["interval_95"][1] - p["success_rate"]) for p in pts]]
            ax.errorbar(d, rate, yerr=err, marker="o", capsize=3, color=colour,
                        label=f"{r['strategy']} (min z {r['min_z']:.2f}, {r['length_m']:.2f} m, "
                              f"{r['turning_rad']:.1f} rad)")
            ax.axvline(r["min_z"], color=colour, linestyle=":", linewidth=1)
        ax.set_title(name)
        ax.set_xlabel("disturbance D (z's norm)")
        ax.set_ylim(-0.05, 1.05)
        ax.legend(fontsize=7, loc="lower left")
    axes[0][0].set_ylabel("success rate (95 % interval)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


if __name__ == "__main__":
    main()
