"""The scenario as a MuJoCo model (MJCF text), with the settings that gave clean thresholds
(``../shared/notes/physics-check.md``, :mod:`benchmarks.physics`): condim 3, elliptic cones,
``impratio`` 10, solref (0.02, 1), 1 ms steps.

- **The table** is the plane z = ``height``; with friction patches it is tiled instead, into the
  convex pieces :func:`robots.terrain.split_by_patches` cuts it into (each a prism with its μ, the
  top at the table's height), over the planning bounds widened by the object's size and
  :data:`TABLE_MARGIN`.
- **Obstacles** are boxes or convex meshes with their μ.
- **The object** is a free body with the scenario's mass and inertia (frame at the COM). It touches
  the terrain through small spheres (:data:`FOOT_RADIUS`): one inside each corner and a grid on
  every face (:data:`FEET_PER_EDGE`), so that a face resting on the table presses with a nearly
  uniform pressure, as the measure's surface contacts assume. MuJoCo's own box-on-plane contact is
  four corners, under which a two-point push cannot turn as tightly as on a uniform pressure
  (measured: docs/benchmarks.md, "Plans executed in a simulator"). The actors touch its shape. The
  object's geoms have friction 0, so that each contact takes the other body's μ (MuJoCo takes the
  larger of the two).
- **Actors** are spheres on three slide joints along the world's x, y, z, touching only the object:
  ``spheres`` kinematic ones (pusher points, position-controlled fingertips), heavy, whose joint
  positions *and velocities* are set to their targets every step, and ``forces``
  force-controlled fingertips, light, with a motor on each joint. (Mocap bodies would not do:
  MuJoCo's solver sees them at rest, so their friction resists every turn of the object, as if
  the pusher stood still.) For these Cartesian joints J = I, so the joint forces τ = Jᵀ f of a
  force finger are the planned contact force f itself. Unused actors are parked out of reach
  (:data:`PARK_HEIGHT`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robots.poses import pose_vector
from robots.scene import Scene
from robots.terrain import split_by_patches

#: [m] Radius of the spheres through which the object touches the terrain.
FOOT_RADIUS = 0.002
#: Spheres along each side of the grid on each of the object's faces.
FEET_PER_EDGE = 5
#: [m] The tiled table reaches this far beyond the planning bounds and the object's size.
TABLE_MARGIN = 0.5
#: [m] Thickness of the table's tiles.
TILE_DEPTH = 0.05
#: [m] Height where unused actors wait.
PARK_HEIGHT = 10.0
#: [kg] Mass of a kinematic actor (gravity compensated): its position and velocity are set every
#: step, and the contacts hardly move it within one.
ACTOR_MASS = 100.0
#: [kg] Mass of a force-controlled fingertip (gravity compensated).
TIP_MASS = 0.01
#: [N] Largest force a fingertip's motors give.
MAX_TIP_FORCE = 1e3


@dataclass(frozen=True)
class Physics:
    """MuJoCo's settings: ``timestep`` [s], ``impratio`` (the friction cone's hardness), ``solref``
    (time constant [s], damping ratio) of every contact."""

    timestep: float = 1e-3
    impratio: float = 10.0
    solref: tuple[float, float] = (0.02, 1.0)


def _f(values) -> str:
    return " ".join(f"{float(v):.9g}" for v in np.ravel(values))


def foot_centres(shape, per_edge: int = FEET_PER_EDGE) -> np.ndarray:
    """Centres [m, object frame] of the spheres of radius :data:`FOOT_RADIUS` through which the
    object of ``shape`` touches the terrain: one inside each corner, :data:`FOOT_RADIUS` inside every face that
    meets there (least squares where more than three meet), and on each face a grid of up to
    ``per_edge`` x ``per_edge`` over the face's bounding rectangle shrunk by :data:`FOOT_RADIUS`
    (those at least :data:`FOOT_RADIUS` inside the face's edges; on a box's face the grid's corners
    are the corners' spheres)."""
    normals, offsets = shape.facet_normals, shape.facet_offsets
    r = FOOT_RADIUS
    tol = 1e-9 * max(shape.size, 1.0) + 1e-12
    centres = []
    for v in shape.vertices:
        n = normals[np.abs(normals @ v + offsets) <= tol]
        shift, *_ = np.linalg.lstsq(n, -r * np.ones(len(n)), rcond=None)  # n_i · (c - v) = -r
        centres.append(v + shift)
    for n, b in zip(normals, offsets):
        on = shape.vertices[np.abs(shape.vertices @ n + b) <= tol]
        u = on[1] - on[0]
        u /= np.linalg.norm(u)
        w = np.cross(n, u)
        uv = (on - on[0]) @ np.column_stack([u, w])
        (u0, w0), (u1, w1) = uv.min(axis=0), uv.max(axis=0)
        grid = np.array([[a, c] for a in np.linspace(u0 + r, u1 - r, per_edge)
                         for c in np.linspace(w0 + r, w1 - r, per_edge)])
        points = on[0] + grid @ np.vstack([u, w])
        # keep the points at least r inside the face's other planes (the neighbouring faces)
        others = np.abs(normals @ n) < 1 - 1e-9
        inside = np.all(normals[others] @ points.T + offsets[others, None] <= -r + tol, axis=0)
        centres.extend(points[inside] - r * n)
    return np.unique(np.round(np.array(centres), 12), axis=0)


def table_tiles(scene: Scene, bounds: np.ndarray) -> list[tuple[np.ndarray, float]]:
    """The convex pieces of ``scene``'s table over ``bounds`` ([[x0, x1], [y0, y1]] of the COM)
    widened by the object's size and :data:`TABLE_MARGIN`, as prisms :data:`TILE_DEPTH` deep under the table's top:
    (their vertices [m], the top's corners counter-clockwise then the bottom's, (2k, 3); μ)."""
    table = scene.environment.table
    grow = scene.object.shape.size + TABLE_MARGIN
    (x0, x1), (y0, y1) = bounds[0] + [-grow, grow], bounds[1] + [-grow, grow]
    square = np.array([[x0, y0], [x1, y0], [x1, y1], [x0, y1]], dtype=float)
    pieces = split_by_patches(square, table.patches, table.friction, 1e-9)
    out = []
    for piece, mu, _ in pieces:
        if len(piece) >= 3:
            top = np.column_stack([piece, np.full(len(piece), table.height)])
            out.append((np.vstack([top, top - [0.0, 0.0, TILE_DEPTH]]), mu))
    return out


def scene_xml(scene: Scene, bounds: np.ndarray, spheres: int, forces: int, physics: Physics = Physics()) -> str:
    """The MJCF text of ``scene`` (its table over the planning ``bounds``, [[x0, x1], [y0, y1]]
    [m]) with ``spheres`` kinematic actors and ``forces`` force-controlled fingertips (see the module's
    text), under the settings ``physics``. Bodies are named ``object``, ``actor{i}`` and ``tip{i}``,
    with joints ``actor{i}_x``, ``_y``, ``_z`` (the same for tips, whose motors have their joints'
    names)."""
    env, obj = scene.environment, scene.object
    g = np.asarray(env.gravity, dtype=float)
    assets, world = [], []
    solref = _f(physics.solref)
    # Collision bits: the terrain (2) meets the object's spheres, the actors (1) the object's shape.
    world_geom = f'contype="2" conaffinity="0" condim="3" solref="{solref}"'
    table = env.table
    if table is not None:
        if not table.patches:
            world.append(f'<geom name="table" type="plane" size="0 0 1" pos="0 0 {table.height:.9g}" '
                         f'friction="{table.friction:.9g} 0 0" {world_geom}/>')
        else:
            for k, (vertices, mu) in enumerate(table_tiles(scene, bounds)):
                assets.append(f'<mesh name="tile{k}" vertex="{_f(vertices)}"/>')
                world.append(f'<geom name="tile{k}" type="mesh" mesh="tile{k}" friction="{mu:.9g} 0 0" {world_geom}/>')
    for k, o in enumerate(env.obstacles):
        x, y, z, qx, qy, qz, qw = pose_vector(o.pose)
        pos, quat = (x, y, z), (qw, qx, qy, qz)  # MuJoCo's quaternions are (w, x, y, z)
        where = f'pos="{_f(pos)}" quat="{_f(quat)}" friction="{o.friction:.9g} 0 0" {world_geom}'
        if o.shape.kind == "box":
            half = o.shape.vertices.max(axis=0)
            world.append(f'<geom name="obstacle{k}" type="box" size="{_f(half)}" {where}/>')
        else:
            assets.append(f'<mesh name="obstacle{k}" vertex="{_f(o.shape.vertices)}"/>')
            world.append(f'<geom name="obstacle{k}" type="mesh" mesh="obstacle{k}" {where}/>')
    shape = obj.shape
    body_geom = f'contype="0" conaffinity="1" condim="3" friction="0 0 0" solref="{solref}"'
    foot_geom = f'contype="0" conaffinity="2" condim="3" friction="0 0 0" solref="{solref}"'
    if shape.kind == "box":
        main = f'<geom name="object" type="box" size="{_f(shape.vertices.max(axis=0))}" {body_geom}/>'
    else:
        assets.append(f'<mesh name="object" vertex="{_f(shape.vertices)}"/>')
        main = f'<geom name="object" type="mesh" mesh="object" {body_geom}/>'
    feet = "".join(f'<geom name="foot{k}" type="sphere" size="{FOOT_RADIUS}" pos="{_f(c)}" {foot_geom}/>'
                   for k, c in enumerate(foot_centres(shape)))
    I = obj.inertia
    inertial = (f'<inertial pos="0 0 0" mass="{obj.mass:.12g}" fullinertia="{I[0, 0]:.12g} {I[1, 1]:.12g} '
                f'{I[2, 2]:.12g} {I[0, 1]:.12g} {I[0, 2]:.12g} {I[1, 2]:.12g}"/>')
    actor_geom = f'contype="1" conaffinity="0" condim="3" solref="{solref}"'
    actors, motors = [], []
    for name, count, mass in (("actor", spheres, ACTOR_MASS), ("tip", forces, TIP_MASS)):
        for i in range(count):
            joints = "".join(f'<joint name="{name}{i}_{a}" type="slide" axis="{axis}"/>'
                             for a, axis in (("x", "1 0 0"), ("y", "0 1 0"), ("z", "0 0 1")))
            actors.append(f'<body name="{name}{i}" gravcomp="1">{joints}'
                          f'<inertial pos="0 0 0" mass="{mass:.9g}" diaginertia="{mass * 1e-4:.9g} {mass * 1e-4:.9g} '
                          f'{mass * 1e-4:.9g}"/>'
                          f'<geom name="{name}{i}" type="sphere" size="0.005" friction="0.5 0 0" {actor_geom}/></body>')
    for i in range(forces):
        motors += [f'<motor name="tip{i}_{a}" joint="tip{i}_{a}" ctrllimited="true" '
                   f'ctrlrange="{-MAX_TIP_FORCE} {MAX_TIP_FORCE}"/>' for a in "xyz"]
    return (f'<mujoco model="graspless">'
            f'<option timestep="{physics.timestep:.9g}" gravity="{_f(g)}" cone="elliptic" '
            f'impratio="{physics.impratio:.9g}"/>'
            f'<asset>{"".join(assets)}</asset>'
            f'<worldbody>{"".join(world)}'
            f'<body name="object" pos="0 0 {PARK_HEIGHT + 5.0:.9g}"><freejoint name="object"/>'
            f'{inertial}{main}{feet}</body>'
            f'{"".join(actors)}</worldbody>'
            f'<actuator>{"".join(motors)}</actuator></mujoco>')


def mujoco_module():
    """The ``mujoco`` module, or a :class:`~stability.GrasplessError` saying how to install it."""
    from stability import GrasplessError

    try:
        import mujoco
    except ImportError:
        raise GrasplessError("Expected MuJoCo for simulation: pip install 'graspless[sim]' (or mujoco>=3.2)",
                             "simulate") from None
    return mujoco

