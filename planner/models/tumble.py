"""Tumbling: rotating the object about one of its bottom edges onto the adjacent side face.

The edge is a line contact rotating about itself: with the object's angular velocity ω along the
edge and v = ω × (COM − edge point), every point of the edge has zero velocity, so the edge
sticks and the representative points are its two ends. Fingers are position-controlled and
stick to the object (they drive the rotation). z is evaluated along the tilt angle θ, strictly
between resting on the bottom face (θ = 0) and landing on the side face.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

import stability
from robots import FingerContact, Scene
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
