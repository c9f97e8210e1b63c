"""Finger contacts (:class:`FingerContact`): a finger's tip (or a rigid pusher point) touching the
object, where its tip centre goes, its IK, and the point contact of the stability problem it gives.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import numpy as np
import pinocchio as pin

from stability import ContactKind, PointContact
from stability.cache import BoundedCache
from stability.contacts import MAX_EDGES
from stability.errors import GrasplessError
from stability.validation import MAX_MAGNITUDE, check_friction, check_integer, check_unit_direction, check_vector

from .finger import Finger
from .live import LiveScene
from .poses import check_pose


class _FingerMemo:
    """What one finger contact keeps between queries (its Data beside the frozen contact): the
    tip centre for the last normal and radius, and the IK solution of the last target."""

    __slots__ = ("centre", "ik")

    def __init__(self) -> None:
        self.centre: tuple | None = None
        self.ik: BoundedCache[np.ndarray] = BoundedCache(1)


@dataclass(frozen=True, eq=False)
class FingerContact:
    """A finger (or a rigid pusher point) touching the object at ``p_in_object``.

    ``p_in_object`` is the contact point [m] on the object's surface, object frame. ``finger`` is
    the finger whose tip is placed there by IK; ``None`` for an ideal pusher point
    (position-controlled, no kinematics). ``q0`` is the start configuration for the IK (it
    chooses the branch, e.g. elbow up or down).

    ``control`` is ``"position"`` (the default; a C_env contact: the finger holds its position)
    or ``"force"`` (C_rob: constant joint torques τ, with J at the IK configuration). Under force
    control, ``force`` is the force [N] the tip applies to the object, object axes, with
    τ = Jᵀ f; or ``torque`` gives the joint torques τ directly (instead of ``force``).

    ``friction`` and ``edges`` are the Coulomb coefficient at the fingertip and the edges of its
    cone (``None``: the scene's). ``normal`` is the unit normal into the object; ``None``: the
    object's face normal at the point.
    """

    p_in_object: Any
    finger: Finger | None = None
    control: str = "position"
    friction: Any = 0.0
    edges: int | None = None
    normal: Any = None
    force: Any = None
    torque: Any = None
    q0: Any = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "p_in_object", check_vector(self.p_in_object, "contact", 3))
        object.__setattr__(self, "friction", check_friction(self.friction))
        if self.control not in ("position", "force"):
            raise GrasplessError(f"Expected 'position' or 'force', got {self.control!r}", "control")
        if self.normal is not None:
            object.__setattr__(self, "normal", check_unit_direction(self.normal, "normal"))
        if self.edges is not None:
            object.__setattr__(self, "edges", check_integer(self.edges, "edges", minimum=3, maximum=MAX_EDGES))
        if self.control == "force":
            if self.finger is None:
                raise GrasplessError("Expected a robot for a force-controlled finger (τ = Jᵀ f needs its J)", "robot")
            if (self.force is None) == (self.torque is None):
                raise GrasplessError("Expected exactly one of 'force' [N] and 'torque' for a force-controlled finger",
                                     "force")
            if self.force is not None:
                object.__setattr__(self, "force", check_vector(self.force, "force", 3))
            else:
                object.__setattr__(self, "torque", check_vector(self.torque, "torque", self.finger.dof))
        elif self.force is not None or self.torque is not None:
            name = "force" if self.force is not None else "torque"
            raise GrasplessError(f"Expected no {name} for a position-controlled finger", name)
        if self.q0 is not None:
            if self.finger is None:
                raise GrasplessError("Expected no q0 for a pusher point without a robot", "q0")
            object.__setattr__(self, "q0", self.finger.check_configuration(self.q0, "q0"))

    @cached_property
    def _memo(self) -> _FingerMemo:
        """This contact's memos (made on first use; cached_property writes past the frozen fields)."""
        return _FingerMemo()

    def tip_centre(self, object_pose: Any, normal: np.ndarray) -> np.ndarray:
        """Where the tip frame goes [m, world] with the object at ``object_pose`` (``world_T_object``):
        the tip sphere's centre, its radius out from the contact point against ``normal`` (the unit
        normal into the object, object frame)."""
        return self._tip_centre(check_pose(object_pose, "object_pose"), normal)

    def _tip_centre(self, pose: pin.SE3, normal: np.ndarray) -> np.ndarray:
        radius = self.finger.tip_radius if self.finger is not None else 0.0
        key = (normal.tobytes(), radius)
        memo = self._memo  # the tip centre in the object frame, for the last normal and radius
        if memo.centre is None or memo.centre[0] != key:
            memo.centre = (key, self.p_in_object - radius * normal)
        return np.asarray(pose.act(memo.centre[1]))

    def configuration(self, object_pose: Any, normal: np.ndarray) -> np.ndarray | None:
        """The finger's joint configuration (IK) with the object at ``object_pose`` (``world_T_object``)
        and its tip touching the contact point from outside (``normal``: into the object, object
        frame); ``None`` for a pusher point."""
        if self.finger is None:
            return None
        return self._configuration(check_pose(object_pose, "object_pose"), normal).copy()

    def _configuration(self, pose: pin.SE3, normal: np.ndarray) -> np.ndarray:
        """The IK solution for a checked pose (a finger is required); the memo's own array: do not modify it."""
        target = self._tip_centre(pose, normal)
        key = target.tobytes()
        memo = self._memo.ik  # one pose at a time is what callers ask
        q = memo.get(key)
        if q is None:
            try:
                memo.clear()  # as before: nothing kept if this IK fails
                if np.abs(target).max() <= MAX_MAGNITUDE:
                    q = memo.put(key, self.finger._ik(target, self.q0))
                else:  # the checked path refuses it, as before
                    q = memo.put(key, self.finger.ik(target, self.q0))
            except GrasplessError as exc:
                raise GrasplessError(exc.message, "contact", exc.source) from None
        return q


def inward_normal(f: FingerContact, live: LiveScene) -> np.ndarray:
    """The unit normal into the object (object frame) at the contact of finger contact ``f``, on the
    object of the scene of ``live`` (checked against its faces): computed once per finger contact
    and scene (the memo's own array: do not modify it)."""
    hit = live.finger_normals.get(id(f))
    if hit is not None and hit[0] is f:
        return hit[1]
    normal = live.object.shape.surface_normal(f.p_in_object, f.normal, live.contact_tolerance, "contact")
    live.finger_normals.put(id(f), (f, normal))
    return normal


def finger_point(f: FingerContact, pose: pin.SE3, rotation: np.ndarray, live: LiveScene, edges: int) -> PointContact:
    """The point contact of finger contact ``f`` at a checked ``pose`` (``world_T_object``;
    ``rotation``: its 3 x 3 matrix) in the scene of ``live``, its cone of ``edges`` edges unless
    ``f`` has its own."""
    normal = inward_normal(f, live)
    edges = f.edges or edges
    if f.control == "position":
        if f.finger is not None:
            f._configuration(pose, normal)  # an unreachable contact is an error, not a silent pusher point
        key = (id(f), edges)  # the same contact at every pose: built once
        hit = live.finger_points.get(key)
        if hit is not None and hit[0] is f:
            return hit[1]
        point = PointContact(ContactKind.POSITION_FINGER, f.p_in_object, normal, f.friction, edges)
        live.finger_points.put(key, (f, point))
        return point
    q = f._configuration(pose, normal)
    offset = rotation @ (f.finger.tip_radius * normal)  # tip centre -> touching point
    jacobian = f.finger._jacobian(q, rotation, offset)
    torque = f.torque if f.torque is not None else jacobian.T @ f.force
    return PointContact(ContactKind.FORCE_FINGER, f.p_in_object, normal, f.friction, edges,
                        jacobian=jacobian, torque=torque)
