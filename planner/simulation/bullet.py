"""The scenario in PyBullet, the second simulator: rigid contacts solved by sequential impulses,
under which a pushed box slides quasi-statically (MuJoCo's soft contacts make it rattle: see
docs/benchmarks.md, "Plans executed in a simulator").

The world holds what :mod:`.mjcf` builds for MuJoCo, with the settings of physics-check.md for
PyBullet (cone friction, ERP 0.2, 100 solver iterations, 1 ms steps):

- **the terrain**: the table as a plane, or tiled into convex prisms where there are friction
  patches (:func:`robots.terrain.split_by_patches`), and the obstacles, static, with their μ;
- **the object**: its main shape (a box or a convex hull) carries the mass and the inertia (in
  its principal frame) and touches only the actors; the spheres of :func:`.mjcf.foot_centres`
  touch only the terrain. PyBullet makes at most 16 shapes of one compound, so the spheres are
  links of up to 16, fixed to the main shape, of negligible mass;
- **kinematic actors** (pusher points, position fingers): 1 kg spheres held by a fixed
  constraint whose pivot and orientation follow the plan every step (at most
  :attr:`BulletPhysics.actor_force` N), so that they carry their velocity, and turn with the
  object as a sticking contact does;
- **force tips**: light spheres pushed by the plan's contact force (plus the weak spring and
  damper of :mod:`.trial` and their weight), their orientation held to the plan's.

PyBullet combines two bodies' frictions by their product: the object's is 1, so that each contact
takes the other body's μ. The actors of a stage exist while it lasts (those of the next stage,
when its contacts differ, are made at their targets): parked bodies would share the solver.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.poses import pose_vector
from stability.quiet import c_streams_closed

from planner.simulation.mjcf import FOOT_RADIUS, TIP_MASS, foot_centres, table_tiles
from planner.simulation.script import TIP_DAMPING, TIP_STIFFNESS

#: Spheres per compound shape at most (PyBullet drops the others silently).
MAX_COMPOUND = 16
#: [kg] Mass of a kinematic actor (held by its constraint).
ACTOR_MASS = 1.0
#: [kg] Mass of each link of the object's feet (fixed to its main shape).
FOOT_LINK_MASS = 1e-6


@dataclass(frozen=True)
class BulletPhysics:
    """PyBullet's settings: ``timestep`` [s], ``iterations`` of the constraint solver, ``erp`` (the
    error reduction of contacts, friction and joints), ``actor_force`` [N], the most a kinematic
    actor's constraint exerts, and the feet's compliance: each foot a spring and damper such that
    the object resting on a face sinks ``sink_m`` [m] under its weight, at ``damping_ratio`` of the
    critical damping of its share of the mass (an elastic foundation: the pressure over the
    resting face is linear, determined, instead of the arbitrary split a rigid solver makes among
    redundant contacts, which turned tight arcs one way and not the other). ``feet_per_edge``: the
    grid of feet on each face (:func:`.mjcf.foot_centres`)."""

    timestep: float = 2e-3
    iterations: int = 20
    erp: float = 0.2
    actor_force: float = 1000.0
    sink_m: float = 5e-5
    damping_ratio: float = 2.0
    feet_per_edge: int = 5


def bullet_module():
    """The ``pybullet`` module, or a :class:`~stability.GrasplessError` saying how to install it."""
    from stability import GrasplessError

    try:
        with c_streams_closed():  # its build-time banner
            import pybullet
    except ImportError:
        raise GrasplessError("Expected PyBullet for --engine bullet: pip install 'graspless[sim]' (or pybullet)",
                             "engine") from None
    return pybullet


def _quaternion(rotation: np.ndarray) -> list[float]:
    """PyBullet's (x, y, z, w) of the rotation matrix ``rotation``: the plan files' quaternion
    (:func:`robots.poses.pose_vector`)."""
    import pinocchio as pin

    return pose_vector(pin.SE3(np.asarray(rotation, dtype=float), np.zeros(3)))[3:]


class BulletWorld:
    """One trial's PyBullet world for the execution ``ex`` (:class:`.trial.Execution`): built on
    construction, closed by :meth:`close`. The methods are those :meth:`.trial.Execution.run`
    drives every world by."""

    def __init__(self, ex) -> None:
        pb = bullet_module()
        from pybullet_utils import bullet_client

        self.ex, self.pb = ex, pb
        physics: BulletPhysics = ex.physics
        with c_streams_closed():  # each connection prints argv[0]
            self.client = c = bullet_client.BulletClient(connection_mode=pb.DIRECT)
        env, obj = ex.scenario.scene.environment, ex.scenario.scene.object
        c.setGravity(*np.asarray(env.gravity, dtype=float))
        self.gravity = np.asarray(env.gravity, dtype=float)
        c.setTimeStep(physics.timestep)
        c.setPhysicsEngineParameter(numSolverIterations=physics.iterations, erp=physics.erp, contactERP=physics.erp,
                                    frictionERP=physics.erp, enableConeFriction=1)
        self.terrain = self._terrain(ex)
        self.body, self.feet_links, self.inertial = self._object(obj, ex.pose[0])
        self.stage = -1
        self.spheres: list[tuple[int, int]] = []  # (body, constraint) of the stage's kinematic actors
        self.tips: list[int] = []

    # --- the world -------------------------------------------------------------------------------------
    def _terrain(self, ex) -> list[int]:
        pb, c = self.pb, self.client
        scene = ex.scenario.scene
        table, bodies = scene.environment.table, []
        if table is not None:
            if not table.patches:
                bodies.append((c.createMultiBody(0, c.createCollisionShape(pb.GEOM_PLANE),
                                                 basePosition=[0.0, 0.0, table.height]), table.friction))
            else:
                for vertices, mu in table_tiles(scene, ex.scenario.bounds):
                    bodies.append((c.createMultiBody(0, c.createCollisionShape(pb.GEOM_MESH, vertices=vertices)), mu))
        for o in scene.environment.obstacles:
            if o.shape.kind == "box":
                shape = c.createCollisionShape(pb.GEOM_BOX, halfExtents=o.shape.vertices.max(axis=0).tolist())
            else:
                shape = c.createCollisionShape(pb.GEOM_MESH, vertices=o.shape.vertices.tolist())
            placed = pose_vector(o.pose)
            bodies.append((c.createMultiBody(0, shape, basePosition=placed[:3], baseOrientation=placed[3:]),
                           o.friction))
        for body, mu in bodies:
            c.changeDynamics(body, -1, lateralFriction=float(mu))
        return [body for body, _ in bodies]

    def _object(self, obj, pose: np.ndarray) -> tuple[int, list[int], np.ndarray]:
        """The object's body at ``pose`` (x y z qx qy qz qw), its feet links, and the rotation of its
        principal (inertial) frame in the object frame."""
        pb, c = self.pb, self.client
        shape = obj.shape
        if shape.kind == "box":
            main = c.createCollisionShape(pb.GEOM_BOX, halfExtents=shape.vertices.max(axis=0).tolist())
        else:
            main = c.createCollisionShape(pb.GEOM_MESH, vertices=shape.vertices.tolist())
        physics: BulletPhysics = self.ex.physics
        feet = foot_centres(shape, physics.feet_per_edge)
        chunks = [feet[i:i + MAX_COMPOUND] for i in range(0, len(feet), MAX_COMPOUND)]
        links = [c.createCollisionShapeArray([pb.GEOM_SPHERE] * len(ch), radii=[FOOT_RADIUS] * len(ch),
                                             collisionFramePositions=ch.tolist()) for ch in chunks]
        moments, axes = np.linalg.eigh(np.asarray(obj.inertia, dtype=float))
        if np.linalg.det(axes) < 0:
            axes[:, 0] *= -1.0
        n = len(links)
        body = c.createMultiBody(
            obj.mass, main, basePosition=pose[:3].tolist(), baseOrientation=pose[3:].tolist(),
            baseInertialFramePosition=[0.0, 0.0, 0.0], baseInertialFrameOrientation=_quaternion(axes),
            linkMasses=[FOOT_LINK_MASS] * n, linkCollisionShapeIndices=links, linkVisualShapeIndices=[-1] * n,
            linkPositions=[[0.0, 0.0, 0.0]] * n, linkOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
            linkInertialFramePositions=[[0.0, 0.0, 0.0]] * n, linkInertialFrameOrientations=[[0.0, 0.0, 0.0, 1.0]] * n,
            linkParentIndices=[0] * n, linkJointTypes=[pb.JOINT_FIXED] * n, linkJointAxis=[[0.0, 0.0, 1.0]] * n)
        c.changeDynamics(body, -1, lateralFriction=1.0, localInertiaDiagonal=moments.tolist())
        # a face rests on about feet_per_edge² feet: each carries that share of the weight at the sink
        share = obj.mass / physics.feet_per_edge ** 2  # [kg]
        stiffness = share * float(np.linalg.norm(self.gravity)) / physics.sink_m  # [N/m]
        damping = physics.damping_ratio * 2.0 * np.sqrt(stiffness * share)  # [N s/m]
        for link in range(n):
            c.changeDynamics(body, link, lateralFriction=1.0, contactStiffness=stiffness, contactDamping=damping)
        for t in self.terrain:
            c.setCollisionFilterPair(body, t, -1, -1, 0)  # the main shape meets the actors only
        return body, list(range(n)), axes

    def _actor(self, radius: float, friction: float, centre: np.ndarray, q: np.ndarray, mass: float) -> int:
        pb, c = self.pb, self.client
        body = c.createMultiBody(mass, c.createCollisionShape(pb.GEOM_SPHERE, radius=radius),
                                 basePosition=centre.tolist(), baseOrientation=q.tolist())
        c.changeDynamics(body, -1, lateralFriction=friction)
        for t in self.terrain:
            c.setCollisionFilterPair(body, t, -1, -1, 0)
        for link in self.feet_links:
            c.setCollisionFilterPair(body, self.body, -1, link, 0)
        return body

    # --- what a trial drives -----------------------------------------------------------------------------
    @property
    def actor_bodies(self) -> list[int]:
        """The bodies of the stage's kinematic actors, then of its tips."""
        return [body for body, _ in self.spheres] + list(self.tips)

    def start(self) -> None:
        """Nothing to place: the object was made at the first planned pose."""

    def enter(self, stage: int, k: int) -> None:
        """Stage ``stage`` begins at step ``k``: the previous stage's actors go when its contacts
        differ (else they stay, moving on), this one's are made at their targets."""
        ex, c = self.ex, self.client
        if self.stage >= 0 and ex.stages[self.stage].key == ex.stages[stage].key:
            self.stage = stage
            return
        for body, constraint in self.spheres:
            c.removeConstraint(constraint)
            c.removeBody(body)
        for body in self.tips:
            c.removeBody(body)
        self.spheres, self.tips, self.stage = [], [], stage
        q = ex.pose[k, 3:]
        slot_s, slot_f = 0, ex.n_spheres
        for actor in ex.stages[stage].actors:
            if actor.force:
                self.tips.append(self._actor(actor.radius, actor.friction, ex.target[k, slot_f], q, TIP_MASS))
                slot_f += 1
            else:
                body = self._actor(actor.radius, actor.friction, ex.target[k, slot_s], q, ACTOR_MASS)
                constraint = c.createConstraint(body, -1, -1, -1, self.pb.JOINT_FIXED, [0, 0, 0], [0, 0, 0],
                                                ex.target[k, slot_s].tolist(), childFrameOrientation=q.tolist())
                self.spheres.append((body, constraint))
                slot_s += 1

    def drive(self, k: int) -> None:
        """The actors to their targets of step ``k``; the tips' forces."""
        ex, c = self.ex, self.client
        q = ex.pose[k, 3:].tolist()
        force_limit = ex.physics.actor_force
        for i, (_, constraint) in enumerate(self.spheres):
            c.changeConstraint(constraint, jointChildPivot=ex.target[k, i].tolist(), jointChildFrameOrientation=q,
                               maxForce=force_limit)
        for i, body in enumerate(self.tips):
            slot = ex.n_spheres + i
            x, _ = c.getBasePositionAndOrientation(body)
            v, _ = c.getBaseVelocity(body)
            f = (ex.force[k, i] + TIP_STIFFNESS * (ex.target[k, slot] - x) + TIP_DAMPING * (ex.velocity[k, slot] - v)
                 - TIP_MASS * self.gravity)
            c.resetBasePositionAndOrientation(body, x, q)  # held to the plan's orientation, as slide joints hold
            c.resetBaseVelocity(body, v, [0.0, 0.0, 0.0])
            c.applyExternalForce(body, -1, f.tolist(), list(x), self.pb.WORLD_FRAME)

    def apply(self, wrench: np.ndarray | None) -> None:
        """The disturbance ``wrench`` [F (N); τ (N·m)] in the world frame at the COM this step (None:
        none)."""
        if wrench is not None:
            c = self.client
            com, _ = c.getBasePositionAndOrientation(self.body)
            c.applyExternalForce(self.body, -1, wrench[:3].tolist(), list(com), self.pb.WORLD_FRAME)
            c.applyExternalTorque(self.body, -1, wrench[3:].tolist(), self.pb.WORLD_FRAME)

    def step(self) -> None:
        """One time step."""
        self.client.stepSimulation()

    def object_pose(self) -> np.ndarray:
        """The object frame's pose x y z qx qy qz qw [m] in the world (PyBullet reports the principal
        frame's; the COM is the object frame's origin)."""
        com, q = self.client.getBasePositionAndOrientation(self.body)
        return np.array([*com, *_quaternion(self._object_frame(q))])

    def object_rotation(self) -> np.ndarray:
        """The object frame's rotation in the world."""
        return self._object_frame(self.client.getBasePositionAndOrientation(self.body)[1])

    def _object_frame(self, q) -> np.ndarray:
        """The object frame's rotation of the principal frame's quaternion ``q`` (x, y, z, w)."""
        return np.array(self.client.getMatrixFromQuaternion(q)).reshape(3, 3) @ self.inertial.T

    def centres(self) -> list[np.ndarray]:
        """The centres [m, world] of the stage's kinematic actors, then of its tips."""
        c = self.client
        return ([np.array(c.getBasePositionAndOrientation(b)[0]) for b, _ in self.spheres]
                + [np.array(c.getBasePositionAndOrientation(b)[0]) for b in self.tips])

    def close(self) -> None:
        """Disconnect the client."""
        self.client.disconnect()
