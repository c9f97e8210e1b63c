"""Live stability: z evaluated at every sampled pose of a push, in the whole scene.

:class:`planner.PushModel` looks z up in a table built before planning: one value per (pusher
placement, segment kind), exact on one flat table where z does not depend on the planar pose.
:class:`LiveStabilityModel` has the same states, motions (Dubins segments), collision checks and
motion costs, but the margin of a motion is the least z over its sampled poses (no point of the
object or the pusher moving more than ``collision_step`` between two, the poses the collision
checks use), each evaluated at that pose from the scene's own contacts (coal): the table and
every obstacle the object touches there, sliding by the segment's twist. A wall the object is
pushed along is then a contact of the measure, not ignored.

Caching is exact only: a z is reused for the same pose (the same floats), placement and segment
kind, never across poses. Under a threshold (the bottleneck search's, or ``min_margin``) a
motion's poses are evaluated in order and stop at the first below it: that motion is invalid
whatever the rest, and its partial margin (an upper bound) is kept only to answer the same
question again; a lower threshold evaluates it again.
"""

from __future__ import annotations

import math

import numpy as np

import stability
from stability.errors import GrasplessError
from planner.geometry.planar import se3
from planner.models.push import Motion, PushModel
from planner.plugin.model import margin_of

#: Pose z values kept (an exact cache: cleared when full).
POSE_CACHE = 200_000


class LiveStabilityModel(PushModel):
    """A push margin model whose z is evaluated live at each sampled pose (see the module).

    The z table of :class:`PushModel` is still built: it chooses the ``"auto"`` turning radius and
    gives the bottleneck search its levels (the flat table's values; with obstacles touched along
    a motion, z can take others, and a path's own minimum is exact in any case).
    """

    def __post_init__(self) -> None:
        super().__post_init__()
        self._z: dict[tuple, float] = {}  # (x, y, yaw, placement, kind) -> z
        self._partial: set[tuple] = set()  # motion keys whose margin stopped below a bound
        self.live_evaluations = 0  # z evaluated (cache misses)
        # The table's levels are every z only where no obstacle can touch the object.
        self.exact_levels = not self.scenario.environment.obstacles

    # --- z at a pose ----------------------------------------------------------------------------

    def pose_z(self, x: float, y: float, yaw: float, placement: int, kind: str | None) -> float:
        """z of the object at (x [m], y [m], yaw [rad]) on the table, pushed with ``placement``
        along a segment of ``kind`` ("S", "L", "R"), or held at rest by it (``kind`` None), in the
        whole scene; -inf where infeasible."""
        key = (x, y, yaw, placement, kind)
        hit = self._z.get(key)
        if hit is not None:
            return hit
        self.live_evaluations += 1
        p = self.scenario.placements[placement]
        twist = np.zeros(6) if kind is None else self.twist(p, kind)
        z = self._evaluate(lambda: self.problem(p, twist, se3((x, y, yaw), self.scenario.rest_height)))
        if len(self._z) >= POSE_CACHE:
            self._z.clear()
        self._z[key] = z
        return z

    def rest_z(self, x: float, y: float, yaw: float) -> float:
        """z of the object alone at rest at (x, y, yaw) in the whole scene (a re-placement)."""
        key = (x, y, yaw, -1, None)
        hit = self._z.get(key)
        if hit is None:
            self.live_evaluations += 1
            hit = self._evaluate(lambda: self.scenario.scene.contacts(se3((x, y, yaw), self.scenario.rest_height)))
            self._z[key] = hit
        return hit

    @staticmethod
    def _evaluate(problem) -> float:
        """z of ``problem()``; -inf where the scene refuses the pose or the motion there: the object
        overlaps a body (the collision check refuses it too), or the twist moves part of a touching
        face into its body (an arc along a wall: one end of the face would enter it). Supports the
        twist leaves entirely are left out (the box pushed off a wall)."""
        try:
            return margin_of(stability.evaluate(problem()))
        except GrasplessError as exc:
            if exc.field == "pose" or exc.field.startswith(("surfaces", "contacts", "twist")):
                return -math.inf
            raise

    # --- motions -------------------------------------------------------------------------------

    def _bound(self) -> float:
        """Margins below this make a motion invalid: the threshold and min_margin (and 0)."""
        return max(self.threshold, self.min_margin, 0.0)

    def motion(self, a: tuple, b: tuple) -> Motion:
        key = (*a, *b)
        hit = self._cache.get(key)
        if hit is not None and (key not in self._partial or hit.margin < self._bound()):
            return hit
        self._partial.discard(key)
        motion = self._motion(a, b)
        if motion.margin < self._bound():  # _margin stopped at its first pose below the bound
            self._partial.add(key)
        if len(self._cache) > 500_000:
            self._cache.clear()
            self._partial.clear()
        self._cache[key] = motion
        return motion

    def _margin(self, motion: Motion) -> float:
        """The least live z over the motion's sampled poses (and at rest at its start if the
        pusher is re-placed there), stopping at the first pose below :meth:`_bound`."""
        bound = self._bound()
        margin = math.inf
        if motion.replaced:
            margin = self.replacement_margin(motion)
        for segment, poses in zip(motion.segments, self.poses(motion)):
            for x, y, yaw in poses.tolist():
                if margin < bound:
                    return margin
                margin = min(margin, self.pose_z(x, y, yaw, motion.placement, segment.kind))
        return margin

    def segment_margins(self, motion: Motion, poses: list[np.ndarray]) -> list[float]:
        """The least live z over each segment's written poses (denser than the checked ones)."""
        return [min((self.pose_z(x, y, yaw, motion.placement, s.kind) for x, y, yaw in p.tolist()), default=math.inf)
                for s, p in zip(motion.segments, poses)]

    def replacement_margin(self, motion: Motion) -> float:
        x, y, h = motion.start
        return self.rest_z(float(x), float(y), float(self.yaw(h, motion.placement)))

    def motion_margin(self, s1, s2) -> float:
        """The motion's margin (live; see :meth:`_margin`)."""
        a, b = self.values(s1), self.values(s2)
        if max(a[3], b[3]) >= len(self._offsets):
            return -math.inf
        return self.motion(a, b).margin

    # --- states ---------------------------------------------------------------------------------

    def state_valid(self, state) -> bool:
        x, y, h, p = self.values(state)
        if p >= len(self.scenario.placements):
            return False
        yaw = self.yaw(h, p)
        return bool(self.usable[p] and self.pose_free(x, y, yaw, p) and self.pose_z(x, y, yaw, p, None) > 0)

    def state_margin(self, state) -> float:
        x, y, h, p = self.values(state)
        if p >= len(self.scenario.placements):
            return -math.inf
        return self.pose_z(x, y, self.yaw(h, p), p, None)
