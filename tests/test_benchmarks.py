"""The benchmark scripts still run (no timing is asserted: figures belong in the README)."""

import json
import subprocess
import sys

import pytest

from conftest import ROOT


def _run_quick(script: str, out) -> None:
    """``benchmarks/<script> --quick --out <out>`` succeeds."""
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / script), "--quick", "--out", str(out)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]


def test_bench_stability_quick(tmp_path):
    _run_quick("bench_stability.py", tmp_path)
    data = json.loads((tmp_path / "stability.json").read_text())
    assert len(data["section_6"]) == 6
    assert all(row["max_rel_dz"] <= 1e-7 for row in data["section_6"])
    assert data["agreement"]["max_rel_dz"] <= 1e-7 and data["agreement"]["feasibility_mismatches"] == 0
    assert all(row["answers_correct"] for row in data["threshold"])
    png = (tmp_path / "stability_time_vs_size.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_bench_planning_quick(tmp_path):
    _run_quick("bench_planning.py", tmp_path)
    data = json.loads((tmp_path / "planning.json").read_text())
    assert [row["planner"] for row in data["planners"]] == ["RRTstar", "RRTConnect"]
    assert all(row["success_rate"] == 1.0 for row in data["planners"])
    assert data["motion_checks"]["valid"] > 0
    assert (tmp_path / "planning.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_modes_quick(tmp_path):
    _run_quick("bench_modes.py", tmp_path)
    data = json.loads((tmp_path / "modes.json").read_text())
    assert [row["scenario"] for row in data["scenarios"]] == ["pivot_walk"]
    assert data["scenarios"][0]["runs"][0]["modes"]["pivot"] >= 1
    assert data["push_only_pivot_walk"].startswith("Expected some way to move the object")
    assert (tmp_path / "pivot_walk_plan.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_section6(tmp_path):
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "section6.py"), "--out", str(tmp_path)],
                          capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads((tmp_path / "section6.json").read_text())
    assert [round(r["z"], 4) for r in data["examples"]] == [1.3208, 0.0, 0.2642, 1.2474, 1.1354, 0.7472]
    assert all(r["abs_diff"] <= 1e-7 for r in data["examples"])
    assert data["sweep"]["one_point_feasible_deg"] == [0.0] and data["sweep"]["one_point_straight"] == 0.0
    assert data["sweep"]["two_point_positive_deg"] == data["sweep"]["two_point_feasible_deg"]
    assert len(data["sweep"]["two_point_feasible_deg"]) == 11
    assert (tmp_path / "one_vs_two_point_push.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_batch_quick(tmp_path):
    _run_quick("bench_batch.py", tmp_path)
    data = json.loads((tmp_path / "batch.json").read_text())
    assert [(r["sweep"], r["points"], r["identical"]) for r in data["sweeps"]] == [("friction", 30, True)]
    assert (tmp_path / "friction.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_ompl_quick(tmp_path):
    _run_quick("bench_ompl.py", tmp_path)
    summary = (tmp_path / "summary.txt").read_text()
    assert "paper_push  RRTstar     2/2" in summary and "paper_push  RRTConnect  2/2" in summary
    assert sorted(p.name for p in tmp_path.iterdir()) == ["benchmark.db", "paper_push.log", "paper_push_min_z.png",
                                                          "summary.txt"]


def test_bench_plans_quick(tmp_path):
    _run_quick("bench_plans.py", tmp_path)
    data = json.loads((tmp_path / "plans_quick.json").read_text())
    rows = {(r["scenario"], r["strategy"]): r for r in data["rows"]}
    assert set(rows) == {(s, k) for s in ("paper_push", "push_around_wall") for k in ("bottleneck", "lexicographic", "length")}
    assert rows["paper_push", "length"]["length_ratio"] == 1.0  # the reference: the straight 10 m push
    assert rows["paper_push", "bottleneck"]["median"]["min_z"] > rows["paper_push", "length"]["median"]["min_z"]


def test_bench_live_model_quick(tmp_path):
    _run_quick("bench_live_model.py", tmp_path)
    data = json.loads((tmp_path / "live_model_quick.json").read_text())
    wall, ramp = data["push_along_wall"], data["push_up_ramp"]
    assert wall["states_per_s"] > 0 and ramp["motion_checks_per_s_live"] > 0
    (only,) = wall["plans"]
    assert only["solved"] and abs(only["min_z"] - 1.3221669585) < 1e-8  # along the wall, live
    assert len(ramp["plans"]) == 1  # 2 s: too short to count on a plan around the ramps (10 s in the benchmark)


def test_bench_viewer_quick(tmp_path, chromium):
    _run_quick("bench_viewer.py", tmp_path)
    data = json.loads((tmp_path / "viewer_quick.json").read_text())
    big = data["5 pivot segments, two fingers"]
    assert big["segments"] == 5 and big["poses"] == 5 * data["pivot_walk"]["poses"] and big["html_mb"] > 0


def test_bench_radius_quick(tmp_path):
    _run_quick("bench_radius.py", tmp_path)
    data = json.loads((tmp_path / "radius_quick.json").read_text())
    assert len(data["section6"]) == 6
    for row in data["section6"]:
        assert all(row[f"tol{t}"]["certified"] for t in ("0.001", "1e-06", "1e-09"))
    two = next(r for r in data["section6"] if r["example"] == "two_point_push")
    assert abs(two["tol1e-09"]["lo"] - 0.3840922828) < 1e-9
    assert {(r["scenario"], r["objective"]) for r in data["plans"]} == {("paper_push", "z"), ("paper_push", "radius")}
    assert all(r["solved"] for r in data["plans"])
    assert (tmp_path / "radius_vs_n_quick.png").stat().st_size > 10_000


def test_bench_physics_quick(tmp_path):
    pytest.importorskip("mujoco", reason="MuJoCo (pip install mujoco) is missing: make test installs it")
    _run_quick("bench_physics.py", tmp_path)
    data = json.loads((tmp_path / "physics_quick.json").read_text())
    groups = {row["group"] for row in data["cases"]}
    assert groups == {"stationary", "ramp", "push", "patch"}
    for row in data["cases"]:
        stays, moves = row["simulated"]
        assert stays <= moves
        if row["group"] != "patch" and row["predicted"]["union"] > 0:  # union agrees off the ice (to 8 bisections)
            assert 0.93 <= row["ratio"]["union"] <= 1.01
        if row["predicted"]["rigid"] > 0:
            assert 0.93 <= row["ratio"]["rigid"] <= 1.01
    assert (tmp_path / "physics_quick.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_bench_rules_plans_quick(tmp_path):
    _run_quick("bench_rules_plans.py", tmp_path)
    data = json.loads((tmp_path / "rules_plans_quick.json").read_text())
    assert [(r["scenario"], r["rule"]) for r in data["rows"]] == [
        ("flip_then_push", "admissible"), ("flip_then_push", "union"),
        ("icy_patch", "admissible"), ("icy_patch", "union")]
    assert all(len(r["runs"]) == 1 and r["tables_s"] >= 0 for r in data["rows"])  # solved or not: timed planning


def test_bench_query_quick(tmp_path):
    """This tree only (no baseline worktree in a test): every figure is there and positive."""
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_query.py"), "--quick", "--baseline", "none",
                           "--out", str(tmp_path)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    data = json.loads((tmp_path / "query.json").read_text())
    figures = {row["figure"]: row["now"] for row in data["figures"]}
    for key in ("table4_warm_evaluate_us", "table4_batch_evaluate_us", "scene_contacts_us", "live_states_per_s",
                "motion_checks_per_s", "rigid64_cold_ms", "eq16_union_equilibrium_cold_us",
                "eq16_union_evaluate_feasible_warm_us"):
        assert figures[key] > 0, key
    assert all(row["baseline"] is None for row in data["figures"])


def test_bench_peers_quick_or_skipped(tmp_path):
    """The peer is optional: without it one line says why; with it, the rigid answers agree with
    hpp's on every query off the boundary when both use hpp's cones."""
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "bench_peers.py"), "--quick", "--out",
                           str(tmp_path)], capture_output=True, text=True, cwd=ROOT, timeout=600)
    assert done.returncode == 0, done.stderr[-2000:]
    if "bench_peers: skipped:" in done.stdout:
        assert not (tmp_path / "peers.json").exists()
        return
    data = json.loads((tmp_path / "peers.json").read_text())
    for row in data["agreement"]:
        assert row["evaluate_equals_equilibrium"] == row["evaluate_checked"], row["case"]
        if row["case"] != "a_edge":  # the COM exactly on the footprint's edge: a tie either may call
            assert row["rigid_matched_agree"] == row["queries"], row["case"]


def test_bench_execution_quick(tmp_path):
    """The experiment's quick mode: paper_push's two plans at D = 0 and two sizes, 4 trials each, and
    its figure. The straight length-only plan executes; the max-min-z plan's turns do not (see
    docs/benchmarks.md, "Plans executed in a simulator")."""
    pytest.importorskip("mujoco")
    _run_quick("bench_execution.py", tmp_path)
    data = json.loads((tmp_path / "execution_quick.json").read_text())
    rows = {r["strategy"]: r for r in data["rows"]}
    assert rows["length"]["turning_rad"] == 0.0 and rows["bottleneck"]["min_z"] > rows["length"]["min_z"]
    assert all(p["success_rate"] == 1.0 for p in rows["length"]["points"])
    assert rows["bottleneck"]["points"][0]["success_rate"] == 0.0
    png = (tmp_path / "execution_quick.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000


def test_bench_push_arcs_quick(tmp_path):
    """The arc study's quick mode: a 0.23 m arc and a straight push of push_around_wall's box with its
    wider pusher. Under a pressure linear over the bottom face the straight push needs no pusher
    friction (the table's friction is along the push, its tipping moment taken by the pressure's
    tilt) and the arc about a tenth; both have z > 0. PyBullet executes both quasi-statically
    (within 2 mm and 0.005 rad, no vertical motion, the pushers always loaded); MuJoCo's box rattles
    (docs/benchmarks.md, "Plans executed in a simulator")."""
    pytest.importorskip("mujoco")
    pytest.importorskip("pybullet")
    from planner.simulation.trial import FAILURES

    _run_quick("bench_push_arcs.py", tmp_path)
    rows = json.loads((tmp_path / "push_arcs_quick.json").read_text())["rows"]
    arc, straight = rows
    assert straight["radius_m"] is None and straight["elastic_least_pusher_friction"] <= 1e-6
    assert arc["radius_m"] == pytest.approx(0.225, abs=1e-9)
    assert 0.09 <= arc["elastic_least_pusher_friction"] <= 0.12 < arc["pusher_friction"]
    assert arc["planner_z"] > 0 and straight["planner_z"] > 0
    for row in rows:
        bullet = row["bullet"]
        assert bullet["outcome"] == "success"
        assert bullet["largest_position_error_m"] < 0.002 and bullet["largest_yaw_error_rad"] < 0.005
        assert bullet["rms_vertical_speed_m_s"] < 1e-3 and bullet["no_pusher_load_share"] < 0.01
        assert row["mujoco"]["outcome"] == "success" or row["mujoco"]["outcome"] in FAILURES
    assert straight["mujoco"]["outcome"] == "success"
