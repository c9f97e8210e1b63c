"""The plan file's forces: at every written pose the nominal contact forces (the least squeeze that
holds the undisturbed motion, :func:`stability.nominal.nominal_forces`) and, at a segment's weakest
pose, the limiting disturbance (the smallest one the contacts cannot resist, :func:`stability.evaluate`)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

import stability
from stability import GrasplessError, Problem
from stability.nominal import nominal_forces


def forces_field(problem: Problem | None, rotation: np.ndarray | None = None) -> dict[str, Any] | None:
    """``{"contacts": [{"contact", "points_in_object", "forces_in_object"}], "finger_torques"}`` at one
    pose: per contact of the problem (``contacts[i]``, ``surfaces[j]``) its points [m] and the forces
    they apply to the object [N], object frame, and for each finger contact with a Jacobian its joint
    torques Jᵀ f [N·m]; None where no forces hold the equilibrium (or no problem is known there).
    ``problem``: the pose's :class:`stability.Problem`, or None. ``rotation``: turns the problem's
    frame into the object's (a face frame's problem: its transpose); None: the identity."""
    if problem is None:
        return None
    try:
        forces = nominal_forces(problem)
    except GrasplessError:
        return None
    r = np.eye(3) if rotation is None else rotation
    contacts: dict[str, dict[str, Any]] = {}
    for c in forces.points:
        name = c.source.split(" ")[0]
        entry = contacts.setdefault(name, {"contact": name, "points_in_object": [], "forces_in_object": []})
        entry["points_in_object"].append(np.round(r @ c.p_in_object, 9).tolist())
        entry["forces_in_object"].append(np.round(r @ c.force_in_object, 9).tolist())
    out: dict[str, Any] = {"contacts": list(contacts.values())}
    if forces.finger_torques:
        out["finger_torques"] = {f"contacts[{i}]": np.round(t, 9).tolist() for i, t in forces.finger_torques.items()}
    return out


def limiting_field(problem: Problem | None) -> list[float] | None:
    """The limiting disturbance [N, N·m] (6,), object frame at the COM, of ``problem`` (as
    :func:`stability.evaluate` finds it); None where there is none (no problem, infeasible, or z
    infinite)."""
    if problem is None:
        return None
    try:
        result = stability.evaluate(problem)
    except GrasplessError:  # a degenerate LP (SolverError): the plan is still written, without the arrow
        return None
    if not result.feasible or result.limiting_disturbance is None:
        return None
    return np.round(np.asarray(result.limiting_disturbance, dtype=float), 9).tolist()


def weakest_index(pose_z) -> int:
    """The index of the first pose whose z in ``pose_z`` (a segment's z at each pose) is the least
    to 1e-9 relative (ties are common: the same problem on flat ground at either end of a ramp),
    0 without per-pose z (``pose_z`` None or empty)."""
    if pose_z is None or not len(pose_z):
        return 0
    z = np.asarray(pose_z, dtype=float)
    least = float(z.min())
    if not math.isfinite(least):
        return int(np.argmin(z))
    return int(np.flatnonzero(z <= least + 1e-9 * abs(least))[0])


def memoized(function):
    """``function`` wrapped so that ``function(problem, *args)`` is computed once per problem object
    (a table model hands out one per segment kind); the other arguments must be the same for the
    same problem. A None problem is passed through, never memoized."""
    memo: dict[int, tuple[Problem, Any]] = {}

    def call(problem: Problem | None, *args):
        if problem is None:
            return function(None, *args)
        hit = memo.get(id(problem))
        if hit is None or hit[0] is not problem:
            hit = memo[id(problem)] = (problem, function(problem, *args))
        return hit[1]

    return call
