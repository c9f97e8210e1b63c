"""The measure at query speed (issue 31): each figure beside the same run's figure of a baseline commit.

Run from the repo root::

    .venv/bin/python benchmarks/bench_query.py             # 5 rounds against de1e96e (about 6 minutes)
    .venv/bin/python benchmarks/bench_query.py --quick     # 1 round, fewer samples (about a minute)
    .venv/bin/python benchmarks/bench_query.py --baseline none   # this tree only

The baseline is another commit of this repository (default ``de1e96e``, the last one before the
batch, the layouts and the live batches), checked out once into a git worktree under the system's
temporary folder, its kernel built there. Each round measures both trees, each in a process of
its own, in turn (the first one alternating), so that the machine's drift affects both alike (its
speed here varies by up to 2x from one minute to the next); every figure is the best of the rounds
(the least time, the highest rate). The figures (both trees, the same code):

- ``table``: a 1 kg box on its 4 bottom corners (μ 0.5, cones of 4 and of 12 edges, ``paper76``):
  ``evaluate`` warm along a random walk of gravity (0.01 rad steps, ``generators.tilted``: each
  step a new problem from the same contacts), and cold (a fresh engine, new contact objects);
- ``scene``: ``scene.contacts(pose, twist=...)`` of the paper's two-point push, a new pose along the
  slide and a new twist every call (bench_live's ``push``); the same calls again (each twist seen
  before, as along a planner's segment); and ``Problem(...)`` rebuilt from its contacts;
- ``live``: on push_up_ramp, live states per second (a fresh model, seeded random (x, y, yaw,
  kind) in the bounds: rest pose, supports, problem, z) and uncached random motion checks per second
  (0 to 0.3 m, a fresh model);
- ``rigid``: 32 and 64 non-coplanar contacts (a bowl, 12-edge cones) cold under ``pieces="rigid"``.

This tree only (the baseline has no such calls; their baselines are measured beside them):
``equilibrium`` warm and cold on 4 to 16 contacts under "union" and "rigid", against
``evaluate(p).feasible`` in the same process; the in-kernel batch (``evaluate_batch``,
``equilibrium_batch``) per item against a loop of ``evaluate``. Writes ``benchmarks/results/query.json``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
BASELINE = "de1e96e"
SEED = 31


# --- the figures, measured in a child process on one tree ------------------------------------------

def _box_corners(edges: int, stability):
    """A 1 kg, 2 x 2 x 1 box on its 4 bottom corners (μ 0.5), new contact objects every call."""
    import numpy as np

    contacts = [stability.PointContact("environment", [x, y, -0.5], [0, 0, 1], 0.5, edges)
                for x in (-1, 1) for y in (-1, 1)]
    return stability.Problem.from_inertia(1.0, np.diag([5 / 12, 5 / 12, 2 / 3]), [0, 0, -9.81, 0, 0, 0],
                                          contacts=contacts)


def _bowl(count: int, stability, edges: int = 12, pieces: str = "union"):
    """bench_stability's bowl: a 1 kg body on ``count`` non-coplanar contacts below its COM, under
    the rule ``pieces`` (bench_stability imported here, after the tree under test is on the path)."""
    import dataclasses

    sys.path.insert(1, str(Path(__file__).resolve().parent))
    from bench_stability import _bowl as bowl

    return dataclasses.replace(bowl(count, edges=edges), pieces=pieces)


def _timed(calls, repeat: int = 1) -> float:
    """Median wall time [s] of the calls (each a function of no argument)."""
    times = []
    for call in calls:
        for _ in range(repeat):
            start = time.perf_counter()
            call()
            times.append(time.perf_counter() - start)
    return statistics.median(times)


def _walk(problem, steps: int, rng):
    from stability.generators import tilted

    out = []
    for _ in range(steps):
        problem = tilted(problem, rng)
        out.append(problem)
    return out


def figures(quick: bool) -> dict:
    """Every figure of this process's tree (see the module)."""
    import numpy as np
    import pinocchio as pin

    import stability
    from stability.backends.fast import FastEngine

    rng = np.random.default_rng(SEED)
    out: dict = {}
    steps = 300 if quick else 1500
    # the table, warm and cold
    for edges in (4, 12):
        problem = _box_corners(edges, stability)
        walk = _walk(problem, steps, rng)
        engine = FastEngine()
        for p in walk[:20]:
            engine.evaluate(p)
        out[f"table{edges}_warm_evaluate_us"] = 1e6 * _timed([lambda p=p, e=engine: e.evaluate(p) for p in walk[20:]])
        colds = [(FastEngine(), _box_corners(edges, stability)) for _ in range(15 if quick else 60)]
        out[f"table{edges}_cold_evaluate_us"] = 1e6 * _timed([lambda e=e, p=p: e.evaluate(p) for e, p in colds])
        if hasattr(stability, "evaluate_batch"):
            wrenches = np.array([p.known_wrench for p in walk[20:]])
            batch = FastEngine()
            batch.evaluate_batch(problem, wrenches[:20])
            start = time.perf_counter()
            batch.evaluate_batch(problem, wrenches)
            out[f"table{edges}_batch_evaluate_us"] = 1e6 * (time.perf_counter() - start) / len(wrenches)
            start = time.perf_counter()
            batch.equilibrium_batch(problem, wrenches)
            out[f"table{edges}_batch_equilibrium_us"] = 1e6 * (time.perf_counter() - start) / len(wrenches)
            siblings = [problem.with_known_wrench(w) for w in wrenches]
            out[f"table{edges}_loop_evaluate_us"] = 1e6 * _timed([lambda p=p, e=batch: e.evaluate(p) for p in siblings])
    # a problem from a scene
    import robots

    setup = robots.load_scene(ROOT_UNDER_TEST / "examples" / "scenes" / "paper_two_point_push.toml")
    rotation = np.asarray(setup.pose.rotation)
    slide = rotation @ (setup.twist[:3] / np.linalg.norm(setup.twist[:3]))
    calls = []
    for _ in range(200 if quick else 1000):
        pose = pin.SE3(rotation, np.asarray(setup.pose.translation) + rng.uniform(-0.05, 0.05) * slide)
        twist = np.array([-rng.uniform(0.5, 1.5), rng.uniform(-0.05, 0.05), 0, 0, 0, rng.uniform(-0.05, 0.05)])
        calls.append((pose, twist))
    scene, fingers = setup.scene, tuple(setup.fingers)
    for pose, twist in calls[:5]:
        scene.contacts(pose, fingers, twist)
    out["scene_contacts_us"] = 1e6 * _timed([lambda c=c: scene.contacts(c[0], fingers, c[1]) for c in calls[5:]])
    # calls whose twists were seen before (a planner's states along one segment kind): 200 of them,
    # asked twice, the second time timed (fewer than the layouts a problem keeps)
    again = calls[5:205]
    for pose, twist in again:
        scene.contacts(pose, fingers, twist)
    out["scene_contacts_known_twist_us"] = 1e6 * _timed([lambda c=c: scene.contacts(c[0], fingers, c[1])
                                                         for c in again])
    p = scene.contacts(*calls[0][:1], fingers, calls[0][1])
    out["problem_rebuilt_us"] = 1e6 * _timed(
        [lambda: stability.Problem(p.mass_matrix, p.known_wrench, p.contacts, p.surfaces, p.twist, p.directions)],
        200 if quick else 1000)
    # the live model on push_up_ramp
    from planner import load_scenario
    from planner.models.live import LiveStabilityModel
    from planner.plugin.model import RunContext

    scenario = load_scenario(ROOT_UNDER_TEST / "examples" / "scenarios" / "push_up_ramp.toml")
    b = scenario.bounds
    live_rng = np.random.default_rng(2026)
    states = [(float(live_rng.uniform(*b[0])), float(live_rng.uniform(*b[1])), float(live_rng.uniform(-math.pi, math.pi)),
               ["S", "L", "R", None][int(live_rng.integers(4))]) for _ in range(400 if quick else 2000)]
    model = LiveStabilityModel(scenario)
    start = time.perf_counter()
    for x, y, yaw, kind in states:
        model.pose_z(x, y, yaw, 0, kind)
    out["live_states_per_s"] = len(states) / (time.perf_counter() - start)
    motions = []
    for _ in range(40 if quick else 150):
        a = (float(live_rng.uniform(*b[0])), float(live_rng.uniform(*b[1])), float(live_rng.uniform(-math.pi, math.pi)), 0)
        d, turn = live_rng.uniform(0.0, 0.3), live_rng.uniform(-math.pi, math.pi)
        motions.append((a, (a[0] + d * math.cos(turn), a[1] + d * math.sin(turn),
                            float(live_rng.uniform(-math.pi, math.pi)), 0)))
    model = LiveStabilityModel(scenario)
    run = RunContext()
    start = time.perf_counter()
    for a, bb in motions:
        model.check(a, bb, run)
    out["motion_checks_per_s"] = len(motions) / (time.perf_counter() - start)
    # many contacts, rigid
    for count in (32, 64):
        colds = [(FastEngine(), _bowl(count, stability)) for _ in range(3 if quick else 7)]
        out[f"rigid{count}_cold_ms"] = 1e3 * _timed([lambda e=e, p=p: e.evaluate(p, pieces="rigid") for e, p in colds])
    if hasattr(stability, "equilibrium"):
        out.update(equilibrium_figures(quick, stability, FastEngine, rng))
    return out


def equilibrium_figures(quick: bool, stability, FastEngine, rng) -> dict:
    """equilibrium warm and cold on 4 to 16 contacts (the table's corners, then bowls), against
    evaluate(p).feasible in the same process."""
    import stability.problem

    clear_layouts = getattr(stability.problem, "clear_layouts", lambda: None)  # a baseline without layouts
    out: dict = {}
    steps = 100 if quick else 400
    for count in (4, 8, 16):
        for rule in ("union", "rigid"):
            def build(rule=rule, count=count):
                if count == 4:
                    return _pieces(_box_corners(4, stability), rule)
                return _bowl(count, stability, edges=4, pieces=rule)
            problem = build()
            walk = _walk(problem, steps, rng)
            for name, ask in (("equilibrium", lambda e, p: e.equilibrium(p)),
                              ("evaluate_feasible", lambda e, p: e.evaluate(p).feasible)):
                key = f"eq{count}_{rule}_{name}"
                if name == "evaluate_feasible" and count == 16 and rule == "union":
                    walk_here = walk[:10]  # 8,008 pieces: seconds per call
                else:
                    walk_here = walk
                engine = FastEngine()
                ask(engine, problem)
                out[f"{key}_warm_us"] = 1e6 * _timed([lambda p=p, e=engine, f=ask: f(e, p) for p in walk_here])
                colds = []
                for _ in range(3 if count == 16 and rule == "union" and name != "equilibrium" else 25):
                    clear_layouts()
                    colds.append((FastEngine(), build()))
                out[f"{key}_cold_us"] = 1e6 * _timed([lambda e=e, p=p, f=ask: f(e, p) for e, p in colds])
    return out


def _pieces(problem, rule: str):
    import dataclasses

    return dataclasses.replace(problem, pieces=rule)


# --- the parent: both trees, alternately -------------------------------------------------------------

def baseline_tree(rev: str) -> Path:
    """A worktree of ``rev`` with its kernel built (made once, then reused)."""
    sha = subprocess.run(["git", "-C", str(ROOT), "rev-parse", "--short", rev], check=True, capture_output=True,
                         text=True).stdout.strip()
    tree = Path(tempfile.gettempdir()) / f"graspless-baseline-{sha}"
    if not (tree / "stability").is_dir():
        subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "--force", str(tree), sha], check=True,
                       capture_output=True)
    if not list((tree / "stability").glob("_kernel*.so")):
        print(f"building the kernel of {sha} in {tree} ...", flush=True)
        subprocess.run([sys.executable, "setup.py", "build_ext", "--inplace"], cwd=tree, check=True,
                       capture_output=True)
    return tree


def child(tree: Path, quick: bool) -> dict:
    """The figures of ``tree``, measured in a process of its own."""
    args = [sys.executable, str(Path(__file__).resolve()), "--child", str(tree)] + (["--quick"] if quick else [])
    done = subprocess.run(args, check=True, capture_output=True, text=True, env={**os.environ, "PYTHONHASHSEED": "0"})
    return json.loads(done.stdout.strip().splitlines()[-1])


#: Each figure with its target (issue 31) and whether more is better.
TARGETS = {
    "table4_warm_evaluate_us": ("<= 20", False), "table12_warm_evaluate_us": ("", False),
    "table4_cold_evaluate_us": ("", False), "table12_cold_evaluate_us": ("", False),
    "table4_batch_evaluate_us": ("<= 5", False), "table12_batch_evaluate_us": ("", False),
    "table4_batch_equilibrium_us": ("", False), "table12_batch_equilibrium_us": ("", False),
    "table4_loop_evaluate_us": ("", False), "table12_loop_evaluate_us": ("", False),
    "scene_contacts_us": ("<= 50", False), "scene_contacts_known_twist_us": ("<= 50", False),
    "problem_rebuilt_us": ("", False),
    "live_states_per_s": (">= 10,000", True), "motion_checks_per_s": (">= 1,000", True),
    "rigid32_cold_ms": ("<= 3", False), "rigid64_cold_ms": ("<= 10", False),
}


def best(rounds: list[dict]) -> dict:
    keys = rounds[0].keys()
    return {k: (max if TARGETS.get(k, ("", False))[1] else min)(r[k] for r in rounds if k in r) for k in keys}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one round, fewer samples")
    parser.add_argument("--baseline", default=BASELINE, help="the commit to compare with ('none': this tree only)")
    parser.add_argument("--rounds", type=int, default=None, help="rounds of both trees (5; --quick: 1)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    parser.add_argument("--child", type=Path, default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child is not None:  # measure the tree given, print one JSON line
        global ROOT_UNDER_TEST
        ROOT_UNDER_TEST = args.child.resolve()
        sys.path.insert(0, str(ROOT_UNDER_TEST))
        print(json.dumps(figures(args.quick)))
        return 0
    rounds = args.rounds or (1 if args.quick else 5)
    base = None if args.baseline == "none" else baseline_tree(args.baseline)
    now_rounds, base_rounds = [], []
    for k in range(rounds):  # this tree first in even rounds, the baseline first in odd ones
        order = [("this tree", ROOT, now_rounds)] + ([] if base is None else [(args.baseline, base, base_rounds)])
        for name, tree, into in (order if k % 2 == 0 else order[::-1]):
            print(f"round {k + 1}/{rounds}: {name}", flush=True)
            into.append(child(tree, args.quick))
    now = best(now_rounds)
    then = best(base_rounds) if base_rounds else {}
    rows = []
    print(f"\n| figure | target | this tree | {args.baseline} | ratio |\n|---|---|---|---|---|")
    for key, value in now.items():
        target = TARGETS.get(key, ("", False))[0]
        old = then.get(key)
        ratio = (value / old) if old else None
        rows.append({"figure": key, "target": target, "now": value, "baseline": old, "ratio": ratio})
        print(f"| {key} | {target} | {value:.4g} | {'-' if old is None else f'{old:.4g}'} | "
              f"{'-' if ratio is None else f'{ratio:.3g}'} |")
    args.out.mkdir(parents=True, exist_ok=True)
    path = args.out / "query.json"
    path.write_text(json.dumps({"baseline": args.baseline, "rounds": rounds, "quick": args.quick,
                                "figures": rows, "now_rounds": now_rounds, "baseline_rounds": base_rounds},
                               indent=1) + "\n")
    print(f"\nwrote {path}")
    return 0


ROOT_UNDER_TEST = ROOT

if __name__ == "__main__":
    sys.exit(main())
