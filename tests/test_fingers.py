"""Finger kinematics against independent computations: finite differences, RNEA, forward kinematics."""

import re

import numpy as np
import pinocchio as pin
import pytest

import robots
from stability import GrasplessError

BASE = {"position": [0.1, -0.2, 0.05], "rpy": [0.3, -0.2, 1.1]}
FINGERS = [
    ("graspless_finger", None),
    ("finger_edu", None),
    ("allegro_right_hand", "link_7.0_tip"),
    ("panda", None),
]


@pytest.fixture(params=FINGERS, ids=[f"{n}-{t}" if t else n for n, t in FINGERS])
def finger(request):
    name, tip = request.param
    return robots.load_finger(name, base=BASE, tip=tip)


def _configurations(finger, n, seed):
    rng = np.random.default_rng(seed)
    return [rng.uniform(finger.lower, finger.upper) for _ in range(n)]


def test_dof_and_chain():
    assert robots.load_finger("graspless_finger").dof == 3
    assert robots.load_finger("finger_edu").dof == 3
    assert robots.load_finger("allegro_right_hand", tip="link_3.0_tip").dof == 4  # one finger of the 16-DoF hand
    assert robots.load_finger("panda").dof == 7  # the gripper joints are locked


def test_jacobian_matches_finite_differences(finger):
    eps = 1e-6
    for q in _configurations(finger, 5, seed=1):
        numeric = np.column_stack(
            [(finger.forward(q + eps * e) - finger.forward(q - eps * e)) / (2 * eps) for e in np.eye(finger.dof)]
        )
        np.testing.assert_allclose(finger.jacobian(q), numeric, atol=1e-8)


def test_jacobian_in_object_frame_is_rotated(finger):
    pose = robots.check_pose({"position": [1, 2, 3], "rpy": [0.4, 0.1, -0.7]})
    q = _configurations(finger, 1, seed=2)[0]
    np.testing.assert_allclose(finger.jacobian(q, pose), pose.rotation.T @ finger.jacobian(q), atol=1e-12)


def test_base_placement_moves_the_tip():
    here = robots.load_finger("finger_edu")
    there = robots.load_finger("finger_edu", base=BASE)
    q = np.array([0.2, -0.4, 0.9])
    np.testing.assert_allclose(there.forward(q), robots.check_pose(BASE).act(here.forward(q)), atol=1e-12)


def test_torques_match_rnea_with_external_force(finger):
    """τ = Jᵀ f equals the static torques RNEA needs against the reaction −f on the tip (no gravity)."""
    model = pin.Model(finger.model)
    model.gravity = pin.Motion.Zero()
    data = model.createData()
    rng = np.random.default_rng(3)
    for q in _configurations(finger, 3, seed=4):
        f_world = rng.normal(size=3)
        pin.framesForwardKinematics(model, data, q)
        tip = model.frames[finger.tip_id]
        joint_placement = data.oMi[tip.parentJoint]
        p_tip = data.oMf[finger.tip_id].translation
        f_base = finger.base.rotation.T @ f_world  # the force in the model's (base) frame
        # The object pushes back with -f at the tip: as a spatial force about the joint origin, joint axes.
        r = joint_placement.rotation.T @ (p_tip - joint_placement.translation)
        force_local = joint_placement.rotation.T @ (-f_base)
        fext = [pin.Force.Zero() for _ in range(model.njoints)]
        fext[tip.parentJoint] = pin.Force(force_local, np.cross(r, force_local))
        tau_rnea = pin.rnea(model, data, q, np.zeros(model.nv), np.zeros(model.nv), fext)
        np.testing.assert_allclose(finger.torques(q, f_world), tau_rnea, atol=1e-10)


def test_ik_reaches_reachable_points_within_limits(finger):
    for k, q in enumerate(_configurations(finger, 4, seed=5)):
        target = finger.forward(q)
        solution = finger.ik(target, seed=k)
        assert finger.within_limits(solution)
        assert np.linalg.norm(finger.forward(solution) - target) < 1e-6


def test_ik_refuses_unreachable_points(finger):
    far = finger.base.act(np.array([0.0, 0.0, 5.0]))
    with pytest.raises(GrasplessError, match="Expected a point that finger .* can reach") as info:
        finger.ik(far)
    assert info.value.field == "point"


def test_ik_respects_joint_limits_where_the_unlimited_arm_would_reach():
    """A point the finger reaches only past a joint limit is refused, not reached by breaking it."""
    finger = robots.load_finger("graspless_finger")
    q = np.array([0.0, 1.8, 0.0])  # the shoulder at its upper limit, arm straight
    target = finger.forward(np.array([0.0, 2.2, 0.0]))  # the same arm 0.4 rad further
    with pytest.raises(GrasplessError, match="can reach within its joint limits"):
        finger.ik(target)
    assert np.linalg.norm(finger.forward(finger.ik(finger.forward(q))) - finger.forward(q)) < 1e-6


@pytest.mark.parametrize(
    "call, field, words",
    [
        (lambda: robots.load_finger("trifinger"), "robot", "Unknown robot 'trifinger'"),
        (lambda: robots.load_finger("finger_edu", tip="fingertip"), "tip", "Unknown frame 'fingertip'"),
        (lambda: robots.load_finger("graspless_finger", base={"position": [0, 0]}), "base.position", "shape (3,)"),
        (lambda: robots.load_finger("graspless_finger", base={"quaternion": [0, 0, 0, 0]}), "base.quaternion",
         "non-zero quaternion"),
        (lambda: robots.load_finger("graspless_finger").forward([0, 0]), "q", "shape (3,)"),
        (lambda: robots.load_finger("graspless_finger").torques([0, 0, 0], [1, 0]), "force", "shape (3,)"),
        (lambda: robots.load_finger("graspless_finger").ik([0, 0, float("nan")]), "point", "finite"),
    ],
)
def test_bad_finger_input(call, field, words):
    with pytest.raises(GrasplessError, match=re.escape(words)) as info:
        call()
    assert info.value.field == field
