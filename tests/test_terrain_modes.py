"""Tumbles evaluated live on terrain (planner.models.tumble.live_tumble through ModeModel): on a
friction patch and on a ramp against independent flat-table computations, near an obstacle where
the tables refused them, and the tip_onto_platform scenario planned on a budget."""

from __future__ import annotations

import dataclasses
import math
import tomllib

import numpy as np
import pytest

import robots
import stability
from conftest import ROOT
from planner import load_mode_scenario
from planner.geometry import faces as fc
from planner.geometry.planar import compose
from planner.models.modes import ModeModel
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


def test_the_box_is_tipped_onto_the_platform_and_pushed_there():
    """tip_onto_platform planned on a budget: the plan tumbles the box onto the platform (the
    tumble's second pivot the platform's corner) and pushes it there to the goal; min z the push
    lying flat (0.7366, the tumble inf and the rests above it). The plan file is written, the
    tumble's poses ending on the platform."""
    ms = load_mode_scenario(SCENARIOS / "tip_onto_platform.toml")
    result = plan(ms, seed=1, budget=1000, time_limit=120)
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
