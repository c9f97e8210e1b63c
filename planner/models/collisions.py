"""Collision checks of a pushed object: the object and the pusher's spheres against the
obstacles (coal), and the bounds of the COM."""

from __future__ import annotations

import math

import coal
import numpy as np

from planner.scenarios.push import Placement, Scenario


def inside_bounds(bounds: np.ndarray, poses: np.ndarray) -> bool:
    """Whether every pose of ``poses`` (k x 3: x, y, yaw) has its COM inside ``bounds``
    [[x_min, x_max], [y_min, y_max]] [m]."""
    xy = poses[:, :2]
    return bool(np.all((xy >= bounds[:, 0]) & (xy <= bounds[:, 1])))


class CollisionChecker:
    """The object and the pusher's spheres against the obstacles, and the bounds of the COM.

    A bounding sphere around the object and its pusher is tested against every obstacle's face
    planes in numpy for all poses at once (a pose whose sphere is beyond one face plane cannot
    touch that convex obstacle); coal is called only for the poses left. ``sc`` is the scenario
    (its object, pusher, obstacles and bounds).
    """

    def __init__(self, sc: Scenario):
        self.sc = sc
        self.height = sc.rest_height
        self.shape = sc.object.shape.geometry
        self.radius = float(np.linalg.norm(sc.object.shape.vertices, axis=1).max())
        self.obstacles = []
        for o in sc.environment.obstacles:
            self.obstacles.append((o.shape.geometry, coal.Transform3s(np.asarray(o.pose.rotation),
                                                                      np.asarray(o.pose.translation)), *o.planes()))
        self.sphere = coal.Sphere(max(sc.pusher_radius, 1e-9))
        self.tolerance = sc.scene.contact_tolerance
        self.request = coal.CollisionRequest()

    def free(self, poses: np.ndarray, placement: Placement) -> bool:
        """True if none of ``poses`` (k x 3: x, y, yaw) collides or leaves the bounds, with the pusher
        of ``placement``."""
        if not inside_bounds(self.sc.bounds, poses):
            return False
        if not self.obstacles:
            return True
        pusher = placement.points_in_object - self.sc.pusher_radius * placement.normal_in_object
        reach = max(self.radius, float(np.linalg.norm(pusher, axis=1).max()) + self.sc.pusher_radius)
        centres = np.column_stack([poses[:, :2], np.full(len(poses), self.height)])
        for geometry, tf, normals, offsets in self.obstacles:
            near = np.flatnonzero((centres @ normals.T + offsets).max(axis=1) <= reach)
            for k in near:
                x, y, yaw = poses[k]
                c, s = math.cos(yaw), math.sin(yaw)
                rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
                if self._hits(self.shape, coal.Transform3s(rotation, centres[k]), geometry, tf):
                    return False
                for p in pusher:  # the sphere just outside the face, its centre a radius out
                    if self._hits(self.sphere, coal.Transform3s(np.eye(3), rotation @ p + centres[k]), geometry, tf):
                        return False
        return True

    def _hits(self, s1, t1, s2, t2) -> bool:
        result = coal.CollisionResult()
        coal.collide(s1, t1, s2, t2, self.request, result)
        if not result.isCollision():
            return False
        return -min(result.getContact(k).penetration_depth for k in range(result.numContacts())) > self.tolerance
