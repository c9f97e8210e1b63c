"""Speed and plans of the live stability model (``planner.models.live.LiveStabilityModel``).

Run from the repo root::

    .venv/bin/python benchmarks/bench_live_model.py            # 300 poses per case, 100 motions, 5 plans
    .venv/bin/python benchmarks/bench_live_model.py --quick    # 60 poses, 20 motions, 1 plan

On ``examples/scenarios/push_along_wall.toml``:

- live poses per second (resting pose on the table, the scene's contacts by coal, z), each at a
  new seeded pose: straight pushes along the wall (touching it) and arcs off it;
- motion checks per second on seeded random motions (0 to 0.3 m), the live model against the
  z table of ``PushModel`` in the same process;
- plans (5 seeds x 5 s): min z, length, turning, re-placements, time to the first solution.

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

SCENARIO = ROOT / "examples" / "scenarios" / "push_along_wall.toml"
SEED = 2026


def poses_per_second(model: LiveStabilityModel, poses: list[tuple], kind: str) -> float:
    start = time.perf_counter()
    for x, y, yaw in poses:
        model.pose_z(x, y, yaw, 0, kind)
    return len(poses) / (time.perf_counter() - start)


def checks_per_second(model, motions: list[tuple]) -> tuple[float, int]:
    start = time.perf_counter()
    valid = sum(model.check(a, b)[0] for a, b in motions)
    return len(motions) / (time.perf_counter() - start), valid


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="fewer poses, motions and plans")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="folder of the JSON")
    args = parser.parse_args()
    n_poses, n_motions, seeds = (60, 20, [1]) if args.quick else (300, 100, [1, 2, 3, 4, 5])
    scenario = load_scenario(SCENARIO)
    rng = np.random.default_rng(SEED)
    live = LiveStabilityModel(scenario)
    wall = [(float(rng.uniform(0.0, 1.0)), 0.0, 0.0) for _ in range(n_poses)]
    off = [(float(rng.uniform(0.0, 1.0)), float(rng.uniform(-0.6, -0.2)), float(rng.uniform(-3, 3)))
           for _ in range(n_poses)]
    rows = {"poses_per_s_along_wall": poses_per_second(live, wall, "S"),
            "poses_per_s_off_wall": poses_per_second(live, off, "L")}
    motions = []
    for _ in range(n_motions):
        a = (float(rng.uniform(0.0, 1.2)), float(rng.uniform(-0.6, -0.1)), float(rng.uniform(-math.pi, math.pi)), 0)
        d, turn = rng.uniform(0.0, 0.3), rng.uniform(-math.pi, math.pi)
        b = (a[0] + d * math.cos(turn), a[1] + d * math.sin(turn), float(rng.uniform(-math.pi, math.pi)), 0)
        motions.append((a, b))
    table = PushModel(scenario)
    rows["motion_checks_per_s_live"], valid_live = checks_per_second(LiveStabilityModel(scenario), motions)
    rows["motion_checks_per_s_table"], valid_table = checks_per_second(table, motions)
    rows["valid_motions_live_table"] = [valid_live, valid_table]
    plans = []
    for seed in seeds:
        result = plan(scenario, model=LiveStabilityModel(scenario), seed=seed, time_limit=5.0)
        terms = result.terms
        plans.append({"seed": seed, "solved": result.solved, "min_z": result.min_z, "length_m": terms.length,
                      "turning_rad": terms.turning, "replacements": terms.replacements,
                      "first_solution_s": result.first_solution_s})
    rows["plans"] = plans
    print(f"machine: {cpu_name()}, python {sys.version.split()[0]}; {SCENARIO.name}")
    print(f"live poses/s: along the wall {rows['poses_per_s_along_wall']:.0f}, off it {rows['poses_per_s_off_wall']:.0f}"
          f" (target 2,000)")
    print(f"motion checks/s on {n_motions} random motions: live {rows['motion_checks_per_s_live']:.1f}, z table "
          f"{rows['motion_checks_per_s_table']:.0f} ({rows['motion_checks_per_s_table'] / rows['motion_checks_per_s_live']:.0f}x);"
          f" valid {valid_live} live, {valid_table} table (target 200 live)")
    solved = [p for p in plans if p["solved"]]
    print(f"plans: solved {len(solved)}/{len(plans)}, min z median "
          f"{statistics.median(p['min_z'] for p in solved) if solved else float('nan'):.4f}, length median "
          f"{statistics.median(p['length_m'] for p in solved) if solved else float('nan'):.3f} m, first solution median "
          f"{statistics.median(p['first_solution_s'] for p in solved) if solved else float('nan'):.3f} s")
    out = args.out / ("live_model_quick.json" if args.quick else "live_model.json")
    out.write_text(json.dumps({"machine": cpu_name(), **rows}, indent=1) + "\n")
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
