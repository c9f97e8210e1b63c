"""Why turning pushes fail in MuJoCo: single constant-twist arcs, the model's verdict and two simulators'.

    .venv/bin/python benchmarks/bench_push_arcs.py [--quick] [--out DIR]

The box of push_around_wall (20 x 20 x 10 cm, 1 kg, table μ 0.4, two-point pusher μ 0.5 at the
COM's height) is pushed along one 90° arc (or 0.5 m straight) per turning radius and pusher
spacing, open loop, at the simulation's default pace (planner.simulation). For each arc:

- **planner z**: the measure's z of that push (the table's bottom face in rotation about the
  arc's COR, any load distribution over it), what the planner accepts an arc by;
- **elastic μ**: the least pusher friction under which the arc is in quasi-static equilibrium when
  the table's pressure is linear over the bottom face (a rigid box on an elastic foundation, the
  pressure that MuJoCo's grid of soft contact spheres approximates): one HiGHS LP per bisection
  step, the pressure p(x, y) = a + b x + c y ≥ 0 at the corners, the friction -μ p v̂ integrated
  over a 61 x 61 grid, the pusher forces in their cones;
- **MuJoCo** and **PyBullet** (planner.simulation.bullet: rigid contacts, the box on compliant
  feet): the outcome (the failure kind of planner.simulation.trial), the largest position and yaw
  errors, and two measures of how far the simulated push is from quasi-static: the RMS vertical
  speed of the box, and the share of sampled steps in which no pusher touches it.

Writes push_arcs.json (push_arcs_quick.json with --quick: two arcs) to DIR (default
benchmarks/results/) and prints the table of docs/benchmarks.md ("Why the arcs fail").
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import time
from pathlib import Path

import numpy as np
from scipy.optimize import linprog

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from planner.cli.simulate import settings_for  # noqa: E402
from planner.geometry import dubins  # noqa: E402
from planner.models.push import PushModel  # noqa: E402
from planner.plugin.model import measure_margin  # noqa: E402
from planner.scenarios.modes import load_any_scenario  # noqa: E402
from planner.simulation.trial import Execution  # noqa: E402

SCENARIO = "push_around_wall"
#: Turning radii, times the object's size (None: a straight push).
RADII = (0.5, 0.75, 1.0, 2.0, 4.0, None)
#: [rad] The arcs' angle; [m] the straight push's length.
ARC_RAD, STRAIGHT_M = math.pi / 2, 0.5
#: Written poses per arc.
POSES = 60
#: Grid points per side of the bottom face in the elastic-foundation integral.
GRID = 61
#: [s] The simulated rattle is sampled this often, from the first push on.
SAMPLE_S = 0.005


def arc_poses(twist: np.ndarray, length_m: float, z_m: float) -> np.ndarray:
    """(POSES, 7) poses x y z qx qy qz qw of an object starting at the origin with yaw 0 and moving
    with the constant object-frame ``twist`` (unit speed, ω about z) for ``length_m`` [m], its COM at
    height ``z_m`` [m]."""
    v, w = twist[:2], twist[5]
    s = np.linspace(0.0, length_m, POSES)
    yaw = w * s
    if abs(w) < 1e-12:
        xy = np.outer(s, v)
    else:
        sin, one_minus_cos = np.sin(yaw), 1.0 - np.cos(yaw)
        xy = np.column_stack([sin * v[0] - one_minus_cos * v[1], one_minus_cos * v[0] + sin * v[1]]) / w
    return np.column_stack([xy, np.full(POSES, z_m), np.zeros(POSES), np.zeros(POSES), np.sin(yaw / 2),
                            np.cos(yaw / 2)])


def elastic_least_friction(scenario, placement, twist: np.ndarray) -> float:
    """The least pusher friction at which ``placement`` pushes ``scenario``'s box at ``twist`` in
    quasi-static equilibrium under a pressure linear over the bottom face (inf: none up to 5)."""
    obj = scenario.scene.object
    half = obj.shape.vertices.max(axis=0)  # a box: its half extents [m]
    mu_t, weight = scenario.environment.table.friction, obj.mass * 9.81
    axis = np.linspace(-1.0, 1.0, GRID)
    x, y = (g.ravel() for g in np.meshgrid(axis * half[0], axis * half[1]))
    ends = np.ones(GRID)
    ends[[0, -1]] = 0.5
    area = (np.outer(ends, ends).ravel() * (2 * half[0] / (GRID - 1)) * (2 * half[1] / (GRID - 1)))
    vx, vy = twist[0] - twist[5] * y, twist[1] + twist[5] * x
    speed = np.hypot(vx, vy)
    speed[speed < 1e-12] = np.inf
    force = np.column_stack([-mu_t * vx / speed, -mu_t * vy / speed, np.ones_like(x)])
    lever = np.column_stack([x, y, np.full_like(x, -half[2])])
    moment = np.cross(lever, force)
    table = [np.r_[(force * (area * f)[:, None]).sum(0), (moment * (area * f)[:, None]).sum(0)]
             for f in (np.ones_like(x), x, y)]  # the wrench of the pressures 1, x, y
    columns = list(table)
    for p in placement.points_in_object:  # per point: normal, then the two tangents
        n = np.asarray(placement.normal_in_object, dtype=float)
        t1 = np.cross(n, [0.0, 0.0, 1.0])
        t1 /= np.linalg.norm(t1)
        for f in (n, t1, np.cross(n, t1)):
            columns.append(np.r_[f, np.cross(p, f)])
    a_eq, b_eq = np.array(columns).T, np.array([0.0, 0.0, weight, 0.0, 0.0, 0.0])
    k = len(placement.points_in_object)
    corners = [(sx * half[0], sy * half[1]) for sx in (-1, 1) for sy in (-1, 1)]
    bounds = [(None, None)] * 3 + [(0.0, None), (None, None), (None, None)] * k

    def feasible(mu: float) -> bool:
        rows = [np.r_[-1.0, -cx, -cy, np.zeros(3 * k)] for cx, cy in corners]  # p >= 0 at the corners
        for i in range(k):
            for j in (1, 2):
                for sign in (1.0, -1.0):  # |t_j| <= μ n, a box inside the cone
                    r = np.zeros(3 + 3 * k)
                    r[3 + 3 * i], r[3 + 3 * i + j] = -mu / math.sqrt(2.0), sign
                    rows.append(r)
        res = linprog(np.zeros(3 + 3 * k), A_ub=np.array(rows), b_ub=np.zeros(len(rows)), A_eq=a_eq, b_eq=b_eq,
                      bounds=bounds, method="highs")
        return res.status == 0

    lo, hi = 0.0, 5.0
    if not feasible(hi):
        return math.inf
    for _ in range(30):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if feasible(mid) else (mid, hi)
    return hi


def simulate_arc(scenario, settings, placement, twist: np.ndarray, length_m: float) -> dict:
    """The arc executed in the simulator of ``settings``: its outcome, errors and rattle."""
    segment = {"mode": "push", "poses": arc_poses(twist, length_m, scenario.rest_height).tolist(),
               "pusher": {"placement": placement.name, "points_in_object": placement.points_in_object.tolist(),
                          "normal_in_object": list(placement.normal_in_object)}}
    ex = Execution({"segments": [segment]}, scenario, settings.physics, settings.pace, settings.tolerances)
    first = int(ex.stages[0].times[0] / ex.dt)
    sample = max(1, round(SAMPLE_S / ex.dt))
    vertical, loaded = [], []
    force = np.zeros(6)
    if ex.engine == "mujoco":  # the model's indices, looked up once
        m = ex.model
        vz = int(m.jnt_dofadr[m.body_jntadr[m.body("object").id]]) + 2
        pushers = {m.geom(f"actor{i}").id for i in range(len(placement.points_in_object))}

    def observe(k: int, world) -> None:
        if k < first or k % sample:
            return
        if ex.engine == "mujoco":
            m, d = world.model, world.data
            vertical.append(float(d.qvel[vz]))
            load = 0.0
            for i in range(d.ncon):
                if d.contact[i].geom1 in pushers or d.contact[i].geom2 in pushers:
                    ex.mujoco.mj_contactForce(m, d, i, force)
                    load += force[0]
        else:
            c = world.client
            vertical.append(float(c.getBaseVelocity(world.body)[0][2]))
            load = sum(p[9] for a in world.actor_bodies for p in c.getContactPoints(bodyA=a, bodyB=world.body))
        loaded.append(load > 0.0)

    t0 = time.perf_counter()
    r = ex.run(keep_going=True, observer=observe)
    errors = r.errors
    return {"outcome": "success" if r.success else r.failure, "failed_at_pose": r.failed_at,
            "largest_position_error_m": round(float(np.nanmax(errors[:, 0])), 4),
            "largest_yaw_error_rad": round(float(np.nanmax(errors[:, 1])), 4),
            "rms_vertical_speed_m_s": round(float(np.sqrt(np.mean(np.square(vertical)))), 4),
            "push_speed_m_s": settings.pace.speed,
            "no_pusher_load_share": round(1.0 - float(np.mean(loaded)), 3),
            "wall_s": round(time.perf_counter() - t0, 2)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true")
    parser.add_argument("--out", default=str(ROOT / "benchmarks" / "results"))
    args = parser.parse_args()
    path = ROOT / "examples" / "scenarios" / f"{SCENARIO}.toml"
    scenario = load_any_scenario(str(path), name=str(path.relative_to(ROOT)))
    engines = {engine: settings_for(scenario, engine=engine) for engine in ("mujoco", "bullet")}
    model = PushModel(scenario)
    size = scenario.object.shape.size
    placements = [p for p in scenario.placements if p.name.startswith("+x")]
    radii = (RADII[1], None) if args.quick else RADII
    rows = []
    for placement in placements[-1:] if args.quick else placements:
        for factor in radii:
            kind, radius = ("S", 1.0) if factor is None else ("R", factor * size)
            twist = model.twist(placement, kind, radius)
            length = STRAIGHT_M if factor is None else ARC_RAD * radius
            row = {"pusher": placement.name, "spacing_m": round(float(np.ptp(placement.points_in_object[:, 1])), 4),
                   "radius_m": None if factor is None else radius, "turn": dubins.TURN[kind],
                   "planner_z": round(measure_margin(model.problem(placement, twist), scenario.measure), 4),
                   "elastic_least_pusher_friction": round(elastic_least_friction(scenario, placement, twist), 4),
                   "pusher_friction": scenario.pusher_friction}
            for engine, settings in engines.items():
                row[engine] = simulate_arc(scenario, settings, placement, twist, length)
            rows.append(row)
            print(f"{row['pusher']:>16} R {'straight' if factor is None else f'{radius:.2f} m':>8}: "
                  f"z {row['planner_z']:.3f}, elastic μ {row['elastic_least_pusher_friction']:.3f} "
                  f"(has {row['pusher_friction']})", flush=True)
            for engine in engines:
                e = row[engine]
                print(f"{'':>20}{engine:>7} {e['outcome']:<18} pos {e['largest_position_error_m']:.4f} "
                      f"yaw {e['largest_yaw_error_rad']:.4f} vz rms {e['rms_vertical_speed_m_s']:.4f} "
                      f"unloaded {e['no_pusher_load_share']:.2f}  {e['wall_s']:.2f} s", flush=True)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    name = "push_arcs_quick.json" if args.quick else "push_arcs.json"
    (out / name).write_text(json.dumps({"scenario": SCENARIO, "rows": rows}, indent=1) + "\n")
    print(f"wrote {out / name}")


if __name__ == "__main__":
    main()
