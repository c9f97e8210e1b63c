"""Edges of the object's bottom face: the edges it tumbles or pivots about, their ends and frames,
and the object's pose and twist turning about one."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots import Scene
from robots.poses import check_pose
from stability.errors import GrasplessError


@dataclass(frozen=True)
class TumbleEdge:
    """A bottom edge to tumble over, in the object frame at the COM.

    ``point_in_object`` [m] is a point of the edge, ``axis_in_object`` the unit rotation axis
    (the object tips towards the side face when turning about it by +θ), ``landing`` [rad] the
    angle at which the side face lies on the table.
    """

    name: str
    point_in_object: np.ndarray
    axis_in_object: np.ndarray
    side_normal_in_object: np.ndarray  # outward normal of the face it lands on
    bottom_normal_in_object: np.ndarray  # outward normal of the face it rests on
    landing: float


def bottom_edges(scene: Scene, rest_pose) -> list[TumbleEdge]:
    """The edges between the face the object of ``scene`` rests on at ``rest_pose``
    (``world_T_object``) and each adjacent face (not those meeting it at a vertex only)."""
    pose = check_pose(rest_pose, "pose")
    shape = scene.object.shape
    down = np.asarray(pose.rotation).T @ np.array([0.0, 0.0, -1.0])  # world down, object frame
    k_bottom = int(np.argmax(shape.facet_normals @ down))
    n_bottom = shape.facet_normals[k_bottom]
    if n_bottom @ down < 1 - 1e-9:
        raise GrasplessError("Expected the object resting on a face (a face normal pointing straight down)", "pose")
    tol = 1e-9 * shape.size + 1e-12
    on_bottom = np.abs(shape.vertices @ n_bottom + shape.facet_offsets[k_bottom]) <= tol
    edges = []
    for k, (n, d) in enumerate(zip(shape.facet_normals, shape.facet_offsets)):
        if k == k_bottom:
            continue
        shared = shape.vertices[on_bottom & (np.abs(shape.vertices @ n + d) <= tol)]
        if len(shared) < 2:
            continue  # meets the bottom face at a vertex only
        axis = np.cross(n, n_bottom)
        axis /= np.linalg.norm(axis)
        landing = math.acos(float(np.clip(n @ n_bottom, -1.0, 1.0)))
        edges.append(TumbleEdge(f"face {k}", shared[0], axis, n, n_bottom, landing))
    return edges


def tumble_pose(rest_pose, edge: TumbleEdge, angle: float) -> pin.SE3:
    """``world_T_object`` after turning by ``angle`` [rad] about ``edge`` from ``rest_pose``
    (``world_T_object``)."""
    pose = check_pose(rest_pose, "pose")
    pivot = pose.act(edge.point_in_object)
    turn = pin.exp3(np.asarray(pose.rotation) @ edge.axis_in_object * angle)
    return pin.SE3(turn @ np.asarray(pose.rotation), pivot + turn @ (np.asarray(pose.translation) - pivot))


def tumble_twist(edge: TumbleEdge) -> np.ndarray:
    """The object's twist [v (m/s), ω (rad/s)] at unit tilting speed about ``edge``, object frame at
    the COM."""
    omega = edge.axis_in_object
    return np.concatenate([np.cross(omega, -edge.point_in_object), omega])


def tipping_angle(edge: TumbleEdge) -> float:
    """The tilt [rad] about ``edge`` at which the COM passes over it (gravity then helps the tumble)."""
    r = -edge.point_in_object  # edge -> COM, across the axis
    r = r - (r @ edge.axis_in_object) * edge.axis_in_object
    up = -edge.bottom_normal_in_object  # at rest
    return math.atan2(float(np.linalg.norm(np.cross(up, r))), float(up @ r))


def edge_frame(shape, edge: TumbleEdge) -> pin.SE3:
    """``face_T_edge`` of ``edge``, a bottom edge of ``shape`` (the object's shape in the face frame):
    origin at the edge's midpoint, x the horizontal tilt direction, z up."""
    h = edge.side_normal_in_object[:2] / np.linalg.norm(edge.side_normal_in_object[:2])
    rotation = np.array([[h[0], -h[1], 0.0], [h[1], h[0], 0.0], [0.0, 0.0, 1.0]])
    return pin.SE3(rotation, edge_ends(shape, edge).mean(axis=0))


def edge_ends(shape, edge: TumbleEdge) -> np.ndarray:
    """The two ends [m] of ``edge``, a bottom edge of ``shape`` (face frame), in order along its axis."""
    tol = 1e-9 * shape.size + 1e-12
    d = shape.vertices - edge.point_in_object
    on = np.linalg.norm(d - np.outer(d @ edge.axis_in_object, edge.axis_in_object), axis=1) <= tol
    on &= np.abs((shape.vertices - edge.point_in_object) @ edge.bottom_normal_in_object) <= tol
    points = shape.vertices[on]
    t = (points - edge.point_in_object) @ edge.axis_in_object
    return np.array([points[np.argmin(t)], points[np.argmax(t)]])
