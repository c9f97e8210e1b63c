"""A plan as a timed script for the simulator: when the object should be at each written pose,
and where every actor is at every step.

The plan is run at a quasi-static pace (:class:`Pace`): from one written pose to the next in
``max(distance / speed, angle / turn_speed)``, position and orientation interpolated linearly
(orientation by normalized quaternions, the poses being close). When a segment's actors differ
from the previous one's (a re-placement, another mode), the actors move to the new contacts at
rest and the object waits ``dwell_s`` there.

Actors follow the *planned* object pose, open loop, as a position-controlled robot would:

- a push segment's pusher points (two ends for a line pusher, whose statics are the same),
  spheres of the scenario's pusher radius outside the face;
- a tumble's fingers (points of the tumble's friction, the pusher's radius);
- a pivot's fingers: the position finger as a sphere of its robot's tip radius, the force
  finger as a force-controlled tip pressing with the plan's contact force at that pose.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from robots.loaders import ROBOTS
from stability import GrasplessError

#: [N/m] and [N s/m]: the weak spring and damper that keep a force-controlled tip near its planned
#: place (at 1 mm from it, 0.02 N beside the planned force).
TIP_STIFFNESS, TIP_DAMPING = 20.0, 2.0


@dataclass(frozen=True)
class Pace:
    """How fast a plan is run: ``speed`` [m/s] of the COM, ``turn_speed`` [rad/s] of the object's
    rotation, ``dwell_s`` [s] at rest where the actors change, ``settle_s`` [s] before the start
    and after the end."""

    speed: float = 0.05
    turn_speed: float = 0.5
    dwell_s: float = 0.3
    settle_s: float = 0.5


@dataclass(frozen=True)
class Actor:
    """One actor of a segment: a sphere of ``radius`` [m] and friction ``friction`` whose centre
    is ``centre_in_object`` [m] in the planned object frame; a force-controlled one (``force``)
    also presses with ``force_in_object`` [N] (one row per pose of the segment)."""

    centre_in_object: np.ndarray
    radius: float
    friction: float
    force_in_object: np.ndarray | None = None

    @property
    def force(self) -> bool:
        """Whether the actor is force-controlled."""
        return self.force_in_object is not None


@dataclass
class Stage:
    """One segment of the plan: its ``mode``, written ``poses`` (n x 7, x y z qx qy qz qw), the
    actors, the times [s] the object is at each pose, and the actors' key (equal keys: the same
    contacts, no dwell between)."""

    mode: str
    poses: np.ndarray
    actors: list[Actor]
    key: tuple
    times: np.ndarray = field(default_factory=lambda: np.zeros(0))


def _inward_normal(shape, p: np.ndarray) -> np.ndarray:
    """The inward normal of the object's ``shape`` at the surface point ``p`` (the face's; on an
    edge or a corner, towards the COM)."""
    try:
        return shape.surface_normal(p, tolerance=1e-6)
    except GrasplessError:
        return -p / np.linalg.norm(p)


def _contact_forces(segment: dict, index: int) -> np.ndarray:
    """The planned force [N, object frame] of ``contacts[index]`` at every pose of ``segment``."""
    out = []
    for forces in segment["forces"]:
        f = next((c["forces_in_object"][0] for c in forces["contacts"] if c["contact"] == f"contacts[{index}]"),
                 [0.0, 0.0, 0.0])
        out.append(f)
    return np.asarray(out, dtype=float)


def stages(plan: dict, scenario, pivot_fingers: tuple = ()) -> list[Stage]:
    """The plan file's segments (``plan``, checked) as stages, with the actors the base push
    ``scenario``, the plan and the mode scenario's ``pivot_fingers`` (their friction) say."""
    shape = scenario.scene.object.shape
    out = []
    for s in plan["segments"]:
        mode, poses = s["mode"], np.asarray(s["poses"], dtype=float)
        if mode == "push":
            p = s["pusher"]
            n = np.asarray(p["normal_in_object"], dtype=float)
            r = scenario.pusher_radius
            actors = [Actor(np.asarray(q, dtype=float) - r * n, r, scenario.pusher_friction)
                      for q in p["points_in_object"]]
            key = ("push", p["placement"], tuple(np.round(np.ravel(p["points_in_object"]), 9)))
        elif mode in ("tumble", "pivot"):
            actors = []
            for i, f in enumerate(s["fingers"]):
                q = np.asarray(f["p_in_object"], dtype=float)
                r = ROBOTS[f["robot"]].tip_radius if "robot" in f else scenario.pusher_radius
                centre = q - r * _inward_normal(shape, q)
                force = _contact_forces(s, i) if f.get("control") == "force" else None
                mu = f["friction"] if "friction" in f else pivot_fingers[i].friction
                actors.append(Actor(centre, r, float(mu), force))
            key = (mode, id(s))  # fingers are placed anew for every tumble or pivot
        else:
            raise GrasplessError(f"Expected a segment mode push, tumble or pivot, got {mode!r}", "mode")
        out.append(Stage(mode, poses, actors, key))
    return out


def _step_time(a: np.ndarray, b: np.ndarray, pace: Pace) -> float:
    distance = float(np.linalg.norm(b[:3] - a[:3]))
    angle = 2.0 * float(np.arccos(min(1.0, abs(float(a[3:] @ b[3:])))))
    return max(distance / pace.speed, angle / pace.turn_speed)


def timeline(plan_stages: list[Stage], pace: Pace) -> float:
    """Set the ``times`` [s] of each stage of ``plan_stages`` at the ``pace``; returns the time the
    last pose is reached."""
    t = pace.settle_s
    previous = None
    for stage in plan_stages:
        if previous is not None and stage.key != previous.key:
            t += pace.dwell_s
        steps = [_step_time(a, b, pace) for a, b in zip(stage.poses[:-1], stage.poses[1:])]
        stage.times = t + np.concatenate([[0.0], np.cumsum(steps)])
        t = float(stage.times[-1])
        previous = stage
    return t


def _nlerp(q0: np.ndarray, q1: np.ndarray, s: np.ndarray) -> np.ndarray:
    """Normalized linear interpolation of the quaternions rows ``q0``, ``q1`` (shortest way) at ``s``."""
    q1 = np.where((np.sum(q0 * q1, axis=1) < 0)[:, None], -q1, q1)
    q = q0 + s[:, None] * (q1 - q0)
    return q / np.linalg.norm(q, axis=1, keepdims=True)


def rotate(q: np.ndarray, v: np.ndarray) -> np.ndarray:
    """The vectors ``v`` (n x 3) rotated by the unit quaternions ``q`` (n x 4, x y z w)."""
    u, w = q[:, :3], q[:, 3:4]
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)


def planned_poses(stage: Stage, times: np.ndarray) -> np.ndarray:
    """The planned object pose (len(times) x 7) of ``stage`` at ``times`` [s] (held at the ends)."""
    t = stage.times
    if len(t) == 1:
        return np.repeat(stage.poses[:1], len(times), axis=0)
    k = np.clip(np.searchsorted(t, times, side="right") - 1, 0, len(t) - 2)
    span = np.maximum(t[k + 1] - t[k], 1e-12)
    s = np.clip((times - t[k]) / span, 0.0, 1.0)
    a, b = stage.poses[k], stage.poses[k + 1]
    position = a[:, :3] + s[:, None] * (b[:, :3] - a[:, :3])
    return np.column_stack([position, _nlerp(a[:, 3:], b[:, 3:], s)])
