"""Live pivots (issue 30): a pivot phase evaluated in the whole scene (friction patches, obstacles
within reach) at its own planar start, instead of the table's phase profile.

A :class:`planner.models.pivot.PivotModel` computes z along each phase once, at the canonical
start (the face frame at the origin, the table alone). On flat table the phase started at the
planar pose ``s`` is that problem moved rigidly by ``se3(s)``: the object at
``se3(s) · pose(kind, v)``, the finger bases at ``se3(s) · base`` (they are placed in the hold
frame at every phase's start), the same joint configurations, the same τ₀ of the
force-controlled fingers (it depends on the relative posture only) and the same twist in the
object frame. What changes is what the object touches: the supports found by the whole scene
at that pose, each with its own μ (a patch), and any other body within the contact tolerance.
:func:`phase_z` evaluates z there at the phase's own sample values (``PivotModel.values``), so a
phase's margin is read as the table's is (:meth:`LivePhase.margin`): on a patch of the table's μ
it is the table's z.

The pivot must start resting on the table (the terrain settles the object there flat, as the
canonical start): a pivot on a ramp or a platform top, whose hold frame and turn axis would tilt
with the support, is not modelled (:func:`on_table` False: refused by the caller).
"""

from __future__ import annotations

import dataclasses
import math
import weakref
from dataclasses import dataclass, field

import numpy as np
import pinocchio as pin

import stability
from robots import FingerContact, Scene
from robots.contacts import ContactRequest
from stability.errors import GrasplessError

from planner.geometry.planar import se3
from planner.models.pivot import Phase, PivotModel
from planner.plugin.model import margin_of

#: A settled pose and the flat table pose are the same within this [m] (and this / size [rad]).
ON_TABLE_TOL = 1e-9
#: Supports are the table's when their points agree to this [m] (and their normals to this).
SAME_SUPPORT_TOL = 1e-12

# PivotModel -> {(phase key, sample): (the table's supports at the canonical pose, its raw z)}
_TABLE: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def table_sample(model: PivotModel, key: str, k: int) -> tuple[list, float]:
    """The supports (the table alone) and z at sample ``k`` of phase ``key`` of ``model`` at the
    canonical start, as its profile evaluated it (not cumulated); cached per model."""
    memo = _TABLE.setdefault(model, {})
    hit = memo.get((key, k))
    if hit is None:
        value = float(model.values(key)[k])
        supports = model.scene.supports(model.pose(key, value))
        found = model.problem_at(key, value)
        try:
            z = -math.inf if found is None else margin_of(stability.evaluate(found[0]))
        except GrasplessError:
            z = -math.inf
        hit = memo[(key, k)] = (supports, z)
    return hit


def same_supports(a: list, b: list) -> bool:
    """Whether the supports ``a`` and ``b`` (object frame) are the same: bodies, friction, points and
    normals (to :data:`SAME_SUPPORT_TOL`), in order."""
    return len(a) == len(b) and all(
        s.body == t.body and s.friction == t.friction and s.points_in_object.shape == t.points_in_object.shape
        and np.abs(s.points_in_object - t.points_in_object).max() <= SAME_SUPPORT_TOL
        and np.abs(np.asarray(s.normal_in_object) - np.asarray(t.normal_in_object)).max() <= SAME_SUPPORT_TOL
        for s, t in zip(a, b))


def on_table(rest: pin.SE3 | None, flat: pin.SE3, size: float) -> bool:
    """Whether the settled pose ``rest`` (``world_T_faceframe``, None: no rest) is the flat table
    pose ``flat`` within :data:`ON_TABLE_TOL` (translation [m]; rotation entries times ``size`` [m],
    the object's size)."""
    if rest is None:
        return False
    return bool(np.abs(np.asarray(rest.translation) - np.asarray(flat.translation)).max() <= ON_TABLE_TOL
                and np.abs(np.asarray(rest.rotation) - np.asarray(flat.rotation)).max() * size <= ON_TABLE_TOL)


def reached(model: PivotModel, key: str) -> int:
    """How many leading samples of phase ``key`` of ``model`` the fingers reach without hitting the
    object or the table (as the table's profile found them; the same on flat table at every planar
    start)."""
    return min((len(qs) for qs in model.configurations[key]), default=len(model.values(key)))


@dataclass(eq=False)
class LivePhase:
    """z of one pivot phase (``key``: "tilt_up", "A+", ...) of ``model`` started at the planar pose
    ``start``, from the contacts of ``scene`` (the face frame's object in the whole environment),
    at the phase's sample values, evaluated lazily up to the samples asked for.

    A sample whose supports in the scene are the table's at the canonical start (the same bodies,
    μ and points: nothing else within the contact tolerance, no patch under the edge) is the
    table's problem moved rigidly, so its z is the table's sample (:func:`table_sample`, computed
    once per model); the others are evaluated (their fingers' inverse kinematics, the costly part).

    ``z[k]`` is the z at sample k (-inf where the fingers do not reach, infeasible, no contact, and
    at every sample when not ``on_table``: the object does not rest flat on the table at ``start``);
    :meth:`margin` reads it as :meth:`PivotModel.phase_margin` reads the table's profile.
    """

    model: PivotModel
    scene: Scene
    key: str
    start: np.ndarray
    on_table: bool = True
    z: list[float] = field(default_factory=list)
    evaluations: int = 0  # samples evaluated in the scene
    table_samples: int = 0  # samples whose supports are the table's at the canonical start (its z)

    def __post_init__(self) -> None:
        self._frame = se3(self.start)
        self._fingers = [dataclasses.replace(f, base=self._frame * f.base) for f in self.model.fingers_models]
        self._reached = reached(self.model, self.key)

    def fingers(self, sample: int | None = None) -> list[FingerContact]:
        """The finger contacts of the phase at this start (bases moved with it, the phase's τ₀); at a
        sample of the table's profile (``sample``) their IK starts from the table's configuration
        there (the same posture, relative to the object: found at once)."""
        m = self.model
        torques = m.torques.get(self.key)
        configs = m.configurations.get(self.key, [])
        out = []
        for i, (f, (p, _), finger) in enumerate(zip(m.fingers, m.contacts, self._fingers)):
            q0 = f.q0
            if sample is not None and i < len(configs) and sample < len(configs[i]):
                q0 = np.asarray(configs[i][sample], dtype=float)
            if f.control == "position":
                out.append(FingerContact(p, finger=finger, friction=f.friction, q0=q0))
            else:
                out.append(FingerContact(p, finger=finger, control="force", torque=torques[i], friction=f.friction,
                                         q0=q0))
        return out

    def pose(self, value: float) -> pin.SE3:
        """``world_T_faceframe`` at the phase value ``value`` [rad]."""
        return self._frame * self.model.pose(self.key, value)

    def problem(self, value: float, sample: int | None = None, supports: list | None = None):
        """(problem, finger contacts, pose) at ``value`` [rad] from the scene's contacts; None where
        the fingers cannot reach or nothing touches. ``sample``: the index of ``value`` in the
        phase's samples (the fingers' IK starts from the table's configuration there);
        ``supports``: the scene's supports at that pose, if known."""
        canonical = self.model.pose(self.key, value)
        fingers = self.fingers(sample)
        pose = self._frame * canonical
        try:
            return (self.scene.contacts(pose, fingers, self.model.twist(self.key, canonical),
                                        ContactRequest(supports=supports)), fingers, pose)
        except GrasplessError:
            return None

    def upto(self, last: int) -> np.ndarray:
        """z at samples 0..``last`` (evaluated as far as not yet)."""
        values = self.model.values(self.key)
        while len(self.z) <= last:
            k = len(self.z)
            if not self.on_table or k >= self._reached or (self.z and self.z[-1] == -math.inf):
                self.z.append(-math.inf)  # past the fingers' reach, or past a failure (as the table stops)
                continue
            try:
                supports = self.scene.supports(self.pose(float(values[k])))
            except GrasplessError:  # it overlaps a body
                self.z.append(-math.inf)
                continue
            table_supports, table_z = table_sample(self.model, self.key, k)
            if same_supports(supports, table_supports):  # the table's problem moved rigidly: its z
                self.table_samples += 1
                self.z.append(table_z)
                continue
            found = self.problem(float(values[k]), k, supports)
            self.evaluations += 1
            if found is None:
                self.z.append(-math.inf)
                continue
            try:
                self.z.append(margin_of(stability.evaluate(found[0])))
            except GrasplessError:
                self.z.append(-math.inf)
        return np.asarray(self.z[:last + 1], dtype=float)

    def margin(self, angle: float = 0.0) -> float:
        """min z over the tilt, or over a turn of ``angle`` [rad] (the samples up to the first at or
        beyond it; inf for 0): :meth:`PivotModel.phase_margin` on this phase's live z."""
        m = self.model
        if self.key.startswith("tilt"):
            return float(self.upto(m.samples - 1).min())
        if angle == 0.0:
            return math.inf
        return float(self.upto(m._last_sample(angle)).min())

    def weakest_value(self, angle: float = 0.0) -> float:
        """The sample value [rad] where :meth:`margin` of ``angle`` is reached (the first)."""
        z = self.margin(angle)
        profile = np.minimum.accumulate(np.asarray(self.z, dtype=float))
        return float(self.model.values(self.key)[int(np.argmax(profile <= z))])
