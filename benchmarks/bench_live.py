"""Speed of the live chain: ``scene.contacts(pose, fingers, twist)``, then ``stability.evaluate``.

Run from the repo root::

    .venv/bin/python benchmarks/bench_live.py            # 300 rounds per case
    .venv/bin/python benchmarks/bench_live.py --quick    # 60 rounds per case

Two cases (and a third for comparison), every call with a new pose (a seeded random move along
the sliding direction) and a new twist, as a controller or a planner asks:

- ``push``: the paper's two-point push (``examples/scenes/paper_two_point_push.toml``): the
  cuboid slid along -x on the table by two pusher points; new speed, sideways drift and yaw rate.
- ``pivot``: a turn about end A of the pivot walk (``examples/scenarios/pivot_walk.toml``), the
  tilted box held by two graspless_finger robots (IK of both at every call, the front one
  force-controlled with the phase's constant torques); new turn angle and turn rate.
- ``push_yaw`` (for comparison): the same push with the pose also yawed at random by up to 0.3 rad,
  so that the support polygon in the object frame changes bit for bit at every call (in ``push``
  it does not: moved along x, the box's patch has the same bits, and its memos hit).

Each round makes three calls, each with a pose and a twist of its own, and times the parts in
turn, so that the machine's drifting speed affects them alike. Columns (medians over the rounds,
in ms): ``contacts`` (scene.contacts alone, first call), split into ``robots side`` and
``stability ctors`` (the time the second call spends in the constructors of stability's
``Problem``, ``PointContact`` and ``SurfaceContact``); ``problem`` (rebuilding the first call's
``stability.Problem`` from its contacts), ``contact_points`` (``problem.contact_points()`` of
that new problem), ``evaluate`` (alone, of the first call's problem) and ``contacts+evaluate``
(the chain end to end, third call). A cProfile of ``scene.contacts`` (top 15 by tottime) follows
for each case.
"""

from __future__ import annotations

import argparse
import cProfile
import dataclasses
import io
import pstats
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

import robots  # noqa: E402
import stability  # noqa: E402

SEED = 2024


@dataclasses.dataclass
class Case:
    """A scene, its fingers, and the (pose, twist) of every call."""

    name: str
    scene: robots.Scene
    fingers: tuple
    calls: list[tuple[pin.SE3, np.ndarray]]  # three per measured round (see measure)
    warmup: list[tuple[pin.SE3, np.ndarray]]


def push_case(count: int, rng: np.random.Generator, yaw: float = 0.0) -> Case:
    """``yaw`` > 0: each pose also turned about the vertical by up to ``yaw`` [rad] (the ``push_yaw``
    row: the support polygon's bits then change at every call, so its memos never hit)."""
    setup = robots.load_scene(ROOT / "examples" / "scenes" / "paper_two_point_push.toml")
    rotation = np.asarray(setup.pose.rotation)
    slide = rotation @ (setup.twist[:3] / np.linalg.norm(setup.twist[:3]))  # world
    calls = []
    for _ in range(count):
        turn = pin.rpy.rpyToMatrix(0.0, 0.0, rng.uniform(-yaw, yaw)) if yaw else np.eye(3)
        pose = pin.SE3(turn @ rotation, np.asarray(setup.pose.translation) + rng.uniform(-0.05, 0.05) * slide)
        twist = np.array([-rng.uniform(0.5, 1.5), rng.uniform(-0.05, 0.05), 0.0, 0.0, 0.0, rng.uniform(-0.05, 0.05)])
        calls.append((pose, twist))
    return Case("push_yaw" if yaw else "push", setup.scene, tuple(setup.fingers), calls[5:], calls[:5])


def pivot_case(count: int, rng: np.random.Generator) -> Case:
    """The hold of the pivot walk on the start face's first bottom edge, built as the planner does."""
    from planner.geometry import faces as fc
    from planner.scenarios.modes import load_mode_scenario
    from planner.models.pivot import PivotModel
    from planner.geometry.edges import bottom_edges

    ms = load_mode_scenario(ROOT / "examples" / "scenarios" / "pivot_walk.toml")
    base = ms.base
    table_only = robots.Environment(base.environment.table, (), base.environment.gravity)
    fobj = fc.face_object(base.object, ms.start_face)
    scene = dataclasses.replace(base.scene, object=fobj, environment=table_only)
    height = base.environment.table.height
    edge = bottom_edges(scene, fc.pose3(fobj, (0.0, 0.0, 0.0), height))[0]
    model = PivotModel(scene, edge, ms.pivot_fingers, height, ms.pivot_tilt, ms.pivot_max_turn, samples=2)
    kind = "A+"
    fingers = tuple(model.finger_contacts(model.pose(kind, 0.0), model.torques[kind]))
    calls = []
    for _ in range(count):
        pose = model.pose(kind, rng.uniform(0.0, model.max_turn))
        calls.append((pose, model.twist(kind, pose) * rng.uniform(0.5, 2.0)))
    return Case("pivot", scene, fingers, calls[5:], calls[:5])


def _median_ms(times: list[float]) -> float:
    return 1e3 * statistics.median(times)


class ConstructorTimer:
    """Times the constructors of stability's ``Problem``, ``PointContact`` and ``SurfaceContact``
    that the scene's modules call, by wrapping the names each calls them by (``with``: restored
    after)."""

    #: (module, name) of each constructor call site: robots/scene.py builds the problem,
    #: robots/contacts.py the supports' contacts, robots/finger_contact.py the fingers'.
    SITES = (("robots.scene", "Problem"), ("robots.contacts", "PointContact"), ("robots.contacts", "SurfaceContact"),
             ("robots.finger_contact", "PointContact"))

    def __init__(self) -> None:
        import importlib

        self.sites = [(importlib.import_module(module), name) for module, name in self.SITES]
        self.originals = [getattr(module, name) for module, name in self.sites]
        self.spent = 0.0

    def _timed(self, cls):
        def build(*args, **kwargs):
            start = time.perf_counter()
            try:
                return cls(*args, **kwargs)
            finally:
                self.spent += time.perf_counter() - start

        return build

    def __enter__(self) -> ConstructorTimer:
        self.spent = 0.0
        for (module, name), original in zip(self.sites, self.originals):
            setattr(module, name, self._timed(original))
        return self

    def __exit__(self, *exc) -> None:
        for (module, name), original in zip(self.sites, self.originals):
            setattr(module, name, original)


def measure(case: Case) -> dict:
    """Median times [ms] of the chain's parts over the case's rounds (see the module's docstring)."""
    scene, fingers = case.scene, case.fingers
    for pose, twist in case.warmup:  # imports, caches, the scene's first call
        stability.evaluate(scene.contacts(pose, fingers, twist))
    timer = ConstructorTimer()
    keys = ("contacts", "robots", "constructors", "problem", "points", "evaluate", "chain")
    times: dict[str, list[float]] = {k: [] for k in keys}
    feasible = 0
    # Each timed call has a pose and a twist of its own (three per round): a repeated pose would find
    # the finger's IK and the support polygon in their memos.
    rounds = len(case.calls) // 3
    for k in range(rounds):
        (pose, twist), (pose_split, twist_split), (pose_chain, twist_chain) = case.calls[3 * k: 3 * k + 3]
        start = time.perf_counter()
        p = scene.contacts(pose, fingers, twist)
        times["contacts"].append(time.perf_counter() - start)
        with timer:
            start = time.perf_counter()
            scene.contacts(pose_split, fingers, twist_split)
            total = time.perf_counter() - start
        times["constructors"].append(timer.spent)
        times["robots"].append(total - timer.spent)
        start = time.perf_counter()
        again = stability.Problem(p.mass_matrix, p.known_wrench, p.contacts, p.surfaces, p.twist, p.directions)
        times["problem"].append(time.perf_counter() - start)
        start = time.perf_counter()
        again.contact_points()
        times["points"].append(time.perf_counter() - start)
        start = time.perf_counter()
        stability.evaluate(p)
        times["evaluate"].append(time.perf_counter() - start)
        start = time.perf_counter()
        result = stability.evaluate(scene.contacts(pose_chain, fingers, twist_chain))
        times["chain"].append(time.perf_counter() - start)
        feasible += bool(result.feasible)
    row = {"case": case.name, "calls": rounds, "feasible": feasible}
    names = {"contacts": "contacts_ms", "robots": "robots_ms", "constructors": "constructors_ms",
             "problem": "problem_ms", "points": "contact_points_ms", "evaluate": "evaluate_ms",
             "chain": "contacts_evaluate_ms"}
    row.update({names[k]: _median_ms(v) for k, v in times.items()})
    return row


def cases(quick: bool) -> list[Case]:
    count = 3 * (60 if quick else 300) + 5
    rng = np.random.default_rng(SEED)
    return [push_case(count, rng), pivot_case(count, rng), push_case(count, rng, yaw=0.3)]


def live_rows(quick: bool) -> list[dict]:
    """One row of median times [ms] per case (see the module's docstring)."""
    return [measure(c) for c in cases(quick)]


def profile(case: Case, top: int = 15) -> str:
    """cProfile of ``scene.contacts`` over the case's calls, the ``top`` functions by tottime."""
    profiler = cProfile.Profile()
    profiler.enable()
    for pose, twist in case.calls:
        case.scene.contacts(pose, case.fingers, twist)
    profiler.disable()
    out = io.StringIO()
    pstats.Stats(profiler, stream=out).sort_stats("tottime").print_stats(top)
    return out.getvalue()


def table(rows: list[dict]) -> str:
    columns = [("contacts_ms", "contacts"), ("robots_ms", "robots side"), ("constructors_ms", "stability ctors"),
               ("problem_ms", "problem"), ("contact_points_ms", "contact_points"), ("evaluate_ms", "evaluate"),
               ("contacts_evaluate_ms", "contacts+evaluate")]
    head = f"{'case':<7}{'rounds':>7}{'feasible':>9}" + "".join(f"{label:>18}" for _, label in columns)
    lines = ["median times per call [ms]", head, "-" * len(head)]
    for r in rows:
        values = "".join(f"{r[key]:>18.3f}" for key, _ in columns)
        lines.append(f"{r['case']:<7}{r['calls']:>7}{r['feasible']:>9}{values}")
    return "\n".join(lines)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="60 rounds per case instead of 300")
    parser.add_argument("--no-profile", action="store_true", help="skip the cProfile tables")
    args = parser.parse_args()
    built = cases(args.quick)
    rows = [measure(c) for c in built]
    print(table(rows))
    if not args.no_profile:
        for c in built:
            print(f"\ncProfile of scene.contacts, case {c.name} ({len(c.calls)} calls), top 15 by tottime:")
            print(profile(c))
    return 0


if __name__ == "__main__":
    sys.exit(main())
