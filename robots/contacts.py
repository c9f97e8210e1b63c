"""From the supports and fingers at one pose to the contacts of the stability problem: the twist's
check, the twist that follows the terrain, the supports a motion leaves or is making, the
environment contact of each support (memoized), and errors named after the scene's bodies.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Any

import numpy as np

from stability import ContactKind, PointContact, Representation, SurfaceContact
from stability.errors import GrasplessError
from stability.problem import NORMAL_SPEED_RTOL
from stability.validation import MAX_MAGNITUDE, check_vector

from .live import LiveScene
from .supports import Support
from .terrain import MAX_SUPPORT_TILT


class Leaving(str, Enum):
    """What :meth:`robots.Scene.contacts` does with a support the twist moves entirely away from:
    ``REFUSE`` it (the twist is probably wrong) or ``DROP`` it (the contact breaks at once, as in a
    planner's motion; so is an edge or a vertex the twist moves into: a contact being made)."""

    REFUSE = "refuse"
    DROP = "drop"


@dataclass(frozen=True)
class ContactRequest:
    """How :meth:`robots.Scene.contacts` builds a problem beyond its pose, fingers and twist (as coal's
    request structs): ``leaving`` (a :class:`Leaving`, or its value ``"refuse"`` / ``"drop"``);
    ``extra``, contacts the caller built (stability :class:`PointContact` and :class:`SurfaceContact`,
    object frame: a pusher's points or line), added as they are; ``follow``: the twist is the least
    change of the given one that keeps every support from below sliding on it (a pushed object
    follows the terrain); ``supports``: the scene's supports at the pose, if the caller has them
    (not computed again). Checked once, here."""

    leaving: Leaving = Leaving.REFUSE
    extra: tuple = ()
    follow: bool = False
    supports: tuple | None = None

    def __post_init__(self) -> None:
        try:
            object.__setattr__(self, "leaving", Leaving(self.leaving))
        except ValueError:
            raise GrasplessError(f"Expected 'refuse' or 'drop', got {self.leaving!r}", "leaving") from None
        for i, c in enumerate(self.extra):
            if not isinstance(c, (PointContact, SurfaceContact)):
                raise GrasplessError(f"Expected a PointContact or a SurfaceContact, got {type(c).__name__}",
                                     f"extra[{i}]")
        if not isinstance(self.follow, bool):
            raise GrasplessError(f"Expected true or false, got {self.follow!r}", "follow")
        object.__setattr__(self, "extra", tuple(self.extra))
        if self.supports is not None:
            object.__setattr__(self, "supports", tuple(self.supports))


#: The request of a plain call: supports left refused, no extra contacts, the twist as given.
PLAIN = ContactRequest()


def check_twist(twist: Any) -> np.ndarray:
    """``check_vector(twist, "twist", 6)`` of ``twist``: a float64 array of 6 finite numbers of magnitude
    at most MAX_MAGNITUDE copied without its general path; anything else goes through it (and its
    errors)."""
    if type(twist) is np.ndarray and twist.dtype == np.float64 and twist.shape == (6,):
        values = twist.tolist()
        if all(abs(v) <= MAX_MAGNITUDE for v in values):  # False for nan; inf exceeds the bound
            return np.array(values)
    return check_vector(twist, "twist", 6)


def support_contact(live: LiveScene, s: Support, edges: int, surface: Representation,
                    half_lines: int) -> PointContact | SurfaceContact:
    """The environment contact of support ``s`` (a point for a vertex, else a surface with ``surface``
    and ``half_lines``; ``edges`` edges per cone), memoized on its bits in ``live``."""
    points = s.points_in_object
    key = (points.shape[0], points.tobytes(), s.normal_in_object.tobytes(), s.friction, edges, surface,
           half_lines)
    memo = live.support_contacts
    hit = memo.get(key)
    if hit is None:
        if len(points) == 1:
            hit = PointContact(ContactKind.ENVIRONMENT, points[0], s.normal_in_object, s.friction, edges)
        else:
            hit = SurfaceContact(ContactKind.ENVIRONMENT, points, s.normal_in_object, s.friction, edges, surface,
                                 half_lines)
        memo.put(key, hit)
    return hit


def followed_twist(supports: list[Support], twist: np.ndarray, rotation: np.ndarray, reach: float) -> np.ndarray:
    """``twist`` changed least (ω weighted by the object's ``reach`` [m]) so that no point of a support
    of ``supports`` from below (the object at ``rotation``, ``world_R_object``) moves along its
    normal (rows [n, p × n] · twist = 0), where it moves some point into one (across a ramp's foot);
    unchanged otherwise (sliding, or leaving a support: it is dropped), so a flat table gives the
    same problem bit for bit."""
    rows = [np.concatenate([s.normal_in_object, np.cross(p, s.normal_in_object)])
            for s, below in zip(supports, from_below(supports, rotation)) if below for p in s.points_in_object]
    if not rows:
        return twist
    a = np.array(rows)
    scale = speed_scale(twist, reach)
    speeds = a @ twist
    if speeds.min() >= -NORMAL_SPEED_RTOL * scale:  # into no support: nothing to follow (leaving is dropped)
        return twist
    weights = np.array([1.0, 1.0, 1.0, reach, reach, reach])
    # Every support kept first; if that blocks the motion, the supports it enters alone: the
    # others then lift off where the motion leaves them (within coal's patch tolerance a face
    # tilted across a ramp's foot is still reported whole, though only its edge stays down).
    for keep in (slice(None), speeds < -NORMAL_SPEED_RTOL * scale):
        change = np.linalg.lstsq(a[keep] / weights, speeds[keep], rcond=None)[0] / weights
        followed = twist - change
        if float(np.linalg.norm(followed[:3]) + np.linalg.norm(followed[3:]) * reach) >= 1e-6 * scale:
            return followed
    raise GrasplessError("Expected a motion the supports allow, got one they block (the object is jammed)", "twist")


def from_below(supports: list[Support], rotation: np.ndarray) -> tuple[bool, ...]:
    """Which of ``supports`` hold the object from below at ``rotation`` (``world_R_object``): their
    normal within MAX_SUPPORT_TILT of up, the supports :func:`followed_twist` follows. With the
    supports and the twist, this is all the twist of a problem depends on."""
    up = math.cos(MAX_SUPPORT_TILT)
    return tuple(bool((rotation @ s.normal_in_object)[2] >= up) for s in supports)


def is_made(s: Support, twist: np.ndarray, reach: float) -> bool:
    """Whether support ``s`` is an edge or a vertex that ``twist`` moves into its body: a contact
    being made at this instant (the cube's front edge meeting a ramp's foot), which carries no
    force yet; a face the twist drives into is refused instead (an arc into a wall). ``reach`` [m]:
    the object's, as in :func:`speed_scale`."""
    if len(s.points_in_object) > 2:
        return False
    speeds, scale = normal_speeds(s, twist, reach)
    return bool(np.any(speeds < -NORMAL_SPEED_RTOL * scale))


def is_leaving(s: Support, twist: np.ndarray, reach: float) -> bool:
    """Whether ``twist`` moves every point of support ``s`` away from its body (normal speeds
    above stability's NORMAL_SPEED_RTOL of the fastest an object point moves, the object's
    ``reach`` [m] as in :func:`speed_scale`)."""
    speeds, scale = normal_speeds(s, twist, reach)
    return bool(np.all(speeds > NORMAL_SPEED_RTOL * scale))


def normal_speeds(s: Support, twist: np.ndarray, reach: float) -> tuple[np.ndarray, float]:
    """The speeds [m/s] of support ``s``'s points along its normal (positive: away from the body),
    and the fastest an object point moves under ``twist`` (:func:`speed_scale` with ``reach``)."""
    speeds = (twist[:3] + np.cross(twist[3:], s.points_in_object)) @ s.normal_in_object
    return speeds, speed_scale(twist, reach)


def speed_scale(twist: np.ndarray, reach: float) -> float:
    """[m/s] ``‖v‖ + ‖ω‖ reach`` of ``twist`` = [v, ω], the object's ``reach`` [m] the farthest its
    points are from the COM: the fastest an object point moves under the twist."""
    return float(np.linalg.norm(twist[:3]) + np.linalg.norm(twist[3:]) * reach)


def relabel(exc: GrasplessError, labels: dict[str, list[str]]) -> GrasplessError:
    """Name the scene body behind the problem field of error ``exc``, such as ``surfaces[0]`` (e.g.
    the table): ``labels`` maps ``"contacts"`` and ``"surfaces"`` to the body of each entry.

    Such an error says that the twist breaks that contact, so it is reported on ``twist``.
    """
    field_name = exc.field or ""
    for key, names in labels.items():
        for i, name in enumerate(names):
            prefix = f"{key}[{i}]"
            if field_name == prefix or field_name.startswith((prefix + " ", prefix + ".")):
                where = name if name.startswith("fingers") else f"the contact with {name!r}"
                return GrasplessError(f"{exc.message} ({where})", "twist", exc.source)
    return exc
