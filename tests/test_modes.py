"""Multi-mode planning: faces, pivot kinematics and z, and the two shipped scenarios over 5 seeds,
every segment re-evaluated independently (z with a fresh scene in the object's own frame, joint
limits, collisions)."""

from __future__ import annotations

import math
import re

import numpy as np
import pinocchio as pin
import pytest
from conftest import ROOT, set_field

import stability
from planner.geometry import faces as fc
from planner.geometry import planar
from planner.models.modes import ModeModel
from planner.plans.plan import plan
from planner.plugin.model import RunContext
from planner.scenarios.modes import PivotFinger, load_mode_scenario
from planner.models.pivot import PHASE_KINDS, _link_motion, pivot_models
from planner.geometry.edges import tumble_twist
from robots import Environment, FingerContact, RigidObject, Scene, Table, box, load_finger
from stability.errors import GrasplessError

PIVOT = ROOT / "examples" / "scenarios" / "pivot_walk.toml"
FLIP = ROOT / "examples" / "scenarios" / "flip_then_push.toml"
SEEDS = range(1, 6)


def test_face_frames_put_each_face_down_and_tumbles_land_on_the_side():
    obj = RigidObject.from_shape(box([0.2, 0.15, 0.1]), mass=0.5)
    all_faces = fc.faces(obj.shape)
    for f in all_faces:
        np.testing.assert_allclose(f.rotation @ f.normal_in_object, [0, 0, -1], atol=1e-12)
    bottom = fc.find_face(obj.shape, "-z", "face")
    landings = {all_faces[t.target].label: t.transform for t in fc.tumbles(obj, all_faces, bottom, 0.0)}
    # over the +x edge the COM moves by half the length plus half the height: 0.1 + 0.05
    np.testing.assert_allclose(landings["+x"], [0.15, 0, 0], atol=1e-12)
    np.testing.assert_allclose(landings["-y"], [0, -0.125, 0], atol=1e-12)
    with pytest.raises(GrasplessError, match="Unknown face"):
        fc.find_face(obj.shape, "+w", "goal.face")


@pytest.mark.parametrize("source, path, value, field, message", [
    (FLIP, ("goal", "face"), "+w", "goal.face", "Unknown face"),
    (FLIP, ("start", "face"), [0, 0, 0], "start.face", "Expected a face label or an outward normal"),
    (FLIP, ("modes",), ["push", "fly"], "modes", "distinct modes"),
    (FLIP, ("tumble", "friction"), -1, "tumble.friction", ">= 0"),
    (FLIP, ("tumble", "samples"), 1, "tumble.samples", ">= 3"),
    (FLIP, ("tumble", "speed"), 1, "tumble.speed", "Unknown field; expected one of"),
    (PIVOT, ("pivot", "tilt"), -0.1, "pivot.tilt", "> 0"),
    (PIVOT, ("pivot", "max_turn"), 2.0, "pivot.max_turn", "at most pi/2"),
    (PIVOT, ("pivot", "fingers", 0, "robot"), "nofinger", "pivot.fingers[0].robot", "Unknown robot"),
    (PIVOT, ("pivot", "fingers", 1, "force"), math.nan, "pivot.fingers[1].force", "finite"),
    (PIVOT, ("pivot", "fingers", 0, "face"), "side", "pivot.fingers[0].face", "'back' or 'front'"),
    (PIVOT, ("pivot", "fingers", 0, "q0"), [0.0, -0.3], "pivot.fingers[0].q0", "shape (3,)"),
    (PIVOT, ("pivot", "fingers", 0, "height"), 1.5, "pivot.fingers[0].height", "fraction"),
    (PIVOT, ("pivot", "fingers"), [], "pivot.fingers", "two [[pivot.fingers]]"),
])
def test_bad_mode_scenarios_name_the_field(source, path, value, field, message):
    import tomllib

    data = tomllib.loads(source.read_text())
    set_field(data, path, value)
    with pytest.raises(GrasplessError, match=re.escape(message)) as info:
        load_mode_scenario(data, name="bad.toml")
    assert info.value.field == field and info.value.source == "bad.toml"


def _pivot_setup(control_back="position", control_front="force"):
    obj = RigidObject.from_shape(box([0.1, 0.1, 0.3]), mass=0.5)
    scene = Scene(obj, Environment(Table(friction=0.9)), surface="rotation", half_lines=4)
    fingers = (PivotFinger("graspless_finger", "back", 0.65, np.array([-0.17, 0, 0]), control_back,
                           1.0 if control_back == "force" else 0.0, 0.8, np.array([0, -0.3, 1.5])),
               PivotFinger("graspless_finger", "front", 0.4, np.array([0.22, 0, 0]), control_front,
                           1.0 if control_front == "force" else 0.0, 0.8, np.array([0, 0.3, -1.5])))
    return scene, pivot_models(scene, 0.0, fingers, 0.15, 0.4, 5)[0]


def test_pivot_walk_and_steering_are_exact():
    _, m = _pivot_setup()
    s = np.array([0.1, 0.2, 0.3])
    x = s
    for p in m.walk_phases(s, 0.25):
        assert abs(p.angle) <= m.max_turn + 1e-12
        x = m.turn(x, p.kind, p.angle)
    np.testing.assert_allclose(x, planar.compose(s, (0.25 * m.h[0], 0.25 * m.h[1], 0)), atol=1e-12)
    for goal in ([0.5, 0.4, 1.0], [-0.3, 0.1, -2.5], [0.0, 0.0, 0.1]):
        motion = m.steer(s, np.array(goal))
        x = s
        for p in motion.phases:
            if p.kind in ("A", "B"):
                x = m.turn(x, p.kind, p.angle)
        np.testing.assert_allclose(x, goal, atol=1e-9)


def test_pivot_z_matches_a_fresh_evaluation_and_two_force_fingers_give_zero():
    scene, m = _pivot_setup()
    # turning about end A, 0.1 rad: the line contact in rotation with its COR at the end
    pose = m.pose("A+", 0.1)
    fingers = m.finger_contacts(pose, m.torques["A+"])
    result = stability.evaluate(scene.contacts(pose, fingers, m.twist("A+", pose)), method="brute_force")
    assert result.z == pytest.approx(m.profiles["A+"][2], rel=1e-6) or result.z >= m.profiles["A+"][2] - 1e-9
    assert m.profiles["A+"][-1] == pytest.approx(0.1281, abs=2e-3)
    # The edge carries no moment about itself and a force-controlled finger with rank-3 J applies
    # a fixed force: held by two force-controlled fingers the object has z = 0 (or is not held).
    scene2, m2 = _pivot_setup("force", "force")
    pose = m2.pose("tilt_up", 0.1)
    fingers = m2.finger_contacts(pose, None)
    result = stability.evaluate(scene2.contacts(pose, fingers, tumble_twist(m2.edge)))
    assert not result.feasible or result.z == pytest.approx(0.0, abs=1e-9)


@pytest.fixture(scope="module")
def pivot_model():
    ms = load_mode_scenario(PIVOT)
    return ms, ModeModel(ms)


@pytest.fixture(scope="module")
def flip_model():
    ms = load_mode_scenario(FLIP)
    return ms, ModeModel(ms)


def test_pivot_walk_push_only_fails():
    ms = load_mode_scenario(PIVOT)
    import dataclasses

    push_only = dataclasses.replace(ms, modes=("push",))
    with pytest.raises(GrasplessError, match="no way to move|Expected some way to move"):
        ModeModel(push_only)


def _world_scene(ms):
    return Scene(ms.base.object, ms.base.environment, surface="rotation", half_lines=4)


def _check_pivot_segment(ms, seg):
    """Re-evaluate z at the plan's poses with a fresh scene in the object's frame; limits, reach."""
    scene = _world_scene(ms)
    z_seg = float(seg["z"])
    fingers = ms.pivot_fingers
    for phase_k, phase in enumerate(seg["phases"]):
        first = phase["first_pose"]
        last = seg["phases"][phase_k + 1]["first_pose"] if phase_k + 1 < len(seg["phases"]) else len(seg["poses"])
        bases = [pin.XYZQUATToSE3(np.array(b)) for b in phase["finger_bases"]]
        models = [load_finger(f.robot, base=b) for f, b in zip(fingers, bases)]
        for k in range(first, last, 2):
            pose = pin.XYZQUATToSE3(np.array(seg["poses"][k]))
            contacts = []
            for i, (f, fm) in enumerate(zip(fingers, models)):
                q = np.array(seg["fingers"][i]["q"][k])
                assert fm.within_limits(q)
                p = np.array(seg["fingers"][i]["p_in_object"])
                # the tip sphere touches the contact point (IK of the plan)
                tip = fm.forward(q)
                normal_world = pose.rotation @ scene.contact_normal(FingerContact(p))
                np.testing.assert_allclose(tip, pose.act(p) - fm.tip_radius * normal_world, atol=1e-5)
                torque = seg["fingers"][i]["torque_per_phase"][phase_k]
                contacts.append(FingerContact(p, finger=fm, friction=f.friction, q0=q) if f.control == "position" else
                                FingerContact(p, finger=fm, control="force", torque=torque, friction=f.friction, q0=q))
                assert not scene.finger_collisions(pose, fm, q)
            if phase["kind"] == "turn":
                end = pose.act(np.array(phase["end_in_object"]))
                omega_world = np.array([0, 0, 1.0 if phase["angle_rad"] >= 0 else -1.0])
                omega = pose.rotation.T @ omega_world
                twist = np.concatenate([np.cross(omega, -np.array(phase["end_in_object"])), omega])
                assert abs(end[2]) < 1e-9  # the end stays on the floor
            else:
                edge = np.array(seg["support"]["edge_in_object"])
                axis = (edge[1] - edge[0]) / np.linalg.norm(edge[1] - edge[0])
                twist = None  # tilts: every contact sticks; the sign does not matter
                omega = axis
                twist = np.concatenate([np.cross(omega, -edge[0]), omega])
            result = stability.evaluate(scene.contacts(pose, contacts, twist))
            assert result.feasible and result.z >= z_seg - 1e-6


@pytest.mark.parametrize("seed", SEEDS)
def test_pivot_walk_is_solved_by_pivoting(pivot_model, seed):
    """On a budget (3,000 work units, about 2.5 s here): counted, so the same plan under any load."""
    ms, model = pivot_model
    result = plan(ms, model=model, seed=seed, budget=3000)
    assert result.solved
    modes = result.modes()
    assert "pivot" in modes and "push" not in modes
    data = result.to_dict()
    assert data["final_pose_error"]["position_m"] <= ms.base.position_tolerance
    assert data["final_pose_error"]["yaw_rad"] <= ms.base.yaw_tolerance
    assert result.min_z >= ms.base.min_margin
    for seg in data["segments"]:
        _check_pivot_segment(ms, seg)


def test_a_cross_face_motion_uses_its_valid_option(flip_model):
    """A motion whose best-margin option leaves the bounds is made by its other option."""
    ms, model = flip_model
    start = [h for h, hold in enumerate(model.holds) if hold.face == model.face_of[ms.start_face.index]]
    goal = [h for h, hold in enumerate(model.holds) if hold.face == model.face_of[ms.goal_face.index]]
    a, b = (0.0, 0.0, 0.0, start[2]), (0.6, 0.0, 0.0, goal[0])
    s1, s2 = np.array(a[:3]), np.array(b[:3])
    t, choice = next((t, c) for t, c in model.faces[model.holds[a[3]].face].tumbles
                     if model.face_of[t.target] == model.holds[b[3]].face)
    # tumble first, then push on the goal face: the larger margin, but the push loops out of the bounds
    first = model._tumble_at(s1, model.holds[a[3]].face, model.holds[b[3]].face, t, choice)
    tumble_first = first + [model.continuous(model.holds[b[3]], first[-1].end, s2, 0.0)]
    motion = model.motion(a, b, RunContext())
    assert min(p.z for p in tumble_first) > motion.margin >= ms.base.min_margin
    assert not all(model.part_free(p) for p in tumble_first)
    assert motion.valid and [p.kind for p in motion.parts] == ["push", "rest", "tumble", "rest"]
    assert all(model.part_free(p) for p in motion.parts)
    np.testing.assert_allclose(motion.parts[-1].end, s2, atol=1e-9)


def test_a_mode_plan_is_collision_free_at_its_written_poses(flip_model, monkeypatch):
    """A push part of a mode plan is checked for collisions at the plan file's denser poses (half
    the collision step), as a push plan is: a push grazing an obstacle between two checks is not
    kept. Found by a review: only live z was checked there."""
    ms, model = flip_model
    start = [h for h, hold in enumerate(model.holds) if hold.face == model.face_of[ms.start_face.index]]
    goal = [h for h, hold in enumerate(model.holds) if hold.face == model.face_of[ms.goal_face.index]]
    states = [(0.0, 0.0, 0.0, start[2]), (0.6, 0.0, 0.0, goal[0])]
    assert model.written_free(states, RunContext())
    steps = []
    for fm in model.faces:
        def refuse_dense(motion, step=None, _free=fm.push.motion_is_free):
            steps.append(step)
            return step is None or step >= ms.base.collision_step or _free(motion, step)
        monkeypatch.setattr(fm.push, "motion_is_free", refuse_dense)
    assert model.written_free(states, RunContext())
    assert steps and all(step == pytest.approx(ms.base.collision_step / 2) for step in steps)
    for fm in model.faces:
        monkeypatch.setattr(fm.push, "motion_is_free", lambda motion, step=None: step is None)
    assert not model.written_free(states, RunContext())


@pytest.mark.parametrize("seed", SEEDS)
def test_flip_then_push_contains_a_tumble(flip_model, seed):
    """On a budget (3,000 work units, about 0.2 s here; the timed test took 10 s a seed)."""
    ms, model = flip_model
    result = plan(ms, model=model, seed=seed, budget=3000)
    assert result.solved
    assert "tumble" in result.modes()
    data = result.to_dict()
    assert data["final_pose_error"]["position_m"] <= ms.base.position_tolerance
    assert result.min_z >= ms.base.min_margin
    scene = _world_scene(ms)
    # the plan ends on the goal face (a tumble's poses stop just short of landing; its rest follows)
    assert model.faces[result.parts[-1].face].face.index == ms.goal_face.index
    last = pin.XYZQUATToSE3(np.array(data["segments"][-1]["poses"][-1]))
    # cos(FACE_CLEARANCE): a tumble's last pose is 1e-3 rad short of landing
    assert (last.rotation @ ms.goal_face.normal_in_object)[2] == pytest.approx(-1, abs=1e-6)
    for seg in data["segments"]:
        if seg["mode"] == "tumble":  # re-evaluate z along the tilt with the plan's finger points
            edge = np.array(seg["support"]["edge_in_object"])
            fingers = [FingerContact(f["p_in_object"], friction=f["friction"]) for f in seg["fingers"]]
            for pose7 in seg["poses"][::3]:
                pose = pin.XYZQUATToSE3(np.array(pose7))
                axis = pose.rotation.T @ (pose.rotation @ (edge[1] - edge[0]))
                axis /= np.linalg.norm(axis)
                problem = scene.contacts(pose, fingers, np.concatenate([np.cross(axis, -edge[0]), axis]))
                problem_rev = scene.contacts(pose, fingers, -np.concatenate([np.cross(axis, -edge[0]), axis]))
                z = max(stability.evaluate(problem).z if stability.evaluate(problem).feasible else -1,
                        stability.evaluate(problem_rev).z if stability.evaluate(problem_rev).feasible else -1)
                assert z >= min(float(seg["z"]) if seg["z"] != "inf" else math.inf, 1e9) - 1e-6 or z == math.inf
                assert all(c.second == "table" for c in scene.object_collisions(pose))
        elif seg["mode"] == "push":
            pose = pin.XYZQUATToSE3(np.array(seg["poses"][len(seg["poses"]) // 2]))
            pts = [FingerContact(p, friction=ms.base.pusher_friction) for p in seg["pusher"]["points_in_object"]]
            result_z = stability.evaluate(scene.contacts(pose, pts, seg["twist_in_object"]))
            assert result_z.z == pytest.approx(float(seg["z"]), rel=1e-6, abs=1e-9)


def _with_block(source, position, size=(0.05, 0.05, 0.05), **changes):
    import tomllib

    data = tomllib.loads(source.read_text())
    data["environment"]["obstacles"] = [{"name": "block", "shape": "box", "size": list(size),
                                         "pose": {"position": list(position)}, "friction": 0.5}]
    for path, value in changes.items():
        set_field(data, path.split("."), value)
    return load_mode_scenario(data, name="block.toml")


def test_pivot_fingers_are_checked_against_obstacles():
    """A block where the front finger's base stands (0.22 m ahead of the +x edge) but clear of the
    box: the pivot from there is refused for the finger, the same pivot elsewhere is free."""
    ms = _with_block(PIVOT, (0.27, 0.0, 0.025))
    model = ModeModel(ms)
    hold = next(h for h, x in enumerate(model.holds)
                if x.mode == "pivot" and model.faces[x.face].pivots[x.index].h @ [1, 0] > 0.99)
    for start, free in (((0.0, 0.0, 0.0), False), ((0.0, -0.35, 0.0), True)):
        s1 = np.array(start)
        part = model.continuous(model.holds[hold], s1, s1 + [0.05, 0.0, 0.0], 0.0)
        assert model._free(part.face, model._face_poses(part))  # the box alone never touches the block
        assert model._fingers_free(part) is free
        assert model.motion((*start, hold), (start[0] + 0.05, start[1], 0.0, hold), RunContext()).valid is free


def test_pivot_link_grid_moves_no_link_point_more_than_the_collision_step():
    """With collision_step 2 mm the z table's 9 samples (links moving up to 5.4 mm between two) are
    refined for the finger links' checks, IK solved again at each new value."""
    import tomllib

    data = tomllib.loads(PIVOT.read_text())
    set_field(data, ["planning", "collision_step"], 0.002)
    model = ModeModel(load_mode_scenario(data, name="fine.toml"))
    pm = next(p for fm in model.faces for p in fm.pivots)
    refined = 0
    for kind in PHASE_KINDS:
        values, configs = pm.link_grid(kind)
        table = pm.values(kind)[:len(values) and min(len(qs) for qs in pm.configurations[kind])]
        placements = [pm._placements(list(qs)) for qs in zip(*configs)]
        assert all(_link_motion(a, b) <= 0.002 + 1e-12 for a, b in zip(placements, placements[1:]))
        if len(values) > 1:
            assert values[0] == pytest.approx(table[0]) and values[-1] == pytest.approx(table[-1])
        refined += len(values) > len(table)
    assert refined >= 4  # the tilts and the turns the fingers can drive


def test_tumble_pushers_are_checked_against_obstacles():
    """A 1 cm block just behind the pusher point on the back face (its sphere's centre is at
    x = -0.06, 5 cm up) of a 10 cm cube tumbled over +x: the object clears it, the sphere does not."""
    ms = _with_block(FLIP, (-0.0625, 0.0, 0.05), size=(0.01, 0.01, 0.01), **{"object.size": [0.1, 0.1, 0.1],
                                                                             "planning.turning_radius": 0.3})
    model = ModeModel(ms)
    k = model.face_of[ms.start_face.index]
    t, choice = next((t, c) for t, c in model.faces[k].tumbles if model.all_faces[t.target].label == "+x")
    np.testing.assert_allclose(sorted(f.p_in_object[0] for f in choice.fingers), [-0.05, 0.0], atol=1e-12)
    for start, free in (((0.0, 0.0, 0.0), False), ((0.0, 0.3, 0.0), True)):
        s1 = np.array(start)
        part = model._tumble_at(s1, k, model.face_of[t.target], t, choice)[1]
        assert model._free(part.face, model._face_poses(part))
        assert model._pushers_free(part) is free
