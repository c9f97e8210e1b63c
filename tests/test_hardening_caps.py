"""Issue 7, work before planning: friction patches (how many, their corners, how many corners they
cut one support into), pusher placements, many-facet objects, and ``--time`` covering the reading
and the z tables. Each cap: exit 2, one line naming the file and the field, nothing written; the
largest accepted inputs are bounded by counts of the work they cause, not by a clock."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from conftest import ROOT
from hypothesis import given, settings
from hypothesis import strategies as st

import robots.environment
from planner.cli import main
from planner.cli.plan import MIN_SEARCH_SHARE, POST_S, POST_SHARE, process_started, search_time
from planner.models.build import push_model
from planner.plugin.model import RunContext
from planner.scenarios.push import MAX_PLACEMENTS, load_scenario
from robots import load_scene, terrain
from robots.environment import MAX_PATCHES, Table
from robots.terrain import MAX_PATCH_CORNERS, MAX_SUPPORT_CORNERS, FrictionPatch, TooManyCorners, split_by_patches
from stability import GrasplessError
from stability.documents import read_document

ICY = ROOT / "examples" / "scenarios" / "icy_patch.toml"
ICY_SCENE = ROOT / "examples" / "scenes" / "box_across_an_icy_patch.toml"
ICE = '''[[environment.table.patches]]
name = "ice"
polygon = [[0.5, -0.45], [1.1, -0.45], [1.1, 0.45], [0.5, 0.45]]   # [m] x, y on the table, convex
friction = 0.05
'''


def _patches_text(polygons, mu=(0.05, 0.3)) -> str:
    return "".join(f'[[environment.table.patches]]\nname = "p{i}"\npolygon = {[list(map(float, p)) for p in poly]}\n'
                   f"friction = {mu[i % len(mu)]}\n\n" for i, poly in enumerate(polygons))


def _with_patches(tmp_path, polygons, source=ICY, name="patches.toml"):
    """``source`` with its one patch replaced by ``polygons``."""
    text = source.read_text()
    assert ICE in text
    path = tmp_path / name
    path.write_text(text.replace(ICE, _patches_text(polygons)))
    return path


def _checkerboard(n: int, x=(-0.3, 1.9), y=(-1.0, 1.0)) -> list[list[list[float]]]:
    xs, ys = np.linspace(*x, n + 1), np.linspace(*y, n + 1)
    return [[[xs[i], ys[j]], [xs[i + 1], ys[j]], [xs[i + 1], ys[j + 1]], [xs[i], ys[j + 1]]]
            for i in range(n) for j in range(n)]


def _disc(cx: float, cy: float, r: float, corners: int) -> list[list[float]]:
    return [[cx + r * math.cos(2 * math.pi * k / corners), cy + r * math.sin(2 * math.pi * k / corners)]
            for k in range(corners)]


def _refused(capsys, argv, path, field, words, written=()):
    """``main(argv)`` exits 2 with one line ``graspless: error: PATH: FIELD: ...words...`` and writes nothing."""
    assert main([str(a) for a in argv]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    assert err.startswith(f"graspless: error: {path}: {field}: "), err
    assert words in err, err
    assert not any(p.exists() for p in written)


# --- the caps, at the file boundary --------------------------------------------------------------------


def test_a_checkerboard_of_400_patches_is_refused(tmp_path, capsys):
    path = _with_patches(tmp_path, _checkerboard(20))
    out = tmp_path / "plan.json"
    _refused(capsys, ["plan", path, "--time", "1", "-o", out], path, "environment.table.patches",
             f"Expected at most {MAX_PATCHES} friction patches, got 400", [out])


def test_a_patch_of_10000_corners_is_refused(tmp_path, capsys):
    path = _with_patches(tmp_path, [_disc(0.8, 0.0, 0.3, 10_000)])
    out = tmp_path / "plan.json"
    _refused(capsys, ["plan", path, "--time", "1", "-o", out], path, "environment.table.patches[0].polygon",
             f"Expected at most {MAX_PATCH_CORNERS} corners, got 10000", [out])


def test_a_scene_file_has_the_same_caps(tmp_path, capsys):
    many = _with_patches(tmp_path, _checkerboard(11, (0.0, 1.1), (-0.5, 0.5)), ICY_SCENE, "many.toml")
    _refused(capsys, ["z", many], many, "environment.table.patches", f"at most {MAX_PATCHES} friction patches, got 121")
    round_ = _with_patches(tmp_path, [_disc(0.8, 0.0, 0.3, MAX_PATCH_CORNERS + 1)], ICY_SCENE, "round.toml")
    _refused(capsys, ["z", round_], round_, "environment.table.patches[0].polygon",
             f"at most {MAX_PATCH_CORNERS} corners, got {MAX_PATCH_CORNERS + 1}")


def test_the_constructors_have_the_caps():
    squares = [FrictionPatch(f"p{i}", square, 0.1) for i, square in enumerate(_checkerboard(11))]
    with pytest.raises(GrasplessError, match=f"at most {MAX_PATCHES} friction patches, got 121") as info:
        Table(0.4, 0.0, tuple(squares))
    assert info.value.field == "patches"
    Table(0.4, 0.0, tuple(squares[:MAX_PATCHES]))
    with pytest.raises(GrasplessError, match=f"at most {MAX_PATCH_CORNERS} corners") as info:
        FrictionPatch("disc", _disc(0.0, 0.0, 1.0, MAX_PATCH_CORNERS + 1), 0.1)
    assert info.value.field == "polygon"
    FrictionPatch("disc", _disc(0.0, 0.0, 1.0, MAX_PATCH_CORNERS), 0.1)


def test_too_many_placements_are_refused(tmp_path, capsys):
    text = ICY.read_text()
    old = 'placements = [{ face = "-x", offset = 0.0, spacing = 0.1 }]'
    assert old in text
    listed = tmp_path / "listed.toml"
    many = ", ".join(f'{{ face = "-x", offset = {0.001 * k:g}, spacing = 0.1 }}' for k in range(MAX_PLACEMENTS + 1))
    listed.write_text(text.replace(old, f"placements = [{many}]"))
    out = tmp_path / "plan.json"
    _refused(capsys, ["plan", listed, "-o", out], listed, "pusher.placements",
             f"Expected at most {MAX_PLACEMENTS} pusher placements, got {MAX_PLACEMENTS + 1}", [out])
    # "auto" on a 12-sided prism: two spacings on each side face
    prism = [[0.1 * math.cos(2 * math.pi * k / 12), 0.1 * math.sin(2 * math.pi * k / 12), z]
             for k in range(12) for z in (-0.05, 0.05)]
    auto = tmp_path / "auto.toml"
    auto.write_text(text.replace(old, 'placements = "auto"').replace(
        'shape = "box"\nsize = [0.2, 0.2, 0.1]        # [m]', f'shape = "convex"\nvertices = {prism}'))
    _refused(capsys, ["plan", auto, "-o", out], auto, "pusher.placements",
             'got 24 from "auto" on 12 side faces', [out])


def test_a_support_cut_into_too_many_corners_has_no_z(tmp_path, capsys):
    """Four 32-gons under the 20 cm box: a start there has no stable rest (one line, exit 2); the
    scene says why, and the live model gives such a pose z = -inf."""
    discs = [_disc(x, y, 0.07, 32) for x in (0.7, 0.9) for y in (-0.09, 0.09)]
    path = _with_patches(tmp_path, discs)
    data = read_document(path)
    model = push_model(load_scenario(data, name=str(path)))  # start and goal clear of the discs
    assert model.pose_z(0.8, 0.0, 0.0, 0, "S") == -math.inf
    scene = model.scenario.scene
    rest = scene.rest(0.8, 0.0, 0.0)
    assert rest.pose is not None and not rest.stable and f"at most {MAX_SUPPORT_CORNERS} corners" in rest.reason
    with pytest.raises(TooManyCorners) as info:
        scene.contacts(rest.pose)
    assert info.value.field == "pose"
    text = path.read_text()
    assert "[start]\nx = 0.0\n" in text
    path.write_text(text.replace("[start]\nx = 0.0\n", "[start]\nx = 0.8\n"))
    out = tmp_path / "plan.json"
    _refused(capsys, ["plan", path, "--time", "1", "-o", out], path, "start",
             f"no stable rest: z cannot be measured there: Expected a support the friction patches cut into pieces of "
             f"at most {MAX_SUPPORT_CORNERS} corners in all, got ", [out])


# --- the largest accepted inputs: bounded work ------------------------------------------------------------


def _counting(monkeypatch, module, name):
    calls = [0]
    real = getattr(module, name)

    def counted(*args, **kwargs):
        calls[0] += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(module, name, counted)
    return calls


def test_a_checkerboard_at_the_cap_cuts_a_support_only_by_the_patches_under_it(tmp_path, monkeypatch):
    """100 patches across the bounds: a box on a corner where four meet is cut into four pieces (no
    slivers along the shared edges: they multiplied into thousands of supports), by a few dozen cuts."""
    path = _with_patches(tmp_path, _checkerboard(10))
    sc = load_scenario(path)
    assert len(sc.environment.table.patches) == MAX_PATCHES
    clips = _counting(monkeypatch, terrain, "_clip")
    corner = (-0.3 + 2.2 * 3 / 10, -1.0 + 2.0 * 4 / 10)  # four cells meet here
    rest = sc.scene.rest_pose(*corner, 0.3)
    assert 0 < clips[0] <= 64
    assert len(rest.supports) == 4 and len({s.body for s in rest.supports}) == 4
    area = sum(_area(s.points_in_object[:, :2]) for s in rest.supports)
    assert area == pytest.approx(0.2 * 0.2, rel=1e-12)


def test_patches_at_both_caps_whose_boxes_all_overlap_are_checked_pairwise(monkeypatch):
    """100 thin 32-gons side by side along a diagonal: every pair of bounding boxes overlaps, and
    every pair is tested (4,950 tests: a quarter of a second here)."""
    patches = []
    for i in range(MAX_PATCHES):
        off = (i - MAX_PATCHES / 2) * 0.004
        c = np.array([0.8 + off / math.sqrt(2), -off / math.sqrt(2)])
        ellipse = [(0.9 * math.cos(a), 0.0015 * math.sin(a)) for a in np.linspace(0, 2 * math.pi, 33)[:-1]]
        patches.append(FrictionPatch(f"p{i}", [c + np.array([u - v, u + v]) / math.sqrt(2) for u, v in ellipse], 0.1))
    tests = _counting(monkeypatch, robots.environment, "polygons_overlap")
    Table(0.4, 0.0, tuple(patches))
    assert tests[0] == MAX_PATCHES * (MAX_PATCHES - 1) // 2


def test_a_box_touching_a_patch_edge_gets_no_sliver_of_it():
    """A face that touches a patch's edge (the box beside the ice, or on it up to its edge) had a
    two-point "piece" of the other side along that edge: z of the straight push off the ice was
    1.2646 instead of 1.1672, on the ice 0.3305 instead of 0.1653."""
    model = push_model(load_scenario(ICY))
    for x, body, z in ((0.4, "table", 1.1672035498281825), (1.0, "table:ice", 0.16527086981103678)):
        rest = model.rest(x, 0.0, 0.0)
        assert [s.body for s in rest.supports] == [body]
        assert model.pose_z(x, 0.0, 0.0, 0, "S") == pytest.approx(z, rel=1e-12)


def test_the_z_table_of_the_most_placements_is_bounded(tmp_path, monkeypatch):
    """16 placements: at most 14 problems each (at rest, straight, both turns at up to six radii)."""
    text = ICY.read_text()
    many = ", ".join(f'{{ face = "{f}", offset = {o:g}, spacing = 0.1 }}'
                     for f in ("-x", "+x", "-y", "+y") for o in (-0.04, -0.01, 0.01, 0.04))
    path = tmp_path / "placements.toml"
    path.write_text(text.replace('placements = [{ face = "-x", offset = 0.0, spacing = 0.1 }]',
                                 f"placements = [{many}]"))
    sc = load_scenario(path)
    assert len(sc.placements) == MAX_PLACEMENTS
    from planner.models import push

    problems = _counting(monkeypatch, push, "measure_margin")
    push_model(sc)
    assert problems[0] <= 1 + 14 * MAX_PLACEMENTS


def test_a_many_facet_object_builds_only_the_faces_it_touches():
    """A 2,000-point sphere on the icy scene: the support polygon of a facet is built when that facet
    touches (it was built for all 3,996 facets with the scene's first contacts)."""
    rng = np.random.default_rng(7)
    points = rng.normal(size=(2000, 3))
    points = 0.1 * points / np.linalg.norm(points, axis=1)[:, None]
    setup = load_scene({"object": {"shape": "convex", "vertices": points.tolist(), "mass": 1.0},
                        "pose": {"rest": [0.8, 0.0, 0.0]},
                        "environment": {"table": {"friction": 0.4, "patches": [
                            {"name": "ice", "polygon": [[0.5, -0.45], [1.1, -0.45], [1.1, 0.45], [0.5, 0.45]],
                             "friction": 0.05}]}}}, name="sphere.toml")
    setup.problem()
    assert [s.friction for s in setup.scene.supports(setup.pose)] == [0.05]  # on the ice
    live = setup.scene._live()
    assert len(setup.scene.object.shape.facet_normals) > 3000 and len(live._face_polygons) <= 2


# --- --time covers the reading and the z tables ------------------------------------------------------------


def test_the_search_gets_what_is_left_of_the_time():
    """The search gets the limit less what was spent and less what writing the files keeps."""
    now = time.perf_counter()
    assert search_time(2.0, now - 0.5) == pytest.approx(2.0 - 0.5 - (POST_SHARE * 2.0 + POST_S), abs=0.01)
    assert search_time(10.0, now) == pytest.approx(10.0 - (POST_SHARE * 10.0 + POST_S), abs=0.01)
    assert search_time(1.0, now - 5.0) == pytest.approx(MIN_SEARCH_SHARE)


def test_the_time_limit_counts_from_the_process_start_only_for_a_fresh_process(monkeypatch):
    """A command run as a program counts its start-up; called from a process older than
    STARTUP_MAX_S (a long-running program), the time counts from the call."""
    import subprocess
    import sys

    from planner.cli import plan as cli_plan

    monkeypatch.setattr(cli_plan, "STARTUP_MAX_S", 0.01)  # this test process is older than that
    assert abs(process_started() - time.perf_counter()) < 0.05
    code = "import time; from planner.cli.plan import process_started; print(time.perf_counter() - process_started())"
    age = float(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True,
                               cwd=ROOT).stdout)
    assert 0.05 < age < 5.0  # the interpreter's start and the imports


def test_plan_counts_the_z_table_in_its_time(monkeypatch):
    """A z table that takes 0.3 s leaves the search at most 0.7 of ``--time 1``."""
    from planner.models import build
    from planner.plans import plan as plans

    real_model, real_plan, limits = build.push_model, plans.plan, []

    def slow_model(scenario):
        time.sleep(0.3)
        return real_model(scenario)

    def recorded(*args, time_limit=None, end=None, **kwargs):
        limits.append((time_limit, end - time.perf_counter()))
        return real_plan(*args, time_limit=0.2, end=end, **kwargs)

    monkeypatch.setattr(build, "push_model", slow_model)
    monkeypatch.setattr(plans, "plan", recorded)
    assert main(["plan", str(ROOT / "examples" / "scenarios" / "paper_push.toml"), "--time", "1"]) in (0, 1)
    (limit, end), = limits
    assert MIN_SEARCH_SHARE <= limit <= 0.7 - (POST_SHARE + POST_S) + 0.01
    assert limit < end <= 1.0 - 0.3  # the command's end: after the search's, within --time


def test_past_the_end_a_model_refuses_only_motions_it_has_not_evaluated():
    """The checks before and between planner runs poll no clock: past the command's end the model
    answers what it knows and refuses the rest (a push on the z table, live, and a mode model)."""
    from planner.models.modes import ModeModel
    from planner.scenarios.modes import load_mode_scenario

    scenarios = ROOT / "examples" / "scenarios"
    models = [push_model(load_scenario(scenarios / "paper_push.toml")), push_model(load_scenario(ICY)),
              ModeModel(load_mode_scenario(scenarios / "flip_then_push.toml"))]
    for model in models:
        a, b, c = (0.0, 0.0, 0.0, 0), (0.3, 0.0, 0.0, 0), (0.2, 0.1, 0.0, 0)
        seen = model.check(a, b, RunContext())
        ended = RunContext(end=time.perf_counter() - 1.0)
        assert model.check(a, b, ended)[:2] == seen[:2]
        evaluated = model.evaluations
        assert model.check(a, c, ended)[:2] == (False, -math.inf) and model.evaluations == evaluated
        model.check(a, c, RunContext())
        assert model.evaluations > evaluated


# --- the cuts, fuzzed ---------------------------------------------------------------------------------------


def _area(poly: np.ndarray) -> float:
    if len(poly) < 3:
        return 0.0
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


@settings(max_examples=60, deadline=None, derandomize=True, database=None)
@given(cells=st.integers(2, 5), corners=st.integers(3, 12), inset=st.floats(0.0, 0.3), seed=st.integers(0, 2**16),
       cx=st.floats(-0.2, 1.2), cy=st.floats(-0.2, 1.2), yaw=st.floats(0.0, 2 * math.pi), size=st.floats(0.05, 0.6))
def test_cutting_a_support_by_many_patches_keeps_its_area(cells, corners, inset, seed, cx, cy, yaw, size):
    """Patches in the cells of a grid over [0, 1]² (squares, or polygons inset in them), a yawed
    rectangle anywhere: the pieces cover its area, each patch's pieces lie in that patch, and the
    rest lies outside every patch."""
    rng = np.random.default_rng(seed)
    step = 1.0 / cells
    patches = []
    for i in range(cells):
        for j in range(cells):
            if rng.random() < 0.3:
                continue
            centre = np.array([(i + 0.5) * step, (j + 0.5) * step])
            if inset == 0.0:
                poly = centre + step / 2 * np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]])
            else:
                angles = np.sort(rng.uniform(0, 2 * math.pi, corners))
                if np.min(np.diff(np.r_[angles, angles[0] + 2 * math.pi])) < 1e-3:
                    continue
                poly = centre + (0.5 - inset) * step * np.column_stack([np.cos(angles), np.sin(angles)])
            patches.append(FrictionPatch(f"p{i}_{j}", poly, 0.1 + 0.01 * len(patches)))
    c, s = math.cos(yaw), math.sin(yaw)
    support = np.array([[cx, cy]]) + np.array([[-1, -0.5], [1, -0.5], [1, 0.5], [-1, 0.5]]) * size @ \
        np.array([[c, s], [-s, c]])
    try:
        pieces = split_by_patches(support, tuple(patches), 0.4, 1e-12)
    except TooManyCorners:  # many small patches under a large support: refused, not cut
        return
    assert sum(_area(p) for p, _, _ in pieces) == pytest.approx(_area(support), rel=1e-9, abs=1e-12)
    by_name = {p.name: p for p in patches}
    assert sum(len(p) for p, _, _ in pieces) <= MAX_SUPPORT_CORNERS
    for piece, mu, name in pieces:
        inside = [by_name[name]] if name is not None else []
        for patch in inside:  # every corner of the piece within the patch
            assert np.all(piece @ patch._normals.T - patch._offsets <= 1e-9)
        if name is None:  # the piece's centre outside every patch
            centre = piece.mean(axis=0)
            assert all(np.max(centre @ p._normals.T - p._offsets) >= -1e-9 for p in patches)
