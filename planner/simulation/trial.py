"""One execution of a plan in a simulator (MuJoCo, or PyBullet) with its disturbances, judged at
every written pose.

A **disturbance** is a wrench Q [N; N·m about the COM] in the object frame of size
``‖Q‖_M = sqrt(Qᵀ M⁻¹ Q) = D`` (z's norm), direction uniform: Q = D M^{1/2} u with u uniform on
the unit sphere of R⁶. ``pulses`` of them per trial, each starting at a uniformly random time of
the execution and lasting ``duration_s`` with a smooth profile D sin²(π t / duration), applied at
the COM (force and moment turned with the simulated object).

**The judge** (:class:`Tolerances`), at every written pose, against the planned pose: the tilt
(the angle between the planned and simulated directions of the vertical in the object frame),
every actor's gap to the object, then the position and the yaw (the rotation about the vertical).
The first that fails names the failure (:data:`FAILURES`); after the last pose and a settle, the
object must be within the scenario's goal tolerances of the plan's end, or the tracking ones where
larger (MuJoCo's soft contacts leave the object a few millimetres behind the pusher).

**The simulators** are chosen by the settings' type: :class:`.mjcf.Physics` runs MuJoCo,
:class:`.bullet.BulletPhysics` PyBullet. Each trial drives a *world* (:class:`MujocoWorld`,
:class:`.bullet.BulletWorld`) through the same steps: enter a stage, drive the actors to their
targets, apply the disturbance, step; the judge reads the object's pose and the actors' centres.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable

import numpy as np

from robots.poses import pose_from_vector

from planner.simulation.bullet import BulletPhysics, BulletWorld, bullet_module
from planner.simulation.mjcf import PARK_HEIGHT, Physics, mujoco_module, scene_xml
from planner.simulation.script import (TIP_DAMPING, TIP_STIFFNESS, Pace, Stage, planned_poses, rotate, stages,
                                       timeline)

#: [m] A target that moves farther in one step is re-placed (a teleport at rest), not moving.
JUMP_M = 0.01

#: The kinds of failure, in the order they are judged at a pose.
FAILURES = {
    "tipped": "the object tipped (tilted away from the plan)",
    "lost_contact": "an actor lost the object (a pusher point or a finger came off it)",
    "slid_on_slope": "the object left the plan on a slope (position or yaw)",
    "left_the_ice": "the object left the plan on a friction patch (position or yaw)",
    "slipped_off_pusher": "the object left the plan on level ground (position or yaw): it slid or turned on the "
                          "pusher or the fingers",
    "missed_goal": "the object did not end within the goal's tolerances",
    "simulation_error": "the simulation diverged (a non-finite state)",
}


@dataclass(frozen=True)
class Tolerances:
    """When a simulated pose still tracks the plan: ``position_m`` [m] of the COM, ``yaw_rad`` and
    ``tilt_rad`` [rad], and ``gap_m`` [m], the largest gap between an actor and the object."""

    position_m: float = 0.02
    yaw_rad: float = 0.1
    tilt_rad: float = 0.1
    gap_m: float = 0.002


@dataclass(frozen=True)
class Disturbances:
    """``pulses`` wrenches of size ``magnitude`` (‖Q‖_M [N/√kg]) per trial, each ``duration_s`` [s]."""

    magnitude: float = 0.0
    pulses: int = 3
    duration_s: float = 0.5


@dataclass
class TrialResult:
    """What one trial did: ``success``, the ``failure`` kind (None on success) and the index of the
    written pose (over the whole plan) where it failed, the errors at each written pose reached
    (position [m], yaw [rad], tilt [rad], largest gap [m]), and the simulated poses (x y z qx qy qz
    qw) at the written poses reached."""

    success: bool
    failure: str | None
    failed_at: int | None
    errors: np.ndarray
    poses: np.ndarray
    final_position_error_m: float | None
    final_yaw_error_rad: float | None


def _yaw_of(R: np.ndarray) -> float:
    return math.atan2(R[1, 0], R[0, 0])


class Execution:
    """A plan ready to run: its stages and the actors' targets at every step, and for MuJoCo the
    model of its scenario (Model: what every trial shares; each :meth:`run` makes its own world).

    ``plan`` is the checked plan file's dict, ``scenario`` its push or mode scenario; ``physics``
    the simulator's settings (:class:`.mjcf.Physics`: MuJoCo, :class:`.bullet.BulletPhysics`:
    PyBullet), ``pace`` how fast the plan runs, ``tolerances`` the judge's;
    ``goal_tolerances`` (position [m], yaw [rad]) at the end (None: the scenario's goal tolerances,
    or the tracking ones where larger).
    """

    def __init__(self, plan: dict, scenario, physics: Physics | BulletPhysics = Physics(), pace: Pace = Pace(),
                 tolerances: Tolerances = Tolerances(), goal_tolerances: tuple[float, float] | None = None) -> None:
        self.engine = "bullet" if isinstance(physics, BulletPhysics) else "mujoco"
        mujoco = mujoco_module() if self.engine == "mujoco" else None
        if mujoco is None:
            bullet_module()
        self.mujoco, self.physics, self.pace, self.tolerances = mujoco, physics, pace, tolerances
        pivot_fingers = getattr(scenario, "pivot_fingers", ())
        scenario = getattr(scenario, "base", scenario)  # a mode scenario's push scenario
        self.scenario = scenario
        self.stages: list[Stage] = stages(plan, scenario, pivot_fingers)
        self.end_s = timeline(self.stages, pace)
        self.goal_tolerances = goal_tolerances or (max(scenario.position_tolerance, tolerances.position_m),
                                                   max(scenario.yaw_tolerance, tolerances.yaw_rad))
        self.n_spheres = max(sum(not a.force for a in s.actors) for s in self.stages)
        self.n_forces = max(sum(a.force for a in s.actors) for s in self.stages)
        if mujoco is not None:
            self.xml = scene_xml(scenario.scene, scenario.bounds, self.n_spheres, self.n_forces, physics)
            self.model = mujoco.MjModel.from_xml_string(self.xml)
            self.dt = self.model.opt.timestep
        else:
            self.xml = self.model = None
            self.dt = physics.timestep
        obj = scenario.scene.object
        from stability import mass_matrix

        w, v = np.linalg.eigh(mass_matrix(obj.mass, obj.inertia))
        self.sqrt_m = (v * np.sqrt(w)) @ v.T  # M^{1/2}
        self.patches = scenario.scene.environment.table.patches if scenario.scene.environment.table else ()
        if mujoco is not None:
            self._addresses()
        self._targets()

    def _addresses(self) -> None:
        """The model's indices a trial uses: the actors' and tips' joint positions and velocities, the
        actors' geoms and bodies (spheres first, then tips), the object's body."""
        m, n_s, n_f = self.model, self.n_spheres, self.n_forces

        def joints(name: str, count: int, attribute: str) -> np.ndarray:
            return np.array([getattr(m.joint(f"{name}{i}_{a}"), attribute)[0] for i in range(count) for a in "xyz"],
                            dtype=int)

        self._actor_q, self._actor_v = joints("actor", n_s, "qposadr"), joints("actor", n_s, "dofadr")
        self._tip_q, self._tip_v = joints("tip", n_f, "qposadr"), joints("tip", n_f, "dofadr")
        names = [f"actor{i}" for i in range(n_s)] + [f"tip{i}" for i in range(n_f)]
        self._actor_geoms = [m.geom(n).id for n in names]
        self._actor_bodies = [m.body(n).id for n in names]
        self._object_body = m.body("object").id

    # --- the script, step by step -----------------------------------------------------------------------
    def _targets(self) -> None:
        """Per step: the stage, the planned pose, the actors' target positions and velocities and the
        force tips' forces."""
        n_steps = int(math.ceil((self.end_s + self.pace.settle_s) / self.dt)) + 1
        times = np.arange(n_steps) * self.dt
        # a step belongs to the first stage not yet ended: the dwell before a stage is its own, held at its
        # first pose; after the end, the last stage holds its last pose
        ends = np.array([s.times[-1] for s in self.stages])
        owner = np.searchsorted(ends, times, side="left").clip(0, len(self.stages) - 1)
        self.owner = owner
        pose = np.zeros((n_steps, 7))
        target = np.tile([0.0, 0.0, 0.0], (n_steps, self.n_spheres + self.n_forces, 1))
        for i in range(self.n_spheres + self.n_forces):
            target[:, i] = [3.0 * i, 6.0, PARK_HEIGHT]  # parked
        force = np.zeros((n_steps, self.n_forces, 3))
        for k, stage in enumerate(self.stages):
            at = np.flatnonzero(owner == k)
            if len(at) == 0:
                continue
            p = planned_poses(stage, times[at])
            pose[at] = p
            slot_s, slot_f = 0, self.n_spheres
            for actor in stage.actors:
                c = p[:, :3] + rotate(p[:, 3:], np.broadcast_to(actor.centre_in_object, (len(at), 3)))
                if actor.force:
                    target[at, slot_f] = c
                    i = np.clip(np.searchsorted(stage.times, times[at], side="right") - 1, 0, len(stage.times) - 1)
                    force[at, slot_f - self.n_spheres] = rotate(p[:, 3:], actor.force_in_object[i])
                    slot_f += 1
                else:
                    target[at, slot_s] = c
                    slot_s += 1
        velocity = np.diff(target, axis=0, append=target[-1:]) / self.dt
        jump = np.linalg.norm(velocity, axis=2) * self.dt > JUMP_M  # a re-placement: no velocity
        velocity[jump] = 0.0
        self.times, self.pose, self.target, self.velocity, self.force = times, pose, target, velocity, force
        # the step at which each written pose is judged (over the whole plan, in order)
        written = np.concatenate([s.times for s in self.stages])
        self.judge_steps = np.minimum(np.round(written / self.dt).astype(int), n_steps - 1)
        self.judge_stage = np.concatenate([np.full(len(s.times), k) for k, s in enumerate(self.stages)])
        self.judge_pose = np.concatenate([s.poses for s in self.stages])
        self.judge_rotation = np.array([pose_from_vector(p).rotation for p in self.judge_pose])

    @property
    def steps(self) -> int:
        """Simulation steps of one trial."""
        return len(self.times)

    # --- one trial ----------------------------------------------------------------------------------------
    def pulses(self, disturbances: Disturbances, rng: np.random.Generator) -> list[tuple[int, int, np.ndarray]]:
        """(first step, last step, wrench Q [object frame]) of each pulse of ``disturbances``, drawn
        from the generator ``rng``."""
        out = []
        if disturbances.magnitude <= 0 or disturbances.pulses <= 0:
            return out
        begin, end = self.pace.settle_s, max(self.end_s - disturbances.duration_s, self.pace.settle_s)
        for _ in range(disturbances.pulses):
            u = rng.standard_normal(6)
            u /= np.linalg.norm(u)
            t0 = rng.uniform(begin, end)
            k0 = int(t0 / self.dt)
            out.append((k0, k0 + int(round(disturbances.duration_s / self.dt)),
                        disturbances.magnitude * (self.sqrt_m @ u)))
        return out

    def run(self, disturbances: Disturbances = Disturbances(), seed: int | None = 0,
            keep_going: bool = False, observer: Callable[[int, Any], None] | None = None) -> TrialResult:
        """One trial with ``disturbances`` at times and directions drawn from ``seed``; it stops at
        the first failure unless ``keep_going``. ``observer``, if given, is called as
        ``observer(k, world)`` after every step ``k`` with the trial's world
        (:class:`MujocoWorld`: its ``model`` and ``data``; :class:`.bullet.BulletWorld`: its
        ``client``, the object's ``body`` and the actors' bodies), to record contact forces, say;
        it must not change the state."""
        world = MujocoWorld(self) if self.engine == "mujoco" else BulletWorld(self)
        try:
            return self._run(world, disturbances, seed, keep_going, observer)
        finally:
            world.close()

    def _run(self, world, disturbances: Disturbances, seed, keep_going: bool, observer) -> TrialResult:
        rng = np.random.default_rng(seed)
        pulses = self.pulses(disturbances, rng)
        world.start()
        apply = np.zeros(len(self.times), dtype=bool)
        for k0, k1, _ in pulses:
            apply[k0:k1] = True
        judge: dict[int, int] = {}  # step -> the first written pose judged there (the others follow it)
        for j, step in enumerate(self.judge_steps.tolist()):
            judge.setdefault(step, j)
        n_judge = len(self.judge_steps)
        errors = np.full((n_judge, 4), np.nan)
        poses = np.full((n_judge, 7), np.nan)
        failure = failed_at = None
        stage = -1
        owner = self.owner
        for k in range(len(self.times)):
            if owner[k] != stage:
                stage = int(owner[k])
                world.enter(stage, k)
            world.drive(k)
            world.apply(self._pulse_wrench(world.object_rotation(), k, pulses) if apply[k] else None)
            world.step()
            if observer is not None:
                observer(k, world)
            j = judge.get(k)
            if j is not None:
                while j is not None:
                    poses[j] = world.object_pose()
                    if not np.all(np.isfinite(poses[j])):
                        failure, failed_at = "simulation_error", j
                        break
                    errors[j] = self._errors(world.centres(), j, poses[j])
                    kind = self._judge(errors[j], j)
                    if kind is not None and failure is None:
                        failure, failed_at = kind, j
                    j = j + 1 if j + 1 < n_judge and self.judge_steps[j + 1] == k else None
                if failure is not None and not keep_going:
                    break
        final_p = final_yaw = None
        if failure is None:
            end = self.judge_pose[-1]
            last = world.object_pose()
            final_p = float(np.linalg.norm(last[:2] - end[:2]))
            final_yaw = abs(_yaw_of(pose_from_vector(last).rotation @ self.judge_rotation[-1].T))
            if not (final_p <= self.goal_tolerances[0] and final_yaw <= self.goal_tolerances[1]):
                failure, failed_at = "missed_goal", n_judge - 1
        return TrialResult(failure is None, failure, failed_at, errors, poses, final_p, final_yaw)

    def _pulse_wrench(self, rotation: np.ndarray, k: int, pulses) -> np.ndarray:
        """The world-frame wrench at step ``k`` of the ``pulses`` (object frame) on an object turned by
        ``rotation``."""
        total = np.zeros(6)
        for k0, k1, q in pulses:
            if k0 <= k < k1:
                s = math.sin(math.pi * (k - k0) / (k1 - k0)) ** 2
                total[:3] += s * (rotation @ q[:3])
                total[3:] += s * (rotation @ q[3:])
        return total

    def _errors(self, centres: list[np.ndarray], j: int, pose: np.ndarray) -> np.ndarray:
        """(position [m], yaw [rad], tilt [rad], largest actor gap [m]) of the simulated object at
        written pose ``j``, where it is at ``pose`` (x y z qx qy qz qw), its stage's actors at
        ``centres`` [m, world] (kinematic ones, then tips)."""
        plan = self.judge_pose[j]
        p_sim = pose[:3]
        R_sim = pose_from_vector(pose).rotation
        R_plan = self.judge_rotation[j]
        position = float(np.linalg.norm(p_sim - plan[:3]))
        up_plan, up_sim = R_plan[2], R_sim[2]  # the world's vertical in the object frame
        tilt = math.acos(max(-1.0, min(1.0, float(up_plan @ up_sim))))
        yaw = abs(_yaw_of(R_sim @ R_plan.T))
        stage = self.stages[self.judge_stage[j]]
        shape = self.scenario.scene.object.shape
        gap = 0.0
        radii = [a.radius for a in stage.actors if not a.force] + [a.radius for a in stage.actors if a.force]
        for c, r in zip(centres, radii):
            local = R_sim.T @ (c - p_sim)
            gap = max(gap, float((shape.facet_normals @ local + shape.facet_offsets).max()) - r)
        return np.array([position, yaw, tilt, gap])

    def _judge(self, e: np.ndarray, j: int) -> str | None:
        t = self.tolerances
        if e[2] > t.tilt_rad:
            return "tipped"
        if e[3] > t.gap_m:
            return "lost_contact"
        if e[0] > t.position_m or e[1] > t.yaw_rad:
            plan = self.judge_pose[j]
            up = self.judge_rotation[j][2]
            if self.stages[self.judge_stage[j]].mode == "push" and not self._on_a_face(up):
                return "slid_on_slope"
            if any(_inside(p.polygon_in_world, plan[:2]) for p in self.patches):
                return "left_the_ice"
            return "slipped_off_pusher"
        return None

    def _on_a_face(self, up: np.ndarray) -> bool:
        """Whether the world's vertical ``up`` (in the object frame) is along a face normal: the
        object stands on that face on level ground (else it is tilted: on a slope, or tumbling)."""
        return bool(np.any(np.abs(self.scenario.scene.object.shape.facet_normals @ up) > 1 - 1e-6))


def _inside(polygon: np.ndarray, p: np.ndarray) -> bool:
    """Whether the point ``p`` (x, y) is inside the convex counter-clockwise ``polygon`` (k x 2)."""
    a, b = polygon, np.roll(polygon, -1, axis=0)
    cross = (b[:, 0] - a[:, 0]) * (p[1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (p[0] - a[:, 0])
    return bool(np.all(cross >= 0))




class MujocoWorld:
    """One trial's MuJoCo state (Data) for the execution ``ex``, whose model it shares: the actors'
    joints set to their targets, the tips' motors, the disturbance on the object's body."""

    def __init__(self, ex: Execution) -> None:
        self.ex, self.mujoco, self.model = ex, ex.mujoco, ex.model
        self.data = ex.mujoco.MjData(ex.model)
        self.stage = -1
        self._disturbed = False

    def start(self) -> None:
        """The object at the first planned pose, the actors and tips at their first targets."""
        ex, d = self.ex, self.data
        start, n_s = ex.pose[0], ex.n_spheres
        d.qpos[:3] = start[:3]
        d.qpos[3:7] = [start[6], start[3], start[4], start[5]]
        d.qpos[ex._actor_q] = ex.target[0, :n_s].ravel()
        d.qpos[ex._tip_q] = ex.target[0, n_s:].ravel()
        self.mujoco.mj_forward(self.model, d)

    def enter(self, stage: int, k: int) -> None:
        """Stage ``stage`` begins at step ``k``: the actor geoms' radius and friction become its
        actors' (unused ones keep theirs, parked), and the tips are placed on their new contacts."""
        ex, m, d = self.ex, self.model, self.data
        self.stage = stage
        spheres = [a for a in ex.stages[stage].actors if not a.force]
        forces = [a for a in ex.stages[stage].actors if a.force]
        for slot, actor in list(enumerate(spheres)) + [(ex.n_spheres + i, a) for i, a in enumerate(forces)]:
            g = ex._actor_geoms[slot]
            m.geom_size[g, 0] = actor.radius
            m.geom_rbound[g] = actor.radius
            m.geom_friction[g, 0] = actor.friction
        if ex.n_forces:
            d.qpos[ex._tip_q] = ex.target[k, ex.n_spheres:].ravel()
            d.qvel[ex._tip_v] = 0.0

    def drive(self, k: int) -> None:
        """The kinematic actors' joint positions and velocities of step ``k``; the tips' planned force,
        and a weak spring to the planned place should a tip lose the object."""
        ex, d, n_s = self.ex, self.data, self.ex.n_spheres
        d.qpos[ex._actor_q] = ex.target[k, :n_s].ravel()
        d.qvel[ex._actor_v] = ex.velocity[k, :n_s].ravel()
        if ex.n_forces:
            d.ctrl[:] = (ex.force[k].ravel() + TIP_STIFFNESS * (ex.target[k, n_s:].ravel() - d.qpos[ex._tip_q])
                         + TIP_DAMPING * (ex.velocity[k, n_s:].ravel() - d.qvel[ex._tip_v]))

    def apply(self, wrench: np.ndarray | None) -> None:
        """The disturbance ``wrench`` [F (N); τ (N·m)] in the world frame at the COM from this step on
        (None: none)."""
        if wrench is not None:
            self.data.xfrc_applied[self.ex._object_body] = wrench
            self._disturbed = True
        elif self._disturbed:
            self.data.xfrc_applied[self.ex._object_body] = 0.0
            self._disturbed = False

    def step(self) -> None:
        """One time step."""
        self.mujoco.mj_step(self.model, self.data)

    def object_pose(self) -> np.ndarray:
        """The object frame's pose x y z qx qy qz qw [m] in the world."""
        q = self.data.qpos[3:7]
        return np.array([*self.data.qpos[:3], q[1], q[2], q[3], q[0]])

    def object_rotation(self) -> np.ndarray:
        """The object frame's rotation in the world."""
        return self.data.xmat[self.ex._object_body].reshape(3, 3)

    def centres(self) -> list[np.ndarray]:
        """The centres [m, world] of the stage's kinematic actors, then of its tips."""
        ex, d = self.ex, self.data
        actors = ex.stages[self.stage].actors
        n_spheres = sum(not a.force for a in actors)
        bodies = ex._actor_bodies
        return ([d.xpos[bodies[i]] for i in range(n_spheres)]
                + [d.xpos[bodies[ex.n_spheres + i]] for i in range(len(actors) - n_spheres)])

    def close(self) -> None:
        """Nothing to release."""
