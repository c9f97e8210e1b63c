"""Batch execution of sweeps: in this process, on local processes and on a Dask cluster.

Run from the repo root (about a minute)::

    .venv/bin/python benchmarks/bench_batch.py            # the three sweeps
    .venv/bin/python benchmarks/bench_batch.py --quick    # the friction sweep only

Times the shipped sweeps (``examples/sweeps``) in one process, on 2 local processes and on a
``dask.distributed.LocalCluster`` of 2 single-threaded workers (the cluster's start is timed
apart), checks that the three give identical numbers, and writes ``benchmarks/results/batch.json`` and
each sweep's heatmap (``<sweep>.png``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name  # noqa: E402
from planner.outputs.figures import plot_sweep
from robots.sweep import load_sweep, run_sweep  # noqa: E402

SWEEPS = ["push_offset_direction", "tilt_finger_height", "friction"]


def main() -> int:
    from distributed import LocalCluster

    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="the smallest sweep only")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    names = SWEEPS[-1:] if args.quick else SWEEPS
    args.out.mkdir(parents=True, exist_ok=True)

    start = time.perf_counter()
    cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    cluster_s = time.perf_counter() - start
    rows = []
    print(f"Dask LocalCluster (2 workers) started in {cluster_s:.1f} s\n")
    print("| sweep | points | one process | 2 local processes | Dask, 2 workers | identical |")
    print("| --- | --- | --- | --- | --- | --- |")
    try:
        for name in names:
            sweep = load_sweep(ROOT / "examples" / "sweeps" / f"{name}.toml")
            runs = {}
            for label, options in (("one", {"workers": 1}), ("local", {"workers": 2}),
                                   ("dask", {"dask": cluster.scheduler_address})):
                start = time.perf_counter()
                runs[label] = run_sweep(sweep, **options)
                runs[label].seconds = time.perf_counter() - start
            same = all(np.array_equal(runs[k].z, runs["one"].z, equal_nan=True)
                       and np.array_equal(runs[k].feasible, runs["one"].feasible)
                       and runs[k].errors == runs["one"].errors for k in runs)
            plot_sweep(runs["one"], args.out / f"{name}.png")
            n = runs["one"].z.size
            rows.append({"sweep": name, "points": n, "identical": same,
                         **{f"{k}_s": r.seconds for k, r in runs.items()}})
            print(f"| `{name}` | {n} | " + " | ".join(f"{r.seconds:.2f} s ({n / r.seconds:.0f}/s)"
                                                     for r in runs.values()) + f" | {'yes' if same else 'NO'} |",
                  flush=True)
    finally:
        cluster.close()
    machine = f"{cpu_name()}, {os.cpu_count()} cores, Python {platform.python_version()}"
    print(f"\nmachine: {machine}")
    (args.out / "batch.json").write_text(json.dumps({"machine": machine, "cluster_start_s": cluster_s, "sweeps": rows},
                                               indent=1) + "\n")
    return 0 if all(r["identical"] for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
