"""Seeded random stability problems, for tests and benchmarks.

A box resting on (or sliding over) the table, through its bottom face or bottom points, touched on
its side faces by position- and force-controlled fingers. Every normal is along an axis of the box,
so a 90° rotation maps the friction cones onto each other when the edge count is a multiple of 4.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import numpy as np

from .contacts import ContactKind, PointContact, Representation, SurfaceContact
from .friction import cone_edges
from .problem import Problem, mass_matrix

GRAVITY = 9.81  # [m/s²]


def tilted(problem: Problem, rng: np.random.Generator, angle: float = 0.01) -> Problem:
    """``problem`` with its known wrench's force turned by ``angle`` [rad] about an axis normal to
    it drawn from ``rng`` (same magnitude; the moment unchanged): a step of a random walk of
    gravity, as a plan's consecutive states see it."""
    q = problem.known_wrench.copy()
    axis = np.cross(q[:3], rng.normal(size=3))
    axis /= np.linalg.norm(axis)
    k = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    q[:3] = (np.eye(3) + math.sin(angle) * k + (1 - math.cos(angle)) * k @ k) @ q[:3]
    return dataclasses.replace(problem, known_wrench=q)


def box_inertia(mass: float, half_extents: np.ndarray) -> np.ndarray:
    """Inertia [kg·m²] about the COM of a solid box, in the box's axes: ``mass`` [kg] and
    ``half_extents`` [m], the three half side lengths along x, y and z."""
    a, b, c = 2.0 * np.asarray(half_extents)
    return mass / 12.0 * np.diag([b * b + c * c, a * a + c * c, a * a + b * b])


def random_problem(
    seed: int,
    *,
    fingers: int | None = None,
    edges: int | None = None,
    directions: Any = "paper76",
    surface: bool | None = None,
    force_fingers: bool = True,
    pusher_face: bool = False,
    motion: str | None = None,
) -> Problem:
    """A random but physically plausible problem, the same for the same ``seed`` (the seed of
    ``numpy.random.default_rng``).

    ``fingers`` is the number of finger contacts on the side faces (default: 1 to 3) and
    ``edges`` the number of friction-cone edges of every contact (default: one of 4, 8, 12);
    ``directions`` is the direction specification of the problem (default ``"paper76"``).
    ``surface`` makes the bottom a surface contact (True) or 3-4 point contacts (False; default
    random). ``force_fingers`` (default True) is whether some fingers may be force-controlled.
    ``pusher_face`` (default False) puts every finger on the −x face, pushing along +x: never a
    force closure (z stays finite), and the pieces grow as 4 · C(fingers, 3) rather than
    combinatorially in all faces. ``motion`` is ``"rest"``, ``"translate"`` or ``"rotate"``
    (default random).
    """
    rng = np.random.default_rng(seed)
    half = rng.uniform(0.5, 1.5, 3)
    mass = float(rng.uniform(0.5, 3.0))
    s = int(edges if edges is not None else rng.choice([4, 8, 12]))
    mu_table = float(rng.uniform(0.1, 0.8))
    known = np.array([0.0, 0.0, -mass * GRAVITY, 0.0, 0.0, 0.0])
    known[:3] += rng.normal(0.0, 0.1 * mass * GRAVITY, 3) * np.array([1.0, 1.0, 0.2])

    motion = rng.choice(["rest", "translate", "rotate"]) if motion is None else motion
    twist = np.zeros(6)
    if motion == "translate":
        twist[:2] = rng.normal(0.0, 1.0, 2)
    elif motion == "rotate":
        twist[5] = rng.choice([-1.0, 1.0]) * rng.uniform(0.2, 2.0)
        cor = rng.uniform(-2.0, 2.0, 2) * half[:2]  # inside or outside the footprint
        twist[:3] = -np.cross(twist[3:], np.array([cor[0], cor[1], 0.0]))

    bottom = -half[2]
    surfaces: list[SurfaceContact] = []
    contacts: list[PointContact] = []
    use_surface = bool(rng.random() < 0.6) if surface is None else surface
    if use_surface:
        corners = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=float) * half[:2]
        polygon = np.column_stack([corners, np.full(4, bottom)])
        surfaces.append(
            SurfaceContact(
                ContactKind.ENVIRONMENT,
                polygon,
                [0.0, 0.0, 1.0],
                mu_table,
                s,
                representation=Representation.ROTATION if rng.random() < 0.7 else Representation.VERTICES,
                half_lines=int(rng.choice([0, 2, 4])),
            )
        )
    else:
        for _ in range(int(rng.integers(3, 5))):
            xy = rng.uniform(-1.0, 1.0, 2) * half[:2]
            contacts.append(PointContact(ContactKind.ENVIRONMENT, [xy[0], xy[1], bottom], [0.0, 0.0, 1.0], mu_table, s))

    n_fingers = int(fingers if fingers is not None else rng.integers(1, 4))
    for i in range(n_fingers):
        axis = 0 if pusher_face else int(rng.integers(0, 2))
        sign = -1.0 if pusher_face else float(rng.choice([-1.0, 1.0]))
        if i == 0 and motion == "translate" and not pusher_face:  # the first finger pushes from behind the motion
            axis = int(np.argmax(np.abs(twist[:2])))
            sign = -float(np.sign(twist[axis]))
        p = rng.uniform(-0.9, 0.9, 3) * half
        p[axis] = sign * half[axis]
        normal = np.zeros(3)
        normal[axis] = -sign
        mu = float(rng.uniform(0.1, 0.8))
        if force_fingers and rng.random() < 0.3:
            jac = rng.normal(0.0, 1.0, (3, 3)) + 2.0 * np.eye(3)
            weights = rng.uniform(0.0, 1.0, s)
            force = cone_edges(normal, mu, s) @ (weights / weights.sum()) * rng.uniform(0.05, 0.3) * mass * GRAVITY
            contacts.append(PointContact(ContactKind.FORCE_FINGER, p, normal, mu, s, jacobian=jac, torque=jac.T @ force))
        else:
            sliding = None
            if rng.random() < 0.3:
                sliding = rng.normal(0.0, 1.0, 3)
                sliding[axis] = 0.0
            contacts.append(PointContact(ContactKind.POSITION_FINGER, p, normal, mu, s, sliding_velocity=sliding))

    return Problem(
        mass_matrix(mass, box_inertia(mass, half)),
        known,
        contacts=contacts,
        surfaces=surfaces,
        twist=twist,
        directions=directions,
    )
