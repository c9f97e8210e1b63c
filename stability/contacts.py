"""Contacts between the object and the environment or the robot fingers.

All vectors are in the object frame, whose origin is the object's centre of mass.
Normals point into the object (they are the direction of the push the object receives).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import Enum
from typing import TYPE_CHECKING

import numpy as np

from .errors import GrasplessError
from .validation import (check_array, check_enum, check_friction, check_integer, check_unit_direction,
                         check_vector)
from .vec import cross, norm

if TYPE_CHECKING:
    from .surfaces import PolygonFrame


#: Bounds that keep one problem within this machine's memory and time.
MAX_EDGES = 256
MAX_HALF_LINES = 256


class ContactKind(str, Enum):
    """Who touches the object: the environment or a position-controlled finger (both in C_env),
    or a force-controlled finger (C_rob, with constant joint torques)."""

    ENVIRONMENT = "environment"
    POSITION_FINGER = "position_finger"
    FORCE_FINGER = "force_finger"

    @classmethod
    def parse(cls, value: object, field_name: str = "type") -> ContactKind:
        """The kind named by ``value`` (a :class:`ContactKind` or its string, e.g. ``"environment"``);
        any other value raises :class:`GrasplessError` naming the field ``field_name``."""
        return check_enum(cls, value, field_name)


class Representation(str, Enum):
    """How a surface contact becomes representative points (Sections 4.1 and 4.2)."""

    VERTICES = "vertices"
    ROTATION = "rotation"

    @classmethod
    def parse(cls, value: object, field_name: str = "representation") -> Representation:
        """The representation named by ``value`` (a :class:`Representation` or its string,
        ``"vertices"`` or ``"rotation"``); any other value raises :class:`GrasplessError` naming the
        field ``field_name``."""
        return check_enum(cls, value, field_name)


def _check_common(obj: PointContact | SurfaceContact) -> None:
    object.__setattr__(obj, "kind", ContactKind.parse(obj.kind))
    object.__setattr__(obj, "normal", check_unit_direction(obj.normal, "normal"))
    object.__setattr__(obj, "friction", check_friction(obj.friction))
    object.__setattr__(obj, "edges", check_integer(obj.edges, "edges", minimum=3, maximum=MAX_EDGES))


@dataclass(frozen=True, eq=False)
class PointContact:
    """One contact point.

    ``kind`` is ``environment``, ``position_finger`` or ``force_finger``. ``p_in_object`` is the
    contact position [m], object frame; ``normal`` the unit normal into the object (normalized on
    construction).

    ``friction`` is the Coulomb coefficient μ >= 0; ``edges`` the number ``s`` of edges of the
    polyhedral friction cone (>= 3). ``sliding_velocity`` is the velocity [m/s] of the object's
    material point relative to the touching body; ``None``: from the problem's twist for the
    environment, zero (sticking) for fingers.

    For force fingers only, ``jacobian`` is the 3 x n fingertip Jacobian expressed in the object
    frame, and ``torque`` the constant joint torques τ [N·m] (n,), with τ = Jᵀ f.
    """

    kind: ContactKind
    p_in_object: np.ndarray
    normal: np.ndarray
    friction: float
    edges: int = 12
    sliding_velocity: np.ndarray | None = None
    jacobian: np.ndarray | None = None
    torque: np.ndarray | None = None

    def __post_init__(self) -> None:
        _check_common(self)
        object.__setattr__(self, "p_in_object", check_vector(self.p_in_object, "position", 3))
        if self.sliding_velocity is not None:
            v = check_vector(self.sliding_velocity, "sliding_velocity", 3)
            if abs(v @ self.normal) > 1e-6 * norm(v):
                raise GrasplessError(
                    f"Expected a velocity in the contact's tangent plane, got {v.tolist()} with "
                    f"{v @ self.normal:.3g} m/s along the normal (the contact would break)",
                    "sliding_velocity",
                )
            object.__setattr__(self, "sliding_velocity", v)
        if self.kind is ContactKind.FORCE_FINGER:
            if self.jacobian is None:
                raise GrasplessError("Expected a 3 x n Jacobian for a force_finger contact, got none", "jacobian")
            if self.torque is None:
                raise GrasplessError("Expected joint torques for a force_finger contact, got none", "torque")
            jac = check_array(self.jacobian, "jacobian", (3, None), "a matrix")
            if jac.shape[1] == 0:
                raise GrasplessError("Expected a 3 x n Jacobian with n >= 1, got shape (3, 0)", "jacobian")
            tau = check_vector(self.torque, "torque", jac.shape[1])
            object.__setattr__(self, "jacobian", jac)
            object.__setattr__(self, "torque", tau)
        elif self.jacobian is not None or self.torque is not None:
            name = "jacobian" if self.jacobian is not None else "torque"
            raise GrasplessError(f"Expected no {name} on a {self.kind.value} contact (force_finger only)", name)
        _freeze(self, ("p_in_object", "normal", "sliding_velocity", "jacobian", "torque"))


@dataclass(frozen=True, eq=False)
class SurfaceContact:
    """A convex polygon (or a line segment) in contact with the environment or a position finger.

    ``kind`` is ``environment`` or ``position_finger`` (force fingers touch at one point).
    ``polygon`` holds the vertices [m] (m x 3, m >= 2) in the object frame, coplanar, in convex
    position, in order around the boundary; two vertices make a line contact. ``normal`` is the
    unit normal into the object, perpendicular to the polygon. ``friction`` and ``edges`` are as
    for :class:`PointContact`.

    ``representation`` is ``vertices`` (Section 4.1: the vertices as point contacts) or
    ``rotation`` (Section 4.2: vertices, boundary points along half-lines from the centre of
    rotation, and the COR); ``half_lines`` is the number H of half-lines of the rotation
    representation (>= 0).

    ``relative_twist`` is the twist [v (m/s), ω (rad/s)] of the object relative to the touching
    body, in the object frame at the COM; ``None``: the problem's twist for the environment, zero
    for a finger.
    """

    kind: ContactKind
    polygon: np.ndarray
    normal: np.ndarray
    friction: float
    edges: int = 12
    representation: Representation = Representation.VERTICES
    half_lines: int = 4
    relative_twist: np.ndarray | None = None
    #: The checked polygon in its own plane (:class:`stability.surfaces.PolygonFrame`).
    frame: PolygonFrame = field(init=False, repr=False)

    def __post_init__(self) -> None:
        _check_common(self)
        if self.kind is ContactKind.FORCE_FINGER:
            raise GrasplessError(
                "Expected 'environment' or 'position_finger' for a surface; a force finger touches at one point "
                "(use a contact)",
                "type",
            )
        object.__setattr__(self, "representation", Representation.parse(self.representation))
        object.__setattr__(self, "half_lines", check_integer(self.half_lines, "half_lines", minimum=0, maximum=MAX_HALF_LINES))
        poly = check_array(self.polygon, "polygon", (None, 3), "a list of 3D vertices")
        if len(poly) < 2:
            raise GrasplessError(f"Expected at least 2 vertices, got {len(poly)}", "polygon")
        object.__setattr__(self, "polygon", poly)
        if self.relative_twist is not None:
            object.__setattr__(self, "relative_twist", check_vector(self.relative_twist, "relative_twist", 6))
        # Geometry checks (coplanar, perpendicular to the normal, convex) live with the geometry;
        # the checked frame is kept for the problem's representative points.
        from .surfaces import polygon_frame

        object.__setattr__(self, "frame", polygon_frame(poly, self.normal))
        _freeze(self, ("polygon", "normal", "relative_twist"))


def _freeze(contact: object, names: tuple[str, ...]) -> None:
    """Make the contact's checked arrays read-only: a contact is immutable, and problems built
    from the same contact objects share what they resolve from them (stability.problem)."""
    for name in names:
        value = getattr(contact, name)
        if value is not None:
            value.setflags(write=False)


@dataclass(frozen=True, eq=False)
class ContactPoint:
    """A point contact resolved for the LP: its edges matrix C_j and, for force fingers, J and τ.

    ``source`` says where it came from, e.g. ``"contacts[0]"`` or ``"surfaces[1] COR"``.
    """

    in_env: bool
    p_in_object: np.ndarray
    normal: np.ndarray
    edges: np.ndarray  # (3, s_j): unit edges C_j
    source: str
    jacobian: np.ndarray | None = None
    torque: np.ndarray | None = None

    @property
    def sliding(self) -> bool:
        """True for a sliding contact: one edge opposing the motion instead of a full cone."""
        return self.edges.shape[1] == 1

    def __post_init__(self) -> None:
        # Computed once: the LP backends read them on every evaluation.
        object.__setattr__(self, "wrench_edges", np.concatenate((self.edges, cross(self.p_in_object, self.edges.T).T)))
        object.__setattr__(self, "normal_wrench", np.concatenate([self.normal, cross(self.p_in_object, self.normal)]))

    #: W_j C_j: the 6 x s_j wrenches [force; p × force] of the unit edges, about the COM.
    wrench_edges: np.ndarray = field(init=False, repr=False)
    #: (n, p × n): the wrench of the unit normal force, used to split C_env into pieces.
    normal_wrench: np.ndarray = field(init=False, repr=False)
