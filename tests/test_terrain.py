"""Terrain: resting poses on ramps, platforms and creases, pushes up and down slopes, friction patches."""

from __future__ import annotations

import math
import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import stability
from robots import (ContactRequest, Environment, FrictionPatch, Leaving, Obstacle, RigidObject, Scene, Table, box,
                    convex, load_scene)
from robots.terrain import split_by_patches
from stability import ContactKind, PointContact
from stability.errors import GrasplessError

CUBE = RigidObject.from_shape(box([0.2, 0.2, 0.2]), 1.0)


def wedge(x0: float, length: float, height: float, width: float = 0.7) -> convex:
    """A ramp rising along +x from the floor at x0 to ``height`` [m] at x0 + length."""
    w = width / 2
    return convex([[x0, -w, 0], [x0 + length, -w, 0], [x0 + length, -w, height],
                   [x0, w, 0], [x0 + length, w, 0], [x0 + length, w, height]])


def slope_scene(degrees: float, obj: RigidObject = CUBE, friction: float = 0.4) -> Scene:
    """A tilted box as the only support (its top face through the origin, rising along +x)."""
    rotation = pin.rpy.rpyToMatrix(0, -math.radians(degrees), 0)
    slope = Obstacle("slope", box([4, 4, 0.2]), pin.SE3(rotation, rotation @ np.array([0, 0, -0.1])), friction)
    return Scene(obj, Environment(None, (slope,)), surface="rotation")


def pusher(obj: RigidObject, height: float, spacing: float, sign: int = 1) -> tuple[PointContact, ...]:
    """Two pusher points on the face behind the push (+x for sign 1), ``height`` [m] above the COM."""
    back = -sign * float(obj.shape.vertices[:, 0].max())
    return tuple(PointContact(ContactKind.POSITION_FINGER, np.array([back, s * spacing / 2, height]),
                              np.array([sign * 1.0, 0, 0]), 0.5, 12) for s in (-1, 1))


def push_z(scene: Scene, height: float = 0.0, spacing: float = 0.1, sign: int = 1) -> float:
    rest = scene.rest_pose(0.0, 0.0, 0.0)
    request = ContactRequest(Leaving.DROP, pusher(scene.object, height, spacing, sign), follow=True)
    problem = scene.contacts(rest.pose, twist=[sign, 0, 0, 0, 0, 0], request=request)
    result = stability.evaluate(problem)
    return result.z if result.feasible else -math.inf


def test_rest_on_the_flat_table_is_the_table_pose():
    scene = Scene(CUBE, Environment(Table(0.4)), surface="rotation")
    rest = scene.rest_pose(0.3, -0.2, 0.7)
    c, s = math.cos(0.7), math.sin(0.7)
    assert np.asarray(rest.pose.rotation) == pytest.approx(np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]]), abs=1e-15)
    assert np.asarray(rest.pose.translation) == pytest.approx([0.3, -0.2, 0.1], abs=1e-15)
    assert rest.bodies == ("table",) and rest.sole_body == 0
    (support,) = rest.supports  # known without coal: the whole bottom face
    assert [s.points_in_object.tolist() for s in scene.supports(rest.pose)] == [support.points_in_object.tolist()]


@pytest.mark.parametrize("degrees", [10.0, 20.0, 35.0])
def test_rest_on_a_slope_lies_flat_on_it(degrees):
    scene = slope_scene(degrees)
    rest = scene.rest_pose(0.05, 0.02, 0.3)
    t = math.radians(degrees)
    normal = np.array([-math.sin(t), 0.0, math.cos(t)])
    rotation, centre = np.asarray(rest.pose.rotation), np.asarray(rest.pose.translation)
    assert rotation[:, 2] == pytest.approx(normal, abs=1e-12)  # the object's z axis is the slope's normal
    assert centre[:2] == pytest.approx([0.05, 0.02], abs=1e-15)  # the COM's x, y kept
    bottom = CUBE.shape.vertices[CUBE.shape.vertices[:, 2] < 0] @ rotation.T + centre
    assert bottom @ normal == pytest.approx(np.zeros(4), abs=1e-12)  # the bottom face on the plane
    assert rest.bodies == ("slope",)


def test_steeper_than_the_support_limit_is_a_wall_not_a_floor():
    scene = slope_scene(50.0)
    rest = scene.rest_pose(0.0, 0.0, 0.0)
    assert rest.pose is None and "nothing" in rest.reason


def test_across_a_ramp_foot_the_object_rests_on_both():
    """At a concave crease neither plane alone holds the cube without overlap: it tilts about the
    crease until its bottom face touches the floor with its back edge and the ramp with its front."""
    ramp = Obstacle("ramp", wedge(0.6, 0.6, 0.6 * math.tan(math.radians(10))), pin.SE3.Identity(), 0.4)
    scene = Scene(CUBE, Environment(Table(0.4), (ramp,)), surface="rotation")
    rest = scene.rest_pose(0.55, 0.0, 0.0)
    assert set(rest.bodies) == {"table", "ramp"}
    pitch = -pin.rpy.matrixToRpy(rest.pose.rotation)[1]
    assert 0.0 < pitch < math.radians(10)
    supports = scene.supports(rest.pose)
    assert sorted((s.body, len(s.points_in_object)) for s in supports) == [("ramp", 2), ("table", 2)]
    # Uphill across the crease the pusher presses harder than on the flat; both contacts slide.
    flat = push_z(Scene(CUBE, Environment(Table(0.4)), surface="rotation"), -0.05)
    problem = scene.contacts(rest.pose, twist=[1, 0, 0, 0, 0, 0],
                             request=ContactRequest(leaving=Leaving.DROP, follow=True, extra=pusher(CUBE, -0.05, 0.1)))
    assert len(problem.surfaces) == 2 and abs(problem.twist[4]) > 0.1  # the object pitches as it climbs
    assert stability.evaluate(problem).z > flat


def test_pushing_uphill_raises_z_and_downhill_lowers_it():
    """The issue's measurement (a tilted box the only support, a two-point pusher behind a 20 cm
    cube, μ 0.4 on the slope, 0.5 at the pusher): 1.14 flat, 1.62 / 2.04 uphill at 10° / 20°,
    0.63 / 0.096 downhill, and no equilibrium downhill at 25° (the box runs away from the pusher)."""
    up = [push_z(slope_scene(d)) for d in (0, 10, 20, 25)]
    down = [push_z(slope_scene(d), sign=-1) for d in (0, 10, 20, 25)]
    assert up == pytest.approx([1.13912, 1.61633, 2.04443, 2.23593], rel=1e-4)
    assert down[:3] == pytest.approx([1.13912, 0.62730, 0.09642], rel=1e-4) and down[3] == -math.inf


def test_a_tall_box_tips_when_pushed_at_or_above_its_com():
    tall = RigidObject.from_shape(box([0.1, 0.1, 0.3]), 1.0)
    scene = slope_scene(0.0, tall)
    low = [push_z(scene, h, 0.05) for h in (-0.1, -0.05)]
    assert low == pytest.approx([0.73454, 0.88808], rel=1e-4)
    assert push_z(scene, 0.0, 0.05) <= 1e-9  # at the COM's height: at the tipping point
    assert push_z(scene, 0.05, 0.05) == -math.inf and push_z(scene, 0.1, 0.05) == -math.inf


def test_off_a_platform_edge_the_object_has_no_stable_rest():
    platform = Obstacle("platform", box([0.6, 0.6, 0.1]), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.05])), 0.4)
    scene = Scene(CUBE, Environment(Table(0.4), (platform,)), surface="rotation")
    on = scene.rest(0.2, 0.0, 0.0)
    assert on.stable and on.bodies == ("platform",) and np.asarray(on.pose.translation)[2] == pytest.approx(0.2)
    hanging = scene.rest(0.31, 0.0, 0.0)  # the COM 1 cm beyond the edge: it would tip off
    assert not hanging.stable and "platform" in hanging.reason
    beside = scene.rest(0.45, 0.0, 0.0)  # clear of the platform: on the floor, against nothing
    assert beside.stable and beside.bodies == ("table",)


def test_where_a_spire_stands_there_is_no_rest():
    """A spire (faces steeper than any support) where the COM would be: no pose rests there."""
    spire = Obstacle("spire", convex([[-0.1, -0.1, 0], [0.1, -0.1, 0], [0.1, 0.1, 0], [-0.1, 0.1, 0], [0, 0, 1.0]]),
                     pin.SE3.Identity(), 0.4)
    scene = Scene(CUBE, Environment(Table(0.4), (spire,)), surface="rotation")
    rest = scene.rest(0.05, 0.0, 0.0)
    assert rest.pose is None and not rest.stable and rest.reason.endswith("without overlapping 'spire'")
    assert scene.rest(0.5, 0.0, 0.0).stable  # clear of it: on the floor


def test_on_top_of_a_wall_is_a_rest_too():
    """Every upward face supports: the top of a 1 m wall under the COM holds the cube up there
    (a motion cannot get it there: its height would jump, see the live model's motion check)."""
    wall = Obstacle("wall", box([0.3, 2.0, 1.0]), pin.SE3(np.eye(3), np.array([0.0, 0.0, 0.5])), 0.4)
    scene = Scene(CUBE, Environment(Table(0.4), (wall,)), surface="rotation")
    rest = scene.rest(0.0, 0.0, 0.0)
    assert rest.stable and rest.bodies == ("wall",) and np.asarray(rest.pose.translation)[2] == pytest.approx(1.1)


def test_follow_leaves_a_flat_push_unchanged_bit_for_bit():
    scene = Scene(CUBE, Environment(Table(0.4)), surface="rotation")
    pose = scene.rest_pose(0.1, 0.2, 0.3).pose
    twist = np.array([1.0, 0.0, 0.0, 0.0, 0.0, 0.7])  # an arc pushed from the -x face
    a = scene.contacts(pose, twist=twist, request=ContactRequest(follow=True, extra=pusher(CUBE, 0.0, 0.1)))
    b = scene.contacts(pose, twist=twist, request=ContactRequest(extra=pusher(CUBE, 0.0, 0.1)))
    assert a.twist.tobytes() == b.twist.tobytes()
    assert stability.evaluate(a).z == stability.evaluate(b).z > 0


# --- friction patches ---------------------------------------------------------------------------------

ICE = FrictionPatch("ice", [[0.0, -1.0], [1.0, -1.0], [1.0, 1.0], [0.0, 1.0]], 0.05)


def test_on_a_patch_the_support_has_its_friction():
    patched = Scene(CUBE, Environment(Table(0.4, 0.0, (ICE,))), surface="rotation")
    icy = Scene(CUBE, Environment(Table(0.05)), surface="rotation")
    pose = patched.rest_pose(0.5, 0.0, 0.2).pose
    (support,) = patched.supports(pose)
    assert support.friction == 0.05 and support.body == "table:ice"
    twist = [1, 0, 0, 0, 0, 0]
    z = stability.evaluate(patched.contacts(pose, twist=twist, request=ContactRequest(extra=pusher(CUBE, 0.0, 0.1)))).z
    assert z == pytest.approx(stability.evaluate(icy.contacts(pose, twist=twist,
                                                              request=ContactRequest(extra=pusher(CUBE, 0.0, 0.1)))).z,
                              rel=1e-12)


def test_a_support_across_a_patch_edge_is_cut_in_two():
    scene = Scene(CUBE, Environment(Table(0.4, 0.0, (ICE,))), surface="rotation")
    pose = scene.rest_pose(0.03, 0.0, 0.0).pose  # 7 cm of the cube's 20 on the table, 13 on the ice
    supports = sorted(scene.supports(pose), key=lambda s: s.friction)
    assert [(s.body, s.friction) for s in supports] == [("table:ice", 0.05), ("table", 0.4)]
    widths = [float(np.ptp(s.points_in_object[:, 0])) for s in supports]
    assert widths == pytest.approx([0.13, 0.07], abs=1e-12)
    z = stability.evaluate(scene.contacts(pose, twist=[1, 0, 0, 0, 0, 0],
                                          request=ContactRequest(extra=pusher(CUBE, 0.0, 0.1)))).z
    assert math.isfinite(z) and z > 0


def test_split_by_patches_conserves_area():
    square = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    corner = FrictionPatch("corner", [[0.2, 0.1], [2.0, 0.1], [2.0, 2.0], [0.2, 2.0]], 0.1)
    pieces = split_by_patches(square, (corner,), 0.4, 1e-12)

    def area(p):
        x, y = p[:, 0], p[:, 1]
        return 0.5 * abs(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    inside = [p for p, mu, name in pieces if name == "corner"]
    assert len(inside) == 1 and area(inside[0]) == pytest.approx(0.3 * 0.4, abs=1e-15)
    assert sum(area(p) for p, _, _ in pieces) == pytest.approx(1.0, abs=1e-15)
    segment = split_by_patches(np.array([[-0.5, 0.3], [0.5, 0.3]]), (corner,), 0.4, 1e-12)
    assert sorted((round(float(np.ptp(p[:, 0])), 12), mu) for p, mu, _ in segment) == [(0.3, 0.1), (0.7, 0.4)]


@pytest.mark.parametrize("patches, field, words", [
    ([FrictionPatch("a", [[0, 0], [1, 0], [1, 1], [0, 1]], 0.1), FrictionPatch("b", [[0.5, 0.5], [2, 0.5], [2, 2]], 0.1)],
     "patches[1].polygon", "do not overlap"),
    ([FrictionPatch("a", [[0, 0], [1, 0], [1, 1]], 0.1), FrictionPatch("a", [[2, 0], [3, 0], [3, 1]], 0.1)],
     "patches[1].name", "distinct"),
])
def test_overlapping_or_twice_named_patches_are_refused(patches, field, words):
    with pytest.raises(GrasplessError, match=words) as info:
        Table(0.4, 0.0, tuple(patches))
    assert info.value.field == field


def test_patches_may_share_an_edge():
    Table(0.4, 0.0, (FrictionPatch("a", [[0, 0], [1, 0], [1, 1], [0, 1]], 0.1),
                     FrictionPatch("b", [[1, 0], [2, 0], [2, 1], [1, 1]], 0.2)))


@pytest.mark.parametrize("polygon, words", [
    ([[0, 0], [1, 0], [0.2, 0.2], [0, 1]], "non-convex"),
    ([[0, 0], [1, 0]], "at least 3 corners"),
    ([[0, 0], [1, 0], [2, 0]], "non-collinear"),
    ([[0, 0], [1, 0], [math.nan, 1]], "finite"),
    ([[0, 0], [1, 0], [1, 1], [0, 1], [1, 0], [0, 0]], "non-collinear|winds|convex"),
])
def test_bad_patch_polygons_are_refused(polygon, words):
    with pytest.raises(GrasplessError, match=words) as info:
        FrictionPatch("p", polygon, 0.1)
    assert info.value.field == "polygon"


def test_a_scene_file_reads_patches_and_names_bad_fields(tmp_path):
    text = """
[object]
shape = "box"
size = [0.2, 0.2, 0.2]
mass = 1.0
[pose]
position = [0.5, 0, 0.1]
[environment.table]
friction = 0.4
[[environment.table.patches]]
name = "ice"
polygon = [[0, -1], [1, -1], [1, 1], [0, 1]]
friction = 0.05
"""
    path = tmp_path / "scene.toml"
    path.write_text(text)
    setup = load_scene(path)
    assert setup.scene.supports(setup.pose)[0].friction == 0.05
    path.write_text(text.replace("friction = 0.05", "frction = 0.05"))
    with pytest.raises(GrasplessError) as info:
        load_scene(path)
    assert str(info.value).startswith(f"{path}: environment.table.patches[0].frction")


SCENES = Path(__file__).resolve().parent.parent / "examples" / "scenes"


def test_the_shipped_terrain_scenes():
    """A scene's ``[pose] rest = [x, y, yaw]`` settles the object on the terrain; ``follow = true``
    makes the given twist slide on the supports from below."""
    foot = load_scene(SCENES / "box_on_a_ramp_foot.toml")
    assert sorted(s.body for s in foot.scene.supports(foot.pose)) == ["ramp", "table"]
    problem = foot.problem()
    assert abs(problem.twist[4]) > 0.1 and stability.evaluate(problem).z == pytest.approx(1.70324, rel=1e-5)
    ice = load_scene(SCENES / "box_across_an_icy_patch.toml")
    assert sorted(s.friction for s in ice.scene.supports(ice.pose)) == [0.05, 0.4]
    assert stability.evaluate(ice.problem()).z == pytest.approx(0.59520, rel=1e-4)


@pytest.mark.parametrize("edit, field, words", [
    (lambda t: t.replace("rest = [0.55, 0.0, 0.0]", "rest = [0.9, 0.0, 0.0, 1.0]"), "pose.rest", "shape (3,)"),
    (lambda t: t.replace("rest = [0.55, 0.0, 0.0]", "rest = [0.55, 0.0, 0.0]\nface = [0, 1, 1]"), "pose.face",
     "outward normal of one of the object's faces"),
    (lambda t: t.replace("rest = [0.55, 0.0, 0.0]", "rest = [0.55, 0.0, 0.0]\nrpy = [0, 0, 0]"), "pose.rpy",
     "Unknown field"),
    (lambda t: t.replace("follow = true ", "follow = 1 "), "motion.follow", "Expected true or false"),
    (lambda t: t.replace("friction = 0.4\n\n[[fingers]]", "friction = 0.4\n\n[[environment.obstacles]]\nname = \"spire\"\n"
                         "shape = \"convex\"\nvertices = [[0.45, -0.1, 0], [0.65, -0.1, 0], [0.65, 0.1, 0], "
                         "[0.45, 0.1, 0], [0.55, 0, 1]]\nfriction = 0.4\n\n[[fingers]]"), "pose.rest",
     "'spire'"),
])
def test_bad_terrain_scene_fields(tmp_path, edit, field, words):
    text = (SCENES / "box_on_a_ramp_foot.toml").read_text()
    changed = edit(text)
    assert changed != text
    path = tmp_path / "scene.toml"
    path.write_text(changed)
    with pytest.raises(GrasplessError, match=re.escape(words)) as info:
        load_scene(path)
    assert info.value.field == field and info.value.source == str(path)


def test_a_rest_on_the_top_face_turns_the_object_over():
    """``face = [0, 0, 1]`` (the top face down) divided by zero in the rotation taking the face
    down (a review found a NaN pose and a misleading known_wrench error): it is a half turn."""
    import tomllib

    from robots.terrain import up_to

    root = Path(__file__).resolve().parents[1]
    np.testing.assert_allclose(up_to(np.array([0.0, 0.0, -1.0])) @ [0, 0, 1], [0, 0, -1])
    data = tomllib.loads((root / "examples/scenes/paper_stationary.toml").read_text())
    data["pose"] = {"rest": [0.0, 0.0, 0.3], "face": [0, 0, 1]}
    setup = load_scene(data)
    np.testing.assert_allclose(setup.pose.rotation @ [0, 0, 1], [0, 0, -1], atol=1e-12)
    assert setup.pose.translation[2] == pytest.approx(0.5)
    assert stability.evaluate(setup.problem()).z == pytest.approx(1.3208, abs=1e-4)  # the box is symmetric
