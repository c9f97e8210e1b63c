"""Plan quality and reliability per shipped scenario (issue 30's targets): plans on search budgets,
5 seeds each, and the wall time of ``graspless plan --time T``.

Run from the repo root::

    .venv/bin/python benchmarks/bench_plans.py            # every scenario x 5 seeds x 3 strategies, then --time 10
    .venv/bin/python benchmarks/bench_plans.py --strategies bottleneck   # the targets only (~10 min; the
                                                          # lexicographic RRT* takes ~35 s a run on live models)
    .venv/bin/python benchmarks/bench_plans.py --quick    # 2 scenarios, 1 seed, --time 3 (< 1 min)

Every ``examples/scenarios/*.toml`` (push and multi-mode; the directory is read, not a list) is
planned with ``planner.plan(scenario, model=model, seed=s, budget=N, time_limit=T)``: ``N`` the
scenario's search budget (its file's ``budget``, else :data:`BUDGETS`; work units: motion checks,
motion costs and planner iterations) and
``T`` [s] only a cap. Reported per scenario and strategy: plans found of the seeds, min z on each
seed and whether it is the same on all of them where the bottleneck is certified, length, turning,
the turning lower bound of push plans (:func:`planner.geometry.turning.plan_turning_bound`, from the
plan's own re-placement poses) and the ratio turning / bound for plans without weaves (a weave
replaces a straight by arcs on purpose and turns more than any straight route), time to the first
plan and wall time. Strategies (``[objective] strategy``): ``bottleneck`` (the default, on which the
targets are checked), ``lexicographic`` and ``length`` (length only: the reference of the length
ratio).

The ``--time`` check runs the whole command ``graspless plan SCENARIO --time T -o FILE`` in a
subprocess per scenario (writing included) against the target ``1.05 T + 0.5 s``.

Targets (issue 30): every scenario solved on all seeds, the same min z on all seeds where
certified, turning within 1.5 x the bound, every command within ``1.05 T + 0.5 s``. Prints tables
and writes ``benchmarks/results/plans.json`` (``plans_quick.json`` with ``--quick``).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name

from planner import build_model, load_any_scenario, plan
from planner.geometry.turning import obstacle_polygons, plan_file_legs, plan_turning_bound
from planner.scenarios.modes import ModeScenario, base_scenario

SCENARIO_DIR = ROOT / "examples" / "scenarios"
QUICK_SCENARIOS = ["paper_push", "push_around_wall"]
STRATEGIES = ["bottleneck", "lexicographic", "length"]
#: Search budgets (work units) per scenario, where the scenario file sets none: those of ``make demo``
#: (a z-table unit costs about 30 µs, a live one 1 to 50 ms: live budgets are smaller).
BUDGETS = {"paper_push": 20000, "push_around_wall": 60000, "narrow_gap": 60000, "flip_then_push": 3000,
           "pivot_walk": 3000, "push_along_wall": 2000, "push_up_ramp": 3000, "icy_patch": 3000,
           "icy_patch_wall_to_wall": 800, "stand_up_the_ramp": 1000, "goal_on_platform": 1500, "ice_band": 300,
           "ridge": 800, "tip_onto_platform": 1000}
DEFAULT_BUDGET = 1500
#: [s] The time cap of a budgeted plan (the budget should end it first).
TIME_CAP = 60.0
QUICK_TIME_CAP = 10.0
#: The targets of issue 30.
TURNING_RATIO = 1.5
TIME_FACTOR, TIME_SLACK = 1.05, 0.5
#: Min z of two seeds "the same": relative.
Z_RTOL = 1e-6


def scenario_names(quick: bool) -> list[str]:
    """The shipped scenarios (the directory's ``.toml`` files, sorted), or the quick mode's two."""
    names = sorted(p.stem for p in SCENARIO_DIR.glob("*.toml"))
    return [n for n in QUICK_SCENARIOS if n in names] if quick else names


def weaves(segments: list[dict]) -> int:
    """How many weaves the plan file's ``segments`` hold: runs of three or more arcs with one
    pusher placement, no re-placement inside, alternating left and right, the inner arcs of one
    length and the first and last of half of it (:mod:`planner.models.weave`)."""
    count, i = 0, 0
    while i < len(segments):
        j = i
        while (j + 1 < len(segments) and segments[j]["kind"] in ("left", "right")
               and segments[j + 1]["kind"] in ("left", "right") and segments[j + 1]["kind"] != segments[j]["kind"]
               and segments[j + 1]["pusher"]["placement"] == segments[i]["pusher"]["placement"]
               and not segments[j + 1]["pusher"]["replaced_at_rest_before"]):
            j += 1
        run = [s["length_m"] for s in segments[i:j + 1]]
        # the run may begin or end with an ordinary arc of the other side than the weave's ends
        if any(len(run) - a - b >= 3 and _weave_lengths(run[a:len(run) - b]) for a in (0, 1) for b in (0, 1)):
            count += 1
        i = j + 1
    return count


def _weave_lengths(run: list[float]) -> bool:
    inner = run[1:-1]
    full = statistics.fmean(inner)
    return (all(math.isclose(x, full, rel_tol=1e-5) for x in inner) and math.isclose(run[0], full / 2, rel_tol=1e-5)
            and math.isclose(run[-1], full / 2, rel_tol=1e-5))


def row(result, scenario, polygons, wall_s: float) -> dict:
    """One plan's figures: its plan file's cost, min z, certification, weaves and turning bound."""
    if not result.solved:
        return {"solved": False, "min_z": None, "certified": False, "wall_s": wall_s,
                "first_solution_s": None, "motion_checks": result.motion_checks}
    data = result.to_dict()
    cost = data["cost"]
    out = {"solved": True, "min_z": result.min_z,
           "certified": bool(data.get("bottleneck") and data["bottleneck"].get("certified")),
           "length_m": cost["length_m"], "turning_rad": cost["turning_rad"], "replacements": cost["replacements"],
           "tumbles": cost["tumbles"], "pivot_phases": cost["pivot_phases"], "cost": cost["total"],
           "first_solution_s": result.first_solution_s, "wall_s": wall_s, "motion_checks": result.motion_checks,
           "turning_bound_rad": None, "turning_ratio": None, "weaves": None}
    if polygons is not None:  # a push plan
        segments = data["segments"]
        bound = plan_turning_bound(scenario, plan_file_legs(data), polygons)
        out["turning_bound_rad"] = bound
        out["weaves"] = weaves(segments)
        out["straights_too_weak"] = straights_too_weak(scenario, result)
        out["turning_ratio"] = ratio(cost["turning_rad"], bound)
    return out


def straights_too_weak(scenario, result) -> bool:
    """Whether a pusher placement of the push plan ``result`` pushes straight below the plan's min z
    on the z table (``scenario.stability == "table"``): its straight stretches are then chains of arcs
    (weaves, or arcs a planner chained itself), which turn more than any straight route by design."""
    z_push = getattr(result.model, "z_push", None)
    if scenario.stability != "table" or z_push is None:
        return False
    floor = result.min_z - Z_RTOL * max(1.0, abs(result.min_z))
    return any(float(z_push[p, 0]) < floor for p in {s.placement for s in result.segments})


def ratio(turning: float, bound: float) -> float:
    """turning / bound, 1 where both are 0 (to 1e-9 rad), inf where only the bound is."""
    if bound > 1e-9:
        return turning / bound
    return 1.0 if turning <= 1e-9 else math.inf


def median(values):
    values = [v for v in values if v is not None]
    return statistics.median(values) if values else None


def summarize(name: str, strategy: str, rows: list[dict], budget: int, build_s: float) -> dict:
    """The entry of one scenario and strategy: its runs, medians and targets."""
    solved = [r for r in rows if r["solved"]]
    keys = ("min_z", "length_m", "turning_rad", "turning_bound_rad", "turning_ratio", "replacements", "tumbles",
            "pivot_phases", "first_solution_s", "wall_s", "cost", "motion_checks")
    m = {k: median([r.get(k) for r in solved]) for k in keys}
    m["wall_s"] = median([r["wall_s"] for r in rows])
    zs = [r["min_z"] for r in solved]
    certified = sum(r["certified"] for r in solved)
    same_z = bool(zs) and max(zs) - min(zs) <= Z_RTOL * max(1.0, abs(max(zs)))
    plain = [r for r in solved if r.get("weaves") == 0 and not r.get("straights_too_weak")
             and r.get("turning_ratio") is not None]
    worst = max((r["turning_ratio"] for r in plain), default=None)
    return {"scenario": name, "strategy": strategy, "budget": budget, "model_build_s": build_s, "runs": rows,
            "solved": len(solved), "seeds": len(rows), "certified": certified, "min_z_per_seed": [r["min_z"] for r in rows],
            "same_min_z": same_z, "median": m, "plans_without_weaves": len(plain), "worst_turning_ratio": worst,
            "targets": {"all_solved": len(solved) == len(rows),
                        "same_min_z_where_certified": same_z if solved and certified == len(solved) else None,
                        "turning_within_1_5": None if worst is None else worst <= TURNING_RATIO}}


def time_check(name: str, seconds: float) -> dict:
    """The wall time [s] of the whole command ``graspless plan SCENARIO --time seconds -o FILE``."""
    exe = Path(sys.executable).with_name("graspless")
    command = [str(exe)] if exe.exists() else [sys.executable, "-c", "import planner; planner.entry()"]
    with tempfile.TemporaryDirectory() as tmp:
        started = time.perf_counter()
        done = subprocess.run([*command, "plan", str(SCENARIO_DIR / f"{name}.toml"), "--time", f"{seconds:g}",
                               "-o", str(Path(tmp) / "plan.json")], capture_output=True, text=True, cwd=ROOT, check=False)
        wall = time.perf_counter() - started
    target = TIME_FACTOR * seconds + TIME_SLACK
    return {"scenario": name, "time_s": seconds, "wall_s": wall, "target_s": target, "ok": wall <= target,
            "status": done.returncode, "summary": (done.stdout.strip().splitlines() or [""])[-1][:300],
            "stderr": done.stderr.strip()[-300:] if done.returncode else ""}


def f(v, digits=4):
    if v is None:
        return "-"
    if isinstance(v, bool):
        return "yes" if v else "no"
    return f"{v:.{digits}g}"


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="2 scenarios, 1 seed, --time 3")
    parser.add_argument("--seeds", type=int, default=5, help="seeds 1 .. N (default 5)")
    parser.add_argument("--scenarios", help="comma-separated scenario names (default: every shipped one)")
    parser.add_argument("--strategies", default=",".join(STRATEGIES), help="comma-separated (default: all three)")
    parser.add_argument("--time", type=float, help="T [s] of the --time check (default 10, quick 3; 0: skip it)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    started_all = time.perf_counter()
    names = args.scenarios.split(",") if args.scenarios else scenario_names(args.quick)
    strategies = [s for s in STRATEGIES if s in args.strategies.split(",")]
    seeds = [1] if args.quick else list(range(1, args.seeds + 1))
    cap = QUICK_TIME_CAP if args.quick else TIME_CAP
    check_s = args.time if args.time is not None else (3.0 if args.quick else 10.0)
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}")
    print(f"{len(names)} scenarios x {len(seeds)} seeds x {len(strategies)} strategies on budgets "
          f"(time cap {cap:g} s); medians over the plans found")
    out = {"seeds": seeds, "time_cap_s": cap, "strategies": strategies, "rows": [], "time_check": []}
    header = ("scenario", "strategy", "budget", "solved", "min z per seed", "certified", "same z", "length m",
              "x shortest", "turning rad", "bound rad", "x bound (plans)", "re-pl.", "first s", "wall s")
    print(" | ".join(header))
    for name in names:
        started = time.perf_counter()
        scenario = load_any_scenario(SCENARIO_DIR / f"{name}.toml")  # push or multi-mode
        model = build_model(scenario)
        build = time.perf_counter() - started
        polygons = None if isinstance(scenario, ModeScenario) else obstacle_polygons(scenario)
        budget = base_scenario(scenario).budget or BUDGETS.get(name, DEFAULT_BUDGET)
        per_strategy = {}
        for strategy in sorted(strategies, key=lambda s: s != "length"):  # "length" first: the ratio's reference
            rows = []
            for s in seeds:
                t0 = time.perf_counter()
                result = plan(scenario, model=model, seed=s, budget=budget, time_limit=cap, strategy=strategy)
                rows.append(row(result, scenario, polygons, time.perf_counter() - t0))
            per_strategy[strategy] = rows
        shortest = median([r["length_m"] for r in per_strategy.get("length", []) if r["solved"]])
        for strategy in strategies:
            entry = summarize(name, strategy, per_strategy[strategy], budget, build)
            length = entry["median"]["length_m"]
            entry["shortest_length_m"] = shortest
            entry["length_ratio"] = length / shortest if shortest and length is not None else None
            out["rows"].append(entry)
            m = entry["median"]
            print(" | ".join([name, strategy, str(budget), f"{entry['solved']}/{entry['seeds']}",
                              " ".join(f(z, 5) for z in entry["min_z_per_seed"]),
                              f"{entry['certified']}/{entry['solved']}", f(entry["same_min_z"]), f(length),
                              f(entry["length_ratio"], 3), f(m["turning_rad"]), f(m["turning_bound_rad"]),
                              f"{f(entry['worst_turning_ratio'], 3)} ({entry['plans_without_weaves']})",
                              f(m["replacements"]), f(m["first_solution_s"], 3), f(m["wall_s"], 3)]), flush=True)
    if check_s > 0:
        print(f"\n--time check: wall time of `graspless plan SCENARIO --time {check_s:g} -o FILE` "
              f"against {TIME_FACTOR:g} T + {TIME_SLACK:g} s = {TIME_FACTOR * check_s + TIME_SLACK:.3g} s")
        for name in names:
            check = time_check(name, check_s)
            out["time_check"].append(check)
            print(f"{name} | {check['wall_s']:.2f} s | {'ok' if check['ok'] else 'OVER'} | exit {check['status']} | "
                  f"{check['summary'] or check['stderr']}", flush=True)
    main_rows = [r for r in out["rows"] if r["strategy"] == "bottleneck"] or out["rows"]
    out["targets"] = {
        "all_solved": [r["scenario"] for r in main_rows if not r["targets"]["all_solved"]],
        "min_z_differs_where_certified": [r["scenario"] for r in main_rows
                                          if r["targets"]["same_min_z_where_certified"] is False],
        "turning_over_1_5_bound": [r["scenario"] for r in main_rows if r["targets"]["turning_within_1_5"] is False],
        "over_time": [c["scenario"] for c in out["time_check"] if not c["ok"]],
    }
    out["wall_s"] = time.perf_counter() - started_all
    print("\ntargets missed (bottleneck strategy): "
          + "; ".join(f"{k}: {', '.join(v) if v else 'none'}" for k, v in out["targets"].items()))
    print(f"bench wall time {out['wall_s']:.1f} s")
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / ("plans_quick.json" if args.quick else "plans.json")).write_text(json.dumps(out, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
