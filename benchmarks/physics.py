"""The simulator check: disturbance thresholds in MuJoCo beside the measure's predictions.

Each :class:`Case` is one physical situation (the paper's 2 x 2 x 1 m, 1 kg cuboid at rest, on a
ramp, pushed, across a friction patch) and one physical disturbance direction ``d`` [N, N·m] in
the object frame (a force at the COM, a moment about it). The measure predicts the threshold
``s`` [N or N·m] along ``d`` (:func:`stability.threshold_along`) under each rule of
:class:`stability.Pieces`; MuJoCo gives an interval (the largest scale that stays, the smallest
that moves) by bisection.

The settings (``../shared/notes/physics-check.md``): condim 3, elliptic cones, impratio 100,
solref (0.02, 1), 1 ms steps; the object touches the ground through small spheres at its
support's vertices (friction 0 on the object's geoms, so each contact takes the ground's μ).
A ramp is gravity tilted by α (the same statics as a tilted plane). A sliding case keeps the
object and the pushers still and moves the ground: a heavy "belt" whose position is reset every
step and whose velocity is held at ``BELT_SPEED``. The protocol: settle, ramp the wrench up over
0.2 s, hold 2 s; a static case "moves" when the pose changed by more than 1e-3 L (``‖Δp‖ + L ‖Δθ‖``,
L the largest half side), a sliding case when it drifts (in the plane of the ground, and in
rotation) faster than 1e-3 of the belt's speed over the hold's last second (a box sliding under
a lateral force in excess ΔF drifts at about ΔF / (μ N) of the belt's speed: a resolution of
about 1 %).

The models' friction cones are circles; the measure's have ``EDGES`` edges, inscribed, so a
friction force is predicted low by up to ``1 - cos(π / EDGES)`` (3.4 % with 12), and a threshold
whose friction is nearly at its limit before the disturbance by up to about twice that.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

import stability
from stability import PointContact, Problem

G = 9.8  # [m/s²]
MASS = 1.0  # [kg]
HALF = np.array([1.0, 1.0, 0.5])  # [m] the paper's cuboid
INERTIA = np.diag([5 / 12, 5 / 12, 2 / 3])  # [kg m²] about the COM
EDGES = 12  # the measure's friction-cone edges
#: Largest shortfall of an inscribed polygonal cone against the circular one (the linearization).
LINEARIZATION = 1.0 - math.cos(math.pi / EDGES)
SPHERE = 0.005  # [m] radius of the contact spheres (object's feet and pushers)
TIMESTEP = 1e-3  # [s]
BELT_SPEED = 0.01  # [m/s]
SETTLE_S, RAMP_S, HOLD_S, JUDGE_S = 1.0, 0.2, 2.0, 1.0
STATIC_MOVE = 1e-3  # of L: a static case moved
SLIDING_MOVE = 1e-3  # of the belt's speed: a sliding case drifts
CORNERS = np.array([[x * HALF[0], y * HALF[1], -HALF[2]] for x in (-1, 1) for y in (-1, 1)])
RULES = ("union", "rigid", "admissible")


@dataclass(frozen=True)
class Pusher:
    """A world-fixed pusher point touching the object at ``p_in_object`` [m] with inward normal ``normal``."""

    p_in_object: tuple[float, float, float]
    normal: tuple[float, float, float]
    friction: float


@dataclass(frozen=True)
class Case:
    """One situation and one disturbance direction.

    ``gravity`` [m/s²] in the object (= world) frame; ``friction`` per corner of the bottom face
    (``CORNERS`` order); ``twist`` the object's velocity over the ground [m/s, rad/s] (nonzero:
    a sliding case, simulated on the belt); ``direction`` the disturbance d (6,) [N, N·m].
    """

    name: str
    group: str
    gravity: tuple[float, float, float]
    friction: tuple[float, float, float, float]
    direction: tuple[float, ...]
    unit: str
    twist: tuple[float, ...] = (0.0,) * 6
    pushers: tuple[Pusher, ...] = ()
    floor: tuple[tuple[float, float, float], ...] = ()  # (x_from, x_to, μ) strips; () one plane of the corners' μ
    note: str = ""
    _problem: dict = field(default_factory=dict, compare=False, repr=False)

    @property
    def sliding(self) -> bool:
        return any(self.twist)

    def problem(self, edges: int = EDGES) -> Problem:
        """The measure's model: four point contacts at the corners, the pushers as position fingers,
        friction cones of ``edges`` edges."""
        if edges not in self._problem:
            contacts = [PointContact("environment", c, [0, 0, 1], mu, edges) for c, mu in zip(CORNERS, self.friction)]
            contacts += [PointContact("position_finger", p.p_in_object, p.normal, p.friction, edges)
                         for p in self.pushers]
            known = np.concatenate([MASS * np.asarray(self.gravity), np.zeros(3)])
            self._problem[edges] = Problem.from_inertia(MASS, INERTIA, known, contacts=contacts, twist=self.twist)
        return self._problem[edges]

    def predicted(self, rule: str, edges: int = EDGES) -> float:
        """The threshold [N or N·m] along the direction under ``rule`` (a :class:`stability.Pieces`
        name), with cones of ``edges`` edges."""
        return stability.threshold_along(self.problem(edges), list(self.direction), pieces=rule)


def cases() -> list[Case]:
    """The suite: the stationary cuboid in six directions, ramps of 5° and 10° at μ 0.2 and 0.4 in
    five, the two-point push's lateral force and yaw moment while sliding, the one-point push, and
    a box with two feet on an icy patch in three (33 cases)."""
    flat = (0.0, 0.0, -G)
    out = []
    mu = 0.2
    c15, s15 = math.cos(math.radians(15)), math.sin(math.radians(15))
    for name, d, unit in (("force +x (along a cone edge)", (1, 0, 0, 0, 0, 0), "N"),
                          ("force at 15° (between two edges)", (c15, s15, 0, 0, 0, 0), "N"),
                          ("pull up at 45°", (math.sqrt(0.5), 0, math.sqrt(0.5), 0, 0, 0), "N"),
                          ("lift +z", (0, 0, 1, 0, 0, 0), "N"),
                          ("roll moment +x", (0, 0, 0, 1, 0, 0), "N·m"),
                          ("yaw moment +z", (0, 0, 0, 0, 0, 1), "N·m")):
        out.append(Case(f"stationary, {name}", "stationary", flat, (mu,) * 4, d, unit))
    for degrees in (5, 10):
        a = math.radians(degrees)
        gravity = (-G * math.sin(a), 0.0, -G * math.cos(a))  # downhill is -x
        for mu in (0.2, 0.4):
            for name, d, unit in (("uphill", (1, 0, 0, 0, 0, 0), "N"), ("downhill", (-1, 0, 0, 0, 0, 0), "N"),
                                  ("lateral", (0, 1, 0, 0, 0, 0), "N"),
                                  ("pitch over the uphill edge", (0, 0, 0, 0, 1, 0), "N·m"),
                                  ("pitch over the downhill edge", (0, 0, 0, 0, -1, 0), "N·m")):
                out.append(Case(f"ramp {degrees}°, μ {mu}, {name}", "ramp", gravity, (mu,) * 4, d, unit))
    two = (Pusher((1.0, 0.5, 0.0), (-1.0, 0.0, 0.0), 0.2), Pusher((1.0, -0.5, 0.0), (-1.0, 0.0, 0.0), 0.2))
    push = (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # pushed towards -x
    out.append(Case("two-point push, lateral force", "push", flat, (0.2,) * 4, (0, 1, 0, 0, 0, 0), "N", push, two))
    out.append(Case("two-point push, yaw moment", "push", flat, (0.2,) * 4, (0, 0, 0, 0, 0, 1), "N·m", push, two))
    one = (Pusher((1.0, 0.0, 0.0), (-1.0, 0.0, 0.0), 0.2),)
    out.append(Case("one-point push, lateral force", "push", flat, (0.2,) * 4, (0, 1, 0, 0, 0, 0), "N", push, one,
                    note="z = 0: any lateral force turns the box away"))
    ice = tuple(0.05 if c[0] > 0 else 0.4 for c in CORNERS)  # the +x feet on ice (μ 0.05), the others on μ 0.4
    strips = ((-50.0, 0.0, 0.4), (0.0, 50.0, 0.05))
    for name, d, unit in (("force +x", (1, 0, 0, 0, 0, 0), "N"), ("force +y", (0, 1, 0, 0, 0, 0), "N"),
                          ("yaw moment +z", (0, 0, 0, 0, 0, 1), "N·m")):
        out.append(Case(f"two feet on ice, {name}", "patch", flat, ice, d, unit, floor=strips))
    return out


def pushed_on_ice() -> Case:
    """The two-point push with the two feet near the pushers on ice (μ 0.05, the others 0.4): no
    threshold here (in MuJoCo the box creeps sideways in proportion to any lateral force), but
    whether the undisturbed push holds at all."""
    two = (Pusher((1.0, 0.5, 0.0), (-1.0, 0.0, 0.0), 0.2), Pusher((1.0, -0.5, 0.0), (-1.0, 0.0, 0.0), 0.2))
    ice = tuple(0.05 if c[0] > 0 else 0.4 for c in CORNERS)
    return Case("two-point push, two feet on ice", "patch", (0.0, 0.0, -G), ice, (0, 1, 0, 0, 0, 0), "N",
                (-1.0, 0.0, 0.0, 0.0, 0.0, 0.0), two, floor=((-50.0, 0.0, 0.4), (0.0, 50.0, 0.05)))


def mjcf(case: Case) -> str:
    """The MuJoCo model of ``case`` (MJCF): the object's COM at (0, 0, HALF_z) above the ground's top."""
    import mujoco  # noqa: F401  (fail here when the simulator is missing)

    r = SPHERE
    feet = "".join(f'<geom type="sphere" size="{r}" pos="{c[0]} {c[1]} {c[2] + r}" friction="0 0 0" '
                   f'contype="1" conaffinity="1"/>' for c in CORNERS)
    pushers = ""
    for p in case.pushers:
        centre = np.asarray(p.p_in_object) - r * np.asarray(p.normal) + np.array([0.0, 0.0, HALF[2]])
        pushers += (f'<geom type="sphere" size="{r}" pos="{centre[0]} {centre[1]} {centre[2]}" '
                    f'friction="{p.friction} 0 0" contype="2" conaffinity="2"/>')
    mu = case.friction[0]
    strips = case.floor or ((-50.0, 50.0, mu),)
    ground = "".join(f'<geom type="box" size="{(b - a) / 2} 50 0.05" pos="{(a + b) / 2} 0 -0.05" friction="{m} 0 0" '
                     f'contype="1" conaffinity="1"/>' for a, b, m in strips)
    if case.sliding:
        ground = (f'<body name="belt"><joint name="belt" type="slide" axis="1 0 0"/>'
                  f'<inertial pos="0 0 0" mass="1000" diaginertia="1e5 1e5 1e5"/>{ground}</body>')
    g = case.gravity
    i = np.diag(INERTIA)
    return f"""<mujoco>
  <option timestep="{TIMESTEP}" cone="elliptic" impratio="100" gravity="{g[0]} {g[1]} {g[2]}"/>
  <default><geom condim="3" solref="0.02 1"/></default>
  <worldbody>
    {ground}{pushers}
    <body name="object" pos="0 0 {HALF[2]}">
      <freejoint/>
      <inertial pos="0 0 0" mass="{MASS}" diaginertia="{i[0]} {i[1]} {i[2]}"/>
      {feet}
      <geom type="box" size="{HALF[0]} {HALF[1]} {HALF[2]}" friction="0 0 0" contype="2" conaffinity="2"/>
    </body>
  </worldbody>
</mujoco>"""


class Simulation:
    """One case's MuJoCo model, run at any scale of its disturbance (:meth:`moves`)."""

    def __init__(self, case: Case):
        import mujoco

        if case.sliding and (abs(case.twist[0]) != 1.0 or any(case.twist[1:])):
            raise ValueError("the belt runs along x only: a sliding case needs the twist (±1, 0, 0, 0, 0, 0)")
        self.case = case
        self.model = mujoco.MjModel.from_xml_string(mjcf(case))
        self.body = self.model.body("object").id
        joint = self.model.body_jntadr[self.body]
        self.qpos = self.model.jnt_qposadr[joint]
        if case.sliding:
            belt = self.model.joint("belt").id
            self.belt_q, self.belt_v = self.model.jnt_qposadr[belt], self.model.jnt_dofadr[belt]
            self.belt_speed = -case.twist[0] * BELT_SPEED  # the ground moves against the object's motion

    def drift(self, scale: float) -> float:
        """How much the object moved under ``scale`` d: ``‖Δp‖ + L ‖Δθ‖`` over the hold [m] (static
        cases), or its rate over the last second relative to the belt's speed (sliding cases)."""
        import mujoco

        m, d = self.model, mujoco.MjData(self.model)
        mujoco.mj_forward(m, d)
        wrench = scale * np.asarray(self.case.direction, float)
        steps = {k: int(round(v / TIMESTEP)) for k, v in (("settle", SETTLE_S), ("ramp", RAMP_S), ("hold", HOLD_S),
                                                         ("judge", JUDGE_S))}

        def run(n: int, w=None, ramp: bool = False) -> None:
            if not self.case.sliding and not ramp:
                d.xfrc_applied[self.body] = 0.0 if w is None else w
                mujoco.mj_step(m, d, nstep=n) if n else None
                return
            for k in range(n):
                if self.case.sliding:
                    d.qpos[self.belt_q], d.qvel[self.belt_v] = 0.0, self.belt_speed
                d.xfrc_applied[self.body] = 0.0 if w is None else (w * (k + 1) / n if ramp else w)
                mujoco.mj_step(m, d)

        def pose() -> tuple[np.ndarray, np.ndarray]:
            return d.qpos[self.qpos:self.qpos + 3].copy(), d.qpos[self.qpos + 3:self.qpos + 7].copy()

        def moved(start) -> float:
            p, q = pose()
            dq = np.zeros(3)
            mujoco.mju_subQuat(dq, q, start[1])
            dp = p - start[0]
            if self.case.sliding:  # on the belt the contacts creep down slowly: judge the drift in the plane
                dp = dp[:2]
            return float(np.linalg.norm(dp) + HALF.max() * np.linalg.norm(dq))

        run(steps["settle"])
        start = pose()
        run(steps["ramp"], wrench, ramp=True)
        if not self.case.sliding:
            run(steps["hold"], wrench)
            return moved(start)
        run(steps["hold"] - steps["judge"], wrench)
        start = pose()
        run(steps["judge"], wrench)
        return moved(start) / JUDGE_S / BELT_SPEED

    def moves(self, scale: float) -> bool:
        """Whether the object leaves its motion under ``scale`` times the disturbance."""
        limit = SLIDING_MOVE if self.case.sliding else STATIC_MOVE * HALF.max()
        return self.drift(scale) > limit


def simulated_interval(case: Case, guess: float, iterations: int = 14) -> tuple[float, float]:
    """``(stays, moves)``: the largest scale found to stay and the smallest found to move, by
    bisection from ``[0, guess]`` (the upper end doubled until it moves)."""
    sim = Simulation(case)
    lo, hi = 0.0, max(guess, 1e-3)
    for _ in range(20):
        if sim.moves(hi):
            break
        lo, hi = hi, 2.0 * hi
    else:
        return lo, math.inf
    if sim.moves(0.0):
        return 0.0, 0.0
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        if sim.moves(mid):
            hi = mid
        else:
            lo = mid
    return lo, hi
