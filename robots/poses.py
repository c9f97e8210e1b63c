"""Rigid placements (``pinocchio.SE3``) from the forms users write: SE3, 4 x 4 matrices, or
``{"position": [x, y, z], "rpy": [roll, pitch, yaw]}`` / ``{"quaternion": [qx, qy, qz, qw]}``."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from stability.errors import GrasplessError
from stability.validation import check_array, check_vector

POSE_KEYS = {"position", "rpy", "quaternion"}


def check_pose(value: Any, field: str = "pose") -> pin.SE3:
    """A rigid placement from ``value``: an SE3 (copied), a homogeneous 4 x 4 matrix, a
    position/orientation mapping, or ``None`` (the identity). ``field`` names it in errors.

    Orientation is ``rpy`` [rad] (roll, pitch, yaw about the fixed x, y, z axes: R = Rz Ry Rx) or
    ``quaternion`` ``[qx, qy, qz, qw]`` (normalized here; a zero quaternion is refused).
    """
    if value is None:
        return pin.SE3.Identity()
    if isinstance(value, pin.SE3):
        return pin.SE3(value)
    if isinstance(value, Mapping):
        unknown = sorted(set(value) - POSE_KEYS)
        if unknown:
            raise GrasplessError(f"Unknown field; expected one of {', '.join(sorted(POSE_KEYS))}", f"{field}.{unknown[0]}")
        if "rpy" in value and "quaternion" in value:
            raise GrasplessError("Expected 'rpy' or 'quaternion', got both", f"{field}.quaternion")
        position = check_vector(value.get("position", np.zeros(3)), f"{field}.position", 3)
        if "quaternion" in value:
            q = check_vector(value["quaternion"], f"{field}.quaternion", 4)
            norm = float(np.linalg.norm(q))
            if norm < 1e-9:
                raise GrasplessError("Expected a non-zero quaternion [qx, qy, qz, qw], got zero", f"{field}.quaternion")
            rotation = pin.Quaternion(q[3], q[0], q[1], q[2]).normalized().matrix()
        else:
            rotation = pin.rpy.rpyToMatrix(check_vector(value.get("rpy", np.zeros(3)), f"{field}.rpy", 3))
        return pin.SE3(rotation, position)
    matrix = check_array(value, field, (4, 4), "a homogeneous transform (a pose mapping or a 4 x 4 matrix)")
    rotation = matrix[:3, :3]
    if not np.allclose(rotation.T @ rotation, np.eye(3), atol=1e-9) or np.linalg.det(rotation) < 0:
        raise GrasplessError("Expected a rotation matrix (orthonormal, det +1) in the upper-left 3 x 3 block", field)
    if not np.allclose(matrix[3], [0, 0, 0, 1]):
        raise GrasplessError(f"Expected the last row [0, 0, 0, 1], got {matrix[3].tolist()}", field)
    return pin.SE3(rotation, matrix[:3, 3])


def to_coal(pose: pin.SE3) -> coal.Transform3s:
    """The placement ``pose`` as a coal transform."""
    return coal.Transform3s(np.asarray(pose.rotation), np.asarray(pose.translation))


def pose_vector(pose: pin.SE3) -> list[float]:
    """``pose`` as ``[x, y, z, qx, qy, qz, qw]`` (the layout of plan files)."""
    q = pin.Quaternion(pose.rotation).coeffs()  # (x, y, z, w)
    return [*map(float, pose.translation), *map(float, q)]


def pose7(pose: pin.SE3, digits: int = 9) -> list[float]:
    """:func:`pose_vector` of ``pose`` rounded to ``digits`` decimals (the plan files' poses)."""
    return [round(v, digits) for v in pose_vector(pose)]


def pose_from_vector(vector) -> pin.SE3:
    """The pose of ``vector``, :func:`pose_vector`'s ``[x, y, z, qx, qy, qz, qw]`` (the quaternion
    normalized: plan files round it)."""
    x, y, z, qx, qy, qz, qw = map(float, vector)
    return pin.SE3(pin.Quaternion(qw, qx, qy, qz).normalized().toRotationMatrix(), np.array([x, y, z]))
