"""graspless bench: OMPL's Benchmark, the logs, the Planner Arena database, summary, plots, bad input."""

import math
import os
import sqlite3

import pytest

from conftest import ROOT
from planner.outputs.bench import BenchTask, add_run_properties, bench_experiment, read_summary, write_database
from planner.cli import main
from stability.documents import read_document

SCENARIOS = ROOT / "examples" / "scenarios"
PAPER_PUSH = SCENARIOS / "paper_push.toml"


@pytest.fixture(scope="module")
def wall_bench(tmp_path_factory):
    """push_around_wall, RRTstar and RRTConnect, 2 runs of 2 s (RRT*'s first path takes 0.2-0.5 s
    here: 0.6 s left a run unsolved twice in fresh clones), through the CLI, from an empty working
    folder that must stay empty (OMPL can write console files there)."""
    out, cwd = tmp_path_factory.mktemp("bench"), tmp_path_factory.mktemp("cwd")
    here = os.getcwd()
    os.chdir(cwd)
    try:
        status = main(["bench", str(SCENARIOS / "push_around_wall.toml"), "--planners", "RRTstar,RRTConnect",
                       "--runs", "2", "--time", "2.0", "--out", str(out)])
    finally:
        os.chdir(here)
    assert list(cwd.iterdir()) == []
    return status, out


def test_cli_writes_logs_database_and_plots(wall_bench, capsys):
    status, out = wall_bench
    assert status == 0
    assert sorted(p.name for p in out.iterdir()) == ["benchmark.db", "push_around_wall.log",
                                                     "push_around_wall_min_z.png"]
    assert (out / "push_around_wall_min_z.png").read_bytes()[:4] == b"\x89PNG"
    log = (out / "push_around_wall.log").read_text()
    assert log.startswith("OMPL version 2.") and "24 properties for each run" in log  # RRTstar's 17 + ours


def test_database_is_planner_arena_shaped_and_consistent(wall_bench):
    _, out = wall_bench
    with sqlite3.connect(out / "benchmark.db") as db:
        names = {n for (n,) in db.execute("SELECT name FROM sqlite_master")}
        assert {"experiments", "plannerConfigs", "runs", "progress", "enums", "bestPlannerConfigs"} <= names
        (experiment, limit, runcount, scenario, seed), = db.execute(
            "SELECT name, timelimit, runcount, scenario, graspless_seed FROM experiments")
        assert (experiment, limit, runcount, seed) == ("push_around_wall", 2.0, 2, 1)
        assert scenario.endswith("push_around_wall.toml")
        rows = db.execute("SELECT plannerConfigs.name, solved, approximate_solution, best_cost, min_z, "
                          "time_to_first_solution, time FROM runs JOIN plannerConfigs ON plannerid = plannerConfigs.id"
                          ).fetchall()
        costs = db.execute("SELECT length, turning, replacements, tumbles, pivot_phases FROM runs").fetchall()
        progress = db.execute("SELECT COUNT(*) FROM progress").fetchone()[0]
    assert [r[0] for r in rows] == ["geometric_RRTstar"] * 2 + ["geometric_RRTConnect"] * 2
    assert progress > 10  # RRT*'s best cost sampled every 0.02 s
    for planner, solved, approximate, best, min_z, first, seconds in rows:
        assert solved == 1 and approximate == 0
        assert 0 < first <= seconds + 1e-9
        # min z re-evaluated on the model along the exact path (the push through the gap has z = 1.0332
        # at worst, 1.3222 at best); for RRT* it is OMPL's own best cost to its printed precision.
        assert 1.0 < min_z <= 1.3222 + 1e-4
        if planner == "geometric_RRTstar":
            assert min_z == pytest.approx(best, abs=1e-6)
        else:
            assert first == seconds  # a feasibility planner stops at its path
    for length, turning, replacements, tumbles, pivot_phases in costs:  # round the wall: at least 1 m
        assert length >= 1.0 and turning >= 0.0 and replacements >= 0 and tumbles == 0 and pivot_phases == 0


def test_summary_reads_the_database(wall_bench, capsys):
    _, out = wall_bench
    rows = read_summary(out / "benchmark.db")
    assert [(r.experiment, r.planner, r.runs, r.solved) for r in rows] == [
        ("push_around_wall", "RRTstar", 2, 2), ("push_around_wall", "RRTConnect", 2, 2)]
    assert all(len(r.min_z) == 2 for r in rows)


def test_mode_scenario_and_a_failed_scenario_in_one_bench(tmp_path, capsys):
    """A pivot scenario benchmarks like a push one; a scenario whose goal is inside an obstacle
    fails in its task, is reported with its input, and the other experiment is still written."""
    blocked = tmp_path / "blocked.toml"
    blocked.write_text(PAPER_PUSH.read_text().replace("[pusher]", "[[environment.obstacles]]\nname = \"rock\"\n"
                       "shape = \"box\"\nsize = [1, 1, 1]\npose = { position = [-10, 0, 0.5] }\nfriction = 0.5\n\n"
                       "[pusher]", 1))
    out = tmp_path / "out"
    status = main(["bench", str(SCENARIOS / "pivot_walk.toml"), str(blocked), "--planners", "RRTstar",
                   "--runs", "1", "--time", "1.5", "--out", str(out)])
    captured = capsys.readouterr()
    assert status == 1
    assert f"bench failed on {blocked} (planners RRTstar, 1 run of 1.5 s, seed 1)" in captured.err
    assert "goal: Expected a goal pose where the object is collision-free" in captured.err
    assert sorted(p.name for p in out.iterdir()) == ["benchmark.db", "pivot_walk.log", "pivot_walk_min_z.png"]
    assert "pivot_walk" in captured.out and "RRTstar" in captured.out


def test_log_properties_are_added_where_ompl_reads_them(tmp_path):
    task = BenchTask(read_document(PAPER_PUSH), str(PAPER_PUSH), "paper_push", ("RRTConnect", "BITstar"), 2, 0.3, 4)
    experiment = bench_experiment(task)
    log = tmp_path / "paper_push.log"
    log.write_text(experiment.log)
    write_database([log], tmp_path / "b.db")
    with sqlite3.connect(tmp_path / "b.db") as db:
        rows = db.execute("SELECT plannerConfigs.name, min_z, time_to_first_solution FROM runs JOIN plannerConfigs "
                          "ON plannerid = plannerConfigs.id ORDER BY runs.id").fetchall()
    assert [r[0] for r in rows] == ["geometric_RRTConnect"] * 2 + ["geometric_kBITstar"] * 2
    # The straight two-point push is the only way (z = 0.2642); an S of arcs can do better.
    assert all(0.2642 - 1e-4 <= z for _, z, _ in rows)
    with pytest.raises(Exception, match="Expected 3 planners in the OMPL log, got 2"):
        add_run_properties(experiment.log, [[[1.0, 1.0]] * 2] * 3)


def test_unsolved_runs_get_empty_values_that_become_null(tmp_path):
    log = "\n".join([
        "OMPL version 2.0.1", "Experiment x", "0 experiment properties", "Running on vm",
        "Starting at 2026-01-01 00:00:00",
        "<<<|", "setup", "|>>>", "<<<|", "cpu", "|>>>", "1 is the random seed", "1 seconds per run",
        "4096 MB per run", "2 runs per planner", "2.0 seconds spent to collect the data", "0 enum types",
        "1 planners", "geometric_RRT", "1 common properties", "range = 1", "3 properties for each run",
        "approximate solution BOOLEAN", "solved BOOLEAN", "time REAL", "2 runs", "0; 1; 0.5; ", "0; 0; 1.0; ",
        "1 progress properties for each run",
        "time REAL", "2 runs", "0.1,;0.2,;", "0.1,;", ".", ""])
    unsolved = [math.nan] * 7
    patched = add_run_properties(log, [[[0.75, 0.5, 2.5, 0.25, 1, 0, 0], unsolved]])
    with_inf = add_run_properties(log, [[[math.inf, 0.25, 2.5, 0.25, 1, 0, 0], unsolved]])
    assert "10 properties for each run" in patched and "0; 1; 0.5; 0.75; 0.5; 2.5; 0.25; 1.0; 0.0; 0.0; " in patched
    assert "0; 0; 1.0; ; ; ; ; ; ; ; " in patched
    path = tmp_path / "x.log"
    path.write_text(patched)
    write_database([path], tmp_path / "x.db")
    with sqlite3.connect(tmp_path / "x.db") as db:
        assert db.execute("SELECT solved, min_z, time_to_first_solution, length, replacements FROM runs").fetchall() \
            == [(1, 0.75, 0.5, 2.5, 1.0), (0, None, None, None, None)]
        assert db.execute("SELECT COUNT(*) FROM progress").fetchone() == (3,)
    path.write_text(with_inf)
    write_database([path], tmp_path / "inf.db")
    (row,) = read_summary(tmp_path / "inf.db")
    assert (row.planner, row.runs, row.solved, row.min_z, row.first_solution_s) == ("RRT", 2, 1, [math.inf], [0.25])
    assert (row.length_m, row.turning_rad) == ([2.5], [0.25])


BAD = [
    (["--planners", "RRTstr"], "--planners: Unknown planner 'RRTstr'; expected one of BITstar"),
    (["--planners", "RRTstar,PRM"],
     "--planners: Planner 'PRM' cannot be used with the stability objective: it deadlocks"),
    (["--planners", "RRTstar,RRTstar"], "--planners: Expected distinct planners"),
    (["--planners", "RRTstar", "--runs", "0"], "--runs: Expected 1 to 10000 runs, got 0"),
    (["--planners", "RRTstar", "--time", "-1"], "--time: Expected a positive, finite time [s], got -1"),
    (["--planners", "RRTstar", "--time", "nan"], "--time: Expected a positive, finite time [s], got nan"),
    (["--planners", "RRTstar", "--workers", "-2"], "--workers: Expected 0 (one per CPU) or more processes"),
    (["--planners", "RRTstar", "--seed", "-3"], "--seed: Expected a seed in 0 .. 2^31 - 2, got -3"),
]


@pytest.mark.parametrize(("args", "message"), BAD)
def test_bad_arguments_exit_2_with_one_line_and_write_nothing(args, message, tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["bench", str(PAPER_PUSH), *args, "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and message in err
    assert not out.exists()


def test_scenario_names_with_spaces_and_outputs_all_or_nothing(tmp_path, capsys):
    spaced = tmp_path / "my push.toml"
    spaced.write_text(PAPER_PUSH.read_text())
    out = tmp_path / "out"
    assert main(["bench", str(spaced), "--planners", "RRTConnect", "--runs", "2", "--time", "0.2",
                 "--out", str(out)]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["benchmark.db", "my_push.log", "my_push_min_z.png"]
    assert ["my_push", "RRTConnect", "2/2"] in [line.split()[:3] for line in capsys.readouterr().out.splitlines()]
    # An unreachable Dask scheduler: refused before any work, no folder made.
    assert main(["bench", str(PAPER_PUSH), "--planners", "RRTstar", "--out", str(tmp_path / "never"),
                 "--dask", "tcp://127.0.0.1:9"]) == 2
    assert not (tmp_path / "never").exists()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["my push.toml", "out"]  # no staging left


def test_bad_files_and_folders(tmp_path, capsys):
    twin = tmp_path / "paper_push.toml"
    twin.write_text(PAPER_PUSH.read_text())
    file_out = tmp_path / "a_file"
    file_out.write_text("")
    for argv, message in [
        ([str(PAPER_PUSH), str(twin), "--out", str(tmp_path / "o")], "Expected scenario files of distinct names"),
        ([str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")], "missing.toml: cannot read the file"),
        ([str(PAPER_PUSH), "--out", str(file_out)], "a_file: --out: Expected a folder, got a file"),
        ([str(PAPER_PUSH), "--out", str(tmp_path / "no" / "such")], "the parent folder does not exist"),
    ]:
        assert main(["bench", *argv, "--planners", "RRTstar"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and message in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a_file", "paper_push.toml"]
    # An output that is a folder could not be replaced: refused before any run, nothing moved.
    out = tmp_path / "o"
    (out / "paper_push_min_z.png").mkdir(parents=True)
    assert main(["bench", str(PAPER_PUSH), "--planners", "RRTConnect", "--runs", "1", "--out", str(out)]) == 2
    assert "o/paper_push_min_z.png: --out: cannot write there: it is a folder" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["paper_push_min_z.png"]


def test_out_through_a_symlink(tmp_path, capsys):
    """The staging folder is inside DIR, so results reach a DIR behind a link (or on another disk)."""
    (tmp_path / "real").mkdir()
    (tmp_path / "link").symlink_to(tmp_path / "real")
    assert main(["bench", str(PAPER_PUSH), "--planners", "RRTConnect", "--runs", "1", "--time", "0.2",
                 "--out", str(tmp_path / "link")]) == 0
    assert sorted(p.name for p in (tmp_path / "real").iterdir()) == ["benchmark.db", "paper_push.log",
                                                                    "paper_push_min_z.png"]


def _bench_plans():
    """benchmarks/bench_plans.py as a module (its helpers, without running it)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("bench_plans", ROOT / "benchmarks" / "bench_plans.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_bench_plans_finds_weaves_and_the_turning_ratio():
    """bench_plans.py counts weaves (half, full .. full, half arcs alternating, possibly between two
    ordinary arcs) in plan files, and leaves weaves and too-weak straights out of the turning ratio:
    push_around_wall's bottleneck plan (arcs 1.3959 above straights 1.3222) is all arcs."""
    from planner import build_model, load_any_scenario, plan
    from planner.geometry.turning import obstacle_polygons

    bench = _bench_plans()

    def seg(kind, length, placement="p", replaced=False):
        return {"kind": kind, "length_m": length, "pusher": {"placement": placement,
                                                             "replaced_at_rest_before": replaced}}

    weave = [seg("left", 0.05), seg("right", 0.1), seg("left", 0.1), seg("right", 0.1), seg("left", 0.05)]
    assert bench.weaves(weave) == 1
    assert bench.weaves([seg("right", 0.3), *weave, seg("right", 0.2)]) == 1
    assert bench.weaves([seg("straight", 1.0), seg("left", 0.3), seg("right", 0.1), seg("left", 0.2)]) == 0
    assert bench.weaves([seg("left", 0.05), seg("right", 0.1), seg("left", 0.05, replaced=True)]) == 0
    assert bench.ratio(0.0, 0.0) == 1.0 and bench.ratio(1.0, 0.0) == math.inf and bench.ratio(3.0, 2.0) == 1.5
    sc = load_any_scenario(SCENARIOS / "push_around_wall.toml")
    model, polygons = build_model(sc), obstacle_polygons(sc)
    row = bench.row(plan(sc, model=model, seed=1, budget=5000, time_limit=30.0), sc, polygons, 0.0)
    assert row["solved"] and row["straights_too_weak"] and row["min_z"] == pytest.approx(1.3959, abs=1e-4)
    assert 0 < row["turning_bound_rad"] <= row["turning_rad"]
    entry = bench.summarize("push_around_wall", "bottleneck", [row], 5000, 0.0)
    assert entry["plans_without_weaves"] == 0 and entry["worst_turning_ratio"] is None
    assert entry["targets"] == {"all_solved": True, "same_min_z_where_certified": True, "turning_within_1_5": None}
