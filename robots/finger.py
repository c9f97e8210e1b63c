"""Fingers and pushers: a Pinocchio model with a fingertip frame and a base placement in the world."""

from __future__ import annotations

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

    Attributes
    ----------
    name:
        The robot's name, e.g. ``"finger_edu"``.
    model:
        The Pinocchio model, expressed in the finger's base frame (every joint with nq = nv).
    tip:
        Name of the fingertip frame in ``model``: the centre of the tip sphere.
    base:
        Placement of the model's frame in the world, ``world_T_base``.
    collision_model:
        Pinocchio geometry model of the links (coal shapes), or ``None``.
    tip_radius:
        Radius [m] of the tip sphere: touching a surface puts the tip frame this far out along
        the normal (0: the tip frame is the touching point).
    tip_allowance:
        Overlap [m] with the object allowed to the geometries of the tip's own link.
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
        """The joint configuration as a float vector of length n (no limit check)."""
        return check_vector(q, field, self.dof)

    def within_limits(self, q: np.ndarray, tolerance: float = 1e-9) -> bool:
        """True when every joint is inside its position limits."""
        return bool(np.all(q >= self.lower - tolerance) and np.all(q <= self.upper + tolerance))

    def forward(self, q: Any) -> np.ndarray:
        """Fingertip position [m] in the world (3,)."""
        q = self.check_configuration(q)
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.asarray(self.base.act(self.data.oMf[self.tip_id].translation)).copy()

    def jacobian(self, q: Any, object_pose: Any = None, offset: Any = None) -> np.ndarray:
        """The 3 x n point Jacobian d p / d q of the tip frame's origin, or of the point of the tip's
        link at ``offset`` [m] (world axes) from it (e.g. where the tip sphere touches).

        ``LOCAL_WORLD_ALIGNED`` (the velocity of the point) in world axes, or in the axes of the
        object frame when ``object_pose`` (``world_T_object``) is given: ``R_objectᵀ J``. With an
        offset r: J_p = J_v − [r]× J_ω.
        """
        q = self.check_configuration(q)
        j6 = pin.computeFrameJacobian(self.model, self.data, q, self.tip_id, pin.LOCAL_WORLD_ALIGNED)
        rotation = np.asarray(self.base.rotation)
        j = rotation @ j6[:3]
        if offset is not None:
            r = check_vector(offset, "offset", 3)
            j = j - np.cross(r, (rotation @ j6[3:]).T).T
        if object_pose is not None:
            j = np.asarray(check_pose(object_pose, "object_pose").rotation).T @ j
        return j

    def torques(self, q: Any, force: Any, object_pose: Any = None, offset: Any = None) -> np.ndarray:
        """Joint torques τ = Jᵀ f [N·m or N] that make the tip apply ``force`` [N] to the object
        (at ``offset`` from the tip frame, as in :meth:`jacobian`).

        ``force`` is in world axes, or in the object's axes when ``object_pose`` is given.
        """
        f = check_vector(force, "force", 3)
        return self.jacobian(q, object_pose, offset).T @ f

    def ik(self, point: Any, q0: Any = None, *, seed: int = 0, tolerance: float = IK_TOLERANCE) -> np.ndarray:
        """A configuration within the joint limits that puts the fingertip at ``point`` (world) [m].

        Bounded least squares (scipy's trust-region reflective, so the limits hold at every
        iterate) from ``q0`` (default: the middle of the limits), then from seeded random starts.

        Raises
        ------
        GrasplessError
            When no start reaches the point within ``tolerance``; the message gives the closest
            distance found.
        """
        target = check_vector(point, "point", 3)
        lower = np.where(np.isfinite(self.lower), self.lower, -np.pi)
        upper = np.where(np.isfinite(self.upper), self.upper, np.pi)
        rng = np.random.default_rng(seed)
        starts = [self.check_configuration(q0, "q0") if q0 is not None else (lower + upper) / 2]
        starts += [rng.uniform(lower, upper) for _ in range(IK_STARTS - 1)]
        best_q, best_error = None, np.inf
        # scipy wants lower < upper strictly: a joint locked by equal limits gets a sliver.
        upper_bound = np.where(self.upper > self.lower, self.upper, self.lower + 1e-12)
        for start in starts:
            start = np.clip(start, self.lower, self.upper)
            fit = least_squares(
                lambda q: self.forward(q) - target,
                start,
                jac=self.jacobian,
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
        """Each collision geometry of the links with its placement in the world."""
        if self.collision_model is None:
            return []
        q = self.check_configuration(q)
        pin.updateGeometryPlacements(self.model, self.data, self.collision_model, self.collision_data, q)
        return [
            (g, self.base * self.collision_data.oMg[i]) for i, g in enumerate(self.collision_model.geometryObjects)
        ]

    def is_tip_geometry(self, geometry: pin.GeometryObject) -> bool:
        """True for the geometries of the fingertip's own link (they touch the object by design)."""
        return geometry.parentJoint == self.model.frames[self.tip_id].parentJoint
