"""Sweeps: the grid, each axis kind, the shipped sweeps' physics, tables, the CLI, bad input."""

import copy
import csv
import math

import numpy as np
import pinocchio as pin
import pytest

import stability
from conftest import ROOT
from planner.cli import main
from robots.scene_file import load_scene
from robots.sweep import Axis, load_sweep, run_sweep
from stability.documents import read_document

SWEEPS = ROOT / "examples" / "sweeps"
SCENE = ROOT / "examples" / "scenes" / "paper_two_point_push.toml"


@pytest.fixture(scope="module")
def one_vs_two():
    sweep = load_sweep(SWEEPS / "one_vs_two_point_push.toml")
    return sweep, run_sweep(sweep, workers=1)


def test_one_point_push_unstable_two_point_stable(one_vs_two):
    """Section 6: pushed straight, one point gives z = 0 and two points z = 0.2642 (the scene's own
    value); off-straight the one-point push is not even possible, the two-point one is, for a while."""
    sweep, table = one_vs_two
    names = list(sweep.axes[0].values)
    one, two = names.index("one_point"), names.index("two_point")
    straight = sweep.axes[1].labels.index(0.0)
    assert table.feasible[one, straight] and table.z[one, straight] == pytest.approx(0.0, abs=1e-9)
    assert not table.feasible[one, np.arange(table.z.shape[1]) != straight].any()
    assert table.z[two, straight] == pytest.approx(0.2642, abs=5e-5)
    assert np.nanargmax(table.z[two]) == straight
    feasible = np.flatnonzero(table.feasible[two])
    assert feasible.size >= 9 and (table.z[two, feasible] > 0).all()
    # The push is mirror-symmetric about the x axis: z(-d) = z(d).
    np.testing.assert_allclose(table.z[two], table.z[two][::-1], atol=1e-9, equal_nan=True)
    assert not table.errors


def test_every_point_matches_its_scene_evaluated_directly_by_brute_force(one_vs_two):
    sweep, table = one_vs_two
    rng = np.random.default_rng(3)
    points = sweep.points()
    for k in rng.choice(len(points), size=6, replace=False):
        p = points[k]
        r = stability.evaluate(load_scene(sweep.document(p)).problem(), method="brute_force")
        assert r.feasible == table.feasible[p]
        if r.feasible:
            assert table.z[p] == pytest.approx(r.z, abs=1e-7)


def test_tilt_sweep_tips_below_the_tipping_angle():
    """A 0.1 x 0.3 box leaning back on an edge falls forward below atan(0.05 / 0.15) = 18.43 deg
    whatever the stop does, and leans on the stop above it."""
    sweep = load_sweep(SWEEPS / "tilt_finger_height.toml")
    sweep.axes[0] = Axis("tilt_deg", "tilt", sweep.axes[0].target, tuple(np.radians([16.0, 18.0, 19.0, 24.0])),
                         degrees=True)
    sweep.axes[1] = Axis("stop_height_m", "shift", "fingers.0.contact", (-0.02, 0.05, 0.12), np.array([0.0, 0, 1]))
    table = run_sweep(sweep, workers=1)
    assert not table.errors
    assert not table.feasible[:2].any()
    assert table.feasible[2:].all() and (table.z[2:] > 0).all()
    assert (table.z[3] > table.z[2]).all()  # leaning further is more stable here


def test_axis_kinds_edit_the_scene_as_documented():
    base = read_document(SCENE)
    sweep = load_sweep({"scene": base, "axes": [
        {"name": "mu", "set": "fingers.*.friction", "values": [0.5]},
        {"name": "offset", "shift": "fingers.*.contact", "along": [0, 1, 0], "values": [0.25]},
        {"name": "turn", "rotate": "motion.twist", "about": [0, 0, 2], "units": "deg", "values": [90]},
        {"name": "pusher", "cases": {"one": {"fingers": [{"contact": [1, 0, 0], "friction": 0.1}],
                                             "environment": {"table": {"friction": 0.3}}}}},
    ]})
    doc = sweep.document((0, 0, 0, 0))
    assert [f["friction"] for f in doc["fingers"]] == [0.1]  # the case came last and replaced the list
    assert doc["environment"]["table"] == {"height": 0.0, "friction": 0.3}  # tables merge
    np.testing.assert_allclose(doc["motion"]["twist"], [0, -1, 0, 0, 0, 0], atol=1e-12)
    shifted = load_sweep({"scene": base, "axes": [
        {"name": "offset", "shift": "fingers.*.contact", "along": [0, 1, 0], "values": [0.25]},
        {"name": "mu", "set": "fingers.*.friction", "values": [0.5]}]}).document((0, 0))
    assert [f["contact"] for f in shifted["fingers"]] == [[1, 0.75, 0], [1, -0.25, 0]]
    assert [f["friction"] for f in shifted["fingers"]] == [0.5, 0.5]
    assert base == read_document(SCENE)  # the base is never edited
    assert sweep.label((0, 0, 0, 0)) == {"mu": 0.5, "offset": 0.25, "turn": 90.0, "pusher": "one"}


@pytest.mark.parametrize("seed", range(3))
def test_tilt_keeps_the_edge_in_place_and_turns_by_the_angle(seed):
    rng = np.random.default_rng(seed)
    base = read_document(SCENE)
    base["pose"] = {"position": rng.uniform(-1, 1, 3).tolist(), "rpy": rng.uniform(-1, 1, 3).tolist()}
    a, b = rng.uniform(-1, 1, (2, 3))
    angle = float(rng.uniform(-1, 1))
    sweep = load_sweep({"scene": base, "axes": [{"name": "t", "tilt": [a.tolist(), b.tolist()], "values": [angle]}]})
    before = pin.SE3(pin.rpy.rpyToMatrix(np.array(base["pose"]["rpy"])), np.array(base["pose"]["position"]))
    pose = sweep.document((0,))["pose"]
    q = pose["quaternion"]
    after = pin.SE3(pin.Quaternion(q[3], q[0], q[1], q[2]).matrix(), np.array(pose["position"]))
    for p in (a, b):  # points of the line stay where they were in the world
        np.testing.assert_allclose(after.act(p), before.act(p), atol=1e-12)
    relative = before.inverse() * after
    assert np.linalg.norm(pin.log3(relative.rotation)) == pytest.approx(abs(angle), abs=1e-12)
    np.testing.assert_allclose(relative.rotation @ (b - a), b - a, atol=1e-12)  # about that line


def test_tables_round_trip(one_vs_two, tmp_path):
    pa = pytest.importorskip("pyarrow.parquet")
    _, table = one_vs_two
    table.write(tmp_path / "t.csv")
    table.write(tmp_path / "t.parquet")
    rows = table.rows()
    with (tmp_path / "t.csv").open() as f:
        read = list(csv.DictReader(f))
    assert len(read) == len(rows) == table.z.size
    for r, w in zip(rows, read):
        assert w["pusher"] == r["pusher"] and float(w["direction_deg"]) == r["direction_deg"]
        assert (math.isnan(float(w["z"])) and math.isnan(r["z"])) or float(w["z"]) == r["z"]  # repr: exact
    parquet = pa.read_table(tmp_path / "t.parquet").to_pylist()
    assert [p["feasible"] for p in parquet] == [r["feasible"] for r in rows]
    assert all((math.isnan(p["z"]) and math.isnan(r["z"])) or p["z"] == r["z"] for p, r in zip(parquet, rows))
    assert sorted(x.name for x in tmp_path.iterdir()) == ["t.csv", "t.parquet"]  # no temporaries left


def test_local_processes_give_identical_numbers(one_vs_two):
    sweep, table = one_vs_two
    other = run_sweep(sweep, workers=2)
    assert other.ran_on == "2 processes" and table.ran_on == "this process"
    np.testing.assert_array_equal(other.z, table.z)
    np.testing.assert_array_equal(other.feasible, table.feasible)


def test_failed_points_are_reported_with_their_input(tmp_path, capsys):
    """An offset that puts a pusher point on the face's edge fails there; the rest is evaluated."""
    data = {"scene": str(SCENE), "axes": [
        {"name": "offset_m", "shift": "fingers.*.contact", "along": [0, 1, 0], "values": [0.0, 0.5]}]}
    path = tmp_path / "edge.toml"
    path.write_text(f'scene = "{SCENE}"\n[[axes]]\nname = "offset_m"\nshift = "fingers.*.contact"\n'
                    'along = [0, 1, 0]\nvalues = [0.0, 0.5]\n')
    table = run_sweep(load_sweep(copy.deepcopy(data), name=str(path)), workers=1)
    assert list(table.errors) == [(1,)] and "fingers[0].contact" in table.errors[(1,)]
    assert table.z[0] == pytest.approx(0.2642, abs=5e-5)
    out = tmp_path / "edge.csv"
    assert main(["sweep", str(path), "-o", str(out), "--workers", "1"]) == 1
    _, err = capsys.readouterr()
    assert "offset_m=0.5" in err and "fingers[0].contact" in err
    rows = list(csv.DictReader(out.open()))
    assert rows[0]["error"] == "" and rows[1]["z"] == "" and "on an edge or a vertex" in rows[1]["error"]


def test_cli_writes_table_and_heatmap(tmp_path, capsys):
    table, picture = tmp_path / "push.csv", tmp_path / "push.png"
    assert main(["sweep", str(SWEEPS / "one_vs_two_point_push.toml"), "-o", str(table), "--plot", str(picture),
                 "--workers", "1"]) == 0
    out, _ = capsys.readouterr()
    # 42 points: the rest after the first chunk is too little work for processes to pay.
    assert "42 points (2 x 21) in " in out and " s (this process), 12 feasible" in out
    assert "max z = 0.2642 at pusher=two_point, direction_deg=0.0" in out
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and picture.stat().st_size > 20_000
    assert len(list(csv.DictReader(table.open()))) == 42


@pytest.mark.parametrize("name", ["tilt_finger_height", "push_offset_direction", "friction"])
def test_shipped_sweeps_load(name):
    sweep = load_sweep(SWEEPS / f"{name}.toml")
    assert len(sweep.points()) == math.prod(sweep.shape) > 20


BAD = [
    ({"axes": [{"name": "a", "set": "x", "values": [1]}]}, "scene: Missing required table"),
    ({"axes": []}, "axes: Expected a non-empty list"),
    ({"axes": [{"name": "a", "values": [1]}]}, "axes[0].set: Expected exactly one of set, shift, rotate, tilt, cases"),
    ({"axes": [{"name": "a", "set": "x", "shift": "y", "values": [1]}]}, "axes[0].shift: Expected exactly one"),
    ({"axes": [{"name": "a", "set": "fingers.*.frictio", "values": [1]}]},
     "axes[0].set.fingers.0.frictio: Expected a field 'frictio' in fingers.0"),
    ({"axes": [{"name": "a", "set": "fingers.7.friction", "values": [1]}]},
     "axes[0].set.fingers.7: Expected '*' or an index below 2"),
    ({"axes": [{"name": "a", "shift": "fingers.*.friction", "along": [0, 1, 0], "values": [1]}]},
     "axes[0].shift.fingers.0.friction: Expected a vector"),
    ({"axes": [{"name": "a", "shift": "fingers.*.contact", "values": [1]}]}, "axes[0].along: Missing required field"),
    ({"axes": [{"name": "a", "rotate": "motion.twist", "about": [0, 0, 0], "values": [1]}]},
     "axes[0].about: Expected a nonzero direction"),
    ({"axes": [{"name": "a", "set": "mass", "values": []}]}, "axes[0].values: Expected a non-empty list"),
    ({"axes": [{"name": "a", "set": "environment.table.friction", "values": {"start": 0, "stop": 1, "num": 0}}]},
     "axes[0].values.num: Expected an integer >= 1"),
    ({"axes": [{"name": "a", "set": "environment.table.friction", "values": [0.1, float("nan")]}]},
     "axes[0].values[1]: Expected a finite number"),
    ({"axes": [{"name": "a", "set": "environment.table.friction", "units": "deg", "values": [1]}]},
     "axes[0].units: Expected units only on an angle axis"),
    ({"axes": [{"name": "z", "set": "environment.table.friction", "values": [1]}]},
     "axes[0].name: Expected a distinct"),
    ({"axes": [{"name": "t", "tilt": [[0, 0, 0], [0, 0, 0]], "values": [1]}]}, "axes[0].tilt: Expected two distinct"),
    ({"axes": [{"name": "t", "tilt": [0, 0, 0], "values": [1]}]}, "axes[0].tilt: Expected two points"),
    ({"axes": [{"name": "c", "cases": {}}]}, "axes[0].cases: Expected at least one case"),
    ({"axes": [{"name": "a", "set": "environment.table.friction", "values": [1]}], "method": "fastest"},
     "method: Expected one of brute_force, fast"),
    ({"axes": [{"name": "a", "set": "environment.table.friction", "values": [1]}, 3]},
     "sweep.toml: axes[1]: Expected a table, got int"),
    ({"axes": [{"name": "c", "cases": {"x": {"fingers": "oops"}}}]},
     "axes[0]: fingers: Expected a list of tables ([[fingers]]), got str (at c=x)"),
    ({"axes": [{"name": f"a{k}", "set": "environment.table.friction", "values": {"start": 0, "stop": 1, "num": 1001}}
               for k in range(2)]}, "axes: Expected at most 1,000,000 grid points, got 1,002,001"),
]


@pytest.mark.parametrize(("change", "message"), BAD)
def test_bad_sweep_files_name_the_field(change, message, tmp_path):
    data = {"scene": read_document(SCENE), **change}
    if message.startswith("scene: Missing"):
        data.pop("scene")
    with pytest.raises(stability.GrasplessError) as info:
        load_sweep(data, name="sweep.toml")
    assert str(info.value).startswith("sweep.toml: ") and message in str(info.value)


def test_an_axis_that_breaks_a_later_one_names_both(tmp_path):
    """A case that drops the contacts a later shift axis moves: refused with the axis, the point and the file."""
    data = {"scene": str(SCENE), "axes": [
        {"name": "pusher", "cases": {"keep": {}, "none": {"fingers": []}}},
        {"name": "offset", "shift": "fingers.0.contact", "along": [0, 1, 0], "values": [0.1]}]}
    sweep = load_sweep(data, name=str(tmp_path / "s.toml"))
    with pytest.raises(stability.GrasplessError) as info:
        run_sweep(sweep, workers=1)
    assert str(info.value) == (f"{tmp_path / 's.toml'}: axes[1]: fingers.0: Expected '*' or an index below 0 into "
                               "fingers, got '0' (at pusher=none, offset=0.1)")


def test_a_case_may_bring_the_fields_a_later_axis_moves():
    base = read_document(SCENE)
    del base["fingers"]
    sweep = load_sweep({"scene": base, "axes": [
        {"name": "pusher", "cases": {"two": {"fingers": [{"contact": [1, 0.5, 0], "friction": 0.2},
                                                         {"contact": [1, -0.5, 0], "friction": 0.2}]}}},
        {"name": "offset", "shift": "fingers.*.contact", "along": [0, 1, 0], "values": [0.0, 0.2]}]})
    table = run_sweep(sweep, workers=1)
    assert table.z[0, 0] == pytest.approx(0.2642, abs=5e-5) and not table.errors


def test_cli_parquet_and_one_axis_picture(tmp_path, capsys):
    pq = pytest.importorskip("pyarrow.parquet")
    path = tmp_path / "offset.toml"
    path.write_text(f'scene = "{SCENE}"\n[[axes]]\nname = "offset_m"\nshift = "fingers.*.contact"\n'
                    'along = [0, 1, 0]\nvalues = { start = -0.6, stop = 0.6, num = 13 }\n')
    out, picture = tmp_path / "t.parquet", tmp_path / "t.png"
    assert main(["sweep", str(path), "-o", str(out), "--plot", str(picture)]) == 1  # ±0.5, ±0.6: off the face
    rows = pq.read_table(out).to_pylist()
    assert [r["offset_m"] for r in rows] == pytest.approx(np.linspace(-0.6, 0.6, 13).tolist())
    assert [bool(r["error"]) for r in rows] == [True, True] + [False] * 9 + [True, True]
    assert max(r["z"] for r in rows if not r["error"]) == pytest.approx(0.2642, abs=5e-5)
    assert picture.read_bytes()[:4] == b"\x89PNG"
    assert "max z = 0.2642 at offset_m=-0.3 and 6 more points within 1e-9" in capsys.readouterr().out


def test_bad_scene_and_cli_input_exit_2_with_one_line(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text('scene = "missing.toml"\n[[axes]]\nname = "a"\nset = "mass"\nvalues = [1]\n')
    assert main(["sweep", str(bad)]) == 2
    err = capsys.readouterr()[1].strip()
    assert len(err.splitlines()) == 1 and "missing.toml: cannot read the file" in err
    negative = tmp_path / "negative.toml"
    negative.write_text(f'scene = "{SCENE}"\n[[axes]]\nname = "mu"\nset = "environment.table.friction"\n'
                        'values = [0.2, -0.1]\n')
    assert main(["sweep", str(negative), "-o", str(tmp_path / "t.csv")]) == 2  # a mistake of the sweep file
    assert capsys.readouterr()[1].strip() == (f"graspless: error: {negative}: axes[0]: environment.table.friction: "
                                              "Expected a number >= 0, got -0.1 (at mu=-0.1)")
    for args, text in [(["-o", str(tmp_path / "t.xlsx")], "Expected a table file ending in .csv, .parquet"),
                       (["--plot", str(tmp_path / "p.jpg")], "Expected a picture file ending in .png"),
                       (["--workers", "-1"], "--workers: Expected 0 (one per CPU) or more")]:
        assert main(["sweep", str(SWEEPS / "friction.toml"), *args]) == 2
        err = capsys.readouterr()[1].strip()
        assert len(err.splitlines()) == 1 and text in err
    assert sorted(x.name for x in tmp_path.iterdir()) == ["bad.toml", "negative.toml"]
