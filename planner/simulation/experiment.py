"""Many trials of one plan: the success rate with its 95 % (Wilson) interval, the failures by kind
and the tracking error along the path, run in local processes or on a Dask cluster
(:func:`stability.batch.run_tasks`). Trial ``i`` of seed ``K`` draws its disturbances from
``numpy.random.default_rng([K, i])``: the same trials on any machine and in any chunking."""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field

import numpy as np

from stability import GrasplessError
from stability.batch import TaskFailure, run_tasks

from planner.simulation.bullet import BulletPhysics
from planner.simulation.mjcf import Physics
from planner.simulation.script import Pace
from planner.simulation.trial import FAILURES, Disturbances, Execution, Tolerances, TrialResult

#: The two-sided 95 % normal quantile of the Wilson interval.
Z95 = 1.959963984540054
#: Trials per task at most (each task builds the MuJoCo model once).
MAX_CHUNK = 25


@dataclass(frozen=True)
class Settings:
    """Everything a trial depends on besides the plan and its scenario."""

    disturbances: Disturbances = Disturbances()
    pace: Pace = Pace()
    physics: Physics | BulletPhysics = Physics()
    tolerances: Tolerances = Tolerances()


@dataclass
class Summary:
    """The outcome of ``trials`` trials: successes, failures by kind, the tracking errors per written
    pose (median and largest over the trials that reached it), the first trial's simulated poses."""

    trials: int
    successes: int
    failures: dict[str, int]
    failed_at: list[int]
    tracking: dict[str, dict[str, list]]
    first_trial_poses: list
    wall_time_s: float
    settings: Settings = field(default_factory=Settings)

    @property
    def success_rate(self) -> float:
        """Successes over trials."""
        return self.successes / self.trials

    @property
    def interval(self) -> tuple[float, float]:
        """The success rate's 95 % Wilson interval."""
        return wilson(self.successes, self.trials)


def wilson(successes: int, trials: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of a binomial proportion (``successes`` of ``trials``) at the
    normal quantile ``z`` (95 %: 1.96): (p̂ + z²/2n ± z sqrt(p̂(1−p̂)/n + z²/4n²)) / (1 + z²/n)."""
    if trials <= 0:
        raise GrasplessError(f"Expected at least one trial, got {trials}", "trials")
    p, n = successes / trials, trials
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def _physics_document(physics: Physics | BulletPhysics) -> dict:
    """RESULT.json's account of the simulator and its settings ``physics``."""
    if isinstance(physics, BulletPhysics):
        return {"simulator": "PyBullet", **asdict(physics), "cone_friction": True}
    return {"simulator": "MuJoCo", **asdict(physics), "cone": "elliptic", "condim": 3}


def _chunk(task: tuple) -> list[TrialResult]:
    """Run the trials ``indices`` of one task ``(plan, scenario, settings, seed, indices)``."""
    plan, scenario, settings, seed, indices = task
    execution = Execution(plan, scenario, settings.physics, settings.pace, settings.tolerances)
    return [execution.run(settings.disturbances, seed=[seed, i]) for i in indices]


def simulate(plan: dict, scenario, settings: Settings = Settings(), trials: int = 1, seed: int = 0,
             workers: int = 1, dask=None, progress: bool = False) -> Summary:
    """``trials`` executions of the checked ``plan`` on its ``scenario`` (push or mode) under
    ``settings``, disturbances drawn from ``seed``; in ``workers`` local processes (0: one per
    CPU) or on the Dask cluster ``dask``. A progress bar when ``progress``."""
    if trials < 1:
        raise GrasplessError(f"Expected at least one trial, got {trials}", "trials")
    started = time.perf_counter()
    Execution(plan, scenario, settings.physics, settings.pace, settings.tolerances)  # refuse a bad plan here
    size = max(1, min(MAX_CHUNK, math.ceil(trials / max(1, 4 * (workers or 2)))))
    chunks = [list(range(a, min(trials, a + size))) for a in range(0, trials, size)]
    tasks = [(plan, scenario, settings, seed, c) for c in chunks]
    out = run_tasks(_chunk, tasks, workers=workers, dask=dask, progress=progress, desc="trials", unit="trial",
                    sizes=[len(c) for c in chunks])
    results: list[TrialResult] = []
    for o in out:
        if isinstance(o, TaskFailure):
            raise GrasplessError(f"Expected the trials to run, got a failure in a worker: {o}", "simulate")
        results.extend(o)
    return summarize(results, time.perf_counter() - started, settings)


def summarize(results: list[TrialResult], wall_time_s: float, settings: Settings = Settings()) -> Summary:
    """The :class:`Summary` of trial ``results``, which took ``wall_time_s`` [s] under ``settings``."""
    failures = {kind: 0 for kind in FAILURES}
    for r in results:
        if r.failure is not None:
            failures[r.failure] += 1
    errors = np.stack([r.errors for r in results])  # trials x poses x 4 (NaN: not reached)
    reached = np.isfinite(errors[:, :, 0])
    tracking = {}
    for k, name in enumerate(("position_m", "yaw_rad", "tilt_rad", "gap_m")):
        column = errors[:, :, k]
        median = [None if not reached[:, j].any() else round(float(np.median(column[reached[:, j], j])), 6)
                  for j in range(column.shape[1])]
        largest = [None if not reached[:, j].any() else round(float(np.max(column[reached[:, j], j])), 6)
                   for j in range(column.shape[1])]
        tracking[name] = {"median": median, "max": largest}
    first = [None if not np.all(np.isfinite(p)) else np.round(p, 6).tolist() for p in results[0].poses]
    return Summary(len(results), sum(r.success for r in results), failures,
                   [r.failed_at for r in results if r.failed_at is not None], tracking, first, wall_time_s, settings)


def result_document(summary: Summary, plan: dict, plan_source: str, scenario_source: str) -> dict:
    """RESULT.json's contents for ``summary`` of the plan file ``plan_source`` (its dict ``plan``) on
    the scenario file ``scenario_source``."""
    s = summary.settings
    lo, hi = summary.interval
    return {
        "plan": plan_source,
        "scenario": scenario_source,
        "min_z": plan.get("min_z"),
        "trials": summary.trials,
        "successes": summary.successes,
        "success_rate": round(summary.success_rate, 6),
        "interval_95": [round(lo, 6), round(hi, 6)],
        "failures": {k: v for k, v in summary.failures.items() if v},
        "failure_kinds": FAILURES,
        "failed_at_pose": summary.failed_at,
        "disturbance": {"magnitude": s.disturbances.magnitude, "norm": "sqrt(Q^T M^-1 Q), z's norm",
                        "pulses_per_trial": s.disturbances.pulses, "duration_s": s.disturbances.duration_s,
                        "directions": "uniform on the unit sphere of M^-1/2 Q", "profile": "D sin^2(pi t / duration)"},
        "tolerances": asdict(s.tolerances),
        "pace": asdict(s.pace),
        "physics": _physics_document(s.physics),
        "tracking": summary.tracking,
        "first_trial_poses": summary.first_trial_poses,
        "wall_time_s": round(summary.wall_time_s, 3),
    }
