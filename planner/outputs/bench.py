"""Planner benchmarks (``graspless bench``): OMPL's own Benchmark, logs and Planner Arena database.

Each scenario is one OMPL experiment, run by ``ompl.tools.Benchmark`` with the stability
objective and written as an OMPL ``.log`` file; the ``ompl_benchmark_statistics`` script shipped
with OMPL turns the logs into the SQLite database that Planner Arena (plannerarena.org) reads.

These run properties are added to OMPL's own (they are in the logs and the database):

- ``min z``: the minimum z along the run's exact solution path, re-evaluated on the scenario's
  model (empty when the run found no exact path, and when it is inf: OMPL's log reader turns
  "inf" into NULL; the time to the first solution tells the two apart). For optimizing planners it equals OMPL's
  ``best cost``; feasibility planners have no cost of their own.
- ``time to first solution``: [s] the first progress sample with a path (optimizing planners,
  sampled every ``update`` seconds), or the run's time (feasibility planners stop at their path).
- ``length`` [m], ``turning`` [rad], ``replacements``, ``tumbles``, ``pivot phases``: the motion
  cost's terms (:mod:`planner.plugin.cost`) of the exact path, empty without one.

The planners run as OMPL's Benchmark runs them, on the max-min objective alone: this measures the
planners, not graspless's bottleneck search (``benchmarks/bench_plans.py`` measures that).
"""

from __future__ import annotations

import math
import os
import pickle
import re
import sqlite3
import subprocess
import sys
import tempfile
from dataclasses import dataclass, field
from pathlib import Path
import numpy as np
from ompl import geometric as og
from ompl import tools as ot
from ompl import util as ou
from tqdm import tqdm

from stability.errors import GrasplessError

from planner.plugin.planners import OPTIMIZING, make_planner
from planner.plugin.model import RunContext
from planner.plugin.problem import fill_endpoints, path_min_z, path_terms, space_information, start_run

#: [s] between OMPL's progress samples (the resolution of the time to the first solution).
UPDATE_S = 0.02
#: [MB] OMPL's memory limit per run.
MAX_MEMORY_MB = 4096.0
#: The run properties graspless adds to OMPL's (name, type), in this order.
EXTRA_PROPERTIES = (("min z", "REAL"), ("time to first solution", "REAL"), ("length", "REAL"), ("turning", "REAL"),
                    ("replacements", "REAL"), ("tumbles", "REAL"), ("pivot phases", "REAL"))
DATABASE = "benchmark.db"


@dataclass(frozen=True)
class BenchTask:
    """One experiment: a scenario document, the planners, runs per planner, time per run [s], seed."""

    document: dict
    source: str
    name: str
    planners: tuple[str, ...]
    runs: int
    time: float
    seed: int
    progress: bool = False


@dataclass(frozen=True)
class Experiment:
    """One scenario's benchmark as OMPL logged it, with graspless's run properties added."""

    name: str
    log: str


def experiment_name(path: str) -> str:
    """The experiment (and log) name of the scenario file ``path``: its stem, whitespace as ``_``
    (OMPL's log reader keeps only the last word of the experiment's name); ``"scenario"`` for an
    empty stem."""
    return re.sub(r"\s+", "_", Path(path).stem.strip()) or "scenario"


def display_name(ompl_name: str) -> str:
    """A planner's name as the user asked for it, from its name in OMPL's results ``ompl_name``
    (without the ``geometric_`` prefix; OMPL names the k-nearest BIT* ``kBITstar``)."""
    name = ompl_name.removeprefix("geometric_")
    return {"kBITstar": "BITstar"}.get(name, name)


def check_planners(names: list[str]) -> tuple[str, ...]:
    """The planner ``names`` as a tuple, after checking that there is at least one, that they are
    distinct and that the stability objective can use each (else a
    :class:`~stability.GrasplessError` with the reason or the choices)."""
    from ompl import base as ob

    if not names:
        raise GrasplessError("Expected at least one planner", "planners")
    if len(set(names)) != len(names):
        raise GrasplessError(f"Expected distinct planners, got {', '.join(names)}", "planners")
    space = ob.RealVectorStateSpace(2)
    space.setBounds(0.0, 1.0)
    si = ob.SpaceInformation(space)
    for n in names:
        make_planner(si, n)  # raises with the reason or the choices
    return tuple(names)


def _model(task: BenchTask):
    """The scenario's margin model with its OMPL space and the problem filled into a SimpleSetup."""
    from planner.models.build import build_model
    from planner.scenarios.modes import base_scenario, load_any_scenario

    scenario = load_any_scenario(task.document, name=task.source)
    model = build_model(scenario)
    space, run, keep = model.space(), RunContext(), []
    si = space_information(model, space, run)
    ss = og.SimpleSetup(si)
    fill_endpoints(ss.getProblemDefinition(), model, space, si, run, keep)
    return ss, model, base_scenario(scenario), keep


def bench_experiment(task: BenchTask) -> Experiment:
    """:func:`run_experiment` of ``task`` in a fresh Python process (the batch task of
    ``graspless bench``).

    One process per experiment, because the OMPL bindings leak wrappers of freed states: a
    second Benchmark in the same process can be handed a stale wrapper of the wrong type
    (measured on a Dask worker: ``'CompoundState' object has no attribute 'value'``). A fresh
    process also turns a crash in native code into an error of this task alone.
    """
    with tempfile.TemporaryDirectory() as tmp:
        inbox, outbox = Path(tmp) / "task.pickle", Path(tmp) / "result.pickle"
        inbox.write_bytes(pickle.dumps(task))
        # The child ignores SIGINT: Ctrl-C reaches the whole process group, and the parent, which
        # gets KeyboardInterrupt, kills the child (subprocess.run) without a second traceback.
        code = ("import signal; signal.signal(signal.SIGINT, signal.SIG_IGN); import sys; "
                "from planner.outputs.bench import child; child(*sys.argv[1:])")
        done = subprocess.run([sys.executable, "-c", code, str(inbox), str(outbox)], stdout=subprocess.DEVNULL)
        if not outbox.exists():
            how = f"signal {-done.returncode}" if done.returncode < 0 else f"status {done.returncode}"
            raise RuntimeError(f"the benchmark process of {task.source} died ({how})")
        ok, value = pickle.loads(outbox.read_bytes())
    if not ok:
        raise GrasplessError(value)
    return value


def child(inbox: str, outbox: str) -> None:
    """The child process of :func:`bench_experiment`: the pickled task in the file ``inbox``, the
    pickled (ok, result or error) written to the file ``outbox``; ends the process."""
    task = pickle.loads(Path(inbox).read_bytes())
    try:
        result = (True, run_experiment(task))
    except Exception as exc:  # the parent reports it with the task's input
        result = (False, " ".join(str(exc).split()) or type(exc).__name__)
    Path(outbox).write_bytes(pickle.dumps(result))
    sys.stdout.flush()
    sys.stderr.flush()
    os._exit(0)  # skip the interpreter's teardown, where nanobind lists the OMPL objects it leaked


def run_experiment(task: BenchTask) -> Experiment:
    """Run the experiment ``task`` with ``ompl.tools.Benchmark`` in this process (see
    :func:`bench_experiment`)."""
    start_run(task.time, task.seed)  # OMPL's generator seeded before any planner exists
    try:
        ss, model, scenario, keep = _model(task)
    except GrasplessError as exc:
        raise exc.within(source=task.source) from None
    bench = ot.Benchmark(ss, task.name)
    bench.addExperimentParameter("scenario", "VARCHAR(512)", task.source)
    bench.addExperimentParameter("min_margin", "REAL", repr(float(scenario.min_margin)))
    bench.addExperimentParameter("graspless_seed", "INTEGER", str(task.seed))  # OMPL's "seed" is its own
    planners = _add_planners(bench, ss, task.planners, scenario.range)
    records: list[tuple[bool, float, list[float]]] = []  # (exact, min z, cost terms) per run, in OMPL's order
    bar = tqdm(total=len(planners) * task.runs, desc=f"bench {task.name}", unit="run", disable=not task.progress,
               leave=False)
    bench.setPostRunEvent(_post_run(ss, model, records, bar))
    # No progress printing, no console file (OMPL writes it into the working folder), no simplification.
    request = ot.Request(task.time, MAX_MEMORY_MB, task.runs, UPDATE_S, False, False, False)
    ou.setLogLevel(ou.LOG_NONE)  # BIT*: "no cost-to-go heuristic"; Dubins: "distance larger than the extent"
    try:
        bench.benchmark(request)
    finally:
        ou.setLogLevel(ou.LOG_WARN)
        bar.close()
    data = bench.getRecordedExperimentData()
    if len(records) != len(planners) * task.runs:  # OMPL skipped the post-run event of some run
        raise RuntimeError(f"Expected {len(planners) * task.runs} finished runs, got {len(records)}")
    extras = _run_values(task, data, records)
    with tempfile.TemporaryDirectory() as tmp:
        log = Path(tmp) / f"{task.name}.log"
        bench.saveResultsToFile(str(log))
        text = add_run_properties(log.read_text(), extras)
    planners.clear()
    keep.clear()
    return Experiment(task.name, text)


def _add_planners(bench, ss, names: tuple[str, ...], reach: float | None) -> list:
    """The planners ``names``, each with the scenario's range ``reach`` [m] if it has one, added to ``bench``."""
    planners = []
    for name in names:
        planner, _ = make_planner(ss.getSpaceInformation(), name)
        if reach is not None and hasattr(planner, "setRange"):
            planner.setRange(reach)
        planners.append(planner)
        bench.addPlanner(planner)
    return planners


def _post_run(ss, model, records: list[tuple[bool, float, list[float]]], bar):
    """OMPL's post-run event: the run's (exact, min z, cost terms) appended to ``records``."""

    def after_run(planner, run) -> None:  # in the benchmark's thread
        exact = bool(ss.haveExactSolutionPath())
        if exact:
            path = ss.getSolutionPath()
            t = path_terms(model, path)
            records.append((True, path_min_z(model, path), [t.length, t.turning, t.replacements, t.tumbles,
                                                             t.pivot_phases]))
        else:
            records.append((False, math.nan, [math.nan] * 5))
        bar.update()

    return after_run


def _run_values(task: BenchTask, data, records: list[tuple[bool, float, list[float]]]) -> list[list[list[float]]]:
    """The values of :data:`EXTRA_PROPERTIES` per planner and run, from ``records`` and OMPL's recorded ``data``."""
    extras = []
    for k, (name, recorded) in enumerate(zip(task.planners, data.planners)):
        rows = []
        for j in range(task.runs):
            exact, min_z, terms = records[k * task.runs + j]
            first = math.nan
            if exact:
                first = float(recorded.runs[j].to_dict()["time REAL"])
                if name in OPTIMIZING and j < len(recorded.runsProgressData):
                    first = min(first, _first_path_s(recorded.runsProgressData[j]))
            rows.append([min_z, first, *terms])
        extras.append(rows)
    return extras


def _first_path_s(samples: list[dict]) -> float:
    """[s] the first progress sample whose best cost (best min z) is finite (inf: none)."""
    for s in samples:
        cost = next((v for k, v in s.items() if k.startswith("best cost")), "-inf")
        if math.isfinite(float(cost)) and "time REAL" in s:
            return float(s["time REAL"])
    return math.inf


def add_run_properties(log: str, values: list[list[list[float]]]) -> str:
    """The OMPL log ``log`` with :data:`EXTRA_PROPERTIES` appended to every planner's run
    properties; ``values`` holds them, ``values[planner][run]`` in that order (nan: no value, written empty
    as OMPL does)."""
    lines = log.split("\n")
    out: list[str] = []
    i = 0
    while i < len(lines) and not lines[i].strip().endswith(" planners"):
        out.append(lines[i])
        i += 1
    if i == len(lines):
        raise GrasplessError("the OMPL log has no planners line (OMPL changed its log format?)")
    count = int(lines[i].split()[0])
    if count != len(values):
        raise GrasplessError(f"Expected {len(values)} planners in the OMPL log, got {count}")
    out.append(lines[i])
    i += 1
    for k in range(count):
        out.append(lines[i])  # the planner's name
        n_common = int(lines[i + 1].split()[0])
        out += lines[i + 1:i + 2 + n_common]
        i += 2 + n_common
        n_props = int(lines[i].split()[0])
        out.append(f"{n_props + len(EXTRA_PROPERTIES)} properties for each run")
        out += lines[i + 1:i + 1 + n_props]
        out += [f"{name} {kind}" for name, kind in EXTRA_PROPERTIES]
        i += 1 + n_props
        n_runs = int(lines[i].split()[0])
        out.append(lines[i])
        for j in range(n_runs):
            extra = "".join(f"{'' if not math.isfinite(v) else repr(float(v))}; " for v in values[k][j])
            out.append(lines[i + 1 + j] + extra)
        i += 1 + n_runs
        while lines[i].strip() != ".":  # progress properties and samples, unchanged
            out.append(lines[i])
            i += 1
        out.append(lines[i])
        i += 1
    out += lines[i:]
    return "\n".join(out)


def write_database(logs: list[Path], database: Path) -> None:
    """Run OMPL's ``ompl_benchmark_statistics`` on ``logs`` into the SQLite file ``database``; the
    database appears only when complete."""
    tmp = database.with_name(f".{database.name}.{os.getpid()}.tmp")
    tmp.unlink(missing_ok=True)
    try:
        done = subprocess.run([sys.executable, "-m", "ompl.ompl_benchmark_statistics", "-d", str(tmp),
                               *map(str, logs)], capture_output=True, text=True)
        if done.returncode != 0:
            last = (done.stderr.strip().splitlines() or ["(no message)"])[-1]
            raise GrasplessError(f"ompl_benchmark_statistics failed: {last}", source=str(database))
        os.replace(tmp, database)
    finally:
        tmp.unlink(missing_ok=True)


@dataclass
class Summary:
    """One row of the summary table, read back from the database."""

    experiment: str
    planner: str
    runs: int
    solved: int
    first_solution_s: list[float]
    min_z: list[float]
    length_m: list[float] = field(default_factory=list)
    turning_rad: list[float] = field(default_factory=list)

    def text(self) -> tuple[str, ...]:
        """The row's cells: experiment, planner, solved/runs, and the median [min, max] of the time
        to first solution [s], final min z, length [m] and turning [rad] (``-``: no values)."""
        first = _median_range(self.first_solution_s, "{:.3f}")
        z = _median_range(self.min_z, "{:.4f}")
        return (self.experiment, self.planner, f"{self.solved}/{self.runs}", first, z,
                _median_range(self.length_m, "{:.3g}"), _median_range(self.turning_rad, "{:.3g}"))


def _median_range(values: list[float], fmt: str) -> str:
    if not values:
        return "-"
    v = np.asarray(values)
    return f"{fmt.format(np.median(v))} [{fmt.format(v.min())}, {fmt.format(v.max())}]"


def _exact(solved, approximate, first) -> bool:
    """A run with an exact path: OMPL's solved and not approximate, and graspless's time to it (its
    min z is empty both without a path and for z = inf, which OMPL's log reader cannot store)."""
    return bool(solved) and not approximate and first is not None


def read_summary(database: Path) -> list[Summary]:
    """Per experiment and planner, read from the SQLite file ``database``: runs, exact solutions,
    time to first solution [s], final min z, length [m] and turning [rad]."""
    with sqlite3.connect(database) as db:
        rows = db.execute(
            "SELECT experiments.name, plannerConfigs.name, runs.solved, runs.approximate_solution, "
            "runs.time_to_first_solution, runs.min_z, runs.length, runs.turning FROM runs "
            "JOIN experiments ON runs.experimentid = experiments.id "
            "JOIN plannerConfigs ON runs.plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
    table: dict[tuple[str, str], Summary] = {}
    for experiment, planner, solved, approximate, first, min_z, length, turning in rows:
        planner = display_name(planner)
        s = table.setdefault((experiment, planner), Summary(experiment, planner, 0, 0, [], []))
        s.runs += 1
        if _exact(solved, approximate, first):
            s.solved += 1
            s.first_solution_s.append(float(first))
            s.min_z.append(math.inf if min_z is None else float(min_z))
            if length is not None:
                s.length_m.append(float(length))
                s.turning_rad.append(float(turning))
    return list(table.values())


def format_summary(rows: list[Summary]) -> str:
    """The summary table of ``rows`` (:func:`read_summary`) as text: a header, a rule, one line per
    row, columns aligned."""
    header = ("scenario", "planner", "solved", "first solution [s] median [min, max]", "final min z median [min, max]",
              "length [m]", "turning [rad]")
    cells = [header, *(r.text() for r in rows)]
    widths = [max(len(c[k]) for c in cells) for k in range(len(header))]
    lines = ["  ".join(c[k].ljust(widths[k]) for k in range(len(header))).rstrip() for c in cells]
    lines.insert(1, "-" * len(lines[0]))
    return "\n".join(lines)



def read_progress(database: Path, experiment: str) -> tuple[dict, dict, float]:
    """Per planner of ``experiment`` in the SQLite file ``database``: (times [s], best min z) per
    run of the optimizing planners, (time to first solution [s], min z) per run of every planner
    (nan: unsolved), and the time limit [s]."""
    with sqlite3.connect(database) as db:
        (exp_id, limit), = db.execute("SELECT id, timelimit FROM experiments WHERE name = ?", (experiment,))
        runs = db.execute("SELECT runs.id, plannerConfigs.name, runs.solved, runs.approximate_solution, "
                          "runs.time_to_first_solution, runs.min_z FROM runs JOIN plannerConfigs ON "
                          "runs.plannerid = plannerConfigs.id WHERE runs.experimentid = ? ORDER BY runs.id",
                          (exp_id,)).fetchall()
        columns = [c[1] for c in db.execute("PRAGMA table_info(progress)")]
        samples: dict[int, list] = {}
        if "best_cost" in columns:
            for run_id, t, cost in db.execute("SELECT runid, time, best_cost FROM progress ORDER BY runid, time"):
                samples.setdefault(run_id, []).append((float(t), float(cost) if cost is not None else math.inf))
    series: dict[str, list] = {}
    finals: dict[str, list] = {}
    for run_id, planner, solved, approximate, first, min_z in runs:
        name = display_name(planner)
        ok = _exact(solved, approximate, first)
        z = (math.inf if min_z is None else float(min_z)) if ok else math.nan
        finals.setdefault(name, []).append((float(first) if ok else math.nan, z))
        if run_id in samples:
            t, z = np.array(samples[run_id]).T
            series.setdefault(name, []).append((t, z))
    return series, finals, float(limit)

