"""Batches on a real dask.distributed LocalCluster: the same numbers as local runs, failures kept."""

import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import dask
import numpy as np
import pytest
from distributed import Client, LocalCluster

import stability
from conftest import ROOT
from planner.outputs.bench import BenchTask, bench_experiment
from planner.cli import main
from robots.scene_file import load_scene
from robots.sweep import load_sweep, run_sweep
from stability import batch
from stability.batch import BatchError, TaskFailure, run_tasks
from stability.documents import read_document

SWEEPS = ROOT / "examples" / "sweeps"


@pytest.fixture(scope="module")
def cluster():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None) as c:
        yield c.scheduler_address


def divide(pair):
    """A task that fails for b = 0 (module-level: workers import it by name)."""
    a, b = pair
    return a / b


def crash(x):
    """A task whose process dies for x = 1 (native crashes and the OOM killer look like this), after
    the other tasks, which run beside it, are done."""
    if x == 1:
        time.sleep(0.5)
        os._exit(3)
    return x * 10


def test_sweep_on_dask_equals_the_local_run(cluster):
    sweep = load_sweep(SWEEPS / "push_offset_direction.toml")
    local = run_sweep(sweep, workers=1)
    remote = run_sweep(sweep, dask=cluster)
    np.testing.assert_array_equal(remote.z, local.z)  # bit for bit, nan where infeasible
    np.testing.assert_array_equal(remote.feasible, local.feasible)
    assert remote.errors == local.errors
    assert np.isfinite(local.z).sum() > 100


def test_cli_sweep_on_dask_writes_the_same_table(cluster, tmp_path):
    for name, extra in (("local.csv", ["--workers", "2"]), ("dask.csv", ["--dask", cluster])):
        assert main(["sweep", str(SWEEPS / "one_vs_two_point_push.toml"), "-o", str(tmp_path / name), *extra]) == 0
    assert (tmp_path / "local.csv").read_text() == (tmp_path / "dask.csv").read_text()


def test_failed_tasks_come_back_with_their_input(cluster):
    items = [(1, 2), (3, 0), (5, 5)]
    for options in ({"dask": cluster}, {"workers": 2}, {"workers": 1}):
        out = run_tasks(divide, items, **options)
        assert out[0] == 0.5 and out[2] == 1.0
        assert out[1] == TaskFailure(1, (3, 0), "ZeroDivisionError: division by zero")


def test_a_dead_worker_loses_only_its_task():
    out = run_tasks(crash, [0, 1, 2, 3], workers=2)
    assert [out[0], out[2], out[3]] == [0, 20, 30]
    assert isinstance(out[1], TaskFailure) and out[1].input == 1 and "worker process died" in out[1].error
    # Dask reruns a task whose worker died on another one, and gives up after allowed-failures.
    with dask.config.set({"distributed.scheduler.allowed-failures": 1}):
        # Two threads a worker: a task queued behind the crash on its worker would die with it and,
        # dying twice, be reported too.
        with LocalCluster(n_workers=2, threads_per_worker=2, processes=True, dashboard_address=None) as c:
            out = run_tasks(crash, [0, 1, 2], dask=c.scheduler_address)
    assert [out[0], out[2]] == [0, 20]
    assert isinstance(out[1], TaskFailure) and out[1].input == 1 and out[1].error.startswith("KilledWorker")


def test_evaluate_many_on_dask_equals_local_processes(cluster):
    """Many problems of one geometry (the offset sweep's scenes): warm-cache history changes z in the
    last bits, so only fixed chunks on cold engines make Dask and local processes agree exactly."""
    sweep = load_sweep(SWEEPS / "push_offset_direction.toml")
    problems = []
    for p in sweep.points()[::3]:
        try:
            problems.append(load_scene(sweep.document(p)).problem())
        except stability.GrasplessError:
            pass
    local = stability.evaluate_many(problems, workers=2)
    remote = stability.evaluate_many(problems, dask=cluster)
    assert len(problems) > 80
    np.testing.assert_array_equal([r.z for r in remote], [r.z for r in local])  # nan where infeasible
    here = stability.evaluate_many(problems)  # one warm engine: the same to rounding
    np.testing.assert_allclose([r.z for r in here], [r.z for r in local], rtol=1e-12, atol=1e-12, equal_nan=True)
    bad = stability.Problem.__new__(stability.Problem)  # a problem whose evaluation raises in the worker
    with pytest.raises(BatchError) as info:
        stability.evaluate_many([problems[0], bad], dask=cluster, chunksize=1)
    assert info.value.failures[0].input == "problems[1:2]"


def test_bench_on_dask(cluster, tmp_path, capsys):
    scenario = ROOT / "examples" / "scenarios" / "paper_push.toml"
    task = BenchTask(read_document(scenario), str(scenario), "paper_push", ("RRTConnect",), 1, 0.3, 1)
    experiment, = run_tasks(bench_experiment, [task], dask=cluster)
    assert experiment.log.startswith("OMPL version") and "min z REAL" in experiment.log
    assert main(["bench", str(scenario), "--planners", "RRTstar", "--runs", "1", "--time", "0.5",
                 "--out", str(tmp_path), "--dask", cluster]) == 0
    assert "paper_push  RRTstar  1/1" in capsys.readouterr().out


def test_a_scheduler_without_workers_is_refused(monkeypatch, capsys):
    monkeypatch.setattr(batch, "WORKERS_TIMEOUT_S", 1.0)
    with LocalCluster(n_workers=0, processes=True, dashboard_address=None) as empty:
        assert main(["sweep", str(SWEEPS / "friction.toml"), "--dask", empty.scheduler_address]) == 2
    err = capsys.readouterr().err.strip()
    assert err.endswith("has no workers (none joined in 1 s)") and "--dask: the Dask scheduler at" in err


def test_workers_that_all_leave_do_not_hang_the_run(monkeypatch, tmp_path):
    """A real scheduler and one worker (no nanny to restart it), killed a second into the run."""
    monkeypatch.setattr(batch, "WORKERS_TIMEOUT_S", 2.0)
    dask_bin = Path(sys.executable).parent / "dask"
    address = "tcp://127.0.0.1:8793"
    scheduler = subprocess.Popen([str(dask_bin), "scheduler", "--port", "8793", "--no-dashboard"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    worker = subprocess.Popen([str(dask_bin), "worker", address, "--no-nanny", "--nthreads", "1", "--no-dashboard"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=tmp_path)
    try:
        with Client(address, timeout="20s") as client:
            client.wait_for_workers(1, timeout=60)
            threading.Timer(1.5, worker.kill).start()
            started = time.monotonic()
            out = run_tasks(time.sleep, [0.4] * 40, dask=client)  # a function the scheduler can import
        assert time.monotonic() - started < 30
        lost = [o for o in out if isinstance(o, TaskFailure)]
        assert 1 <= 40 - len(lost) < 40  # some ran before the kill
        assert all(f.error == "lost: the Dask cluster had no worker for 2 s" and f.input == 0.4 for f in lost)
    finally:
        worker.kill()
        scheduler.kill()


def test_unreachable_scheduler_is_one_line_exit_2(capsys):
    assert main(["sweep", str(SWEEPS / "friction.toml"), "--dask", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "--dask: cannot connect to the Dask scheduler at 'tcp://127.0.0.1:9'" in err
