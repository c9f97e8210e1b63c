"""Fingers and pushers: a Pinocchio model with a fingertip frame and a base placement in the world."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from scipy.optimize import least_squares

from stability.errors import GrasplessError
from stability.validation import check_number, check_vector

from .poses import check_pose

#: Fingertip position error [m] below which an IK solution is accepted.
IK_TOLERANCE = 1e-6
#: Start configurations tried by :meth:`Finger.ik` (the first is the given or middle one).
IK_STARTS = 12


@dataclass(eq=False)
class Finger:
    """A finger (or a pusher arm): a serial Pinocchio model, its fingertip frame and its base.

    ``name`` is the robot's name, e.g. ``"finger_edu"``. ``model`` is the Pinocchio model,
    expressed in the finger's base frame (every joint with nq = nv); ``tip`` is the name of the
    fingertip frame in ``model``: the centre of the tip sphere.

    ``base`` is the placement of the model's frame in the world, ``world_T_base`` (default: the
    identity). ``collision_model`` is the Pinocchio geometry model of the links (coal shapes), or
    ``None`` (the default).

    ``tip_radius`` is the radius [m] of the tip sphere: touching a surface puts the tip frame this
    far out along the normal (0, the default: the tip frame is the touching point).
    ``tip_allowance`` is the overlap [m] with the object allowed to the geometries of the tip's
    own link (default 0).
    """

    name: str
    model: pin.Model
    tip: str
    base: pin.SE3 = field(default_factory=pin.SE3.Identity)
    collision_model: pin.GeometryModel | None = None
    tip_radius: float = 0.0
    tip_allowance: float = 0.0

    def __post_init__(self) -> None:
        self.base = check_pose(self.base, "base")
        if not self.model.existFrame(self.tip):
            frames = ", ".join(f.name for f in self.model.frames if f.name != "universe")
            raise GrasplessError(f"Unknown frame {self.tip!r} of robot {self.name!r}; its frames are {frames}", "tip")
        if self.model.nq != self.model.nv or self.model.nq == 0:
            raise GrasplessError(
                f"Expected a finger whose joints are revolute or prismatic (nq = nv > 0), got nq = {self.model.nq}, "
                f"nv = {self.model.nv}",
                "robot",
            )
        self.tip_id = self.model.getFrameId(self.tip)
        self.data = self.model.createData()
        self.lower = np.asarray(self.model.lowerPositionLimit, dtype=float).copy()
        self.upper = np.asarray(self.model.upperPositionLimit, dtype=float).copy()
        if np.isnan(self.lower).any() or np.isnan(self.upper).any() or np.any(self.lower > self.upper):
            raise GrasplessError(
                f"Expected joint limits lower <= upper, got {self.lower.tolist()} and {self.upper.tolist()}", "robot"
            )
        self.tip_radius = check_number(self.tip_radius, "tip_radius", minimum=0.0)
        self.tip_allowance = check_number(self.tip_allowance, "tip_allowance", minimum=0.0)
        if self.collision_model is not None:
            self.collision_data = self.collision_model.createData()

    @property
    def dof(self) -> int:
        """Number of joints n."""
        return self.model.nq

    def check_configuration(self, q: Any, field: str = "q") -> np.ndarray:
        """The joint configuration ``q`` [rad or m per joint] as a float vector of length n (no limit
        check); ``field`` names it in the error when it is not n finite numbers."""
        return check_vector(q, field, self.dof)

    def within_limits(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        """True when every joint of ``q`` (a float vector of length n) is inside its position limits,
        to ``tolerance`` [rad or m]."""
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))

    def forward(self, q: Any) -> np.ndarray:
        """Fingertip position [m] in the world (3,) at configuration ``q``."""
        return self._forward(self.check_configuration(q))

    def _forward(self, q: np.ndarray) -> np.ndarray:
        """:meth:`forward` of a checked configuration (a float vector of length n)."""
        pin.forwardKinematics(self.model, self.data, q)
        pin.updateFramePlacement(self.model, self.data, self.tip_id)
        return np.asarray(self.base.act(self.data.oMf[self.tip_id].translation)).copy()

    def jacobian(self, q: Any, object_pose: Any = None, offset: Any = None) -> np.ndarray:
        """The 3 x n point Jacobian d p / d q at configuration ``q`` of the tip frame's origin, or of
        the point of the tip's link at ``offset`` [m] (world axes) from it (e.g. where the tip
        sphere touches).

        ``LOCAL_WORLD_ALIGNED`` (the velocity of the point) in world axes, or in the axes of the
        object frame when ``object_pose`` (``world_T_object``) is given: ``R_objectᵀ J``. With an
        offset r: J_p = J_v − [r]× J_ω.
        """
        q = self.check_configuration(q)
        r = None if offset is None else check_vector(offset, "offset", 3)
        rotation = None if object_pose is None else np.asarray(check_pose(object_pose, "object_pose").rotation)
        return self._jacobian(q, rotation, r)

    def _jacobian(self, q: np.ndarray, object_rotation: np.ndarray | None = None,
                  offset: np.ndarray | None = None) -> np.ndarray:
        """:meth:`jacobian` of checked input: ``object_rotation`` the 3 x 3 ``R_object`` (or ``None``),
        ``offset`` a 3-vector (or ``None``)."""
        j6 = pin.computeFrameJacobian(self.model, self.data, q, self.tip_id, pin.LOCAL_WORLD_ALIGNED)
        rotation = np.asarray(self.base.rotation)
        j = rotation @ j6[:3]
        if offset is not None:
            # j - np.cross(r, w.T).T with w = R_base J_ω: r × each column of w, the same products and
            # differences in plain floats (np.cross costs tens of µs here)
            r0, r1, r2 = offset.tolist()
            w0, w1, w2 = (rotation @ j6[3:]).tolist()
            j = j - np.array([[r1 * c - r2 * b for b, c in zip(w1, w2)], [r2 * a - r0 * c for a, c in zip(w0, w2)],
                              [r0 * b - r1 * a for a, b in zip(w0, w1)]])
        if object_rotation is not None:
            j = object_rotation.T @ j
        return j

    def torques(self, q: Any, force: Any, object_pose: Any = None, offset: Any = None) -> np.ndarray:
        """Joint torques τ = Jᵀ f [N·m or N] at configuration ``q`` that make the tip apply ``force``
        [N] to the object (at ``offset`` from the tip frame, as in :meth:`jacobian`).

        ``force`` is in world axes, or in the object's axes when ``object_pose`` is given.
        """
        f = check_vector(force, "force", 3)
        return self.jacobian(q, object_pose, offset).T @ f

    def ik(self, point: Any, q0: Any = None, *, seed: int = 0, tolerance: float = IK_TOLERANCE) -> np.ndarray:
        """A configuration within the joint limits that puts the fingertip at ``point`` (world) [m].

        From ``q0`` (default: the middle of the limits): Newton's method when the finger has 3
        joints, as long as its iterates stay within the limits; else (or when it does not
        converge) bounded least squares (scipy's trust-region reflective, so the limits hold at
        every iterate) from ``q0``, then from seeded random starts. On random reachable targets
        Newton lands on the configuration least squares finds from the same start, solved to
        rounding (tip error ~1e-17 m, where least squares stops at up to ~1e-12 m), in about 1 %
        of the time. ``seed`` seeds the random starts.

        Raises :class:`GrasplessError` when no start reaches the point within ``tolerance``; the
        message gives the closest distance found.
        """
        target = check_vector(point, "point", 3)
        return self._ik(target, None if q0 is None else self.check_configuration(q0, "q0"), seed, tolerance)

    def _ik(self, target: np.ndarray, q0: np.ndarray | None = None, seed: int = 0,
            tolerance: float = IK_TOLERANCE) -> np.ndarray:
        """:meth:`ik` of a checked target (3,) and start (n,) or ``None``."""
        if self.dof == 3:
            q = self._newton(target, q0, tolerance)
            if q is not None:
                return q
        return self._ik_least_squares(target, q0, seed, tolerance)

    def _newton(self, target: np.ndarray, q0: np.ndarray | None, tolerance: float,
                iterations: int = 40) -> np.ndarray | None:
        """Newton's method on the tip position (3 joints) from the first start of least squares
        (``q0``, else the middle of the limits, clipped to the limits), to rounding.

        ``None`` when an iterate leaves the joint limits, the Jacobian is singular, or the steps
        do not shrink to 1e-9 rad within ``iterations`` at a tip error within ``tolerance`` (the
        caller then falls back to least squares). Plain floats, in the base frame: a 3 x 3 solve
        through numpy costs more than the kinematics here.
        """
        lower, upper = self.lower.tolist(), self.upper.tolist()
        if q0 is None:
            mid = (np.where(np.isfinite(self.lower), self.lower, -np.pi)
                   + np.where(np.isfinite(self.upper), self.upper, np.pi)) / 2
            q = mid.tolist()
        else:
            q = q0.tolist()
        q = [min(max(v, lo), hi) for v, lo, hi in zip(q, lower, upper)]  # np.clip
        # the target in the base frame: R_baseᵀ (target − t_base)
        (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = np.asarray(self.base.rotation).tolist()
        dx, dy, dz = (target - np.asarray(self.base.translation)).tolist()
        tx, ty, tz = r00 * dx + r10 * dy + r20 * dz, r01 * dx + r11 * dy + r21 * dz, r02 * dx + r12 * dy + r22 * dz
        model, data, tip, frame = self.model, self.data, self.tip_id, pin.LOCAL_WORLD_ALIGNED
        placement = data.oMf[tip]  # a reference: computeFrameJacobian updates it
        for _ in range(iterations):
            (j00, j01, j02), (j10, j11, j12), (j20, j21, j22) = pin.computeFrameJacobian(
                model, data, np.array(q), tip, frame)[:3].tolist()
            px, py, pz = placement.translation.tolist()
            ex, ey, ez = px - tx, py - ty, pz - tz
            # J dq = e by the adjugate (Cramer's rule)
            m00, m01, m02 = j11 * j22 - j12 * j21, j02 * j21 - j01 * j22, j01 * j12 - j02 * j11
            m10, m11, m12 = j12 * j20 - j10 * j22, j00 * j22 - j02 * j20, j02 * j10 - j00 * j12
            m20, m21, m22 = j10 * j21 - j11 * j20, j01 * j20 - j00 * j21, j00 * j11 - j01 * j10
            det = j00 * m00 + j01 * m10 + j02 * m20
            scale = max(abs(j00), abs(j01), abs(j02), abs(j10), abs(j11), abs(j12), abs(j20), abs(j21), abs(j22))
            if not abs(det) > 1e-9 * scale**3:  # singular (or not finite)
                return None
            d0 = (m00 * ex + m01 * ey + m02 * ez) / det
            d1 = (m10 * ex + m11 * ey + m12 * ez) / det
            d2 = (m20 * ex + m21 * ey + m22 * ez) / det
            q = [q[0] - d0, q[1] - d1, q[2] - d2]
            if not (lower[0] <= q[0] <= upper[0] and lower[1] <= q[1] <= upper[1] and lower[2] <= q[2] <= upper[2]):
                return None
            if max(abs(d0), abs(d1), abs(d2)) <= 1e-9:
                # Quadratic convergence: q is the root to rounding, nearer than the iterate before,
                # whose error (a rotation does not change it) was within the tolerance.
                if math.sqrt(ex * ex + ey * ey + ez * ez) <= tolerance:
                    return np.array(q)
                return None
        return None

    def _ik_least_squares(self, target: np.ndarray, q0: np.ndarray | None, seed: int,
                          tolerance: float) -> np.ndarray:
        """Bounded least squares from ``q0`` (default: the middle of the limits), then from seeded random starts."""
        lower = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, np.pi)
        rng = np.random.default_rng(seed)
        starts = [q0 if q0 is not None else (lower + upper) / 2]
        starts += [rng.uniform(lower, upper) for _ in range(IK_STARTS - 1)]
        best_q, best_error = None, np.inf
        # scipy wants lower < upper strictly: a joint locked by equal limits gets a sliver.
        upper_bound = np.where(self.upper > self.lower, self.upper, self.lower + 1e-12)
        for start in starts:
            start = np.clip(start, self.lower, self.upper)
            fit = least_squares(
                lambda q: self._forward(q) - target,
                start,
                jac=self._jacobian,
                bounds=(self.lower, upper_bound),
                xtol=1e-14,
                ftol=1e-14,
                gtol=1e-14,
                max_nfev=200,
            )
            error = float(np.linalg.norm(fit.fun))
            if error < best_error:
                best_q, best_error = fit.x, error
            if error <= tolerance:
                return np.clip(fit.x, self.lower, self.upper)
        raise GrasplessError(
            f"Expected a point that finger {self.name!r} can reach within its joint limits, got "
            f"{np.round(target, 6).tolist()} (world); the closest the tip came is {best_error:.3g} m away, at "
            f"q = {np.round(best_q, 4).tolist()}",
            "point",
        )

    def geometry_placements(self, q: Any) -> list[tuple[pin.GeometryObject, pin.SE3]]:
        """Each collision geometry of the links with its placement in the world at configuration
        ``q`` (an empty list without a collision model)."""
        if self.collision_model is None:
            return []
        q = self.check_configuration(q)
        pin.updateGeometryPlacements(self.model, self.data, self.collision_model, self.collision_data, q)
        return [
            (g, self.base * self.collision_data.oMg[i]) for i, g in enumerate(self.collision_model.geometryObjects)
        ]

    def is_tip_geometry(self, geometry: pin.GeometryObject) -> bool:
        """True when ``geometry`` belongs to the fingertip's own link (such geometries touch the object
        by design)."""
        return geometry.parentJoint == self.model.frames[self.tip_id].parentJoint
