"""Tumbling: rotating the object about one of its bottom edges onto the adjacent side face.

The edge is a line contact rotating about itself: with the object's angular velocity ω along the
edge and v = ω × (COM − edge point), every point of the edge has zero velocity, so the edge
sticks and the representative points are its two ends. Fingers are position-controlled and
stick to the object (they drive the rotation). z is evaluated along the tilt angle θ, strictly
between resting on the bottom face (θ = 0) and landing on the side face.

On terrain (:func:`live_tumble`) the tumble starts from the object's settled pose (tilted on a
ramp) and may roll over a contact it meets (a platform's corner): the object then turns about
the line through that contact parallel to the edge, by the rest of the landing angle, so that
a box standing at a low step can be tipped onto it. z is evaluated from the scene's contacts at
every sampled total tilt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

import stability
from robots import FingerContact, Scene
from robots.contacts import ContactRequest, Leaving
from robots.environment import overlap
from robots.poses import to_coal
from stability.errors import GrasplessError

from planner.geometry.edges import TumbleEdge, tumble_pose, tumble_twist

#: Angles [rad] kept away from the two faces: there the support is a face, whose other points
#: would lift off or sink in under the edge's rotation.
FACE_CLEARANCE = 1e-3


@dataclass(frozen=True)
class TumbleProfile:
    """z along the tilt: ``angles`` [rad], ``z`` (nan where the fingers cannot hold the object)."""

    edge: TumbleEdge
    angles: np.ndarray
    z: np.ndarray

    @property
    def feasible(self) -> bool:
        """z > 0 at every sampled angle (inf counts: the fingers resist every disturbance)."""
        return bool(not np.isnan(self.z).any() and np.all(self.z > 0))

    @property
    def min_z(self) -> float:
        """The least z over the sampled angles; nan where the fingers cannot hold the object at one."""
        return float(np.nan if np.isnan(self.z).any() else self.z.min())


def tumble_profile(scene: Scene, rest_pose, edge: TumbleEdge, fingers: list[FingerContact],
                   samples: int = 91) -> TumbleProfile:
    """z of the object of ``scene`` tumbled about ``edge`` from ``rest_pose`` (``world_T_object``),
    driven by the finger contacts ``fingers``, at ``samples`` tilt angles between the two faces (clear
    of each by :data:`FACE_CLEARANCE`)."""
    if samples < 2:
        raise GrasplessError(f"Expected at least 2 samples, got {samples}", "samples")
    angles = np.linspace(FACE_CLEARANCE, edge.landing - FACE_CLEARANCE, samples)
    twist = tumble_twist(edge)
    z = np.empty(samples)
    for i, angle in enumerate(angles):
        result = stability.evaluate(scene.contacts(tumble_pose(rest_pose, edge, angle), fingers, twist))
        z[i] = result.z if result.feasible else math.nan
    return TumbleProfile(edge, angles, z)


def candidate_fingers(scene: Scene, edge: TumbleEdge, friction: float, offsets: tuple[float, ...] = (-0.25, 0.0, 0.25)
                      ) -> list[FingerContact]:
    """Pusher points (friction coefficient ``friction``) that can drive the tilt about ``edge``: on
    every face of the object of ``scene`` but the bottom, the landing face and the faces the axis
    crosses, at the face's centre and at ``offsets`` (times the face's extent) from it across the
    axis."""
    shape = scene.object.shape
    tol = 1e-9 * shape.size + 1e-12
    out = []
    for n, d in zip(shape.facet_normals, shape.facet_offsets):
        if abs(n @ edge.axis_in_object) > 1 - 1e-9 or n @ edge.bottom_normal_in_object > 1 - 1e-9 \
                or n @ edge.side_normal_in_object > 1 - 1e-9:
            continue
        face = shape.vertices[np.abs(shape.vertices @ n + d) <= tol]
        centre = face.mean(axis=0)
        across = np.cross(n, edge.axis_in_object)
        across /= np.linalg.norm(across)
        extent = float(np.ptp(face @ across))
        for k in offsets:
            out.append(FingerContact(centre + k * extent * across, friction=friction))
    return out


@dataclass(frozen=True)
class TumbleChoice:
    """The best finger placement found for a tumble and its profile (``feasible`` False: none holds)."""

    fingers: tuple[FingerContact, ...]
    profile: TumbleProfile
    tried: int

    @property
    def feasible(self) -> bool:
        """Whether the placement keeps z > 0 at every sampled angle (:attr:`TumbleProfile.feasible`)."""
        return self.profile.feasible


def choose_fingers(scene: Scene, rest_pose, edge: TumbleEdge, candidates: list[FingerContact], samples: int = 31,
                   pairs_of: int = 4) -> TumbleChoice:
    """The one or two of ``candidates`` that keep the largest minimum z over the whole tilt of the
    object of ``scene`` about ``edge`` from ``rest_pose`` (``world_T_object``), at ``samples`` angles.

    Every single candidate is evaluated, then every pair of the ``pairs_of`` best singles (by
    their minimum z, then by how many angles they hold). Infeasible (``feasible`` False, the best
    attempt returned) when no placement keeps z > 0 at every sampled angle: never faked.
    """
    if not candidates:
        raise GrasplessError("Expected at least one candidate finger", "candidates")

    def score(profile: TumbleProfile) -> tuple[float, int]:
        held = int(np.sum(~np.isnan(profile.z) & (profile.z > 0)))
        return (profile.min_z if profile.feasible else -math.inf, held)

    singles = []
    for c in candidates:
        singles.append(((c,), tumble_profile(scene, rest_pose, edge, [c], samples)))
        if singles[-1][1].min_z == math.inf:  # resists every disturbance at every angle: nothing is better
            return TumbleChoice((c,), singles[-1][1], len(singles))
    ranked = sorted(singles, key=lambda fp: score(fp[1]), reverse=True)
    best = ranked[:pairs_of]
    tried = list(singles)
    for i in range(len(best)):
        for j in range(i + 1, len(best)):
            fingers = best[i][0] + best[j][0]
            tried.append((fingers, tumble_profile(scene, rest_pose, edge, list(fingers), samples)))
    fingers, profile = max(tried, key=lambda fp: score(fp[1]))
    return TumbleChoice(fingers, profile, len(tried))


# --- live tumbles: on terrain, from the scene's own contacts ------------------------------------------

#: Most pivots one live tumble may roll over (the bottom edge, then each new contact it tips onto).
MAX_PIVOTS = 4
#: [rad] Contact angles are bisected to this.
CONTACT_XTOL = 1e-12


@dataclass(frozen=True)
class Pivot:
    """One stage of a live tumble: from total tilt ``start`` [rad] the object turns about the line
    through ``point_in_object`` [m] (face frame) along the tumble edge's axis, from ``pose``
    (``world_T_faceframe`` at ``start``)."""

    start: float
    point_in_object: np.ndarray
    pose: pin.SE3
    body: str  # what it turns on: "support" (the start's, under the edge), or the body it tipped onto


@dataclass(frozen=True)
class LiveTumble:
    """A tumble about ``edge`` evaluated in the whole scene from the settled pose ``pivots[0].pose``.

    The object turns about the edge until it touches another body (the side face meets a
    platform's corner), then about the line through that contact parallel to the edge (it rolls
    over onto the platform, the old pivot lifting), and so on, until it has turned by
    ``edge.landing`` in all: the landing face down, at ``landed`` (``world_T_faceframe`` of the
    source face, None when the tumble is blocked, see ``reason``). ``profile``: z at the profile's
    total tilt angles from the scene's contacts there (supports with their μ, the fingers), the
    twist the turn about the pivot of that angle.
    """

    edge: TumbleEdge
    pivots: tuple[Pivot, ...]
    landed: pin.SE3 | None
    profile: TumbleProfile
    reason: str = ""

    @property
    def feasible(self) -> bool:
        """Landed, and z > 0 at every sampled angle."""
        return self.landed is not None and self.profile.feasible

    def pivot_at(self, angle: float) -> Pivot:
        """The stage that turns the object at total tilt ``angle`` [rad]."""
        return next(p for p in reversed(self.pivots) if p.start <= angle)

    def pose(self, angle: float):
        """``world_T_faceframe`` at total tilt ``angle`` [rad]: turned about the pivot of that angle."""
        p = self.pivot_at(angle)
        return tumble_pose(p.pose, _about(self.edge, p.point_in_object), angle - p.start)

    def twist(self, angle: float) -> np.ndarray:
        """The object's twist at unit tilting speed at total tilt ``angle`` [rad] (face frame at the COM)."""
        return tumble_twist(_about(self.edge, self.pivot_at(angle).point_in_object))

    def reach(self, points: np.ndarray) -> float:
        """[m] The farthest of ``points`` (k x 3, face frame) from any of the pivots' axes."""
        axis = self.edge.axis_in_object
        out = 0.0
        for p in self.pivots:
            d = points - p.point_in_object
            out = max(out, float(np.linalg.norm(d - np.outer(d @ axis, axis), axis=1).max()))
        return out


def _about(edge: TumbleEdge, point: np.ndarray) -> TumbleEdge:
    """``edge`` moved to turn about the parallel line through ``point`` (face frame)."""
    return TumbleEdge(edge.name, np.asarray(point, dtype=float), edge.axis_in_object, edge.side_normal_in_object,
                      edge.bottom_normal_in_object, edge.landing)


def _off_line(pivot: Pivot, point: np.ndarray, axis: np.ndarray) -> float:
    """[m] How far ``point`` (face frame) is from the line of ``pivot`` along the unit ``axis``."""
    d = point - pivot.point_in_object
    return float(np.linalg.norm(d - (d @ axis) * axis))


def _depth(scene: Scene, pose: pin.SE3, only: int | None = None) -> tuple[float, int]:
    """The deepest overlap [m] of the object of ``scene`` at ``pose`` with any body (or body ``only``),
    and that body's index."""
    tf = to_coal(pose)
    geometry = scene.object.shape.geometry
    best, which = 0.0, -1
    for k, (_, body, body_tf, _) in enumerate(scene.environment.bodies()):
        if only is not None and k != only:
            continue
        d = overlap(geometry, tf, body, body_tf)
        if d > best:
            best, which = d, k
    return best, which


def _witness(scene: Scene, pose: pin.SE3, body: int) -> np.ndarray:
    """The point of the object (face frame) nearest body ``body`` at ``pose`` (coal's witness)."""
    _, shape, body_tf, _ = scene.environment.bodies()[body]
    result = coal.DistanceResult()
    coal.distance(scene.object.shape.geometry, to_coal(pose), shape, body_tf, coal.DistanceRequest(), result)
    return pose.actInv(np.asarray(result.getNearestPoint1(), dtype=float))


def live_tumble(scene: Scene, start: pin.SE3, edge: TumbleEdge, fingers, angles: np.ndarray, step: float,
                request: ContactRequest | None = None) -> LiveTumble:
    """The tumble of the object of ``scene`` (in a face frame, the whole environment: terrain,
    obstacles, patches) about ``edge`` from its settled pose ``start`` (``world_T_faceframe``),
    driven by the position-controlled points ``fingers``, with z at the total tilt ``angles`` [rad].

    The contacts it tips onto are found on a grid of tilts where no point of the object moves more
    than ``step`` [m] (an overlap of more than the contact tolerance there), their angle bisected
    to :data:`CONTACT_XTOL` (the last angle with no overlap of the body it meets), the witness point (coal's
    nearest point there) becoming the next pivot. A pivot whose turn would drive
    the object into a body at once (a concave trap), more than :data:`MAX_PIVOTS` of them or an
    overlap at the landing is a blocked tumble (``landed`` None, z nan). ``request``: the
    :class:`robots.ContactRequest` of the problems (default: contacts the turn leaves or is making
    dropped, as in a planner's motion).
    """
    request = ContactRequest(leaving=Leaving.DROP) if request is None else request
    tol = scene.contact_tolerance
    points = scene.object.shape.vertices
    pivots = [Pivot(0.0, np.asarray(edge.point_in_object, dtype=float), start, "support")]
    landing = edge.landing
    reason = ""
    blocked = False
    while True:
        p = pivots[-1]
        about = _about(edge, p.point_in_object)
        d = points - p.point_in_object
        radius = float(np.linalg.norm(d - np.outer(d @ edge.axis_in_object, edge.axis_in_object), axis=1).max())
        n = max(2, math.ceil((landing - p.start) * radius / step) + 1)
        grid = np.linspace(0.0, landing - p.start, n)[1:]
        hit = None
        for k, a in enumerate(grid):
            depth, body = _depth(scene, tumble_pose(p.pose, about, float(a)))
            if depth > tol:
                hit = (float(grid[k - 1]) if k else 0.0, float(a), body)
                break
        if hit is None:
            break
        lo, hi, body = hit
        while hi - lo > CONTACT_XTOL:
            mid = 0.5 * (lo + hi)
            if _depth(scene, tumble_pose(p.pose, about, mid), body)[0] > 0.0:
                hi = mid
            else:
                lo = mid
        pose = tumble_pose(p.pose, about, lo)
        name = scene.environment.bodies()[body][0]
        point = _witness(scene, pose, body)
        if len(pivots) >= MAX_PIVOTS or (lo <= 1e-9 and any(_off_line(q, point, edge.axis_in_object) <= tol for q in pivots)):
            blocked = True  # a trap: turning about the new contact drives it back into an earlier one
            reason = (f"more than {MAX_PIVOTS} pivots" if len(pivots) >= MAX_PIVOTS
                      else f"turning about {p.body!r} drives it into {name!r} at once")
            break
        pivots.append(Pivot(p.start + lo, point, pose, name))
    landed = None
    if not blocked:
        last = pivots[-1]
        landed = tumble_pose(last.pose, _about(edge, last.point_in_object), landing - last.start)
        if _depth(scene, landed)[0] > tol:
            landed, reason = None, "it lands overlapping a body"
    tumble = LiveTumble(edge, tuple(pivots), landed, TumbleProfile(edge, np.asarray(angles, dtype=float),
                                                                  np.full(len(angles), math.nan)), reason)
    if landed is None:
        return tumble
    z = np.empty(len(angles))
    for i, angle in enumerate(angles):
        problem = live_problem(scene, tumble, fingers, float(angle), request)
        try:
            result = None if problem is None else stability.evaluate(problem)
        except GrasplessError:
            result = None
        z[i] = result.z if result is not None and result.feasible else math.nan
    return LiveTumble(edge, tumble.pivots, landed, TumbleProfile(edge, tumble.profile.angles, z), reason)


def live_problem(scene: Scene, tumble: LiveTumble, fingers, angle: float, request: ContactRequest | None = None):
    """The stability problem of the live ``tumble`` at total tilt ``angle`` [rad] as
    :func:`live_tumble` evaluates it (the contacts of ``scene`` at :meth:`LiveTumble.pose`, the
    position-controlled ``fingers``, :meth:`LiveTumble.twist`; ``request`` default: contacts the
    turn leaves or is making dropped); None where there is none (no contact, or a face the turn
    drives into)."""
    request = ContactRequest(leaving=Leaving.DROP) if request is None else request
    try:
        return scene.contacts(tumble.pose(angle), list(fingers), tumble.twist(angle), request)
    except GrasplessError:
        return None
