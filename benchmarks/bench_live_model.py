"""Speed and plans of the live stability model (``planner.models.live.LiveStabilityModel``).

Run from the repo root::

    .venv/bin/python benchmarks/bench_live_model.py            # 4 scenarios: 400 states, 100 motions, 5 plans x 10 s
    .venv/bin/python benchmarks/bench_live_model.py --quick    # 2 scenarios: 60 states, 10 motions, 1 plan x 2 s

On the live scenarios (``push_along_wall``, ``push_up_ramp``, ``icy_patch`` and its wall-to-wall
variant), each with a fresh model:

- live states per second: seeded random (x, y, yaw, segment kind) in the bounds, each its resting
  pose on the terrain, the scene's contacts (coal, or the whole face where nothing else is near)
  and z (the cache hits of bit-identical problems included: a planner's states are such states);
- motion checks per second on seeded random motions (0 to 0.3 m), the live model against the
  z table of ``PushModel`` in the same process (uncached: the worst case);
- plans (5 seeds x 10 s): min z, length, turning, re-placements, time to the first solution, and
  the motion checks per second during planning (the planner's own checks over its planning time:
  the issue's target).

Prints a table and writes ``benchmarks/results/live_model.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402
from planner import load_scenario, plan  # noqa: E402
from planner.models.live import LiveStabilityModel  # noqa: E402
from planner.models.push import PushModel  # noqa: E402
from planner.plugin.model import RunContext  # noqa: E402

SCENARIOS = ["push_along_wall", "push_up_ramp", "icy_patch", "icy_patch_wall_to_wall"]
SEED = 2026


def random_states(scenario, rng, n: int) -> list[tuple]:
    """Seeded (x, y, yaw, kind) in the scenario's bounds: what a planner samples."""
    b = scenario.bounds
    return [(float(rng.uniform(*b[0])), float(rng.uniform(*b[1])), float(rng.uniform(-math.pi, math.pi)),
             ["S", "L", "R", None][int(rng.integers(4))]) for _ in range(n)]


def states_per_second(model: LiveStabilityModel, states: list[tuple]) -> float:
    """Live states (resting pose on the terrain, the scene's contacts, z) per second."""
    start = time.perf_counter()
    for x, y, yaw, kind in states:
        model.pose_z(x, y, yaw, 0, kind)
    return len(states) / (time.perf_counter() - start)


def random_motions(scenario, rng, n: int) -> list[tuple]:
    b = scenario.bounds
    out = []
    for _ in range(n):
        a = (float(rng.uniform(*b[0])), float(rng.uniform(*b[1])), float(rng.uniform(-math.pi, math.pi)), 0)
        d, turn = rng.uniform(0.0, 0.3), rng.uniform(-math.pi, math.pi)
        out.append((a, (a[0] + d * math.cos(turn), a[1] + d * math.sin(turn), float(rng.uniform(-math.pi, math.pi)), 0)))
    return out


def checks_per_second(model, motions: list[tuple]) -> tuple[float, int]:
    run = RunContext()  # no threshold, no end: every motion evaluated
    start = time.perf_counter()
    valid = sum(model.check(a, b, run)[0] for a, b in motions)
    return len(motions) / (time.perf_counter() - start), valid


def measure(name: str, n_states: int, n_motions: int, seeds: list[int], time_limit: float) -> dict:
    scenario = load_scenario(ROOT / "examples" / "scenarios" / f"{name}.toml")
    rng = np.random.default_rng(SEED)
    row: dict = {"states_per_s": states_per_second(LiveStabilityModel(scenario), random_states(scenario, rng, n_states))}
    motions = random_motions(scenario, rng, n_motions)
    row["motion_checks_per_s_live"], valid_live = checks_per_second(LiveStabilityModel(scenario), motions)
    row["motion_checks_per_s_table"], valid_table = checks_per_second(PushModel(scenario), motions)
    row["valid_motions_live_table"] = [valid_live, valid_table]
    plans = []
    for seed in seeds:
        result = plan(scenario, model=LiveStabilityModel(scenario), seed=seed, time_limit=time_limit)
        terms = result.terms
        plans.append({"seed": seed, "solved": result.solved, "min_z": result.min_z, "length_m": terms.length,
                      "turning_rad": terms.turning, "replacements": terms.replacements,
                      "first_solution_s": result.first_solution_s, "motion_checks": result.motion_checks,
                      "planning_time_s": result.planning_time_s})
    row["motion_checks_per_s_planning"] = (sum(p["motion_checks"] for p in plans)
                                           / sum(p["planning_time_s"] for p in plans))
    row["plans"] = plans
    return row


def _median(plans: list[dict], key: str) -> float:
    values = [p[key] for p in plans if p["solved"]]
    return statistics.median(values) if values else float("nan")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer states, motions and plans")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="folder of the JSON")
    args = parser.parse_args()
    n_states, n_motions, seeds, limit = (60, 10, [1], 2.0) if args.quick else (400, 100, [1, 2, 3, 4, 5], 10.0)
    rows = {}
    print(f"machine: {cpu_name()}, python {sys.version.split()[0]}; plans: {len(seeds)} seeds x {limit:g} s, medians")
    print("| scenario | live states/s (target 2,000) | motion checks/s in planning (target 200) | random motions: "
          "live | z table | solved | min z | length | turning | re-placements | first solution |")
    print("|---|---|---|---|---|---|---|---|---|---|---|")
    for name in (SCENARIOS[:2] if args.quick else SCENARIOS):
        row = rows[name] = measure(name, n_states, n_motions, seeds, limit)
        plans = row["plans"]
        print(f"| {name} | {row['states_per_s']:.0f} | {row['motion_checks_per_s_planning']:.0f} | "
              f"{row['motion_checks_per_s_live']:.1f} | "
              f"{row['motion_checks_per_s_table']:.0f} | {sum(p['solved'] for p in plans)}/{len(plans)} | "
              f"{_median(plans, 'min_z'):.4f} | {_median(plans, 'length_m'):.2f} m | {_median(plans, 'turning_rad'):.2f} rad "
              f"| {_median(plans, 'replacements'):.0f} | {_median(plans, 'first_solution_s'):.3f} s |", flush=True)
    out = args.out / ("live_model_quick.json" if args.quick else "live_model.json")
    out.write_text(json.dumps({"machine": cpu_name(), **rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
