"""Scenes through coal: support polygons, the paper's values from geometry, force fingers, collisions."""

import numpy as np
import pinocchio as pin
import pytest

import robots
import stability
from conftest import PAPER, ROOT
from stability import ContactKind, GrasplessError

SCENES = ROOT / "examples" / "scenes"
CORNERS = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-0.5, 0.5)])


def cuboid_scene(**options) -> robots.Scene:
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    return robots.Scene(obj, robots.Environment(robots.Table(0.2), gravity=(0, 0, -9.8)), **options)


def resting(rpy) -> pin.SE3:
    """The cuboid turned by ``rpy`` and lowered onto the table (its lowest corner at z = 0)."""
    rotation = pin.rpy.rpyToMatrix(np.array(rpy, dtype=float))
    lowest = (CORNERS @ rotation.T)[:, 2].min()
    return pin.SE3(rotation, np.array([0.3, -0.2, -lowest]))


def area(points: np.ndarray, normal: np.ndarray) -> float:
    """Shoelace area of an ordered planar polygon."""
    total = np.zeros(3)
    for a, b in zip(points, np.roll(points, -1, axis=0)):
        total += np.cross(a, b)
    return abs(float(total @ normal)) / 2


def test_flat_face_gives_the_bottom_rectangle():
    (support,) = cuboid_scene().supports(resting([0, 0, 0.7]))
    assert support.body == "table" and support.friction == 0.2
    np.testing.assert_allclose(support.normal_in_object, [0, 0, 1], atol=1e-12)
    assert len(support.points_in_object) == 4
    np.testing.assert_allclose(support.points_in_object[:, 2], -0.5, atol=1e-9)
    assert area(support.points_in_object, support.normal_in_object) == pytest.approx(4.0, abs=1e-9)


def test_edge_gives_a_line_contact():
    (support,) = cuboid_scene().supports(resting([0.3, 0, 0.2]))
    points = support.points_in_object
    assert len(points) == 2
    # The edge y = -1, z = -0.5 of the cuboid (rolled about x, so that edge is lowest).
    np.testing.assert_allclose(np.sort(points[:, 0]), [-1, 1], atol=1e-9)
    np.testing.assert_allclose(points[:, 1:], [[-1, -0.5], [-1, -0.5]], atol=1e-9)


def test_vertex_gives_a_point_contact():
    scene = cuboid_scene()
    pose = resting([0.3, 0.4, 0])
    (support,) = scene.supports(pose)
    assert len(support.points_in_object) == 1
    lowest = CORNERS[np.argmin((CORNERS @ pose.rotation.T)[:, 2])]
    np.testing.assert_allclose(support.points_in_object[0], lowest, atol=1e-9)
    problem = scene.contacts(pose)
    assert len(problem.contacts) == 1 and not problem.surfaces


def _on_block(position, yaw=0.0):
    block = robots.Obstacle("block", robots.box([2, 2, 1]), {"position": [0, 0, -0.5]}, 0.3)
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(None, (block,), (0, 0, -9.8)))
    return scene, pin.SE3(pin.rpy.rpyToMatrix(0, 0, yaw), np.array(position, dtype=float))


def test_yawed_box_on_a_box_gives_an_octagon():
    scene, pose = _on_block([0, 0, 0.5], yaw=np.pi / 4)
    (support,) = scene.supports(pose)
    assert support.body == "block" and support.friction == 0.3
    assert len(support.points_in_object) == 8
    # Two 2 x 2 squares turned 45 degrees overlap in a regular octagon of area 8 (sqrt(2) - 1).
    assert area(support.points_in_object, support.normal_in_object) == pytest.approx(8 * (np.sqrt(2) - 1), abs=1e-9)


def test_overhang_is_clipped_to_the_overlap():
    scene, pose = _on_block([1.5, 0.3, 0.5])
    (support,) = scene.supports(pose)
    points = support.points_in_object + [1.5, 0.3, 0]  # back to the block's axes
    assert len(points) == 4
    np.testing.assert_allclose(points.min(axis=0)[:2], [0.5, -0.7], atol=1e-9)
    np.testing.assert_allclose(points.max(axis=0)[:2], [1.0, 1.0], atol=1e-9)
    assert area(support.points_in_object, support.normal_in_object) == pytest.approx(0.5 * 1.7, abs=1e-9)


def test_paper_stationary_from_the_scene():
    result = stability.evaluate(cuboid_scene().contacts(resting([0, 0, 0])))
    assert result.z == pytest.approx(1.3208, abs=1e-3)
    assert result.z == pytest.approx(stability.evaluate(stability.load_problem(PAPER / "stationary.json")).z, abs=1e-9)


def test_paper_two_point_push_from_the_scene():
    pushers = [robots.FingerContact([1, 0.5, 0], friction=0.2), robots.FingerContact([1, -0.5, 0], friction=0.2)]
    problem = cuboid_scene().contacts(resting([0, 0, 0]), pushers, twist=[-1, 0, 0, 0, 0, 0])
    assert [p.normal.tolist() for p in problem.contacts] == [[-1, 0, 0], [-1, 0, 0]]  # from the +x face
    result = stability.evaluate(problem)
    assert result.z == pytest.approx(0.2642, abs=1e-3)
    assert result.z == pytest.approx(stability.evaluate(stability.load_problem(PAPER / "two_point_push.json")).z,
                                     abs=1e-9)


@pytest.mark.parametrize("name, z", [("paper_stationary", 1.3208), ("paper_two_point_push", 0.2642)])
def test_shipped_paper_scenes(name, z):
    assert stability.evaluate(robots.load_scene(SCENES / f"{name}.toml").problem()).z == pytest.approx(z, abs=1e-3)


def test_z_is_invariant_under_moving_the_object_on_the_table():
    rng = np.random.default_rng(7)
    scene = cuboid_scene()
    pushers = [robots.FingerContact([1, 0.5, 0], friction=0.2), robots.FingerContact([1, -0.5, 0], friction=0.2)]
    reference = stability.evaluate(scene.contacts(resting([0, 0, 0]), pushers, [-1, 0, 0, 0, 0, 0])).z
    for _ in range(5):
        x, y, yaw = rng.uniform(-5, 5), rng.uniform(-5, 5), rng.uniform(-np.pi, np.pi)
        pose = pin.SE3(pin.rpy.rpyToMatrix(0, 0, yaw), np.array([x, y, 0.5]))
        problem = scene.contacts(pose, pushers, [-1, 0, 0, 0, 0, 0])
        assert stability.evaluate(problem).z == pytest.approx(reference, abs=1e-9)


def test_gravity_is_expressed_in_the_object_frame():
    scene = cuboid_scene()
    pose = resting([0.3, 0, 0])
    np.testing.assert_allclose(scene.known_wrench(pose)[:3], pose.rotation.T @ [0, 0, -9.8], atol=1e-12)
    np.testing.assert_allclose(scene.known_wrench(pose)[3:], 0)


def test_convex_object_is_centred_at_its_com_with_its_inertia():
    offset = np.array([5.0, -2.0, 1.0])
    obj = robots.RigidObject.from_shape(robots.convex(CORNERS + offset), density=0.25)
    np.testing.assert_allclose(obj.com_offset, offset, atol=1e-9)
    np.testing.assert_allclose(obj.shape.vertices.mean(axis=0), 0, atol=1e-9)
    assert obj.mass == pytest.approx(1.0)  # 4 m^3 at 0.25 kg/m^3
    np.testing.assert_allclose(obj.inertia, np.diag([5, 5, 8]) / 12, atol=1e-9)
    as_box = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.2), gravity=(0, 0, -9.8)))
    z_convex = stability.evaluate(scene.contacts({"position": [0, 0, 0.5]})).z
    scene_box = robots.Scene(as_box, scene.environment)
    assert z_convex == pytest.approx(stability.evaluate(scene_box.contacts({"position": [0, 0, 0.5]})).z, abs=1e-9)


def test_triangular_prism_rests_on_its_square_face():
    vertices = [[-1, -1, 0], [1, -1, 0], [-1, 1, 0], [1, 1, 0], [-1, 0, 1], [1, 0, 1]]
    obj = robots.RigidObject.from_shape(robots.convex(vertices), mass=2.0)
    assert obj.com_offset[2] == pytest.approx(1 / 3)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.5)))
    (support,) = scene.supports({"position": [0, 0, 1 / 3]})
    assert len(support.points_in_object) == 4
    assert stability.evaluate(scene.contacts({"position": [0, 0, 1 / 3]})).z > 0


# --- fingers ----------------------------------------------------------------------------------------


def test_force_controlled_finger_edu_rows_match_pinocchio():
    setup = robots.load_scene(SCENES / "finger_edu_force.toml")
    problem = setup.problem()
    (finger_point,) = [p for p in problem.contact_points() if not p.in_env]
    contact = setup.fingers[0]
    finger = contact.finger
    q = setup.scene.finger_configuration(setup.pose, contact)
    assert finger.within_limits(q)
    np.testing.assert_allclose(finger_point.normal, [-1, 0, 0], atol=1e-12)
    # The tip sphere (radius 9.5 mm) touches the +x face from outside: its centre is 9.5 mm out.
    touching = setup.pose.act(contact.p_in_object)
    np.testing.assert_allclose(finger.forward(q), touching + [finger.tip_radius, 0, 0], atol=1e-6)
    # J of the touching point as a point of the tip link, by finite differences of Pinocchio's FK.
    model = finger.model
    data = model.createData()
    tip = model.getFrameId("finger_tip_link")

    def material_point(qq):
        pin.framesForwardKinematics(model, data, qq)
        return (finger.base * data.oMf[tip]).act(local)

    pin.framesForwardKinematics(model, data, q)
    local = (finger.base * data.oMf[tip]).actInv(touching)
    eps = 1e-7
    numeric = np.column_stack([(material_point(q + eps * e) - material_point(q - eps * e)) / (2 * eps)
                               for e in np.eye(finger.dof)])
    j_object = setup.pose.rotation.T @ numeric
    np.testing.assert_allclose(finger_point.jacobian, j_object, atol=1e-7)
    # The LP's rows Jᵀ C k = τ: coefficients Jᵀ C_j and right-hand side τ = Jᵀ f with f = (-1, 0, 0) N.
    np.testing.assert_allclose(finger_point.jacobian.T @ finger_point.edges, j_object.T @ finger_point.edges, atol=1e-7)
    np.testing.assert_allclose(finger_point.torque, j_object.T @ np.array([-1.0, 0, 0]), atol=1e-7)


def test_force_finger_given_torques_equal_given_force():
    setup = robots.load_scene(SCENES / "finger_edu_force.toml")
    contact = setup.fingers[0]
    q = setup.scene.finger_configuration(setup.pose, contact)
    offset = setup.pose.rotation @ (contact.finger.tip_radius * np.array([-1.0, 0, 0]))
    tau = contact.finger.torques(q, [-1.0, 0, 0], setup.pose, offset)
    by_torque = robots.FingerContact(contact.p_in_object, contact.finger, "force", 0.5, torque=tau)
    z_force = stability.evaluate(setup.problem()).z
    z_torque = stability.evaluate(setup.scene.contacts(setup.pose, [by_torque])).z
    assert z_force == pytest.approx(z_torque, abs=1e-9)
    assert z_force > 0


def test_pressing_harder_than_friction_allows_is_infeasible():
    setup = robots.load_scene(SCENES / "finger_edu_force.toml")
    contact = setup.fingers[0]
    # Table friction 0.5 holds at most 0.5 * 0.3 kg * 9.81 = 1.47 N sideways.
    push = robots.FingerContact(contact.p_in_object, contact.finger, "force", 0.5, force=[-2.0, 0, 0])
    result = stability.evaluate(setup.scene.contacts(setup.pose, [push]))
    assert not result.feasible


def test_position_finger_becomes_a_c_env_contact():
    finger = robots.load_finger("graspless_finger", base={"position": [1.45, -0.2, 0.35]})
    scene = cuboid_scene()
    contact = robots.FingerContact([1, 0, 0], finger, "position", 0.3)
    problem = scene.contacts(resting([0, 0, 0]), [contact])
    (point,) = problem.contacts
    assert point.kind is ContactKind.POSITION_FINGER and point.friction == 0.3


def test_unreachable_finger_contact_is_an_error():
    finger = robots.load_finger("graspless_finger", base={"position": [5, 0, 0]})
    with pytest.raises(GrasplessError, match="can reach") as info:
        cuboid_scene().contacts(resting([0, 0, 0]), [robots.FingerContact([1, 0, 0], finger, friction=0.3)])
    assert info.value.field == "fingers[0].contact"


# --- collisions ---------------------------------------------------------------------------------------


def test_object_overlapping_an_obstacle():
    wall = robots.Obstacle("wall", robots.box([0.2, 4, 2]), {"position": [1.05, 0, 1]}, 0.5)
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.2), (wall,)))
    pose = {"position": [0, 0, 0.5]}
    (collision,) = scene.object_collisions(pose)
    assert collision.second == "wall" and collision.depth == pytest.approx(0.05, abs=1e-6)
    with pytest.raises(GrasplessError, match="'wall'.*0.05 m inside"):
        scene.contacts(pose)
    assert scene.distances({"position": [-0.5, 0, 0.5]})["wall"] == pytest.approx(0.45, abs=1e-6)


def test_object_against_a_wall_touches_both():
    wall = robots.Obstacle("wall", robots.box([0.2, 4, 2]), {"position": [1.1, 0, 1]}, 0.5)
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.2), (wall,)))
    supports = scene.supports({"position": [0, 0, 0.5]})
    assert sorted(s.body for s in supports) == ["table", "wall"]
    wall_support = next(s for s in supports if s.body == "wall")
    np.testing.assert_allclose(wall_support.normal_in_object, [-1, 0, 0], atol=1e-9)
    assert area(wall_support.points_in_object, wall_support.normal_in_object) == pytest.approx(2.0, abs=1e-9)


def test_finger_links_collide_with_obstacles_but_the_tip_may_touch_the_object():
    setup = robots.load_scene(SCENES / "finger_edu_force.toml")
    contact = setup.fingers[0]
    q = setup.scene.finger_configuration(setup.pose, contact)
    assert setup.scene.finger_collisions(setup.pose, contact.finger, q) == []
    # A block around the finger's middle link.
    placements = {g.name: p for g, p in contact.finger.geometry_placements(q)}
    centre = placements["finger_middle_link_0"].translation
    block = robots.Obstacle("block", robots.box([0.05, 0.05, 0.05]), {"position": centre}, 0.5)
    scene = robots.Scene(setup.scene.object, robots.Environment(robots.Table(0.5), (block,), (0, 0, -9.81)))
    collisions = scene.finger_collisions(setup.pose, contact.finger, q)
    assert any(c.second == "block" and "finger_middle_link" in c.first for c in collisions)
    blocked = robots.SceneSetup(scene, setup.pose, setup.twist, setup.fingers, source="x.toml")
    with pytest.raises(GrasplessError, match="Expected collision-free fingers.*'block'"):
        blocked.problem()


# --- regressions from review -----------------------------------------------------------------------


@pytest.mark.parametrize("scale", [1.0, 10.0, 50.0])
def test_box_resting_exactly_on_a_block_at_any_scale(scale):
    """coal's box-box normal is ~1e-5 rad off; the patch must be cut along the exact face normal."""
    block = robots.Obstacle("block", robots.box([6 * scale, 6 * scale, scale]), {"position": [0, 0, -0.5 * scale]}, 0.2)
    obj = robots.RigidObject.from_shape(robots.box([2 * scale, 2 * scale, scale]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(None, (block,), (0, 0, -9.8)))
    pose = {"position": [0.3 * scale, -0.2 * scale, 0.5 * scale]}
    (support,) = scene.supports(pose)
    assert len(support.points_in_object) == 4
    np.testing.assert_allclose(support.points_in_object[:, 2], -0.5 * scale, atol=1e-12 * scale)
    assert stability.evaluate(scene.contacts(pose)).z == pytest.approx(1.3208, abs=1e-3)


@pytest.mark.parametrize("tilt", [1e-6, 1e-5, 1.7453292519943296e-05, 3e-5, 1e-4])
def test_tiny_tilts_give_a_value_not_a_solver_failure(tilt):
    """At 1e-5 rad every simplex variant gave up on a barely infeasible equilibrium LP. The union
    (the default) stays within O(tilt) of the flat box's 3.3020; the admissibility rule collapses
    linearly with the tilt (see docs/measure.md). The brute force's HiGHS cannot settle every
    union ray from 1.7e-5 rad on: pressing the box down moves its centre of pressure towards a
    diagonal it reaches only at infinity, and the entry LPs of those pieces end without a verdict
    (kUnknown, with every retry); the kernel decides them (a miss)."""
    obj = robots.RigidObject.from_shape(robots.box([1, 1, 1]), mass=1.0)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.5), gravity=(0, 0, -9.8)))
    problem = scene.contacts({"position": [0, 0, 0.5 + 0.5 * np.sin(tilt)], "rpy": [0, tilt, 0]})
    admissible = stability.evaluate(problem, pieces="admissible")
    assert admissible.z == pytest.approx(stability.evaluate(problem, pieces="admissible", method="brute_force").z,
                                         rel=1e-7)
    try:
        reference = stability.evaluate(problem, method="brute_force").z
    except stability.SolverError:  # from 1.7e-5 rad: a ray grazing a piece, entering only near infinity
        assert tilt > 1e-5
    else:
        assert stability.evaluate(problem).z == pytest.approx(reference, rel=1e-7)
    flat = stability.evaluate(scene.contacts({"position": [0, 0, 0.5]})).z
    assert flat == pytest.approx(3.3020479, rel=1e-7)
    assert abs(stability.evaluate(problem).z - flat) <= 10 * tilt
    assert admissible.z == pytest.approx(6.6 * tilt, rel=0.05)


@pytest.mark.parametrize("size, degrees", [(0.002, 20), (0.01, 5), (1.0, 0.05)])
def test_small_tilt_of_a_small_box_is_an_edge(size, degrees):
    """The patch tolerance scales with the object: 1e-4 of its size."""
    obj = robots.RigidObject.from_shape(robots.box([size] * 3), mass=0.01)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.5)))
    rotation = pin.rpy.rpyToMatrix(0, np.radians(degrees), 0)
    lowest = (CORNERS / 2 * [1, 1, 2] * size @ rotation.T)[:, 2].min()
    (support,) = scene.supports(pin.SE3(rotation, np.array([0, 0, -lowest])))
    assert len(support.points_in_object) == 2


def test_finger_reaching_through_the_object_is_a_collision():
    finger = robots.load_finger("graspless_finger", base={"position": [0.12, 0, 0]})
    obj = robots.RigidObject.from_shape(robots.box([0.1, 0.1, 0.06]), mass=0.3)
    scene = robots.Scene(obj, robots.Environment(robots.Table(0.5)))
    pose = {"position": [0, 0, 0.03]}
    far = robots.FingerContact([-0.05, 0, 0], finger, "position", 0.5)  # the face away from the finger
    collisions = scene.finger_collisions(pose, finger, scene.finger_configuration(pose, far))
    assert any(c.second == "object" for c in collisions)
    finger = robots.load_finger("graspless_finger", base={"position": [0.2, 0, 0]})
    near = robots.FingerContact([0.05, 0, 0], finger, "position", 0.5)
    assert scene.finger_collisions(pose, finger, scene.finger_configuration(pose, near)) == []


@pytest.mark.parametrize(
    "point, normal, words",
    [([1.5, 0, 0], [-1, 0, 0], "on the object's surface"),
     ([0, 0, 0], [-1, 0, 0], "on the object's surface"),
     ([1, 0, 0], [1, 0, 0], "pointing into the object")],
)
def test_explicit_normals_are_checked(point, normal, words):
    contact = robots.FingerContact(point, friction=0.2, normal=normal)
    with pytest.raises(GrasplessError, match=words):
        cuboid_scene().contacts(resting([0, 0, 0]), [contact])


def test_explicit_normal_at_an_edge_within_the_cone():
    contact = robots.FingerContact([1, 1, 0], friction=0.2, normal=[-1, -1, 0])
    (point,) = cuboid_scene().contacts(resting([0, 0, 0]), [contact]).contacts
    np.testing.assert_allclose(point.normal, np.array([-1, -1, 0]) / np.sqrt(2))


def test_convex_mesh_with_extra_surface_vertices():
    vertices = [*CORNERS.tolist(), [0, 0, 0.5], [1, 0, 0], [1, 0, 0]]  # face centre, edge... and a repeat
    faces = [[0, 1, 3, 2], [4, 6, 7, 5], [0, 4, 5, 1], [2, 3, 7, 6], [0, 2, 6, 4], [1, 5, 7, 3]]
    shape = robots.convex(vertices, faces)
    assert len(shape.vertices) == 8 and shape.volume == pytest.approx(4.0)
    with pytest.raises(GrasplessError, match="not at a corner"):
        robots.convex(vertices)  # without faces a non-corner point may be an L's inner corner
