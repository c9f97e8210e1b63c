"""Speed and agreement of the fast stability engine against the brute-force reference.

Run from the repo root::

    .venv/bin/python benchmarks/bench_stability.py            # full run (2 to 10 minutes here)
    .venv/bin/python benchmarks/bench_stability.py --quick    # smoke run (seconds)

Prints tables and writes ``benchmarks/results/stability.json`` and ``stability_time_vs_size.png``;
its "rules" rows time the three rules of ``pieces`` (union, admissible, rigid) cold and warm on
Section 6, the scenes and two ramps, and rigid on 16 to 64 non-coplanar contacts.
All times are measured in this process, brute force and fast path alike. "cold" is a first
evaluation: a fresh engine and a problem object just built (building it is not counted);
"warm" evaluates the same contact geometry along a random walk of the gravity direction in
0.01 rad steps (what a plan's consecutive states look like): every step is a new problem whose
values are recomputed and re-certified, never looked up; "live" is ``scene.contacts`` with a new
pose and a new twist every call, then the evaluation (``benchmarks/bench_live.py``).
"""

from __future__ import annotations

import argparse
import os
import cProfile
import dataclasses
import io
import json
import math
import platform
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import stability  # noqa: E402
import bench_live  # noqa: E402
from stability.backends import brute_force  # noqa: E402
from stability.backends.fast import FastEngine  # noqa: E402
from stability.generators import random_problem, tilted  # noqa: E402

PAPER = ROOT / "examples" / "paper"
SECTION_6 = [
    "stationary",
    "one_point_push",
    "two_point_push",
    "rotation_cor_vertices_boundary",
    "rotation_cor_vertices",
    "rotation_vertices",
]
SIZES = [(2, 4), (4, 8), (8, 16), (12, 24), (16, 32)]  # (fingers, cone edges)
BRUTE_FULL_LIMIT = 30000  # LPs; beyond this the brute-force time is extrapolated from a sample


def cpu_name() -> str:
    """The CPU model from /proc/cpuinfo (Linux), else what platform knows."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def walk(problem: stability.Problem, rng: np.random.Generator, steps: int) -> list[stability.Problem]:
    """``steps`` problems along a random walk of the gravity direction."""
    out = []
    for _ in range(steps):
        problem = tilted(problem, rng)
        out.append(problem)
    return out


def warm_times(engine: FastEngine, problems: list[stability.Problem], **options) -> tuple[float, list]:
    """Median time [s] of evaluating each problem in turn on a warm engine, and the results."""
    times, results = [], []
    for p in problems:
        start = time.perf_counter()
        results.append(engine.evaluate(p, **options))
        times.append(time.perf_counter() - start)
    return statistics.median(times), results


def timed(fn, repeat: int) -> tuple[float, object]:
    """Median wall time [s] over ``repeat`` calls, and the last result."""
    times, out = [], None
    for _ in range(repeat):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def rel_diff(a: float, b: float) -> float:
    if math.isinf(a) and math.isinf(b):
        return 0.0
    if math.isnan(a) and math.isnan(b):
        return 0.0
    return abs(a - b) / max(1.0, abs(b))


def fresh(problem: stability.Problem) -> stability.Problem:
    """An equal problem without the memo of derived data, as a user would build it anew."""
    return dataclasses.replace(problem)


def cold_eval(problem: stability.Problem) -> stability.Result:
    return FastEngine().evaluate(fresh(problem))


def cold_time(problem: stability.Problem, repeat: int, **options) -> tuple[float, stability.Result, dict]:
    """Median time [s] of a fresh engine's evaluation of a problem built just before (not timed),
    the last result and the kernel's counts (``options``: those of ``evaluate``)."""
    times, out, stats = [], None, {}
    for _ in range(repeat):
        p, engine = fresh(problem), FastEngine()
        start = time.perf_counter()
        out = engine.evaluate(p, **options)
        times.append(time.perf_counter() - start)
        stats = engine.last_stats
    return statistics.median(times), out, stats


def brute_estimate(problem: stability.Problem, sample: int, rng: np.random.Generator) -> tuple[float, int]:
    """Brute-force time extrapolated from ``sample`` random (direction, piece) LPs: (seconds, LPs)."""
    from stability.backends.brute_force import all_bases, holds_equilibrium, ray_value
    from stability.pieces import build_pieces, normal_wrenches
    from stability.scaling import LpScaling

    points = problem.contact_points()
    dirs = stability.disturbance_directions(problem.directions, problem.mass_matrix)
    start = time.perf_counter()
    pieces = build_pieces(points, all_bases(normal_wrenches(points, problem.lever_scale)))
    scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
    setup = time.perf_counter() - start
    picks = rng.integers(0, len(pieces), sample)
    start = time.perf_counter()
    adm = [holds_equilibrium(pieces[j], problem.known_wrench, scaling) for j in picks[: sample // 4]]
    eq_time = (time.perf_counter() - start) / len(adm)
    good = [pieces[j] for j, ok in zip(picks, adm * 4) if ok] or pieces[:1]
    start = time.perf_counter()
    for t in range(sample):
        ray_value(good[t % len(good)], problem.known_wrench, dirs[t % len(dirs)], scaling)
    ray_time = (time.perf_counter() - start) / sample
    admissible_fraction = sum(adm) / len(adm)
    lps = len(pieces) + int(admissible_fraction * len(pieces)) * len(dirs)
    return setup + eq_time * len(pieces) + ray_time * admissible_fraction * len(pieces) * len(dirs), lps


def section_6(quick: bool, rng: np.random.Generator) -> list[dict]:
    rows = []
    for name in SECTION_6:
        problem = stability.load_problem(PAPER / f"{name}.json")
        big = name == "rotation_cor_vertices_boundary"
        t_brute, ref = timed(lambda: brute_force.evaluate(fresh(problem)), 1 if (big or quick) else 3)
        t_cold, cold, stats = cold_time(problem, 5 if quick else 31)
        engine = FastEngine()
        engine.evaluate(problem)
        steps = walk(problem, rng, 5 if quick else 200)
        t_warm, warm = warm_times(engine, steps)
        checks = [0, len(steps) - 1] if quick or big else list(range(0, len(steps), 8))
        warm_diff = max(rel_diff(warm[k].z, brute_force.evaluate(steps[k]).z) for k in checks)
        rows.append(
            {
                "example": name,
                "z": ref.z,
                "pieces": f"{len(ref.pieces)}/{ref.candidate_pieces}",
                "lp_pairs": ref.candidate_pieces * len(ref.directions),
                "brute_s": t_brute,
                "cold_s": t_cold,
                "warm_s": t_warm,
                "ratio_cold": t_brute / t_cold,
                "ratio_warm": t_brute / t_warm,
                "max_rel_dz": max(rel_diff(cold.z, ref.z), warm_diff),
                "cold_lps": cold.lp_solves,
                "cold_kernel": stats,
            }
        )
        print(f"  {name:32s} z={ref.z:.4f}  brute {t_brute * 1e3:9.1f} ms  cold {t_cold * 1e3:7.3f} ms "
              f"warm {t_warm * 1e3:6.3f} ms  x{t_brute / t_cold:7.0f} / x{t_brute / t_warm:7.0f}  "
              f"|dz| {rows[-1]['max_rel_dz']:.1e}  cold LPs {stats['equilibrium_lps']}+{stats['ray_lps']}", flush=True)
    return rows


def threshold(quick: bool, rng: np.random.Generator) -> list[dict]:
    rows = []
    for name in ("rotation_cor_vertices_boundary", "stationary", "two_point_push"):
        problem = stability.load_problem(PAPER / f"{name}.json")
        for label, pick in (("no (t = 2z)", lambda z: 2.0 * z + 0.1), ("yes (t = z/2)", lambda z: 0.5 * z)):
            engine = FastEngine()
            engine.evaluate(problem)
            steps = walk(problem, rng, 5 if quick else 30)
            # Time both queries on the same states, each from the same warm start.
            full, thr, answers = [], [], []
            for p in steps:
                z = engine.evaluate(dataclasses.replace(p)).z
                for bucket, opts in ((full, {}), (thr, {"threshold": pick(z)})):
                    again = dataclasses.replace(p)  # a new problem object, built before the clock starts
                    start = time.perf_counter()
                    r = engine.evaluate(again, **opts)
                    bucket.append(time.perf_counter() - start)
                answers.append(r.meets_threshold == (z >= pick(z)))
            z0 = stability.evaluate(problem).z
            t_cold_full, _, _ = cold_time(problem, 5)
            t_cold_thr, r0 = cold_threshold_time(problem, pick(z0), 5)
            rows.append(
                {
                    "example": name,
                    "query": label,
                    "answers_correct": all(answers) and r0.meets_threshold == (z0 >= pick(z0)),
                    "warm_full_s": statistics.median(full),
                    "warm_threshold_s": statistics.median(thr),
                    "cold_full_s": t_cold_full,
                    "cold_threshold_s": t_cold_thr,
                }
            )
            row = rows[-1]
            print(f"  {name:32s} {label:14s} correct {row['answers_correct']!s:5}  warm {row['warm_full_s'] * 1e3:6.3f} -> "
                  f"{row['warm_threshold_s'] * 1e3:6.3f} ms (x{row['warm_full_s'] / row['warm_threshold_s']:.1f})  cold "
                  f"{t_cold_full * 1e3:6.1f} -> {t_cold_thr * 1e3:6.1f} ms (x{t_cold_full / t_cold_thr:.1f})", flush=True)
    return rows


def growth(quick: bool, rng: np.random.Generator) -> list[dict]:
    rows = []
    sizes = SIZES[:2] if quick else SIZES
    for fingers, edges in sizes:
        for seed in range(2):
            # Fingers pushing on one face of a box at rest on the table: z stays finite at every size.
            problem = random_problem(1000 + seed, fingers=fingers, edges=edges, pusher_face=True, motion="rest",
                                     force_fingers=False)
            t_cold, cold, _ = cold_time(problem, 1 if quick or fingers >= 12 else 5)
            pairs = cold.candidate_pieces * len(cold.directions)
            if pairs <= BRUTE_FULL_LIMIT:
                t_brute, ref = timed(lambda: brute_force.evaluate(fresh(problem)), 1)
                dz, estimated = rel_diff(cold.z, ref.z), False
            else:
                t_brute, _ = brute_estimate(problem, 200 if quick else 1500, rng)
                dz, estimated = None, True
            engine = FastEngine()
            engine.evaluate(problem)
            t_warm, _ = warm_times(engine, walk(problem, rng, 3 if quick or fingers >= 12 else 10))
            rows.append(
                {
                    "fingers": fingers,
                    "edges": edges,
                    "seed": 1000 + seed,
                    "points": len(cold.points),
                    "pieces": cold.candidate_pieces,
                    "lp_pairs": pairs,
                    "z": cold.z,
                    "brute_s": t_brute,
                    "brute_estimated": estimated,
                    "cold_s": t_cold,
                    "warm_s": t_warm,
                    "ratio_cold": t_brute / t_cold,
                    "ratio_warm": t_brute / t_warm,
                    "max_rel_dz": dz,
                }
            )
            print(f"  fingers {fingers:2d} edges {edges:2d} seed {1000 + seed}: pieces {cold.candidate_pieces:5d} z={cold.z:8.4f} "
                  f"brute {t_brute:8.2f} s{' (est.)' if estimated else '       '} cold {t_cold * 1e3:8.1f} ms "
                  f"warm {t_warm * 1e3:7.2f} ms  x{t_brute / t_cold:6.0f} / x{t_brute / t_warm:7.0f}  "
                  f"|dz| {'-' if dz is None else f'{dz:.1e}'}", flush=True)
    return rows


def _support_polygon(vertices: int) -> stability.Problem:
    """The stationary cuboid of Section 6 standing on a regular polygon of ``vertices`` vertices (a
    cylinder's bottom), as a surface contact: C(k, 3) candidate pieces."""
    d = json.loads((PAPER / "stationary.json").read_text())
    angles = 2 * np.pi * np.arange(vertices) / vertices
    d["surfaces"][0]["polygon"] = [[math.cos(a), math.sin(a), -0.5] for a in angles]
    return stability.problem_from_dict(d)


def _point_contacts(count: int) -> stability.Problem:
    """The stationary cuboid on ``count`` point contacts of the table (two rings): C(count, 3) pieces."""
    d = json.loads((PAPER / "stationary.json").read_text())
    table = d.pop("surfaces")[0]
    d["contacts"] = [
        {"type": "environment", "position": [r * math.cos(a), r * math.sin(a), -0.5], "normal": [0, 0, 1],
         "friction": table["friction"], "edges": table.get("edges", 12)}
        for i in range(count)
        for a, r in [(2 * math.pi * i / count, 0.5 + 0.4 * ((i * 7) % 5) / 4)]
    ]
    return stability.problem_from_dict(d)


def _ramp(degrees: float, mu: float) -> stability.Problem:
    """The stationary cuboid of Section 6 on four corners, gravity tilted by ``degrees``: where the
    union and the admissibility rule part."""
    a = math.radians(degrees)
    contacts = [stability.PointContact("environment", [x, y, -0.5], [0, 0, 1], mu, 12)
                for x in (-1, 1) for y in (-1, 1)]
    return stability.Problem.from_inertia(1.0, np.diag([5 / 12, 5 / 12, 2 / 3]),
                                          [-9.8 * math.sin(a), 0, -9.8 * math.cos(a), 0, 0, 0], contacts=contacts)


def _bowl(count: int, seed: int = 5, edges: int = 12) -> stability.Problem:
    """A 1 kg body on ``count`` non-coplanar contacts below its COM (a bowl's), normals near the
    radii: finite z, and C(count, 6) candidate pieces, which only ``pieces = "rigid"`` avoids."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, 3))
    p[:, 2] = -np.abs(p[:, 2]) - 0.3
    p /= np.linalg.norm(p, axis=1, keepdims=True)
    normals = -p + 0.05 * rng.normal(size=(count, 3)) * [1, 1, 0]
    contacts = [stability.PointContact("environment", pi, ni, 0.3, edges) for pi, ni in zip(p, normals)]
    return stability.Problem.from_inertia(1.0, np.eye(3) * 0.4, [0, 0, -9.8, 0, 0, 0], contacts=contacts)


def rules(quick: bool, rng: np.random.Generator) -> dict:
    """Cold and warm times of the three rules of ``pieces`` on Section 6, the scenes and two
    ramps (same process), and rigid on 16 to 64 non-coplanar contacts."""
    import robots

    problems = {name: stability.load_problem(PAPER / f"{name}.json") for name in SECTION_6}
    for path in sorted((ROOT / "examples" / "scenes").glob("*.toml")):
        problems[path.stem] = robots.load_scene(path).problem()
    problems["ramp 10°, μ 0.4"] = _ramp(10.0, 0.4)
    problems["ramp 5°, μ 0.2"] = _ramp(5.0, 0.2)
    rows = []
    for name, problem in problems.items():
        row = {"problem": name}
        steps = walk(problem, rng, 5 if quick else 100)
        for rule in ("admissible", "union", "rigid"):
            times, z, stats = [], math.nan, {}
            for _ in range(3 if quick else 21):
                p, engine = fresh(problem), FastEngine()
                start = time.perf_counter()
                z = engine.evaluate(p, pieces=rule).z
                times.append(time.perf_counter() - start)
                stats = engine.last_stats
            engine = FastEngine()
            engine.evaluate(problem, pieces=rule)
            t_warm, _ = warm_times(engine, steps, pieces=rule)
            row[rule] = {"z": z, "cold_s": statistics.median(times), "warm_s": t_warm, "cold_lps": stats["lp_solves"],
                         "chain_lps": stats["chain_lps"]}
        for rule in ("union", "rigid"):
            row[f"{rule}_over_admissible"] = {k: row[rule][f"{k}_s"] / row["admissible"][f"{k}_s"]
                                              for k in ("cold", "warm")}
        rows.append(row)
        u, r = row["union_over_admissible"], row["rigid_over_admissible"]
        print(f"  {name:32s} z {row['admissible']['z']:.4f} / {row['union']['z']:.4f} / {row['rigid']['z']:.4f}  "
              f"cold {row['admissible']['cold_s'] * 1e3:.3f} / {row['union']['cold_s'] * 1e3:.3f} / "
              f"{row['rigid']['cold_s'] * 1e3:.3f} ms  warm {row['admissible']['warm_s'] * 1e6:.0f} / "
              f"{row['union']['warm_s'] * 1e6:.0f} / {row['rigid']['warm_s'] * 1e6:.0f} us  union x{u['cold']:.2f} / "
              f"x{u['warm']:.2f}, rigid x{r['cold']:.2f} / x{r['warm']:.2f}", flush=True)
    many = []
    for count in ((16, 32) if quick else (16, 32, 64)):
        problem = _bowl(count)
        t_cold, cold, stats = cold_time(problem, 3 if quick else 21, pieces="rigid")
        engine = FastEngine()
        engine.evaluate(problem, pieces="rigid")
        t_warm, _ = warm_times(engine, walk(problem, rng, 5 if quick else 100), pieces="rigid")
        ref = brute_force.evaluate(fresh(problem), pieces="rigid")
        many.append({"contacts": count, "edges": 12, "z": cold.z, "cold_s": t_cold, "warm_s": t_warm,
                     "lp_solves": stats["lp_solves"], "max_rel_dz": rel_diff(cold.z, ref.z)})
        print(f"  rigid, {count} non-coplanar contacts (12 edges): z={cold.z:.4f} cold {t_cold * 1e3:.2f} ms "
              f"warm {t_warm * 1e3:.3f} ms, {stats['lp_solves']} LPs, |dz| {many[-1]['max_rel_dz']:.1e}", flush=True)
    return {"problems": rows, "rigid_many_contacts": many}


def cold_threshold_time(problem: stability.Problem, t: float, repeat: int) -> tuple[float, stability.Result]:
    times, out = [], None
    for _ in range(repeat):
        p, engine = fresh(problem), FastEngine()
        start = time.perf_counter()
        out = engine.evaluate(p, threshold=t)
        times.append(time.perf_counter() - start)
    return statistics.median(times), out


def many_contacts(quick: bool, rng: np.random.Generator) -> list[dict]:
    rows = []
    cases = [("polygon", 16), ("polygon", 24)] if quick else [("polygon", 16), ("polygon", 24), ("polygon", 32),
                                                              ("points", 40)]
    for kind, k in cases:
        problem = _support_polygon(k) if kind == "polygon" else _point_contacts(k)
        t_cold, cold, stats = cold_time(problem, 1 if quick else 3)
        engine = FastEngine()
        engine.evaluate(problem)
        t_warm, _ = warm_times(engine, walk(problem, rng, 3 if quick else 10))
        t_brute, lps = brute_estimate(problem, 100 if quick else 600, rng)
        rows.append({"support": f"{k} {'vertices' if kind == 'polygon' else 'point contacts'}", "pieces": cold.candidate_pieces,
                     "lp_pairs": cold.candidate_pieces * len(cold.directions),
                     "admissible": len(cold.pieces), "z": cold.z, "cold_s": t_cold, "warm_s": t_warm,
                     "brute_s_estimated": t_brute, "brute_lps": lps, "ratio_cold": t_brute / t_cold, "cold_kernel": stats})
        r = rows[-1]
        print(f"  {r['support']:20s} pieces {r['pieces']:5d} ({r['admissible']} admissible) z={r['z']:.4f}  cold "
              f"{t_cold * 1e3:7.1f} ms  warm {t_warm * 1e3:6.2f} ms  brute {t_brute:7.1f} s (est.)  x{t_brute / t_cold:6.0f}  "
              f"LPs {stats['equilibrium_lps']}+{stats['ray_lps']}, {stats['bounded_by_duals']} bounded by duals", flush=True)
    return rows


def live(quick: bool) -> list[dict]:
    rows = bench_live.live_rows(quick)
    for r in rows:
        print(f"  {r['case']:6s} scene.contacts {r['contacts_ms']:6.3f} ms (robots {r['robots_ms']:.3f}, stability "
              f"constructors {r['constructors_ms']:.3f})  evaluate {r['evaluate_ms']:6.3f} ms  end to end "
              f"{r['contacts_evaluate_ms']:6.3f} ms", flush=True)
    return rows


def startup(repeat: int) -> dict:
    """Wall time [s] of ``graspless z examples/paper/stationary.json`` in a fresh process (median)."""
    import subprocess

    exe = Path(sys.executable).with_name("graspless")
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        subprocess.run([str(exe), "z", str(PAPER / "stationary.json")], check=True, capture_output=True)
        times.append(time.perf_counter() - start)
    out = {"graspless_z_stationary_s": statistics.median(times), "runs": repeat}
    print(f"  graspless z examples/paper/stationary.json: {out['graspless_z_stationary_s']:.2f} s in a fresh process "
          f"(median of {repeat})", flush=True)
    return out


def agreement(n: int) -> dict:
    problems = [random_problem(seed) for seed in range(n)]
    start = time.perf_counter()
    refs = stability.evaluate_many(problems, workers=2, method="brute_force", progress=True)
    t_brute = time.perf_counter() - start
    engine = FastEngine()
    start = time.perf_counter()
    fast = [engine.evaluate(p) for p in problems]
    t_fast = time.perf_counter() - start
    diffs = [rel_diff(a.z, b.z) for a, b in zip(fast, refs)]
    mismatched_feasibility = sum(a.feasible != b.feasible for a, b in zip(fast, refs))
    out = {
        "problems": n,
        "feasible": sum(r.feasible for r in refs),
        "unbounded": sum(r.feasible and math.isinf(r.z) for r in refs),
        "max_rel_dz": max(diffs),
        "feasibility_mismatches": mismatched_feasibility,
        "brute_s_2_workers": t_brute,
        "fast_s_1_process": t_fast,
    }
    print(f"  {n} seeded problems: {out['feasible']} feasible ({out['unbounded']} unbounded), "
          f"max |dz|/max(1,z) = {out['max_rel_dz']:.2e}, feasibility mismatches {mismatched_feasibility}; "
          f"brute {t_brute:.1f} s on 2 processes, fast {t_fast:.2f} s on 1", flush=True)
    return out


def profile() -> dict:
    problem = stability.load_problem(PAPER / "rotation_cor_vertices_boundary.json")
    out = {}
    for label, run in (("cold", lambda: [cold_eval(problem) for _ in range(20)]), ("warm", None)):
        if run is None:
            engine = FastEngine()
            engine.evaluate(problem)
            steps = walk(problem, np.random.default_rng(1), 50)
            run = lambda: [engine.evaluate(p) for p in steps]  # noqa: E731
        prof = cProfile.Profile()
        prof.enable()
        run()
        prof.disable()
        buf = io.StringIO()
        pstats.Stats(prof, stream=buf).sort_stats("tottime").print_stats(8)
        lines = [ln for ln in buf.getvalue().splitlines() if ln.strip()]
        start = next(i for i, ln in enumerate(lines) if ln.strip().startswith("ncalls"))
        out[label] = lines[start : start + 9]
    return out


def plot(rows6: list[dict], rows_g: list[dict], rows_m: list[dict], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(8, 5.5))
    for rows, marker, label in ((rows6, "o", "Section 6"), (rows_g, "s", "random")):
        x = [r["lp_pairs"] for r in rows]
        ax.scatter(x, [r["brute_s"] for r in rows], marker=marker, color="tab:red", label=f"brute force ({label})")
        ax.scatter(x, [r["cold_s"] for r in rows], marker=marker, color="tab:blue", label=f"fast, cold ({label})")
        ax.scatter(x, [r["warm_s"] for r in rows], marker=marker, color="tab:green", label=f"fast, warm ({label})")
    if rows_m:
        x = [r["lp_pairs"] for r in rows_m]
        ax.scatter(x, [r["brute_s_estimated"] for r in rows_m], marker="^", facecolors="none", edgecolors="tab:red",
                   s=70, label="brute force, many contacts (extrapolated)")
        ax.scatter(x, [r["cold_s"] for r in rows_m], marker="^", color="tab:blue", label="fast, cold (many contacts)")
        ax.scatter(x, [r["warm_s"] for r in rows_m], marker="^", color="tab:green", label="fast, warm (many contacts)")
    est = [r for r in rows_g if r["brute_estimated"]]
    if est:
        ax.scatter([r["lp_pairs"] for r in est], [r["brute_s"] for r in est], marker="s", facecolors="none",
                   edgecolors="black", s=90, label="brute force extrapolated")
    ax.set_xscale("log")
    ax.set_yscale("log")
    ax.set_xlabel("problem size: candidate pieces × directions (LPs of the brute force)")
    ax.set_ylabel("time per evaluation [s]")
    ax.set_title(f"Stability measure z: fast engine vs brute force\n{cpu_name()}, {os.cpu_count()} cores",
                 fontsize=10)
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=8, loc="upper left")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="a few runs of each, for a smoke test")
    parser.add_argument("--random", type=int, default=None, help="seeded problems for the agreement run (500)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    rng = np.random.default_rng(2026)
    n_random = args.random if args.random is not None else (10 if args.quick else 500)
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), "
          f"python {platform.python_version()}")
    print("Section 6 (brute force / fast, cold and warm):")
    rows6 = section_6(args.quick, rng)
    print("The rules of pieces (z admissible / union / rigid; cold and warm times in the same order):")
    rows_r = rules(args.quick, rng)
    print("Threshold queries (full value -> threshold):")
    rows_t = threshold(args.quick, rng)
    print("Random problems of growing size:")
    rows_g = growth(args.quick, rng)
    print("Many contacts (brute force extrapolated from sampled LPs):")
    rows_m = many_contacts(args.quick, rng)
    print("Live chain (a new pose and twist every call):")
    rows_l = live(args.quick)
    print("Start-up:")
    start_up = startup(1 if args.quick else 5)
    print("Agreement with brute force:")
    agree = agreement(n_random)
    prof = {} if args.quick else profile()
    for label, lines in prof.items():
        print(f"Profile of the fast path, {label} (top functions by own time):")
        print("\n".join("  " + ln for ln in lines))
    args.out.mkdir(parents=True, exist_ok=True)
    result = {
        "machine": {"arch": platform.machine(), "cpu": cpu_name(), "python": platform.python_version(),
                    "cores": os.cpu_count()},
        "quick": args.quick,
        "section_6": rows6,
        "rules": rows_r,
        "threshold": rows_t,
        "growth": rows_g,
        "many_contacts": rows_m,
        "live": rows_l,
        "startup": start_up,
        "agreement": agree,
        "profile": prof,
    }
    (args.out / "stability.json").write_text(json.dumps(result, indent=2, default=float) + "\n")
    plot(rows6, rows_g, rows_m, args.out / "stability_time_vs_size.png")
    print(f"wrote {args.out / 'stability.json'} and {args.out / 'stability_time_vs_size.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
