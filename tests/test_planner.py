"""Push planning: the plugin's semantics, Dubins segments against OMPL, plans re-checked independently."""

import json
import math
import tomllib

import coal
import numpy as np
import pinocchio as pin
import pytest
from ompl import base as ob

import robots
import stability
from conftest import ROOT
from planner import StabilityObjective, load_scenario, make_planner, plan
from planner.geometry import dubins
from planner.cli import main
from planner.models.push import PushModel
from stability import GrasplessError

SCENARIOS = ROOT / "examples" / "scenarios"
SEEDS = [1, 2, 3, 4, 5]
#: push_around_wall's search budget [work units] per plan: every seed with either planner reaches
#: the certified 1.3959 by 10000 (6000 leaves RRTstar's seeds 3 and 5 at 1.3222); ~1 s a plan.
WALL_BUDGET = 20000
#: paper_push's budget: the lifted direct motion is found in ~200 units, before any planner runs.
PAPER_BUDGET = 2000


@pytest.fixture(scope="module")
def wall():
    scenario = load_scenario(SCENARIOS / "push_around_wall.toml")
    return scenario, PushModel(scenario)


@pytest.fixture(scope="module")
def wall_plans(wall):
    scenario, model = wall
    return {name: [plan(scenario, planner=name, seed=s, model=model, budget=WALL_BUDGET) for s in SEEDS]
            for name in ("RRTstar", "RRTConnect")}


# --- Dubins segments against OMPL's own Dubins space ----------------------------------------------------


@pytest.mark.parametrize("radius", [0.15, 0.7, 3.0])
def test_dubins_segments_match_ompl(radius):
    space = ob.DubinsStateSpace(radius)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-100)
    bounds.setHigh(100)
    space.setBounds(bounds)
    a, b, mid = space.allocState(), space.allocState(), space.allocState()
    rng = np.random.default_rng(11)
    for _ in range(300):
        s0, s1 = rng.uniform([-3, -3, -4], [3, 3, 4]), rng.uniform([-3, -3, -4], [3, 3, 4])
        segments = dubins.shortest_path(s0, s1, radius)
        a.setXY(*s0[:2]), a.setYaw(s0[2]), b.setXY(*s1[:2]), b.setYaw(s1[2])
        length = sum(s.length for s in segments)
        assert length == pytest.approx(space.distance(a, b), abs=1e-9)
        end = dubins.sample(s0, segments, radius, 0.1)[-1][-1]
        np.testing.assert_allclose(end[:2], s1[:2], atol=1e-9)
        assert math.cos(end[2] - s1[2]) == pytest.approx(1.0, abs=1e-12)
        fraction = rng.uniform()
        space.interpolate(a, b, fraction, mid)
        pose, left = np.array(s0), fraction * length
        for s in segments:
            step = min(left, s.length)
            pose, left = dubins.advance(pose, s.kind, step, radius), left - step
        np.testing.assert_allclose(pose[:2], [mid.getX(), mid.getY()], atol=1e-9)


@pytest.mark.parametrize("kind", ["L", "R", "S"])
def test_dubins_target_on_one_segment_has_no_extra_loop(kind):
    """A target exactly one arc (or line) away: rounding must not add a full circle (it did for
    ~40 % of such targets, and a 0.2 m arc was evaluated as R + S + a 2πρ loop)."""
    radius = 0.15
    space = ob.DubinsStateSpace(radius)
    bounds = ob.RealVectorBounds(2)
    bounds.setLow(-100)
    bounds.setHigh(100)
    space.setBounds(bounds)
    a, b = space.allocState(), space.allocState()
    rng = np.random.default_rng(5)
    for _ in range(300):
        s0 = rng.uniform([-2, -2, -3], [2, 2, 3])
        length = rng.uniform(0.01, 0.25) * (2 * math.pi * radius if kind != "S" else 4.0)  # arcs up to 90°
        s1 = dubins.advance(s0, kind, length, radius)
        s1[2] = math.remainder(s1[2], 2 * math.pi)
        segments = dubins.shortest_path(s0, s1, radius)
        assert {seg.kind for seg in segments} == {kind}  # an arc may come split in two, never looped
        total = sum(seg.length for seg in segments)
        assert total == pytest.approx(length, abs=1e-6)
        a.setXY(*s0[:2]), a.setYaw(s0[2]), b.setXY(*s1[:2]), b.setYaw(s1[2])
        assert total == pytest.approx(space.distance(a, b), abs=1e-6)


# --- the plugin ---------------------------------------------------------------------------------------


class _Margin:
    def state_margin(self, s):
        return 2.0

    def motion_margin(self, a, b, run):
        return 0.5

    def state_valid(self, s):
        return True

    def motion_valid(self, a, b, run):
        return True


def test_objective_is_a_max_min_bottleneck():
    si = ob.SpaceInformation(ob.SE2StateSpace())
    objective = StabilityObjective(si, _Margin())
    cost = ob.Cost
    assert objective.combineCosts(cost(0.3), cost(0.7)).value() == 0.3
    assert objective.isCostBetterThan(cost(0.7), cost(0.3)) and not objective.isCostBetterThan(cost(0.3), cost(0.7))
    assert objective.identityCost().value() == math.inf
    assert objective.infiniteCost().value() == -math.inf
    assert objective.getCostThreshold().value() == math.inf  # never "satisfied": keep improving
    assert not objective.isSymmetric()
    s = si.allocState()
    assert objective.stateCost(s).value() == 2.0 and objective.motionCost(s, s).value() == 0.5


@pytest.mark.parametrize("name, words", [("PRM", "deadlocks"), ("PRMstar", "deadlocks"), ("FMT", "distance"),
                                         ("AORRTC", "path length"), ("RRTsharp", "Unknown planner")])
def test_planners_that_deadlock_or_ignore_the_objective_are_refused(name, words):
    si = ob.SpaceInformation(ob.SE2StateSpace())
    with pytest.raises(GrasplessError, match=words) as info:
        make_planner(si, name)
    assert info.value.field == "planner"


# --- the z table --------------------------------------------------------------------------------------


def test_paper_push_z_table():
    model = PushModel(load_scenario(SCENARIOS / "paper_push.toml"))
    assert model.z_rest == pytest.approx(1.3208, abs=1e-3)  # the stationary cuboid
    assert model.z_push[0, 0] == pytest.approx(0.2642, abs=1e-3)  # Section 6: the straight two-point push


# --- plans --------------------------------------------------------------------------------------------


def _twist_between(p0, p1, height):
    """The object-frame twist of the constant-twist motion from pose p0 to p1 (SE(3) log)."""
    a = pin.SE3(pin.rpy.rpyToMatrix(0, 0, p0[2]), np.array([p0[0], p0[1], height]))
    b = pin.SE3(pin.rpy.rpyToMatrix(0, 0, p1[2]), np.array([p1[0], p1[1], height]))
    return pin.log6(a.inverse() * b).vector


def _recheck(scenario, result):
    """Independent re-evaluation: z from a scene problem built through coal with the twist read off
    the plan's poses, collisions through the scene and coal spheres; returns the minimum z."""
    scene = scenario.scene
    height = scenario.rest_height
    sphere = coal.Sphere(scenario.pusher_radius)
    values = []
    for seg in result.segments:
        placement = scenario.placements[seg.placement]
        pushers = [robots.FingerContact(p, friction=scenario.pusher_friction, edges=scenario.pusher_edges)
                   for p in placement.points_in_object]
        mid = len(seg.poses) // 2
        twist = _twist_between(seg.poses[mid - 1], seg.poses[mid], height)
        pose = pin.SE3(pin.rpy.rpyToMatrix(0, 0, seg.poses[mid - 1][2]), np.array([*seg.poses[mid - 1][:2], height]))
        z = stability.evaluate(scene.contacts(pose, pushers, twist)).z
        assert z == pytest.approx(seg.z, rel=1e-6, abs=1e-9)
        values.append(z)
        for p in seg.poses:
            pose = pin.SE3(pin.rpy.rpyToMatrix(0, 0, p[2]), np.array([p[0], p[1], height]))
            assert scene.object_collisions(pose) == []
            for point in placement.points_in_object:
                centre = pose.act(point - scenario.pusher_radius * placement.normal_in_object)
                for o in scenario.environment.obstacles:
                    request, out = coal.CollisionRequest(), coal.CollisionResult()
                    coal.collide(sphere, coal.Transform3s(np.eye(3), centre), o.shape.geometry,
                                 coal.Transform3s(o.pose.rotation, o.pose.translation), request, out)
                    assert not out.isCollision() or -out.getContact(0).penetration_depth <= 1e-6
            assert scenario.bounds[0, 0] <= p[0] <= scenario.bounds[0, 1]
            assert scenario.bounds[1, 0] <= p[1] <= scenario.bounds[1, 1]
    for rest in result.rests:
        pose = pin.SE3(pin.rpy.rpyToMatrix(0, 0, rest.pose[2]), np.array([*rest.pose[:2], height]))
        z = stability.evaluate(scene.contacts(pose)).z
        assert z == pytest.approx(rest.z, rel=1e-9)
        values.append(z)
    final = result.segments[-1].poses[-1]  # the last written pose
    assert np.hypot(*(final[:2] - scenario.goal[:2])) <= scenario.position_tolerance
    assert abs(math.remainder(final[2] - scenario.goal[2], 2 * math.pi)) <= scenario.yaw_tolerance
    return min(values)


def test_paper_push_is_solved_above_the_straight_push():
    scenario = load_scenario(SCENARIOS / "paper_push.toml")
    result = plan(scenario, budget=PAPER_BUDGET)
    assert result.solved and result.exact
    assert result.min_z >= 0.24
    assert _recheck(scenario, result) == pytest.approx(result.min_z, rel=1e-9)


@pytest.mark.parametrize("k", range(len(SEEDS)))
def test_push_around_wall_rrtstar_solves_and_rechecks(wall, wall_plans, k):
    """Planned on a budget (it was 10 s: the time honoured is tested on timed runs elsewhere): the
    search spends it, give or take what finishes the paths found."""
    scenario, _ = wall
    result = wall_plans["RRTstar"][k]
    assert result.solved, f"seed {SEEDS[k]}"
    assert result.optimizing and result.budget == WALL_BUDGET and WALL_BUDGET <= result.work <= WALL_BUDGET + 500
    assert _recheck(scenario, result) == pytest.approx(result.min_z, rel=1e-9)
    assert result.min_z >= scenario.min_margin


@pytest.mark.parametrize("name", ["RRTstar", "RRTConnect"])
def test_the_bottleneck_does_not_depend_on_the_cost_planner(wall, wall_plans, name):
    """The bottleneck search runs RRTConnect under z thresholds whatever the scenario's planner
    (which then only optimizes the cost): with either, every plan reaches the widest pusher's
    arcs, z 1.3959, the model's largest (certified), which RRTConnect alone never reached (1.0332:
    its first path): the path found with straights at 1.3222 is lifted to arcs (weaves)."""
    scenario, _ = wall
    for r in wall_plans[name]:
        assert r.solved and _recheck(scenario, r) == pytest.approx(r.min_z, rel=1e-9)
        assert r.search.certified and r.min_z == pytest.approx(1.3958934515, rel=1e-9)
        assert {s.kind for s in r.segments} <= {"L", "R"}
        assert r.terms.length < 3.0  # 1.85 to 2.80 m on this budget (2.0 to 2.2 m after 10 s)


# --- the command line and bad scenarios ----------------------------------------------------------------


def test_cli_plan_writes_json_and_png(tmp_path, capsys):
    out, picture = tmp_path / "plan.json", tmp_path / "plan.png"
    status = main(["plan", str(SCENARIOS / "paper_push.toml"), "--budget", str(PAPER_BUDGET), "--seed", "3",
                   "-o", str(out), "--plot", str(picture)])
    assert status == 0
    data = json.loads(out.read_text())
    for key in ("solved", "exact", "planner", "planning_time_s", "min_z", "segments"):
        assert key in data
    assert data["solved"] and data["min_z"] >= 0.24 and data["seed"] == 3 and data["budget"] == PAPER_BUDGET
    segment = data["segments"][0]
    assert segment["mode"] == "push" and len(segment["poses"][0]) == 7 and segment["pusher"]["placement"]
    assert picture.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "solved by RRTstar" in capsys.readouterr().out


def _scenario_with(tmp_path, text_edit):
    text = (SCENARIOS / "push_around_wall.toml").read_text()
    path = tmp_path / "bad.toml"
    path.write_text(text_edit(text))
    return path


BAD = [
    (lambda t: t.replace("x = 1.0\ny = 0.0", "x = 0.5\ny = 0.0"), "goal", "inside an obstacle"),
    (lambda t: t.replace('planner = "RRTstar"', 'planner = "PRM"'), "planner", "deadlocks"),
    (lambda t: t.replace('planner = "RRTstar"', 'planner = "RRTfast"'), "planner", "Unknown planner"),
    (lambda t: t.replace("[object]", "[object"), None, "invalid TOML"),
    (lambda t: t.replace("table = { height = 0.0, friction = 0.4 }", "table = { height = 0.0, friction = 0.0 }"),
     "start", "stable at rest"),
    (lambda t: t.replace("x = 0.0\ny = 0.0", "x = 0.45\ny = 0.0"), "start", "collision-free"),
    (lambda t: t.replace("friction = 0.5\nradius", "radius"), "pusher.friction", "Missing"),
    (lambda t: t.replace('placements = "auto"', 'placements = [{ face = "+z" }]'), "pusher.placements[0].face",
     "Unknown face"),
    (lambda t: t.replace("min_margin = 0.1", "min_margin = -1"), "min_margin", "Expected a number >= 0"),
]


@pytest.mark.parametrize("edit, field, words", BAD, ids=[b[2] for b in BAD])
def test_bad_scenarios_exit_2_with_one_line(tmp_path, capsys, edit, field, words):
    path = _scenario_with(tmp_path, edit)
    out = tmp_path / "plan.json"
    assert main(["plan", str(path), "--time", "0.5", "-o", str(out)]) == 2
    stdout, stderr = capsys.readouterr()
    assert stdout == "" and not out.exists()
    assert stderr.count("\n") == 1
    line = stderr.strip()
    assert line.startswith(f"graspless: error: {path}: ") and words in line
    if field:
        assert f": {field}: " in line
    assert "Traceback" not in stderr


@pytest.mark.parametrize("args, words", [
    (["-o", "{tmp}/no/plan.json"], "folder does not exist"),
    (["-o", "{tmp}"], "it is a folder"),
    (["-o", "{tmp}/plan.json", "--plot", "{tmp}/plan.xyz"], "ending in .png"),
    (["--plot", "{tmp}/plan"], "ending in .png"),
    (["--time", "inf"], "finite time"),
    (["--time", "0"], "positive, finite time"),
    (["--seed", "-1"], "Expected a seed"),
])
def test_plan_arguments_are_checked_before_planning(tmp_path, capsys, args, words):
    args = [a.replace("{tmp}", str(tmp_path)) for a in args]
    assert main(["plan", str(SCENARIOS / "paper_push.toml"), *args]) == 2
    out, err = capsys.readouterr()
    assert out == "" and words in err and err.count("\n") == 1
    assert not (tmp_path / "plan.json").exists()


def test_same_seed_same_first_path(wall):
    """OMPL is re-seeded for every plan: the search's first run (RRTConnect, stopping at its first
    path) replays. On a budget (it was 2 s) so that the first run is never cut short by a loaded
    machine; the whole plan replaying on a budget is test_search's."""
    scenario, model = wall
    runs = [plan(scenario, seed=s, model=model, budget=3000).search.trials[0] for s in (4, 4, 5)]
    assert runs[0].found and runs[0].path_min_z == runs[1].path_min_z
    assert (runs[0].threshold, runs[0].found) == (runs[2].threshold, runs[2].found)


def test_line_pusher_equals_two_points_at_its_ends():
    """A line contact is represented by its two end points (Section 4.1), so z must agree."""
    text = (SCENARIOS / "paper_push.toml").read_text()
    line = load_scenario(tomllib.loads(text.replace('type = "two_point"', 'type = "line"')), name="line")
    two = load_scenario(SCENARIOS / "paper_push.toml")
    np.testing.assert_allclose(line.placements[0].points_in_object, two.placements[0].points_in_object)
    np.testing.assert_allclose(PushModel(line).z_push, PushModel(two).z_push, rtol=1e-9)


def test_convex_prism_scenario_has_a_placement_per_side_face():
    data = tomllib.loads((SCENARIOS / "paper_push.toml").read_text())
    data["object"] = {"shape": "convex", "mass": 1.0,
                      "vertices": [[x, y, z] for x, y in ((1, 0), (-0.5, 0.866), (-0.5, -0.866)) for z in (-0.5, 0.5)]}
    data["pusher"]["placements"] = "auto"
    data["pusher"]["spacing"] = "auto"
    scenario = load_scenario(data, name="prism")
    faces = {p.name.split("+")[0].split("-")[0] for p in scenario.placements}
    assert len(scenario.placements) == 6 and len(faces) == 3  # 3 side faces x 2 spacings
    for p in scenario.placements:
        assert abs(p.normal_in_object[2]) < 1e-12 and np.linalg.norm(p.normal_in_object) == pytest.approx(1.0)
        for point in p.points_in_object:  # on the face
            assert scenario.object.shape.surface_normal(point, p.normal_in_object, 1e-9) is not None


def test_tipping_box_is_refused():
    data = tomllib.loads((SCENARIOS / "paper_push.toml").read_text())
    data["object"] = {"shape": "convex", "mass": 1.0, "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]}
    with pytest.raises(GrasplessError, match="convex prism") as info:
        load_scenario(data, name="tetra")
    assert info.value.field == "object.shape"


# --- regressions from review ----------------------------------------------------------------------------


def _paper(**edits):
    data = tomllib.loads((SCENARIOS / "paper_push.toml").read_text())
    for path, value in edits.items():
        table, key = path.split(".")
        data[table][key] = value
    return data


def test_start_headings_are_wrapped():
    """yaw -0.1 with the +x pusher gave a heading below -π: OMPL dropped the only start state."""
    scenario = load_scenario(_paper(**{"start.yaw": -0.1, "goal.yaw": -0.1}), name="yaw")
    result = plan(scenario, budget=PAPER_BUDGET)
    assert result.solved and _recheck(scenario, result) == pytest.approx(result.min_z, rel=1e-9)


def test_yaw_tolerance_is_enforced():
    scenario = load_scenario(_paper(**{"goal.position_tolerance": 0.5, "goal.yaw_tolerance": 0.01,
                                       "planning.range": 1.0}), name="yaw-tolerance")
    for planner in ("RRT", "RRTConnect"):
        result = plan(scenario, planner=planner, budget=PAPER_BUDGET)
        assert result.solved
        assert abs(math.remainder(result.segments[-1].poses[-1][2] - scenario.goal[2], 2 * math.pi)) <= 0.01


def test_obstacles_do_not_change_the_z_table():
    """The table was evaluated with the object at the world origin, obstacles included."""
    plain = PushModel(load_scenario(SCENARIOS / "paper_push.toml"))
    data = _paper(**{"start.x": 3.0, "goal.x": -3.0})
    data["environment"]["obstacles"] = [{"name": "lid", "shape": "box", "size": [1, 1, 1], "friction": 0.5,
                                         "pose": {"position": [0, 0, 1.5]}}]  # resting on the object at the origin
    data["planning"]["bounds"] = {"x": [-6, 6], "y": [-6, 6]}
    model = PushModel(load_scenario(data, name="lid"))
    assert model.z_rest == pytest.approx(plain.z_rest, rel=1e-12)
    np.testing.assert_allclose(model.z_push, plain.z_push, rtol=1e-12)


def test_no_point_moves_more_than_a_step_between_poses(wall):
    scenario, model = wall
    corners = scenario.object.shape.vertices[:, :2]
    a, b = (0.0, 0.0, 0.0, 1), (0.1, 0.3, 2.5, 1)  # a sharp turn
    motion = model.motion(a, b)
    for poses in model.poses(motion):
        for p0, p1 in zip(poses, poses[1:]):
            r0, r1 = (np.array([[math.cos(p[2]), -math.sin(p[2])], [math.sin(p[2]), math.cos(p[2])]]) for p in (p0, p1))
            moved = np.linalg.norm((corners @ r1.T + p1[:2]) - (corners @ r0.T + p0[:2]), axis=1).max()
            assert moved <= scenario.collision_step * (1 + 1e-9)


@pytest.mark.parametrize("key, value, words", [("planning.turning_radius", 1e9, "turning radius between"),
                                               ("planning.collision_step", 1e-9, "collision step between")])
def test_sampling_sizes_are_bounded(key, value, words):
    with pytest.raises(GrasplessError, match=words):
        load_scenario(_paper(**{key: value}), name="big")
