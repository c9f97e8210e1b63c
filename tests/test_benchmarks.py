"""The benchmark scripts still run (no timing is asserted: figures belong in the README)."""

import json
import subprocess
import sys

from conftest import ROOT


def test_bench_stability_quick(tmp_path):
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_stability.py"), "--quick", "--out", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads((tmp_path / "stability.json").read_text())
    assert len(data["section_6"]) == 6
    assert all(row["max_rel_dz"] <= 1e-7 for row in data["section_6"])
    assert data["agreement"]["max_rel_dz"] <= 1e-7 and data["agreement"]["feasibility_mismatches"] == 0
    assert all(row["answers_correct"] for row in data["threshold"])
    png = (tmp_path / "stability_time_vs_size.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_bench_planning_quick(tmp_path):
    done = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "bench_planning.py"), "--quick", "--out", str(tmp_path)],
        capture_output=True, text=True, cwd=ROOT, timeout=600,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads((tmp_path / "planning.json").read_text())
    assert [row["planner"] for row in data["planners"]] == ["RRTstar", "RRTConnect"]
    assert all(row["success_rate"] == 1.0 for row in data["planners"])
    assert data["motion_checks"]["valid"] > 0
    assert (tmp_path / "planning.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
