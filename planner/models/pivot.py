"""Pivoting (Aiyama et al.): tilt the object onto a bottom edge, turn it about the vertical axis
through one endpoint of that edge, alternate endpoints to walk it, set it down.

While it turns about an endpoint the edge is a line contact in rotation whose COR is that
endpoint (Section 4.2: the endpoint sticks, the other points slide on circles about it). Two
Pinocchio fingers hold the tilted object: each is position-controlled (rigid, a C_env contact)
or force-controlled (constant joint torques τ₀ = J(q₀)ᵀ f set at the start of the phase, then
τ = Jᵀ C k with J at the IK configuration along the phase, so the applied force drifts as the
finger's posture changes). The finger bases are placed in the *hold frame* at the start of each
phase (origin at the edge's midpoint on the table, x the tilt direction, y along the edge, z up)
and stay fixed in the world during it: every phase is then the same relative motion, so z along
it is computed once per (edge, phase) when the model is built.

Planar kinematics on the face frame: turning about a body point ``a`` by ψ maps the planar pose
``s`` to ``s ∘ (a − R(ψ) a, ψ)``; a straight walk of length L (N alternating turns: −φ about
one end, then ±2φ, ..., then −φ) translates it by L along the tilt direction with no net yaw.
A motion between two planar poses is *turn about an end, walk, turn about an end*, solved in
closed form (:meth:`PivotModel.steer`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Callable

import coal
import numpy as np
import pinocchio as pin

import robots
import stability
from robots import FingerContact, Scene
from stability.errors import GrasplessError

from planner.geometry.planar import compose, inverse, se3, wrap
from planner.plugin.model import margin_of
from planner.geometry.edges import TumbleEdge, bottom_edges, edge_ends, edge_frame, tumble_pose, tumble_twist
from planner.models.tumble import FACE_CLEARANCE
from planner.scenarios.modes import PivotFinger

PHASE_KINDS = ("tilt_up", "tilt_down", "A+", "A-", "B+", "B-")
#: Refinements of a phase's link grid at most (each sets the count from the largest link motion).
LINK_REFINEMENTS = 4


@dataclass(frozen=True)
class Phase:
    """One phase of a pivot motion: a tilt (up or down) or a turn by ``angle`` [rad] about an end
    (``"A"`` or ``"B"``), starting from the planar pose ``start`` (x, y, yaw) of the face frame."""

    kind: str  # "tilt_up", "tilt_down", "A", "B"
    angle: float
    start: np.ndarray

    @property
    def key(self) -> str:
        """The table it reads: its kind, with the turn's sense ("A+", "B-", ...)."""
        return self.kind if self.kind.startswith("tilt") else self.kind + ("+" if self.angle >= 0 else "-")


@dataclass(frozen=True)
class PivotMotion:
    """A pivot motion: its ``phases`` in order (tilt up, turns, tilt down), ``margin`` the least z
    over them, ``length`` [m] walked along the tilt direction."""

    phases: tuple[Phase, ...]
    margin: float
    length: float  # [m] walked along the tilt direction

    @property
    def turning(self) -> float:
        """[rad] the turns about the ends, summed (the walk's included)."""
        return sum(abs(p.angle) for p in self.phases if not p.kind.startswith("tilt"))


@dataclass(eq=False)
class PivotModel:
    """z of every pivot phase about one bottom edge of the face frame, and the pivot steering.

    ``scene``: the object in its face frame on the table alone; ``edge``: a bottom edge of the
    rest pose at the origin; ``tilt`` [rad] the pivoting tilt; ``max_turn`` [rad] the largest turn
    about an end in one phase; ``samples`` per phase.
    """

    scene: Scene
    edge: TumbleEdge
    fingers: tuple[PivotFinger, ...]
    table_height: float
    tilt: float
    max_turn: float
    samples: int = 9
    #: [m] the most any point of a finger link may move between two collision checks.
    link_step: float = math.inf
    profiles: dict[str, np.ndarray] = field(init=False)  # kind -> z at each sample (cumulative min)
    configurations: dict[str, list[list[np.ndarray]]] = field(init=False)  # kind -> per finger, per sample
    torques: dict[str, list[np.ndarray | None]] = field(init=False)  # kind -> τ₀ per finger (None: position)
    _twin: PivotModel | None = field(default=None, repr=False)  # an edge with the same signature

    def __post_init__(self) -> None:
        shape = self.scene.object.shape
        self._reach: float | None = None  # see reach
        self.height = float(np.ptp(shape.vertices[:, 2]))
        self.rest = pin.SE3(np.eye(3), np.array([0.0, 0.0, self.table_height - shape.vertices[:, 2].min()]))
        self.tilted = tumble_pose(self.rest, self.edge, self.tilt)
        e = self.edge
        ends = edge_ends(shape, e)
        self.half_length = float(np.linalg.norm(ends[1] - ends[0]) / 2)
        self.u = e.axis_in_object[:2] / np.linalg.norm(e.axis_in_object[:2])  # along the edge
        self.h = e.side_normal_in_object[:2] / np.linalg.norm(e.side_normal_in_object[:2])  # tilt direction
        mid = ends.mean(axis=0)
        self.mid = mid[:2]
        self.ends = {"A": self.mid - self.half_length * self.u, "B": self.mid + self.half_length * self.u}
        self.ends_in_object = {"A": mid - self.half_length * e.axis_in_object, "B": mid + self.half_length * e.axis_in_object}
        # hold frame in the face frame at the canonical rest pose
        self.hold = pin.SE3(np.column_stack([np.r_[self.h, 0], np.r_[self.u, 0], [0, 0, 1]]),
                            np.array([self.mid[0], self.mid[1], self.table_height]))
        self.contacts = [self._contact_point(f) for f in self.fingers]
        self.fingers_models = [robots.load_finger(f.robot, base=self.hold * pin.SE3(np.eye(3), f.base_in_hold))
                               for f in self.fingers]
        if self._twin is not None:  # the same relative problem: z, configurations and torques are equal
            t = self._twin
            self.profiles, self.configurations, self.torques, self.reasons = t.profiles, t.configurations, t.torques, t.reasons
            self._twin = None
            self._links, self._grids = {}, {}
            return
        self.profiles, self.configurations, self.torques, self.reasons = {}, {}, {}, {}
        for kind in PHASE_KINDS:
            self._profile(kind)
        self._links: dict[tuple[str, int], list[tuple[str, coal.ShapeBase, pin.SE3]]] = {}
        self._grids: dict[str, tuple[np.ndarray, list[list[np.ndarray]]]] = {}

    # --- geometry -----------------------------------------------------------------------------------

    def _contact_point(self, f: PivotFinger) -> tuple[np.ndarray, np.ndarray]:
        """(point, inward normal) of a finger's contact, face frame."""
        shape = self.scene.object.shape
        side = self.edge.side_normal_in_object
        if f.face == "front":
            k = int(np.argmax(shape.facet_normals @ side))
        elif f.face == "back":
            k = int(np.argmin(shape.facet_normals @ side))
        else:
            raise GrasplessError(f"Expected 'back' or 'front', got {f.face!r}", "face")
        n, d = shape.facet_normals[k], shape.facet_offsets[k]
        if abs(n[2]) > 1e-9:
            raise GrasplessError(f"Expected a vertical {f.face} face to hold, got normal {n.round(6).tolist()}", "face")
        z = shape.vertices[:, 2].min() + f.height * self.height
        point = np.r_[self.mid, z]
        point = point - (n @ point + d) * n  # onto the face, centred along the edge
        return point, -n

    def pose(self, kind: str, value: float) -> pin.SE3:
        """``world_T_object`` (canonical start at the origin) in phase ``kind`` (of :data:`PHASE_KINDS`)
        at ``value`` [rad] (tilt angle or turn)."""
        if kind in ("tilt_up", "tilt_down"):
            return tumble_pose(self.rest, self.edge, value)
        a = self.ends[kind[0]]
        end = np.array([a[0], a[1], 0.0])
        rotation = pin.rpy.rpyToMatrix(0, 0, value)
        return pin.SE3(rotation, end - rotation @ end) * self.tilted

    def values(self, kind: str) -> np.ndarray:
        """The sampled values [rad] of phase ``kind`` (of :data:`PHASE_KINDS`): tilt angles (up: from
        the face; down: from the tilt) or turns (0 to ``max_turn`` in the kind's sense)."""
        if kind == "tilt_up":
            return np.linspace(FACE_CLEARANCE, self.tilt, self.samples)
        if kind == "tilt_down":
            return np.linspace(self.tilt, FACE_CLEARANCE, self.samples)
        sign = 1.0 if kind[1] == "+" else -1.0
        return sign * np.linspace(0.0, self.max_turn, self.samples)

    def twist(self, kind: str, pose: pin.SE3) -> np.ndarray:
        """The object's twist [v (m/s), ω (rad/s)] in phase ``kind`` at unit speed, object frame at the
        COM, the object at ``pose`` (``world_T_object``): a tilt about the edge, or a turn about the
        vertical through end A or B."""
        if kind in ("tilt_up", "tilt_down"):
            return tumble_twist(self.edge) * (1.0 if kind == "tilt_up" else -1.0)
        omega = np.asarray(pose.rotation).T @ np.array([0.0, 0.0, 1.0 if kind[1] == "+" else -1.0])
        return np.concatenate([np.cross(omega, -self.ends_in_object[kind[0]]), omega])

    def finger_contacts(self, pose: pin.SE3, torques: list[np.ndarray | None] | None) -> list[FingerContact]:
        """The holding fingers' contacts: a position-controlled finger rigid; a force-controlled one
        pressing with its ``force`` [N] along the inward normal when ``torques`` is None (a phase's
        start), else applying the constant joint torques ``torques[i]`` (τ₀, None for a position
        finger). ``pose`` (``world_T_object``) is not used."""
        out = []
        for i, (f, (p, n_in), finger) in enumerate(zip(self.fingers, self.contacts, self.fingers_models)):
            if f.control == "position":
                out.append(FingerContact(p, finger=finger, friction=f.friction, q0=f.q0))
            elif torques is None:
                out.append(FingerContact(p, finger=finger, control="force", force=f.force * n_in, friction=f.friction,
                                         q0=f.q0))
            else:
                out.append(FingerContact(p, finger=finger, control="force", torque=torques[i], friction=f.friction,
                                         q0=f.q0))
        return out

    def _profile(self, kind: str) -> None:
        values = self.values(kind)
        z = np.full(len(values), -math.inf)
        configs: list[list[np.ndarray]] = [[] for _ in self.fingers]
        torques: list[np.ndarray | None] = []
        reason = ""
        for k, value in enumerate(values):
            pose = self.pose(kind, value)
            try:
                if k == 0:  # τ₀ = J(q₀)ᵀ f at the phase's start, then constant
                    start = self.finger_contacts(pose, None)
                    torques = [None if f.control == "position" else
                               f.finger.torques(self.scene.finger_configuration(pose, f), f.force, pose,
                                                self._tip_offset(f, pose))
                               for f in start]
                fingers = self.finger_contacts(pose, torques)
                qs = [self.scene.finger_configuration(pose, f) for f in fingers]
                hits = [c for f, q in zip(fingers, qs) for c in self.scene.finger_collisions(pose, f.finger, q)]
                if hits:
                    reason = f"{hits[0].first} hits {hits[0].second} by {hits[0].depth:.3g} m"
                    break
                result = stability.evaluate(self.scene.contacts(pose, fingers, self.twist(kind, pose)))
            except GrasplessError as exc:  # unreachable contact (IK)
                reason = exc.message
                break
            for i, q in enumerate(qs):
                configs[i].append(q)
            z[k] = margin_of(result)
            if not result.feasible:
                reason = f"the fingers cannot hold the object at {value:.3g} rad"
                break
        self.profiles[kind] = np.minimum.accumulate(z)
        self.configurations[kind] = configs
        self.torques[kind] = torques
        self.reasons[kind] = reason

    def links(self, key: str, sample: int) -> list[tuple[str, coal.ShapeBase, pin.SE3]]:
        """(name, coal shape, ``world_T_geometry``) of every finger link at a sample of the link grid
        of phase ``key`` ("tilt_up", "A+", ...; :meth:`link_grid`), ``sample`` an index into its
        values, the phase starting at the canonical pose."""
        hit = self._links.get((key, sample))
        if hit is None:
            hit = self._placements([qs[sample] for qs in self.link_grid(key)[1]])
            self._links[(key, sample)] = hit
        return hit

    def _placements(self, qs: list[np.ndarray]) -> list[tuple[str, coal.ShapeBase, pin.SE3]]:
        return [(f"{finger.name}:{g.name}", g.geometry, placement)
                for finger, q in zip(self.fingers_models, qs) for g, placement in finger.geometry_placements(q)]

    def link_grid(self, kind: str) -> tuple[np.ndarray, list[list[np.ndarray]]]:
        """(values, per finger the IK configuration at each) along phase ``kind``: the z table's
        samples (as far as the fingers reach), refined uniformly until no point of any link moves
        more than :attr:`link_step` between two (bounded per geometry by ``|Δt| + r·|Δθ|``, r the
        radius of its bounding box about the link frame; IK runs again at the new values).

        A turn's links are checked at the values up to the first at or beyond its angle, as its z.
        """
        grid = self._grids.get(kind)
        if grid is not None:
            return grid
        configs = self.configurations[kind]
        n = min((len(qs) for qs in configs), default=0)
        values = self.values(kind)[:n]
        for _ in range(LINK_REFINEMENTS):
            placements = [self._placements(list(qs)) for qs in zip(*configs)]
            moved = max(map(_link_motion, placements, placements[1:]), default=0.0)
            if moved <= self.link_step or n < 2:
                break
            values = np.linspace(values[0], values[-1], (len(values) - 1) * math.ceil(moved / self.link_step) + 1)
            fingers = self.finger_contacts(self.pose(kind, float(values[0])), None)
            configs = [[self.scene.finger_configuration(self.pose(kind, float(v)), f) for v in values] for f in fingers]
        self._grids[kind] = values, configs
        return self._grids[kind]

    @property
    def reach(self) -> float:
        """Radius [m] about the hold frame's origin of a sphere holding every finger link at every
        sample of every phase (a phase that starts at the canonical pose)."""
        if self._reach is None:
            origin = np.asarray(self.hold.translation)
            radii = [0.0]
            for key in self.configurations:
                for k in range(len(self.link_grid(key)[0])):
                    for _, geometry, placement in self.links(key, k):
                        geometry.computeLocalAABB()
                        radii.append(float(np.linalg.norm(placement.translation - origin)) + geometry.aabb_radius)
            self._reach = max(radii)
        return self._reach

    def samples_of(self, phase: Phase) -> range:
        """The link grid's sample indices ``phase`` passes through (a turn: up to the first at or beyond
        its angle)."""
        values = self.link_grid(phase.key)[0]
        if phase.kind.startswith("tilt") or len(values) < 2:
            return range(len(values))
        step = abs(values[1] - values[0])
        return range(min(math.ceil(abs(phase.angle) / step - 1e-9), len(values) - 1) + 1)

    def _last_sample(self, angle: float) -> int:
        """The first sample of a turn's table at or beyond ``|angle|``."""
        return min(math.ceil(abs(angle) / self.max_turn * (self.samples - 1) - 1e-9), self.samples - 1)

    # --- margins ------------------------------------------------------------------------------------

    def phase_margin(self, kind: str, angle: float = 0.0) -> float:
        """min z over a tilt (``kind`` "tilt_up" or "tilt_down"), or over a turn of ``angle`` [rad]
        (at most ``max_turn`` in size) about end ``kind`` "A" or "B" (inf for ``angle`` 0)."""
        if kind in ("tilt_up", "tilt_down"):
            return float(self.profiles[kind][-1])
        if angle == 0.0:
            return math.inf
        return float(self.profiles[kind + ("+" if angle > 0 else "-")][self._last_sample(angle)])

    def weakest_value(self, phase: Phase) -> float:
        """The sampled value (tilt angle or turn [rad]) at which the z of ``phase`` is reached: the first
        sample where its running minimum falls to :meth:`phase_margin`."""
        z = self.phase_margin(phase.kind, phase.angle)
        profile = self.profiles[phase.key]
        return float(self.values(phase.key)[int(np.argmax(profile <= z))])

    @property
    def usable(self) -> bool:
        """Whether the edge can be pivoted about: z > 0 over both tilts and over a full turn
        (``max_turn``) about some end in some sense."""
        return self.phase_margin("tilt_up") > 0 and self.phase_margin("tilt_down") > 0 and any(
            self.profiles[k][-1] > 0 for k in ("A+", "A-", "B+", "B-"))

    # --- planar motions -----------------------------------------------------------------------------

    def turn(self, s: np.ndarray, end: str, angle: float) -> np.ndarray:
        """The planar pose after turning ``s`` (x [m], y [m], yaw [rad] of the face frame) by ``angle``
        [rad] about end ``end`` (``"A"`` or ``"B"``)."""
        a = self.ends[end]
        c, si = math.cos(angle), math.sin(angle)
        return compose(s, (a[0] - (c * a[0] - si * a[1]), a[1] - (si * a[0] + c * a[1]), angle))

    def _walk_turns(self, length: float) -> tuple[int, float]:
        """(steps, rot) of a walk: turns rot about A, then steps - 1 turns of ∓2 rot about B and A
        alternately, then rot about A.

        Every turn but the two half ones moves the edge's midpoint 2w sin φ along h, those two
        w sin φ each, so steps · 2w sin φ = |length|, with 2φ <= max_turn.
        """
        sign = 1.0 if length > 0 else -1.0
        w = self.half_length
        steps = max(2, 2 * math.ceil(abs(length) / (4 * w * math.sin(self.max_turn / 2))))
        phi = math.asin(min(1.0, abs(length) / (2 * w * steps)))
        # Turning about A (at -w u) by -φ moves B along +h when u x h < 0, else along -h.
        return steps, -sign * phi * (1.0 if self.u[0] * self.h[1] - self.u[1] * self.h[0] < 0 else -1.0)

    def walk_phases(self, s: np.ndarray, length: float) -> list[Phase]:
        """Alternating turns from the planar pose ``s`` that walk ``length`` [m] along the tilt
        direction (negative: back)."""
        if abs(length) < 1e-12:
            return []
        steps, rot = self._walk_turns(length)
        turns = [("A", rot)] + [("B", -2 * rot) if k % 2 == 0 else ("A", 2 * rot) for k in range(steps - 1)] \
            + [("A", rot)]
        phases = []
        for end, angle in turns:
            phases.append(Phase(end, angle, s))
            s = self.turn(s, end, angle)
        return phases

    def steer(self, s1: np.ndarray, s2: np.ndarray, floor: float | None = None,
              cost: Callable[[float, float, int], float] | None = None) -> PivotMotion:
        """The best *turn, walk, turn* motion from ``s1`` to ``s2`` (planar face-frame poses); turns
        longer than ``max_turn`` are split.

        Without ``floor``: the largest margin, then the cheapest. With ``floor``: the cheapest whose
        margin is at least ``floor`` (else the largest margin). ``cost`` prices a candidate from
        (walked [m], turning [rad], phases) (default: walked + turning × the edge's length).
        """
        if cost is None:
            def cost(walked: float, turning: float, phases: int) -> float:
                return walked + 2 * self.half_length * turning
        d = compose(inverse(s1), s2)
        delta = d[2]
        best = None
        for e1 in ("A", "B"):
            for e2 in ("A", "B"):
                a1, a2 = self.ends[e1], self.ends[e2]
                c = d[:2] - a1 + _rot(delta) @ a2
                gap = (a2 - a1) @ self.u  # a2 - a1 = gap * u
                if c @ c < gap * gap:
                    continue
                for sign in (1.0, -1.0):
                    length = sign * math.sqrt(max(c @ c - gap * gap, 0.0))
                    v = length * self.h + gap * self.u
                    base1 = wrap(math.atan2(c[1], c[0]) - math.atan2(v[1], v[0])) if v @ v > 0 else 0.0
                    # A finger pair may drive one sense of turn only: the long way round is an option.
                    for psi1 in (base1, base1 - 2 * math.pi * math.copysign(1.0, base1)):
                        base2 = wrap(delta - psi1)
                        for psi2 in (base2, base2 - 2 * math.pi * math.copysign(1.0, base2)):
                            best = self._candidate(best, floor, cost, s1, e1, psi1, length, e2, psi2)
        if best is None:  # cannot happen: e1 == e2 always has a solution
            raise GrasplessError("No pivot motion between the two poses", "pivot")
        return self._build(*best[1])

    def _candidate(self, best, floor, cost, s1, e1: str, psi1: float, length: float, e2: str, psi2: float):
        """Keep the better of ``best`` and *turn psi1 about e1, walk length, turn psi2 about e2*
        (margins from the tables; the phases are built only for the winner)."""
        margin = min(self.phase_margin("tilt_up"), self.phase_margin("tilt_down"), self._turn_margin(e1, psi1),
                     self._walk_margin(length), self._turn_margin(e2, psi2))
        n1, n2 = (self._turn_count(a) if abs(a) > 1e-12 else 0 for a in (psi1, psi2))
        turning, phases = abs(psi1) + abs(psi2), 2 + n1 + n2
        if abs(length) >= 1e-12:
            steps, rot = self._walk_turns(length)
            turning += 2 * steps * abs(rot)
            phases += steps + 1
        price = cost(abs(length), turning, phases)
        key = (margin, -price) if floor is None else ((1, -price) if margin >= floor else (0, margin))
        if best is None or key > best[0]:
            return key, (s1, e1, psi1, length, e2, psi2, margin)
        return best

    def _build(self, s1, e1: str, psi1: float, length: float, e2: str, psi2: float, margin: float) -> PivotMotion:
        phases = [Phase("tilt_up", self.tilt, s1)] + self._turns(s1, e1, psi1)
        s = self.turn(s1, e1, psi1)
        phases += self.walk_phases(s, length)
        s = compose(s, (length * self.h[0], length * self.h[1], 0.0))
        phases += self._turns(s, e2, psi2)
        phases.append(Phase("tilt_down", self.tilt, self.turn(s, e2, psi2)))
        return PivotMotion(tuple(phases), margin, abs(length))

    def _turn_count(self, angle: float) -> int:
        """Phases a turn by ``angle`` [rad] is split into (each at most ``max_turn``)."""
        return max(1, math.ceil(abs(angle) / self.max_turn - 1e-9))

    def _turn_margin(self, end: str, angle: float) -> float:
        return self.phase_margin(end, angle / self._turn_count(angle))

    def _walk_margin(self, length: float) -> float:
        if abs(length) < 1e-12:
            return math.inf
        steps, rot = self._walk_turns(length)
        return min(self.phase_margin("A", rot), self.phase_margin("B", -2 * rot),
                   self.phase_margin("A", 2 * rot) if steps > 2 else math.inf)

    def _turns(self, s: np.ndarray, end: str, angle: float) -> list[Phase]:
        n = self._turn_count(angle)
        out = []
        for _ in range(n if abs(angle) > 1e-12 else 0):
            out.append(Phase(end, angle / n, s))
            s = self.turn(s, end, angle / n)
        return out

    def phase_poses(self, phase: Phase, count: int) -> list[tuple[pin.SE3, float]]:
        """(world_T_faceframe, value) at ``count`` values along ``phase`` (its planar start applied)."""
        start = se3(phase.start)
        if phase.kind in ("tilt_up", "tilt_down"):
            tilt = self.values(phase.kind)
            values = np.linspace(tilt[0], tilt[-1], count)
        else:
            values = np.linspace(0.0, phase.angle, count)
        return [(start * self.pose(phase.key, v), float(v)) for v in values]

    def problem_at(self, key: str, value: float):
        """The stability problem of phase ``key`` at ``value`` as its z profile evaluates it (the
        canonical pose, the fingers with the phase's torques), and the finger contacts; None where
        the fingers cannot hold the object there."""
        pose = self.pose(key, value)
        fingers = self.finger_contacts(pose, self.torques.get(key))
        try:
            return self.scene.contacts(pose, fingers, self.twist(key, pose)), fingers, pose
        except GrasplessError:
            return None

    def finger_torques(self, fingers: list, pose: pin.SE3, qs: list[np.ndarray], forces: list[np.ndarray]
                       ) -> list[list[float]]:
        """τ = Jᵀ f [N·m] of each finger of ``fingers`` (finger contacts) at its configuration in ``qs``
        (the object at ``pose``, ``world_T_object``) for the force in ``forces`` [N, object axes] its
        tip applies to the object."""
        return [np.round(f.finger.torques(q, force, pose, self._tip_offset(f, pose)), 9).tolist()
                for f, q, force in zip(fingers, qs, forces)]

    def _tip_offset(self, f: FingerContact, pose: pin.SE3) -> np.ndarray:
        """[m] From the tip frame to the contact point (world axes): the tip sphere's radius along the normal."""
        return np.asarray(pose.rotation) @ (f.finger.tip_radius * self.scene.contact_normal(f))

    def phase_configurations(self, phase: Phase, values: np.ndarray) -> list[list[np.ndarray]]:
        """Per finger, the joint configuration (IK, within limits) at each of ``values`` (tilt angles or
        turns [rad], as :meth:`values`) along ``phase``, started at the canonical pose."""
        out = []
        for f in self.finger_contacts(self.pose(phase.key, float(values[0])), None):
            out.append([self.scene.finger_configuration(self.pose(phase.key, float(v)), f) for v in values])
        return out


def _link_motion(before: list, after: list) -> float:
    """A bound [m] of how far any point of the link geometries moves between two placements (the
    same geometries, in order): |Δt| + r·|Δθ| each, r the extent of its bounding box from its frame."""
    out = 0.0
    for (_, geometry, a), (_, _, b) in zip(before, after):
        geometry.computeLocalAABB()
        r = float(np.linalg.norm(geometry.aabb_center)) + geometry.aabb_radius
        angle = float(np.linalg.norm(pin.log3(a.rotation.T @ b.rotation)))
        out = max(out, float(np.linalg.norm(b.translation - a.translation)) + r * angle)
    return out


def pivot_models(scene: Scene, table_height: float, fingers: tuple[PivotFinger, ...], tilt: float,
                 max_turn: float, samples: int = 9, link_step: float = math.inf) -> list[PivotModel]:
    """A :class:`PivotModel` per bottom edge of the face frame's rest pose (edges with the same
    :func:`signature` share the first one's tables).

    ``scene`` is the object in its face frame on the table alone, ``table_height`` [m] the
    table's height, ``fingers`` the holding fingers, ``tilt`` [rad] the pivoting tilt and
    ``max_turn`` [rad] the largest turn about an end in one phase. ``samples`` is the number of
    z samples per phase (default 9); ``link_step`` [m] the most any point of a finger link may
    move between two collision checks (default unlimited).
    """
    shape = scene.object.shape
    rest = pin.SE3(np.eye(3), np.array([0.0, 0.0, table_height - shape.vertices[:, 2].min()]))
    out: list[PivotModel] = []
    for e in bottom_edges(scene, rest):
        model = PivotModel(scene, e, fingers, table_height, tilt, max_turn, samples, link_step,
                           _twin=_twin(out, scene, e))
        out.append(model)
    return out


def signature(scene: Scene, edge: TumbleEdge) -> tuple:
    """The corners and inertia of the object of ``scene`` and the axis of ``edge``, seen from the
    :func:`edge_frame` of ``edge`` (rounded): edges with the same signature are the same tilting
    problem up to a rigid motion, so they share their z."""
    frame = edge_frame(scene.object.shape, edge)
    r = np.asarray(frame.rotation).T  # face frame -> edge axes
    corners = (scene.object.shape.vertices - np.asarray(frame.translation)) @ r.T
    scale = 1e-9 * scene.object.shape.size
    corners = sorted(map(tuple, np.round(corners / scale).astype(np.int64).tolist()))
    inertia = np.round(r @ scene.object.inertia @ r.T / (1e-9 * max(np.abs(scene.object.inertia).max(), 1e-300)))
    return tuple(corners), tuple(inertia.astype(np.int64).ravel().tolist()), tuple(np.round(r @ edge.axis_in_object, 9))


def _twin(models: list[PivotModel], scene: Scene, edge: TumbleEdge) -> PivotModel | None:
    key = signature(scene, edge)
    return next((m for m in models if signature(scene, m.edge) == key), None)


def _rot(angle: float) -> np.ndarray:
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


