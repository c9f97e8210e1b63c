"""The 3D plan viewer: plan files carry the nominal forces, ``graspless view`` and ``plan --html``
write one self-contained page, and a real headless Chromium (Debian's ``chromium``, driven by
Playwright) shows it offline: not blank, the first and last frames differ, no console error, no
request leaving the page. Screenshots are kept in pytest's temporary folder."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from conftest import PLAN_BUDGETS, ROOT, assert_forces_balance, offline_page, write_plan
from planner.cli import main
from planner.cli.view import viewed_scenario
from stability import GrasplessError

SCENARIOS = ROOT / "examples" / "scenarios"


@pytest.fixture(scope="module")
def plans(tmp_path_factory):
    """push_around_wall and pivot_walk planned (short runs on budgets: the same plans on any
    machine), each with its plan file and page."""
    out = tmp_path_factory.mktemp("viewer")
    made = {}
    for name in ("push_around_wall", "pivot_walk"):
        plan, page = out / f"{name}.json", out / f"{name}.html"
        assert main(["plan", str(SCENARIOS / f"{name}.toml"), "--budget", str(PLAN_BUDGETS[name]), "-o", str(plan),
                     "--html", str(page)]) == 0
        made[name] = (plan, page)
    return out, made


def _check_balance(data: dict) -> None:
    """At every written pose the plan file's forces and their moments about the COM balance gravity
    (in the object's own frame, where the plan writes them) to 1e-5 of the weight; each segment's
    weakest pose has the least z of its poses."""
    sc = viewed_scenario(data["scenario"])
    weight = sc.object.mass * float(np.linalg.norm(sc.environment.gravity))
    for s in data["segments"]:
        assert_forces_balance(s, weight)
        w = s["weakest"]
        assert w["z"] == s["z"] or (w["z"] == "inf" and s["z"] == "inf")
        if "pose_z" in s:
            assert s["pose_z"][w["pose"]] == w["z"] == pytest.approx(min(s["pose_z"]), rel=1e-9)


def test_plan_files_carry_nominal_forces_that_balance(plans, flip):
    """Push, pivot and tumble plans (flip_then_push ends on its -x face: the forces are turned from
    the face frame into the object's); a pivot's force finger applies its constant torques."""
    _, made = plans
    _check_balance(json.loads(flip.read_text()))
    for name in made:
        data = json.loads(made[name][0].read_text())
        _check_balance(data)
        for s in data["segments"]:
            assert s["weakest"]["limiting_disturbance_in_object"] is not None
        if name == "pivot_walk":
            s = data["segments"][0]
            force = next(i for i, f in enumerate(s["fingers"]) if f["control"] == "force")
            tau = s["fingers"][force]["torque_per_phase"]
            phases = [p["first_pose"] for p in s["phases"]] + [len(s["poses"])]
            for k, torques in enumerate(s["finger_torques"]):
                phase = max(i for i, first in enumerate(phases[:-1]) if first <= k)
                assert torques[force] == pytest.approx(tau[phase], abs=1e-6)


def _rotation(qx: float, qy: float, qz: float, qw: float) -> np.ndarray:
    import pinocchio as pin

    return pin.Quaternion(qw, qx, qy, qz).normalized().toRotationMatrix()


def test_the_page_is_one_offline_file(plans):
    """No src= or href= to anywhere, a content security policy that forbids every request, and
    the view command writes the same page from the plan file alone."""
    out, made = plans
    for name, (plan, page) in made.items():
        text = page.read_text()
        assert "default-src 'none'" in text and "http://" not in text.split("<script>")[0]
        assert " src=" not in text and " href=" not in text
        again = out / f"{name}_view.html"
        assert main(["view", str(plan), "-o", str(again)]) == 0
        assert again.read_text() == text


@pytest.mark.parametrize("name", ["push_around_wall", "pivot_walk"])
def test_chromium_shows_the_plan_offline(plans, name, chromium):
    """Headless Chromium, network off: the canvas is drawn (many colours), the first and last
    frames differ, nothing is logged as an error and no request leaves the file."""
    out, made = plans
    page_path = made[name][1]
    with offline_page(chromium, 1000, 700, "--use-angle=swiftshader", "--enable-unsafe-swiftshader") as (
            page, errors, requests):
        page.goto(page_path.as_uri() + "#frame=0")
        page.wait_for_function("window.graspless && window.graspless.ready", timeout=20_000)
        first = out / f"{name}_first.png"
        page.screenshot(path=str(first))
        shown = page.evaluate("window.graspless.visible()")
        frames = page.evaluate("window.graspless.frames")
        page.evaluate(f"window.graspless.show({frames - 1})")
        last = out / f"{name}_last.png"
        page.screenshot(path=str(last))
    assert not errors and not requests, (errors, requests)
    # Every finger link of the first pose and every contact force is drawn (two fingers of one robot too).
    data = json.loads(made[name][0].read_text())
    s = data["segments"][0]
    assert shown["forces"] == sum(np.linalg.norm(np.float16(f)) > 0  # as the page holds them
                                  for c in s["forces"][0]["contacts"] for f in c["forces_in_object"])
    assert shown["links"] == (8 if name == "pivot_walk" else 0)  # 2 fingers x 4 visuals of graspless_finger
    assert shown["spheres"] == (2 if name == "push_around_wall" else 0)
    a, b = _pixels(first), _pixels(last)
    assert len(np.unique(a.reshape(-1, a.shape[-1]), axis=0)) > 500  # a drawn scene, not a blank canvas
    assert np.abs(a - b).mean() > 1e-3  # the object moved


def _pixels(path: Path) -> np.ndarray:
    import matplotlib.image

    return matplotlib.image.imread(str(path))[..., :3]


def test_view_refuses_bad_plans_in_one_line(tmp_path, capsys, plans):
    """A pivot plan without joint angles, a plan whose scenario is gone, an output in a missing
    folder: one line, exit 2, nothing written."""
    _, made = plans
    data = json.loads(made["pivot_walk"][0].read_text())
    del data["segments"][0]["fingers"][0]["q"]
    no_q = tmp_path / "no_q.json"
    no_q.write_text(json.dumps(data))
    gone = json.loads(made["push_around_wall"][0].read_text())
    gone["scenario"] = str(tmp_path / "deleted.toml")
    missing = tmp_path / "missing.json"
    missing.write_text(json.dumps(gone))
    cases = [([str(no_q), "-o", str(tmp_path / "a.html")], "segments[0].fingers[0].q", "joint angles"),
             ([str(missing), "-o", str(tmp_path / "b.html")], "scenario", "no such file"),
             ([str(made["push_around_wall"][0]), "-o", str(tmp_path / "nope" / "c.html")], "--output", "")]
    for args, field, words in cases:
        assert main(["view", *args]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and field in err and words in err, err
    assert not list(tmp_path.glob("*.html")) and not (tmp_path / "nope").exists()


def test_the_packed_frames_give_back_the_plan(plans):
    """The page's frames (base64 typed arrays) decode to the plan's poses (float32) and to its finger
    links' world placements (float16 in the object frame: within 0.5 mm) and forces (1e-3 relative)."""
    import base64

    import pinocchio as pin

    from planner.outputs.viewer import viewer_data
    from robots.loaders import finger_visuals

    _, made = plans
    data = json.loads(made["pivot_walk"][0].read_text())
    page = viewer_data(data, viewed_scenario(data["scenario"]), "pivot_walk")
    f = page["frames"]

    def array(key, dtype, width=1):
        return np.frombuffer(base64.b64decode(f[key]), dtype=np.dtype(dtype).newbyteorder("<")).astype(float).reshape(
            -1, width) if width > 1 else np.frombuffer(base64.b64decode(f[key]), dtype=np.dtype(dtype).newbyteorder("<"))

    poses = array("pose", np.float32, 7)
    segment = data["segments"][0]
    assert poses == pytest.approx(np.array(segment["poses"]), abs=1e-6)
    starts, link_pose = array("link_start", np.uint32), array("link_pose", np.float16, 7)
    force_starts, forces = array("force_start", np.uint32), array("force", np.float16, 6)
    model, visual = finger_visuals("graspless_finger")
    mdata, gdata = model.createData(), pin.GeometryData(visual)
    phases = [p["first_pose"] for p in segment["phases"]]
    for k in (0, len(poses) // 2, len(poses) - 1):
        obj = pin.SE3(pin.Quaternion(*np.r_[poses[k, 6], poses[k, 3:6]]).normalized().toRotationMatrix(), poses[k, :3])
        phase = max(i for i, first in enumerate(phases) if first <= k)
        expected = []
        for i, finger in enumerate(segment["fingers"]):
            x, y, z, qx, qy, qz, qw = segment["phases"][phase]["finger_bases"][i]
            base = pin.SE3(pin.Quaternion(qw, qx, qy, qz).normalized().toRotationMatrix(), np.array([x, y, z]))
            pin.forwardKinematics(model, mdata, np.array(finger["q"][k]))
            pin.updateGeometryPlacements(model, mdata, visual, gdata)
            expected += [(base * gdata.oMg[g]).translation for g in range(len(visual.geometryObjects))]
        got = [(obj * pin.SE3(pin.Quaternion(*np.r_[r[6], r[3:6]]).normalized().toRotationMatrix(), r[:3])).translation
               for r in link_pose[int(starts[k]):int(starts[k + 1])]]
        assert np.array(got) == pytest.approx(np.array(expected), abs=5e-4)
        written = [np.r_[p, q] for c in segment["forces"][k]["contacts"]
                   for p, q in zip(c["points_in_object"], c["forces_in_object"])]
        got = forces[int(force_starts[k]):int(force_starts[k + 1])] * np.r_[np.ones(3), np.full(3, f["force_scale"])]
        assert got == pytest.approx(np.array(written), rel=2e-3, abs=2e-3 * f["force_scale"])


@pytest.fixture(scope="module")
def flip(tmp_path_factory):
    """A flip_then_push plan (a tumble, then a push) and its scenario."""
    out = tmp_path_factory.mktemp("flip")
    plan = out / "flip.json"
    assert main(["plan", str(SCENARIOS / "flip_then_push.toml"), "--budget", str(PLAN_BUDGETS["flip_then_push"]),
                 "-o", str(plan)]) == 0
    return plan


def test_a_tumble_shows_its_pusher_points_outside_the_faces_they_drive(flip, tmp_path):
    """A tumble's pusher spheres sit one radius out from the face each point lies on; --scenario
    names the scenario when the plan's path is not where it was (here: the same file)."""
    from planner.outputs.viewer import viewer_data

    data = json.loads(flip.read_text())
    sc = viewed_scenario(data["scenario"])
    page = viewer_data(data, sc, "flip")
    shape = sc.object.shape
    tumble = next(s for s in page["segments"] if s["mode"] == "tumble")
    assert tumble["spheres"]
    for centre in tumble["spheres"]:
        distance = shape.facet_normals @ np.array(centre) + shape.facet_offsets  # > 0 outside a face's plane
        assert distance.max() == pytest.approx(sc.pusher_radius, abs=1e-6)
    html = tmp_path / "flip.html"
    assert main(["view", str(flip), "-o", str(html), "--scenario", str(SCENARIOS / "flip_then_push.toml")]) == 0
    assert html.stat().st_size > 500_000


def test_robot_meshes_become_triangles():
    """finger_edu's URDF visuals are meshes (example-robot-data): each becomes vertices and faces
    indexing them; graspless_finger's are its primitives."""
    from planner.outputs.viewer import _geometry
    from robots.loaders import finger_visuals

    _, visual = finger_visuals("finger_edu")
    meshes = [_geometry(g) for g in visual.geometryObjects]
    assert meshes and all(m["kind"] == "mesh" for m in meshes)
    for m in meshes:
        faces = np.array(m["faces"])
        assert faces.min() >= 0 and faces.max() < len(m["vertices"])
    _, visual = finger_visuals("graspless_finger")
    assert sorted(_geometry(g)["kind"] for g in visual.geometryObjects) == ["cylinder", "cylinder", "cylinder", "sphere"]


_PLANS: dict = {}


def _small_plans() -> dict:
    """A push and a pivot plan as dicts (planned once, on budgets), with their scenarios.

    A loaded CI machine wrote no push_around_wall plan in 0.5 s (exit 1): planned on a budget,
    the fuzzed plan is the same throughout the test and on any machine (hypothesis replays need
    that)."""
    if not _PLANS:
        import tempfile

        with tempfile.TemporaryDirectory() as tmp:
            for name in ("push_around_wall", "pivot_walk"):
                data = write_plan(name, Path(tmp) / f"{name}.json", budget=PLAN_BUDGETS[name])
                _PLANS[name] = (data, viewed_scenario(data["scenario"]))
    return _PLANS


def _nodes(value, path=()):
    """The path of every node of a plan dict but the root (lists sampled: the first, one inside, the last)."""
    out = []
    children = value.items() if isinstance(value, dict) else (
        [(i, value[i]) for i in sorted({0, len(value) // 2, len(value) - 1})] if isinstance(value, list) and value
        else [])
    for key, child in children:
        out.append((*path, key))
        out += _nodes(child, (*path, key))
    return out


def _set(value, path, new):
    for key in path[:-1]:
        value = value[key]
    if new is _DELETE:
        del value[path[-1]]
    else:
        value[path[-1]] = new


_DELETE = object()


@pytest.mark.filterwarnings("error::RuntimeWarning")  # an overflow in the page's packing is a silent error
@given(st.sampled_from(["push_around_wall", "pivot_walk"]), st.data())
@settings(max_examples=150, deadline=None, derandomize=True, database=None,
          suppress_health_check=[HealthCheck.too_slow])
def test_hostile_plan_files_give_a_page_or_one_error(name, draw):
    """A plan file with one to three fields replaced by hostile values (wrong types, sizes, NaN,
    huge numbers, nested junk) or deleted: the view command's checks refuse it with a
    GrasplessError naming the field, or the page is made; never another exception."""
    import copy

    from planner.cli.view import page
    from planner.plans.plan_file import check_plan

    plan, scenario = _small_plans()[name]
    data = copy.deepcopy(plan)
    leaves = st.one_of(st.none(), st.booleans(), st.integers(-3, 10**6), st.floats(allow_nan=True),
                       st.sampled_from([10**400, -(10**400), 2**63, 10**300, 10**301]), st.text(max_size=5),
                       st.sampled_from(["inf", "-inf", "push", "pivot", "tumble", "graspless_finger", "panda"]))
    values = st.recursive(leaves, lambda inner: st.lists(inner, max_size=8) | st.dictionaries(
        st.text(max_size=4), inner, max_size=3), max_leaves=12)
    for _ in range(draw.draw(st.integers(1, 3))):
        nodes = _nodes(data)
        if not nodes:
            break
        path = draw.draw(st.sampled_from(nodes))
        _set(data, path, draw.draw(st.one_of(values, st.just(_DELETE))))
    try:
        check_plan(data, "plan.json")
    except GrasplessError as exc:
        assert exc.source == "plan.json" and "\n" not in str(exc)
        return
    page(data, scenario, name, "plan.json")


def test_the_weakest_pose_is_the_first_of_equal_ones():
    """Flat ground before and after a ramp gives the same z up to the last bit: the weakest pose is
    the first within 1e-9 of the least, not the one the rounding happens to make smallest."""
    from planner.plans.forces import weakest_index

    assert weakest_index([0.7366131658170284] * 3 + [1.2, 0.736613165817028]) == 0
    assert weakest_index([1.0, 0.5, -float("inf"), 0.2]) == 2
    assert weakest_index(None) == 0 and weakest_index([float("inf")] * 2) == 0


@pytest.mark.parametrize("edit, field", [
    (lambda d: d.update(min_z="inf"), None),  # a page: inf is a z
    (lambda d: d["segments"][0].pop("z"), None),  # a page: no z there
    (lambda d: d["segments"][0]["weakest"].update(z=None), None),
    (lambda d: d["segments"][0]["poses"][0].__setitem__(0, 10**400), "segments[0].poses[0]"),
    (lambda d: d["segments"][0]["weakest"].update(pose=10**6), "segments[0].weakest.pose"),
    (lambda d: d["segments"][0]["forces"][0]["contacts"][0].update(forces_in_object=[[1.0, 2.0]]),
     "segments[0].forces[0].contacts[0].forces_in_object"),
    (lambda d: d["segments"][0]["fingers"][0].update(robot="hand"), "segments[0].fingers[0].robot"),
    (lambda d: d["segments"][0]["poses"][0].__setitem__(slice(3, 7), [0.0, 0.0, 0.0, 0.0]), "segments[0].poses[0]"),
    (lambda d: d["segments"][0]["forces"][0]["contacts"][0]["forces_in_object"].__setitem__(0, [1e9, 0.0, 0.0]),
     None),  # a page: forces beyond a half float are scaled down first
])
@pytest.mark.filterwarnings("error::RuntimeWarning")
def test_plans_that_once_crashed_the_viewer(edit, field):
    """The reviewer's cases: each gives a page or one GrasplessError naming the field."""
    import copy

    from planner.cli.view import page
    from planner.plans.plan_file import check_plan

    name = "pivot_walk" if "fingers" in (field or "") else "push_around_wall"
    plan, scenario = _small_plans()[name]
    data = copy.deepcopy(plan)
    edit(data)
    if field is None:
        check_plan(data, "plan.json")
        assert "<canvas" in page(data, scenario, name, "plan.json")
        return
    with pytest.raises(GrasplessError) as info:
        check_plan(data, "plan.json")
    assert info.value.field.startswith(field) and info.value.source == "plan.json"


def test_a_pivots_weakest_pose_is_where_its_z_is_reached():
    """The pivot's weakest pose lies in its weakest phase, at the sample of the z profile where the
    running minimum reaches the phase's z, and the problem there has exactly that z."""
    import stability
    from planner import load_mode_scenario, plan

    result = plan(load_mode_scenario(SCENARIOS / "pivot_walk.toml"), seed=1, budget=PLAN_BUDGETS["pivot_walk"])
    data = result.to_dict()
    part = next(p for p in result.parts if p.kind == "pivot")
    model = result.model.faces[part.face].pivots[part.hold.index]
    segment = next(s for s in data["segments"] if s["mode"] == "pivot")
    zs = [model.phase_margin(ph.kind, ph.angle) for ph in part.pivot.phases]
    k = int(np.argmin(zs))
    phase = part.pivot.phases[k]
    starts = [p["first_pose"] for p in segment["phases"]] + [len(segment["poses"])]
    assert starts[k] <= segment["weakest"]["pose"] < starts[k + 1]
    assert segment["weakest"]["z"] == pytest.approx(zs[k], rel=1e-12)
    problem = model.problem_at(phase.key, model.weakest_value(phase))[0]
    assert stability.evaluate(problem).z == pytest.approx(zs[k], rel=1e-9)
