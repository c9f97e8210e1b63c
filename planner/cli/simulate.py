"""``graspless simulate PLAN.json -o RESULT.json``: execute a plan in MuJoCo (or PyBullet, ``--engine
bullet``) under random disturbances (:mod:`planner.simulation`) and write the success rate, the failures by kind and
the tracking error; ``--html`` the viewer's page with the first trial's object beside the plan's."""

from __future__ import annotations

import argparse
import json
import math

import numpy as np
from pathlib import Path

from stability import GrasplessError
from stability.documents import read_document

from planner.cli.files import check_distinct, check_output, write_files
from planner.cli.options import check_workers, dask_field
from planner.plans.plan_file import read_plan

#: The simulators ``--engine`` names.
ENGINES = ("mujoco", "bullet")
#: [m/s] The fastest default pace: quasi-static pushing. paper_push's 2 m cube at a quarter of its
#: size per second (0.5 m/s) lags its turns in PyBullet from inertia alone, and tracks them within
#: 3 mm at 0.1 m/s and 0.7 mm at 0.05 m/s.
QUASI_STATIC_SPEED = 0.05


def add_parser(sub) -> None:
    """The ``simulate`` command's parser, added to the subcommands ``sub``."""
    s = sub.add_parser("simulate", help="execute a plan in MuJoCo or PyBullet under random disturbances: success "
                       "rate, failures")
    s.add_argument("plan", metavar="PLAN.json", help="plan file written by graspless plan -o")
    s.add_argument("--scenario", metavar="FILE", help="the plan's scenario file (default: the one the plan names)")
    s.add_argument("--engine", choices=ENGINES, default="mujoco",
                   help="the simulator: mujoco (soft contacts; a pushed box rattles) or bullet (rigid contacts, "
                   "compliant feet: quasi-static pushes) (default: mujoco)")
    s.add_argument("--disturbance", type=float, default=0.0, metavar="D",
                   help="size of each disturbance wrench Q in z's norm sqrt(Q^T M^-1 Q) (default: 0)")
    s.add_argument("--pulses", type=int, default=3, help="disturbances per trial, at random times (default: 3)")
    s.add_argument("--duration", type=float, default=0.5, metavar="S", help="length of each disturbance [s] "
                   "(default: 0.5)")
    s.add_argument("--trials", type=int, default=20, metavar="N", help="trials (default: 20)")
    s.add_argument("--seed", type=int, default=0, metavar="K", help="seed of the disturbances (default: 0)")
    s.add_argument("--speed", type=float, metavar="M_PER_S",
                   help="speed of the COM [m/s] (default: a quarter of the object's size per second, at most "
                   "0.05 m/s)")
    s.add_argument("--position-tolerance", type=float, default=None, metavar="M",
                   help="tracking tolerance of the COM [m] (default: a tenth of the object's size)")
    s.add_argument("--yaw-tolerance", type=float, default=0.1, metavar="RAD", help="tracking tolerance of the yaw "
                   "(default: 0.1)")
    s.add_argument("-o", "--output", required=True, metavar="RESULT.json", help="the result file to write")
    s.add_argument("--html", metavar="PAGE.html", help="the plan in 3D with the first trial's object beside it")
    s.add_argument("--workers", type=int, default=0, help="local processes (default: 0, one per CPU)")
    s.add_argument("--dask", metavar="ADDRESS", help="run on an existing Dask cluster instead")


def _check(args: argparse.Namespace) -> None:
    from planner.plugin.problem import check_seed

    for name, value, least, strict in (("--disturbance", args.disturbance, 0.0, False),
                                       ("--duration", args.duration, 0.0, True),
                                       ("--speed", args.speed, 0.0, True),
                                       ("--position-tolerance", args.position_tolerance, 0.0, True),
                                       ("--yaw-tolerance", args.yaw_tolerance, 0.0, True)):
        if value is None:
            continue
        if not math.isfinite(value) or value < least or (strict and value == least):
            raise GrasplessError(f"Expected a {'positive' if strict else 'non-negative'}, finite number, got {value:g}",
                                 name)
    if not 1 <= args.trials <= 100_000:
        raise GrasplessError(f"Expected 1 to 100000 trials, got {args.trials}", "--trials")
    if not 0 <= args.pulses <= 1000:
        raise GrasplessError(f"Expected 0 to 1000 pulses per trial, got {args.pulses}", "--pulses")
    check_seed(args.seed, "--seed")
    check_workers(args)


def settings_for(scenario, disturbance: float = 0.0, pulses: int = 3, duration: float = 0.5, speed=None,
                 position_tolerance=None, yaw_tolerance: float = 0.1, engine: str = "mujoco"):
    """The :class:`planner.simulation.experiment.Settings` of the command's options for ``scenario``
    (push or mode): ``disturbance`` D, ``pulses`` per trial of ``duration`` [s] each, the COM's
    ``speed`` [m/s] (None: a quarter of the object's size per second, at most
    :data:`QUASI_STATIC_SPEED`), ``position_tolerance`` [m]
    (None: a tenth of its size), ``yaw_tolerance`` [rad] and the simulator ``engine`` ("mujoco" or
    "bullet", with its default settings)."""
    from planner.simulation.bullet import BulletPhysics
    from planner.simulation.experiment import Settings
    from planner.simulation.mjcf import Physics
    from planner.simulation.script import Pace
    from planner.simulation.trial import Disturbances, Tolerances

    base = getattr(scenario, "base", scenario)
    extent = float(np.ptp(base.scene.object.shape.vertices, axis=0).max())
    pace = Pace(speed=min(0.25 * extent, QUASI_STATIC_SPEED) if speed is None else speed)
    tolerances = Tolerances(position_m=0.1 * extent if position_tolerance is None else position_tolerance,
                            yaw_rad=yaw_tolerance, gap_m=0.01 * extent)
    physics = BulletPhysics() if engine == "bullet" else Physics()
    return Settings(Disturbances(disturbance, pulses, duration), pace, physics, tolerances)


def run(args: argparse.Namespace) -> int:
    """Run ``graspless simulate`` on the parsed ``args``; returns 0."""
    from planner.cli.view import page, viewed_scenario
    from planner.scenarios.modes import load_any_scenario
    from planner.simulation.experiment import result_document, simulate
    from planner.simulation.bullet import bullet_module
    from planner.simulation.mjcf import mujoco_module

    _check(args)
    output = check_output(args.output, "--output", (".json",), "a JSON")
    html = check_output(args.html, "--html", (".html",), "an HTML")
    plan = read_plan(args.plan)
    if not plan["segments"]:
        raise GrasplessError("Expected a non-empty list of segments (was the plan solved?)", "segments", args.plan)
    source = args.scenario if args.scenario is not None else plan.get("scenario")
    if not isinstance(source, str) or not source or (args.scenario is None and not Path(source).is_file()):
        raise GrasplessError(f"Expected the plan's scenario file, got {source!r} (give --scenario FILE)",
                             "scenario", args.plan)
    check_distinct([output, html], [("plan file", args.plan), ("scenario file", source)])
    bullet_module() if args.engine == "bullet" else mujoco_module()
    scenario = load_any_scenario(read_document(source), name=source)
    settings = settings_for(scenario, args.disturbance, args.pulses, args.duration, args.speed,
                            args.position_tolerance, args.yaw_tolerance, args.engine)
    try:
        with dask_field():
            summary = simulate(plan, scenario, settings, args.trials, args.seed, workers=args.workers,
                               dask=args.dask, progress=True)
    except GrasplessError as exc:
        raise exc.within(source=args.plan) from None
    document = result_document(summary, plan, args.plan, source)
    text = json.dumps(document, indent=1) + "\n"
    writes = [(output, lambda tmp: tmp.write_text(text))]
    if html is not None:
        page_text = page(plan, viewed_scenario(source), Path(source).stem, args.plan,
                         simulated=summary.first_trial_poses)
        writes.append((html, lambda tmp: tmp.write_text(page_text, encoding="utf-8")))
    write_files(writes)
    lo, hi = summary.interval
    kinds = ", ".join(f"{k} x{v}" for k, v in document["failures"].items()) or "no failures"
    print(f"{args.plan}: {summary.successes}/{summary.trials} trials succeeded (success rate "
          f"{summary.success_rate:.3f}, 95 % interval {lo:.3f}-{hi:.3f}) at D = {args.disturbance:g}; {kinds}; "
          f"{summary.wall_time_s:.1f} s")
    return 0
