"""Nominal contact forces: the least squeeze that holds the undisturbed equilibrium (OSQP).

For the problem's contact points (surfaces expanded into their representative points, each with
its cone edges C_j: a sliding point has the one edge opposing its motion) the forces are
``f_j = C_j k_j`` with ``k_j >= 0`` (inside the polyhedral friction cones), and::

    minimize   Σ_j ‖f_j‖²                       [N²]
    subject to Σ_j W_j C_j k_j = −Q_known         (the equilibrium, Eq. 9 with no disturbance)
               Jᵀ C k = τ                         (force-controlled fingers: their constant torques)
               k >= 0

a convex QP (the objective is strictly convex in the forces, so they are unique even where the
edge coefficients k are not). These are the forces a controller would command to hold the
motion with the least internal squeeze; they say nothing of how much disturbance the contacts
resist (that is z). All contacts act together here, not piece by piece as in Eq. (6).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import osqp
import scipy.sparse as sp

from .errors import GrasplessError, SolverError
from .pieces import union_matrix
from .problem import Problem

#: Relative tolerance on the equilibrium (of the known wrench and the torques) a solution must meet.
BALANCE_RTOL = 1e-6
#: OSQP's tolerances (absolute and relative, on the scaled problem) before polishing.
OSQP_EPS = 1e-9


@dataclass(frozen=True)
class ContactForce:
    """The force one contact point applies to the object, in the object frame."""

    source: str  # the problem's contact: "contacts[0]", or "surfaces[1] COR" for a representative point
    p_in_object: np.ndarray  # (3,) [m] from the COM
    force_in_object: np.ndarray  # (3,) [N] applied to the object
    normal_in_object: np.ndarray  # (3,) the contact normal (into the object)


@dataclass(frozen=True)
class NominalForces:
    """The result of :func:`nominal_forces`.

    ``points``: one :class:`ContactForce` per contact point; ``finger_torques``: for each point
    contact ``contacts[i]`` with a Jacobian, ``Jᵀ f`` [N·m] (for a force-controlled finger its
    given τ, to :data:`BALANCE_RTOL`); ``squeeze``: Σ‖f‖² [N²]; ``residual``: the equilibrium's
    error relative to the known wrench and the torques.
    """

    points: tuple[ContactForce, ...]
    finger_torques: dict[int, np.ndarray]
    squeeze: float
    residual: float

    def resultants(self) -> dict[str, tuple[np.ndarray, np.ndarray]]:
        """Per contact of the problem (``contacts[i]``, ``surfaces[j]``) the total force [N] and its
        moment about the COM [N·m], in the object frame."""
        out: dict[str, tuple[np.ndarray, np.ndarray]] = {}
        for c in self.points:
            name = c.source.split(" ")[0]
            force, moment = out.get(name, (np.zeros(3), np.zeros(3)))
            out[name] = (force + c.force_in_object, moment + np.cross(c.p_in_object, c.force_in_object))
        return out


def nominal_forces(problem: Problem) -> NominalForces:
    """The least-squeeze contact forces of ``problem``'s undisturbed equilibrium (see the module).

    Raises :class:`GrasplessError` (field ``contacts``) when no contact forces hold the equilibrium
    (z is -inf then), and :class:`SolverError` when OSQP does not reach the balance tolerance.
    """
    points = problem.contact_points()
    a, tau, slices = union_matrix(points)
    rhs = np.concatenate([-problem.known_wrench, tau])
    n = a.shape[1]
    # Unit-free rows: moments over the lever scale, everything over the largest right-hand side.
    scale = max(float(np.abs(rhs).max(initial=0.0)), 1e-12)
    rows = a.copy()
    rows[3:6] /= problem.lever_scale
    b = rhs.copy()
    b[3:6] /= problem.lever_scale
    if n == 0:
        if np.abs(b).max(initial=0.0) > BALANCE_RTOL * scale:
            raise GrasplessError("Expected contacts that hold the equilibrium, got none", "contacts")
        return NominalForces((), {}, 0.0, 0.0)
    # P = blockdiag(C_jᵀ C_j): Σ‖f_j‖² in the edge coefficients.
    hessian = sp.block_diag([p.edges.T @ p.edges for p in points], format="csc")
    constraints = sp.vstack([sp.csc_matrix(rows), sp.identity(n, format="csc")], format="csc")
    low = np.concatenate([b / scale, np.zeros(n)])
    high = np.concatenate([b / scale, np.full(n, np.inf)])
    solver = osqp.OSQP()
    solver.setup(hessian, np.zeros(n), constraints.copy(), low, high, verbose=False, eps_abs=OSQP_EPS,
                 eps_rel=OSQP_EPS, polishing=True, max_iter=200_000)
    res = solver.solve(raise_error=False)
    status = res.info.status
    if "infeasible" in status:
        raise GrasplessError("Expected contact forces that hold the undisturbed equilibrium, got none (z is -inf)",
                             "contacts")
    k = np.maximum(np.asarray(res.x, dtype=float), 0.0) * scale if res.x is not None else None
    residual = np.inf if k is None else float(np.abs(a @ k - rhs).max()) / scale
    if k is None or residual > BALANCE_RTOL:
        raise SolverError(f"the nominal-force QP (OSQP: {status}, relative equilibrium error {residual:.3g})", None)
    forces = []
    for p, cols in zip(points, slices):
        forces.append(ContactForce(p.source, p.p_in_object, p.edges @ k[cols], p.normal))
    torques = {}
    for i, c in enumerate(problem.contacts):
        if c.jacobian is not None:
            total = sum((f.force_in_object for f in forces if f.source == f"contacts[{i}]"), np.zeros(3))
            torques[i] = c.jacobian.T @ total
    return NominalForces(tuple(forces), torques, float(sum(f.force_in_object @ f.force_in_object for f in forces)),
                         residual)
