"""Planar poses (x [m], y [m], yaw [rad]): composition, inverse, angle wrapping, and the SE(3)
pose of a planar pose at a height."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin


def se3(planar, z: float = 0.0) -> pin.SE3:
    """The SE(3) pose of the planar pose ``planar`` (x, y, yaw) [m, m, rad]: rotated by yaw about
    the vertical, at (x, y, ``z`` [m])."""
    x, y, yaw = (float(v) for v in planar[:3])
    return pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw), np.array([x, y, z]))


def compose(a, b) -> np.ndarray:
    """Planar composition ``a ∘ b`` of (x, y, yaw) poses [m, m, rad]: ``b`` expressed in the frame
    of ``a``; the yaw is wrapped to [-π, π)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([a[0] + c * b[0] - s * b[1], a[1] + s * b[0] + c * b[1], wrap(a[2] + b[2])])


def inverse(a) -> np.ndarray:
    """The inverse of the planar pose ``a`` (x, y, yaw) [m, m, rad]: ``compose(a, inverse(a))``
    is (0, 0, 0)."""
    c, s = math.cos(a[2]), math.sin(a[2])
    return np.array([-c * a[0] - s * a[1], s * a[0] - c * a[1], wrap(-a[2])])


def wrap(angle: float) -> float:
    """``angle`` [rad] in [-π, π)."""
    return (angle + math.pi) % (2 * math.pi) - math.pi

