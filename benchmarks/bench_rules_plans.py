"""Every shipped scenario planned on each rule of ``pieces``: how plans change with the measure.

    .venv/bin/python benchmarks/bench_rules_plans.py [--quick] [--seeds N] [--rules union,admissible]

For each scenario of examples/scenarios/ and each rule (default ``admissible``, the measure until
now, and ``union``, the default), plans with seeds 1 .. N (default 3) for the scenario's demo time
and prints min z, length, turning, re-placements, tumbles and pivot phases (medians over the seeds
where they differ). Writes rules_plans.json to DIR (default benchmarks/results/) and, with
--pictures FOLDER, the first seed's plan pictures (<scenario>_<rule>.png). --quick: two
scenarios, one seed, 2 s.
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

from bench_stability import cpu_name  # noqa: E402
from planner import load_scenario, plan  # noqa: E402
from planner.models.modes import ModeModel  # noqa: E402
from planner.models.build import push_model  # noqa: E402
from planner.plans.plot import plot_plan  # noqa: E402
from planner.scenarios.modes import is_mode_scenario, load_mode_scenario  # noqa: E402
from robots.scene_file import load_document  # noqa: E402

#: [s] Planning time per scenario: the demo's (make demo), 5 s for those it does not plan.
TIMES = {"push_around_wall": 5, "flip_then_push": 5, "pivot_walk": 10, "push_along_wall": 3, "push_up_ramp": 10,
         "icy_patch": 10, "stand_up_the_ramp": 5, "paper_push": 5, "narrow_gap": 5, "icy_patch_wall_to_wall": 10}


def document(name: str, rule: str) -> dict:
    """The scenario's document with ``[measure] pieces = rule``."""
    data = load_document(ROOT / "examples" / "scenarios" / f"{name}.toml", lambda d, source: d)
    data.setdefault("measure", {})["pieces"] = rule
    return data


def run(name: str, rule: str, seeds: list[int], seconds: float, pictures: Path | None) -> dict:
    data = document(name, rule)
    source = str(ROOT / "examples" / "scenarios" / f"{name}.toml")
    start = time.perf_counter()
    if is_mode_scenario(data):
        ms = load_mode_scenario(data, name=source)
        model = ModeModel(ms)
        go = lambda seed: plan(ms, model=model, time_limit=seconds, seed=seed)  # noqa: E731
    else:
        sc = load_scenario(data, name=source)
        model = push_model(sc)
        go = lambda seed: plan(sc, model=model, time_limit=seconds, seed=seed)  # noqa: E731
    built = time.perf_counter() - start
    runs = []
    for k, seed in enumerate(seeds):
        result = go(seed)
        out = result.to_dict()
        cost = out["cost"]
        runs.append({"seed": seed, "solved": result.solved, "min_z": result.min_z if result.solved else None,
                     "length_m": cost["length_m"], "turning_rad": cost["turning_rad"],
                     "replacements": cost["replacements"], "tumbles": cost["tumbles"],
                     "pivot_phases": cost["pivot_phases"]})
        if pictures is not None and k == 0 and result.solved:
            pictures.mkdir(parents=True, exist_ok=True)
            path = pictures / f"{name}_{rule}.png"
            plot_plan(out, ms if is_mode_scenario(data) else sc, path)
    return {"scenario": name, "rule": rule, "tables_s": built, "runs": runs}


def summary(values: list) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "-"
    lo, hi = min(values), max(values)
    return f"{lo:.4g}" if abs(hi - lo) <= 1e-9 * max(1.0, abs(hi)) else f"{lo:.4g} .. {hi:.4g}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--rules", default="admissible,union")
    parser.add_argument("--scenarios", help="comma-separated (default: every shipped scenario)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    parser.add_argument("--pictures", type=Path, help="folder for the first seed's plan pictures")
    args = parser.parse_args()
    names = args.scenarios.split(",") if args.scenarios else sorted(TIMES)
    if args.quick:
        names = names[:2] if not args.scenarios else names
    seeds = [1] if args.quick else list(range(1, args.seeds + 1))
    rules = args.rules.split(",")
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    rows = []
    print("| scenario | rule | solved | min z | length [m] | turning [rad] | re-placements | tumbles | pivot phases |")
    print("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name in names:
        for rule in rules:
            r = run(name, rule, seeds, 2.0 if args.quick else TIMES[name], args.pictures)
            rows.append(r)
            g = lambda key: summary([x[key] for x in r["runs"]])  # noqa: E731
            print(f"| {name} | {rule} | {sum(x['solved'] for x in r['runs'])}/{len(seeds)} | {g('min_z')} | "
                  f"{g('length_m')} | {g('turning_rad')} | {g('replacements')} | {g('tumbles')} | "
                  f"{g('pivot_phases')} |", flush=True)
    args.out.mkdir(parents=True, exist_ok=True)
    suffix = "_quick" if args.quick else ""
    (args.out / f"rules_plans{suffix}.json").write_text(json.dumps(
        {"machine": {"cpu": cpu_name(), "python": platform.python_version()}, "seeds": seeds, "times_s": TIMES,
         "rows": rows}, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
