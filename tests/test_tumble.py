"""Tumbling about a bottom edge: geometry of the rotation, sticking edge, hand-derived feasibility."""

import math

import numpy as np
import pytest

import robots
import stability
from planner.geometry.edges import bottom_edges, tipping_angle, tumble_pose, tumble_twist
from planner.models.tumble import candidate_fingers, choose_fingers, tumble_profile

REST = {"position": [0.3, -0.2, 0.5], "rpy": [0, 0, 0.4]}


def cuboid(table_friction: float) -> robots.Scene:
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    return robots.Scene(obj, robots.Environment(robots.Table(table_friction), gravity=(0, 0, -9.8)))


def plus_x_edge(scene):
    return next(e for e in bottom_edges(scene, REST) if e.side_normal_in_object[0] > 0.5)


def test_a_box_has_four_bottom_edges_landing_at_90_degrees():
    edges = bottom_edges(cuboid(0.5), REST)
    assert len(edges) == 4
    for e in edges:
        assert e.landing == pytest.approx(math.pi / 2)
        assert tipping_angle(e) == pytest.approx(math.atan2(1.0, 0.5))  # edge -> COM: 1 across, 0.5 up


def test_turning_by_the_landing_angle_rests_the_box_on_its_side_face():
    scene = cuboid(0.5)
    edge = plus_x_edge(scene)
    landed = tumble_pose(REST, edge, edge.landing)
    (support,) = scene.supports(landed)
    assert len(support.points_in_object) == 4
    np.testing.assert_allclose(support.normal_in_object, -edge.side_normal_in_object, atol=1e-9)
    assert landed.translation[2] == pytest.approx(1.0)  # the 2 x 1 face down: COM 1 m up


def test_the_edge_sticks_while_the_box_turns_about_it():
    scene = cuboid(0.5)
    edge = plus_x_edge(scene)
    twist = tumble_twist(edge)
    for p in (edge.point_in_object, edge.point_in_object + 0.7 * edge.axis_in_object):
        np.testing.assert_allclose(twist[:3] + np.cross(twist[3:], p), 0, atol=1e-12)
    problem = scene.contacts(tumble_pose(REST, edge, 0.3), twist=twist)
    points = problem.contact_points()
    assert len(points) == 2 and all(not p.sliding for p in points)  # the edge's two ends, full cones
    np.testing.assert_allclose(sorted(p.p_in_object[1] for p in points), [-1, 1], atol=1e-9)


@pytest.mark.parametrize("table_friction, feasible", [(0.5, False), (2.0, True)])
def test_lifting_from_the_back_needs_friction_at_the_edge(table_friction, feasible):
    """A finger at the back face's centre (friction 0.5) lifting the cuboid at a small tilt: the
    moment about the edge needs F (1/2 + 2 mu_f) >= m g, the edge friction F <= mu (m g - mu_f F):
    F >= mg/1.5 against F <= 0.4 mg for mu = 0.5 (no), F <= mg for mu = 2 (yes)."""
    scene = cuboid(table_friction)
    back = robots.FingerContact([-1, 0, 0], friction=0.5)
    profile = tumble_profile(scene, REST, plus_x_edge(scene), [back], samples=2)
    assert np.isfinite(profile.z[0]) == feasible


def test_profile_matches_the_brute_force_at_every_angle():
    scene = cuboid(0.5)
    edge = plus_x_edge(scene)
    back = robots.FingerContact([-1, 0, 0], friction=0.5)
    profile = tumble_profile(scene, REST, edge, [back], samples=7)
    for angle, z in zip(profile.angles, profile.z):
        result = stability.evaluate(scene.contacts(tumble_pose(REST, edge, angle), [back], tumble_twist(edge)),
                                    method="brute_force")
        assert (result.z if result.feasible else math.nan) == pytest.approx(z, rel=1e-7, nan_ok=True)


def test_finger_choice_reports_infeasible_rather_than_faking():
    """With table friction 0.5 no pusher point lifts the cuboid off its face (see above)."""
    scene = cuboid(0.5)
    edge = plus_x_edge(scene)
    choice = choose_fingers(scene, REST, edge, candidate_fingers(scene, edge, 0.5), samples=5, pairs_of=2)
    assert not choice.feasible and np.isnan(choice.profile.z[0])
    assert choice.tried == 6 + 1  # every single candidate, then the pair of the two best


def test_finger_choice_holds_the_whole_tumble_with_grip():
    scene = cuboid(2.0)
    edge = plus_x_edge(scene)
    candidates = candidate_fingers(scene, edge, 0.5)
    assert len(candidates) == 6  # top face and back face, three points each
    choice = choose_fingers(scene, REST, edge, candidates, samples=5, pairs_of=2)
    assert choice.feasible and choice.profile.min_z > 0
    again = tumble_profile(scene, REST, edge, list(choice.fingers), samples=5)
    np.testing.assert_allclose(again.z, choice.profile.z, rtol=1e-12)
    for f in choice.fingers:  # the back face drives the tilt from rest: the top face cannot lift it
        assert f.p_in_object[0] == pytest.approx(-1.0)
