"""The simulator check: every case of benchmarks/physics.py predicted under the three rules of
``pieces`` and bisected in MuJoCo.

    .venv/bin/python benchmarks/bench_physics.py [--quick] [--out DIR]

Prints the table of docs/benchmarks.md ("z against a physics simulator") and writes physics.json
and physics.png (physics_quick.* with --quick) to DIR (default benchmarks/results/). --quick runs
one case of each group with a short bisection.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np
from tqdm import tqdm

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import physics  # noqa: E402
from bench_stability import cpu_name  # noqa: E402

#: Edges of the cone that stands in for the simulator's circle (its linearization: 7.5e-5).
FINE_EDGES = 256


def measure(case: physics.Case, iterations: int) -> dict:
    """The case's predictions (12 edges under each rule; union and rigid with FINE_EDGES) and its
    simulated interval."""
    predicted = {rule: case.predicted(rule) for rule in physics.RULES}
    circle = {rule: case.predicted(rule, FINE_EDGES) for rule in ("union", "rigid")}
    finite = [v for v in [*predicted.values(), *circle.values()] if math.isfinite(v)]
    start = time.perf_counter()
    stays, moves = physics.simulated_interval(case, 2.0 * max(finite, default=1.0) + 0.1, iterations)
    seconds = time.perf_counter() - start
    simulated = 0.5 * (stays + moves)

    def ratio(v: float) -> float | None:
        return None if not (math.isfinite(v) and simulated > 0) else v / simulated

    return {"case": case.name, "group": case.group, "unit": case.unit, "direction": list(case.direction),
            "predicted": predicted, f"predicted_{FINE_EDGES}_edges": circle, "simulated": [stays, moves],
            "ratio": {rule: ratio(v) for rule, v in predicted.items()},
            f"ratio_{FINE_EDGES}_edges": {rule: ratio(v) for rule, v in circle.items()},
            "simulation_s": seconds, "note": case.note}


def plot(rows: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rows = [r for r in rows if r["predicted"]["union"] > 0]  # the one-point push: 0, as MuJoCo's (no ratio)
    fig, ax = plt.subplots(figsize=(9.5, 0.26 * len(rows) + 1.6))
    y = np.arange(len(rows))[::-1]
    ax.axvspan(1.0 - physics.LINEARIZATION, 1.0, color="0.85", label=f"{physics.EDGES}-edge cone's shortfall "
               f"(1 - cos(π/{physics.EDGES}))")
    ax.axvline(1.0, color="0.4", lw=0.8)
    styles = {"union": ("o", "tab:blue", 7), "rigid": ("x", "tab:green", 7), "admissible": ("^", "tab:red", 6)}
    for rule, (marker, colour, size) in styles.items():
        x = [r["ratio"][rule] if r["ratio"][rule] is not None else np.nan for r in rows]
        ax.plot(x, y, marker, color=colour, ms=size, mfc="none" if marker != "x" else colour, ls="none",
                label=f'pieces = "{rule}"')
    ax.set_yticks(y, [r["case"] for r in rows], fontsize=7)
    ax.set_xscale("log")
    ax.set_xlim(0.03, 1.3)
    ax.set_xlabel(f"predicted threshold / MuJoCo's (cones of {physics.EDGES} edges; 1 = agreement)")
    ax.set_title("The measure's threshold along each disturbance against MuJoCo's")
    ax.legend(loc="lower left", fontsize=8)
    ax.grid(axis="x", which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one case of each group, a short bisection")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results", help="folder for the results")
    args = parser.parse_args()
    cases = physics.cases()
    if args.quick:
        seen: set[str] = set()
        cases = [c for c in cases if not (c.group in seen or seen.add(c.group))]
    start = time.perf_counter()
    rows = [measure(c, 8 if args.quick else 16) for c in tqdm(cases, desc="cases", unit="case", disable=None)]
    total = time.perf_counter() - start
    print(f"| case | unit | union | rigid | admissible | MuJoCo | union / MuJoCo | rigid / MuJoCo "
          f"| union, {FINE_EDGES} edges / MuJoCo |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")

    def num(v: float | None, digits: int = 4) -> str:
        return "-" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.{digits}f}"

    for r in rows:
        p, (lo, hi) = r["predicted"], r["simulated"]
        print(f"| {r['case']} | {r['unit']} | {num(p['union'])} | {num(p['rigid'])} | {num(p['admissible'])} | "
              f"{lo:.4f} to {hi:.4f} | {num(r['ratio']['union'], 3)} | {num(r['ratio']['rigid'], 3)} | "
              f"{num(r[f'ratio_{FINE_EDGES}_edges']['union'], 3)} |")
    print(f"{len(rows)} cases in {total:.1f} s (MuJoCo, {physics.EDGES}-edge cones in the measure)")
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if args.quick else ""
    import mujoco

    (args.out / f"physics{suffix}.json").write_text(json.dumps({
        "machine": {"cpu": cpu_name(), "python": platform.python_version(), "mujoco": mujoco.__version__},
        "settings": {"edges": physics.EDGES, "fine_edges": FINE_EDGES, "timestep_s": physics.TIMESTEP,
                     "impratio": 100, "belt_speed_m_s": physics.BELT_SPEED, "static_move_of_L": physics.STATIC_MOVE,
                     "sliding_move_of_speed": physics.SLIDING_MOVE},
        "cases": rows, "total_s": total}, indent=1))
    plot(rows, args.out / f"physics{suffix}.png")


if __name__ == "__main__":
    main()
