"""Tumbles and pivots evaluated live on terrain (planner.models.tumble.live_tumble and
planner.models.pivot_live through ModeModel): on a friction patch and on a ramp against
independent flat-table computations, near an obstacle where the tables refused them, the
tip_onto_platform scenario and a pivot walk over a patch planned on budgets, and their plan
files' forces."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pinocchio as pin
import pytest

import robots
import stability
from conftest import ROOT, assert_forces_balance
from planner import load_mode_scenario
from planner.geometry import faces as fc
from planner.geometry.planar import compose, se3
from planner.models.modes import ModeModel
from planner.models.pivot import pivot_models
from planner.models.tumble import live_tumble, tumble_profile
from planner.plans.plan import plan
from robots import FingerContact
from robots.terrain import up_to

SCENARIOS = ROOT / "examples" / "scenarios"
PLATFORM = 0.04  # [m] tip_onto_platform's step
Z_PUSH = 0.7366131658  # the box lying flat pushed straight (on the floor or the platform)


def _doc(name: str) -> dict:
    return tomllib.loads((SCENARIOS / name).read_text())


def _stand_and_lie(ms, model):
    """The start's (standing) and the goal's (lying) face indices, and the tumble between them."""
    stand, flat = (model.face_of[f.index] for f in (ms.start_face, ms.goal_face))
    t, choice = next((t, c) for t, c in model.faces[stand].tumbles if model.face_of[t.target] == flat)
    return stand, flat, t, choice


def _one_finger(choice) -> list[FingerContact]:
    """One of the tumble's points alone: z is finite along much of the tilt (two points give inf)."""
    return [dataclasses.replace(choice.fingers[0])]


def test_a_live_tumble_on_a_patch_equals_the_flat_tumble_on_a_table_of_its_friction():
    """stand_up_the_ramp's box standing on a patch of μ 0.3 far from the ramp: the live tumble
    (whole scene: table μ 0.5, the patch, the ramp and platform out of reach) with one pusher point
    has, at every angle, the z of the plain table tumble (tumble_profile, no patches, no live code)
    on a table of μ 0.3, to 1e-9; and not that of the table's μ 0.5. Through the model the tumble
    is live there (not the table's) and its z is the live profile's."""
    doc = _doc("stand_up_the_ramp.toml")
    doc["environment"]["table"]["patches"] = [
        {"name": "mat", "friction": 0.3, "polygon": [[-0.25, -0.25], [0.25, -0.25], [0.25, 0.25], [-0.25, 0.25]]}]
    ms = load_mode_scenario(doc)
    model = ModeModel(ms)
    stand, flat, t, choice = _stand_and_lie(ms, model)
    fingers = _one_finger(choice)
    scene = model._rest_scenes[stand]
    start = model.frame_pose(stand, (0.0, 0.0, 0.0))
    lt = live_tumble(scene, start, t.edge, fingers, choice.profile.angles, ms.base.collision_step)
    assert len(lt.pivots) == 1 and lt.landed is not None
    fobj = model.faces[stand].object
    rest = fc.pose3(fobj, (0.0, 0.0, 0.0), 0.0)
    for mu, same in ((0.3, True), (0.5, False)):
        table = robots.Environment(robots.Table(mu, 0.0), (), ms.base.environment.gravity)
        plain = tumble_profile(dataclasses.replace(ms.base.scene, object=fobj, environment=table), rest, t.edge,
                               fingers, len(choice.profile.angles))
        finite = np.isfinite(plain.z)
        assert finite.sum() >= 3  # something to compare
        if same:
            np.testing.assert_array_equal(np.isfinite(lt.profile.z), finite)
            np.testing.assert_allclose(lt.profile.z[finite], plain.z[finite], rtol=1e-9, atol=1e-12)
        else:
            assert np.nanmax(np.abs(lt.profile.z[finite] - plain.z[finite])) > 1e-3  # μ 0.3 holds less
    part = model._tumble_at(np.zeros(3), stand, flat, t, choice)[1]
    assert part.live is not None and part.z == part.live.profile.min_z == choice.profile.min_z  # inf: two points


def test_a_live_tumble_on_the_ramp_equals_the_flat_tumble_under_tilted_gravity():
    """On the 10° ramp the box settles tilted (A(n)); its live tumble with one pusher point equals,
    to 1e-9 at every angle, the plain table tumble of a world turned with the ramp: a flat table of
    the ramp's μ and gravity A(n)ᵀ g. Its landing is the box lying on the ramp (its settled pose
    there, tilted by the ramp's slope)."""
    ms = load_mode_scenario(_doc("stand_up_the_ramp.toml"))
    model = ModeModel(ms)
    stand, flat, t, choice = _stand_and_lie(ms, model)
    fingers = _one_finger(choice)
    start = model.frame_pose(stand, (0.8, 0.0, 0.0))
    n = np.asarray(start.rotation)[:, 2]
    assert math.degrees(math.acos(n[2])) == pytest.approx(10.0, abs=1e-4)
    lt = live_tumble(model._rest_scenes[stand], start, t.edge, fingers, choice.profile.angles, ms.base.collision_step)
    fobj = model.faces[stand].object
    gravity = up_to(n).T @ np.asarray(ms.base.environment.gravity)
    turned = robots.Environment(robots.Table(0.5, 0.0), (), gravity)
    plain = tumble_profile(dataclasses.replace(ms.base.scene, object=fobj, environment=turned),
                           fc.pose3(fobj, (0.0, 0.0, 0.0), 0.0), t.edge, fingers, len(choice.profile.angles))
    finite = np.isfinite(plain.z)
    assert finite.sum() >= 3 and np.isfinite(plain.z).tolist() == np.isfinite(lt.profile.z).tolist()
    np.testing.assert_allclose(lt.profile.z[finite], plain.z[finite], rtol=1e-9, atol=1e-12)
    land = model._tumble_at(np.array([0.8, 0.0, 0.0]), stand, flat, t, choice)[1].end
    lying = model.frame_pose(flat, land)
    assert math.acos(np.asarray(lying.rotation)[2, 2]) == pytest.approx(math.acos(n[2]), abs=1e-9)


def test_a_tumble_next_to_the_platform_is_now_evaluated_where_it_was_refused():
    """tip_onto_platform's box standing 4 cm from the step: the tables refused this tumble (-inf
    within the object's reach of an obstacle); live it turns about its floor edge until its side
    face meets the platform's corner, then about that corner, and lands lying on the platform
    (COM 4 cm above it), z inf (two position-controlled points; one point: finite values, the same
    through the scene's contacts as a problem built at that pose by hand). A tumble away from the
    platform there lands on the floor, one pivot, the table's z."""
    ms = load_mode_scenario(SCENARIOS / "tip_onto_platform.toml")
    model = ModeModel(ms)
    stand, flat, t, choice = _stand_and_lie(ms, model)
    at = np.array([0.22, 0.0, 0.0])
    assert not model.on_open_ground([model.frame_pose(stand, at)])
    rest, tumble, landed = model._tumble_at(at, stand, flat, t, choice)
    assert tumble.live is not None and [p.body for p in tumble.live.pivots] == ["support", "platform"]
    assert tumble.z == math.inf and rest.z > 0 and landed.z > 0
    pose = model.frame_pose(flat, tumble.end)
    assert float(pose.translation[2]) == pytest.approx(PLATFORM + 0.04, abs=1e-9)
    corner = tumble.live.pivots[1]
    # the side face meets the corner (x = 0.3, z = 0.04) when its plane passes through it
    edge_x = 0.22 + 0.04
    assert corner.start == pytest.approx(math.pi / 2 - math.atan2(PLATFORM, 0.3 - edge_x), abs=1e-9)
    assert np.asarray(corner.pose.act(corner.point_in_object))[[0, 2]] == pytest.approx([0.3, PLATFORM], abs=1e-9)
    assert model._free(stand, model._face_poses(tumble)) and model._pushers_free(tumble)
    # one finger: z from the scene's contacts equals the problem at that pose
    scene = model._rest_scenes[stand]
    one = _one_finger(choice)
    lt = live_tumble(scene, model.frame_pose(stand, at), t.edge, one, choice.profile.angles, ms.base.collision_step)
    for angle, z in zip(lt.profile.angles, lt.profile.z):
        problem = scene.contacts(lt.pose(float(angle)), one, lt.twist(float(angle)),
                                 robots.ContactRequest(leaving="drop"))
        result = stability.evaluate(problem)
        assert (result.z if result.feasible else math.nan) == pytest.approx(z, rel=1e-12, nan_ok=True)
    away = next((u, c) for u, c in model.faces[stand].tumbles if u is not t)
    parts = model._tumble_at(at, stand, model.face_of[away[0].target], *away)
    assert parts[1].live is not None and len(parts[1].live.pivots) == 1 and parts[1].z == away[1].profile.min_z
    assert parts[1].end == pytest.approx(compose(at, away[0].transform), abs=1e-9)


def test_the_box_is_tipped_onto_the_platform_and_pushed_there(tipped):
    """tip_onto_platform planned on a budget: the plan tumbles the box onto the platform (the
    tumble's second pivot the platform's corner) and pushes it there to the goal; min z the push
    lying flat (0.7366, the tumble inf and the rests above it). The plan file is written, the
    tumble's poses ending on the platform."""
    ms, result = tipped
    assert result.solved and result.modes() == ["tumble", "push"]
    assert 0.70 < result.min_z < 0.75 and result.min_z == pytest.approx(Z_PUSH, rel=1e-6)
    tumble = next(p for p in result.parts if p.kind == "tumble")
    assert tumble.live is not None and tumble.live.pivots[-1].body == "platform"
    model = result.model
    lying = model.frame_pose(model.face_of[ms.goal_face.index], tumble.end)
    assert float(lying.translation[2]) == pytest.approx(PLATFORM + 0.04, abs=1e-9)
    doc = result.to_dict()
    segment = next(s for s in doc["segments"] if s["mode"] == "tumble")
    assert segment["poses"][-1][2] > PLATFORM + 0.039  # the last written pose 1e-3 rad short of landing


# --- the tumble's plan file, live --------------------------------------------------------------


@pytest.fixture(scope="module")
def tipped():
    """tip_onto_platform planned on a budget (seed 1, 1000 work units)."""
    ms = load_mode_scenario(SCENARIOS / "tip_onto_platform.toml")
    return ms, plan(ms, seed=1, budget=1000, time_limit=120)


def test_the_live_tumbles_plan_file_has_its_own_forces(tipped):
    """The plan file of tip_onto_platform's live tumble writes the problems of its own poses and
    twists in the whole scene: at every pose the nominal forces balance gravity, and once it has
    rolled onto the platform's corner the contact points include that corner's line (the table's
    tumble about the floor edge at the origin has none there)."""
    ms, result = tipped
    tumble = next(p for p in result.parts if p.kind == "tumble")
    segment = next(s for s in result.to_dict()["segments"] if s["mode"] == "tumble")
    assert_forces_balance(segment, ms.base.object.mass * float(np.linalg.norm(ms.base.environment.gravity)))
    model = result.model
    r = model.faces[tumble.face].face.rotation.T  # face frame -> object frame
    corner = tumble.live.pivots[1]
    rolled = [k for k, a in enumerate(segment["angles_rad"]) if a > corner.start + 1e-6]
    assert rolled
    axis = r @ tumble.live.edge.axis_in_object
    for k in rolled:
        d = np.array([p for c in segment["forces"][k]["contacts"] for p in c["points_in_object"]]) \
            - r @ corner.point_in_object
        assert np.linalg.norm(d - np.outer(d @ axis, axis), axis=1).min() < 1e-6
    assert segment["weakest"]["z"] == segment["z"] == "inf"


# --- live pivots ---------------------------------------------------------------------------------


def _pivot_walk(patch_mu: float | None = None, wall: bool = False):
    """pivot_walk with live stability, a patch of μ ``patch_mu`` over the whole bounds, or a wall
    along +y (x 0.1 ± 0.2, y 0.135 .. 0.185: 8.5 cm from the box at the origin, within its reach)."""
    doc = _doc("pivot_walk.toml")
    doc["planning"]["stability"] = "live"
    if patch_mu is not None:
        doc["environment"]["table"]["patches"] = [
            {"name": "mat", "friction": patch_mu, "polygon": [[-0.4, -0.5], [0.8, -0.5], [0.8, 0.5], [-0.4, 0.5]]}]
    if wall:
        doc["environment"]["obstacles"] = [{"name": "wall", "shape": "box", "size": [0.4, 0.05, 0.3],
                                            "pose": {"position": [0.1, 0.16, 0.15]}, "friction": 0.5}]
    ms = load_mode_scenario(doc)
    return ms, ModeModel(ms)


def _table_pivots(ms, model, face: int, mu: float):
    """The pivot models (tables) of ``face`` built on a plain table of μ ``mu`` (no patch, no live
    code), by edge name."""
    table = robots.Environment(robots.Table(mu, 0.0), (), ms.base.environment.gravity)
    scene = dataclasses.replace(model.faces[face].scene, environment=table)
    return {m.edge.name: m for m in pivot_models(scene, 0.0, ms.pivot_fingers, ms.pivot_tilt, ms.pivot_max_turn,
                                                 ms.pivot_samples)}


def test_a_live_pivot_on_a_patch_equals_the_tables_of_its_friction():
    """pivot_walk on a patch over the whole table: every phase of a walk (0.3 m, 0.1 m aside, a
    1 rad turn) is live. A patch of the table's μ (0.9) gives the table's z at every phase to
    1e-9; a patch of μ 0.5 gives, at every phase, the z of the same edge's tables built on a
    plain table of μ 0.5 (pivot_models, no patch, no live code), to 1e-9, and not the table's."""
    goal = np.array([0.3, 0.1, 1.0])
    for mu in (0.9, 0.5):
        ms, model = _pivot_walk(mu)
        hold = next(h for h in model.holds if h.mode == "pivot")
        pm = model.faces[hold.face].pivots[hold.index]
        part = model.continuous(hold, np.zeros(3), goal, 0.0)
        assert part.live_phases is not None and all(lp is not None for lp in part.live_phases)
        plain = _table_pivots(ms, model, hold.face, mu)[pm.edge.name]
        live = [lp.margin(p.angle) for p, lp in zip(part.pivot.phases, part.live_phases)]
        expected = [plain.phase_margin(p.kind, p.angle) for p in part.pivot.phases]
        np.testing.assert_allclose(live, expected, rtol=1e-9)
        assert part.z == pytest.approx(min(expected), rel=1e-9)
        if mu == 0.9:
            assert part.z == pytest.approx(part.pivot.margin, rel=1e-9)
        else:
            assert abs(part.z - part.pivot.margin) > 1e-3
        assert all(lp.evaluations > 0 for lp in part.live_phases)  # the edge on the patch: evaluated


def test_a_pivot_next_to_a_wall_is_evaluated_where_it_was_refused():
    """pivot_walk with a wall 8.5 cm beside the box: a walk 0.1 m along +x about the edge that
    tilts the box along -x (parallel to the wall, its fingers clear of it) is within the box's
    reach of the wall (the tables refused it: -inf), now live: finite, its
    poses and finger links free. z at the weakest sample equals a problem built there by hand
    (the fingers loaded at the phase's own bases, τ₀ = J(q₀)ᵀ f at the phase's start)."""
    ms, model = _pivot_walk(wall=True)
    k = model.face_of[ms.start_face.index]
    hold = next(h for h in model.holds if h.mode == "pivot" and h.face == k
                and model.faces[k].pivots[h.index].h @ np.array([-1.0, 0.0]) > 0.999)
    pm = model.faces[k].pivots[hold.index]
    part = model.continuous(hold, np.zeros(3), np.array([0.1, 0.0, 0.0]), 0.0)
    assert not model.on_open_ground(model._face_poses(part))
    assert part.live_phases is not None and 0 < part.z < math.inf and model.part_free(part)
    i = int(np.argmin([lp.margin(p.angle) if lp is not None else math.inf
                       for p, lp in zip(part.pivot.phases, part.live_phases)]))
    phase, lp = part.pivot.phases[i], part.live_phases[i]
    assert lp.margin(phase.angle) == part.z
    value = lp.weakest_value(phase.angle)
    sample = int(np.argmin(np.abs(pm.values(phase.key) - value)))
    frame = se3(phase.start)
    scene = model.whole_scene(k)
    start, pose = frame * pm.pose(phase.key, float(pm.values(phase.key)[0])), frame * pm.pose(phase.key, value)
    fingers = []
    for f, (p, inward) in zip(pm.fingers, pm.contacts):
        finger = robots.load_finger(f.robot, base=frame * pm.hold * pin.SE3(np.eye(3), np.asarray(f.base_in_hold)))
        if f.control == "position":
            fingers.append(FingerContact(p, finger=finger, friction=f.friction, q0=f.q0))
            continue
        pressing = FingerContact(p, finger=finger, control="force", force=f.force * inward, friction=f.friction,
                                 q0=f.q0)
        q = scene.finger_configuration(start, pressing)
        offset = np.asarray(start.rotation) @ (finger.tip_radius * scene.contact_normal(pressing))
        fingers.append(FingerContact(p, finger=finger, control="force", friction=f.friction, q0=f.q0,
                                     torque=finger.torques(q, f.force * inward, start, offset)))
    twist = pm.twist(phase.key, pose)
    result = stability.evaluate(scene.contacts(pose, fingers, twist))
    assert result.feasible and result.z == pytest.approx(lp.z[sample], rel=1e-9)
    assert np.minimum.accumulate(lp.z)[sample] == part.z


def test_a_pivot_walk_over_a_patch_of_lower_friction_is_planned_live():
    """pivot_walk with a mat of μ 0.5 across its route (x 0.1 .. 0.3), planned on a budget: the
    plan pivots over the mat with phases evaluated live, its z the least of its phases' (live or
    the table's); the plan file's forces balance gravity at every pose and its weakest z is the
    pivot's."""
    doc = _doc("pivot_walk.toml")
    doc["planning"]["stability"] = "live"
    doc["environment"]["table"]["patches"] = [
        {"name": "mat", "friction": 0.5, "polygon": [[0.1, -0.2], [0.3, -0.2], [0.3, 0.3], [0.1, 0.3]]}]
    ms = load_mode_scenario(doc)
    result = plan(ms, seed=1, budget=50, time_limit=120)
    assert result.solved and result.modes() == ["pivot"]
    model = result.model
    pivots = [p for p in result.parts if p.kind == "pivot"]
    assert any(p.live_phases is not None for p in pivots)
    for p in pivots:
        pm = model.faces[p.face].pivots[p.hold.index]
        live = p.live_phases or (None,) * len(p.pivot.phases)
        assert p.z == min(pm.phase_margin(ph.kind, ph.angle) if lp is None else lp.margin(ph.angle)
                          for ph, lp in zip(p.pivot.phases, live))
    assert result.min_z >= ms.base.min_margin
    weight = ms.base.object.mass * float(np.linalg.norm(ms.base.environment.gravity))
    for segment in result.to_dict()["segments"]:
        assert_forces_balance(segment, weight)
        assert segment["weakest"]["z"] == segment["z"]


def test_a_pivot_on_the_ramp_is_refused():
    """A pivot must start resting flat on the table (its hold frame and turn axis are the table's):
    on stand_up_the_ramp's ramp the box settles tilted and on the platform above the table, so a
    pivot there is refused; on the floor at the ramp's foot (within reach) and on open floor it
    is not."""
    ms = load_mode_scenario(_doc("stand_up_the_ramp.toml"))
    model = ModeModel(ms)
    flat = model.face_of[ms.goal_face.index]
    assert not model.pivot_on_table(flat, (0.8, 0.0, 0.0))  # on the ramp
    assert not model.pivot_on_table(flat, (1.35, 0.0, 0.0))  # on the platform
    near = (0.4, 0.0, 0.0)  # on the floor, the ramp's foot within reach
    assert not model.on_open_ground([model.frame_pose(flat, near)]) and model.pivot_on_table(flat, near)
    assert model.pivot_on_table(flat, (0.0, 0.0, 0.0))
