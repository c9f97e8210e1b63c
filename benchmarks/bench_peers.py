"""Static equilibrium against a peer, hpp-centroidal-dynamics 9.0.2 (answers and speed, same process).

Run from the repo root::

    .venv/bin/pip install -e '.[peers]'                      # optional benchmark dependency (hpp 9.0.2)
    .venv/bin/python benchmarks/bench_peers.py              # full run (under a minute here)
    .venv/bin/python benchmarks/bench_peers.py --quick      # smoke run (about 5 s)

Without the peer it prints ``bench_peers: skipped: <reason>`` and exits 0. The peer's wheel (cmeel)
has no RPATH, so the script re-executes itself once with ``LD_LIBRARY_PATH`` and ``PYTHONPATH`` set
to the running interpreter's ``site-packages/cmeel.prefix`` (marker: ``BENCH_PEERS_REEXEC``).

The question both answer: can a rigid body of mass m stand on point contacts with Coulomb friction
μ (linearized cones) under gravity? hpp answers it with ``EQUILIBRIUM_ALGORITHM_DLP``; in 9.0.2 its
``checkRobustEquilibrium`` is implemented for PP only (with DLP it returns ``LP_STATUS_ERROR`` and a
meaningless flag), so the DLP answer is ``computeEquilibriumRobustness(com, acc)``: optimal with
robustness >= 0, or unbounded (force closure). graspless answers with ``stability.equilibrium``
(``evaluate(problem).feasible`` without the ray LPs) on a problem of ``pieces="rigid"`` (one piece
of every contact: hpp's question); the default ``"union"`` rule (the piece-wise model) is reported
as information.

Friction cones: graspless's edges start at angle 0 from t1 = x̂ projected on the tangent plane
(ŷ when |n·x̂| > 0.9), hpp's at π/4 in the frame t1 = n × ŷ, t2 = n × t1 (checked here: for n = ẑ
hpp's 4 edges lie at ±45°, ±135°, graspless's at 0°, 90°, 180°, 270°). The graspless API takes no
explicit edges, so "rigid, matched cones" gives it hpp's exact cone: one frictionless contact per hpp
generator (normal = the generator) at the same point; "rigid, own cones" is the same contacts with
graspless's cones (same μ and edge count), whose disagreements are explained by the rotated cones
(the matched answer agrees with hpp) or by the boundary (|robustness| / (m g) below ``BAND``).

Timings (medians, microseconds per answer): hpp DLP ``setNewContacts`` + robustness query, and the
query alone (gravity tilted through the query's acceleration); graspless cold (a fresh
``FastEngine``, problem built before the clock) and warm (same engine, same contacts, gravity on a
random walk of 0.01 rad steps, ``stability.generators.tilted``), with ``engine.evaluate(p).feasible``
cold and warm as the baseline; ``Problem.from_inertia`` construction as information. Writes
``benchmarks/results/peers.json``.
"""

from __future__ import annotations

import os
import sys
import sysconfig
from pathlib import Path

_MARK = "BENCH_PEERS_REEXEC"


def _cmeel_paths() -> tuple[Path, Path] | None:
    """(lib, python site-packages) of the running interpreter's cmeel prefix, or None."""
    prefix = Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
    if not prefix.is_dir():
        return None
    py = prefix / "lib" / f"python{sys.version_info.major}.{sys.version_info.minor}" / "site-packages"
    return prefix / "lib", py


def _reexec_with_cmeel() -> None:
    """Re-execute this script once with the cmeel prefix on LD_LIBRARY_PATH and PYTHONPATH (the
    dynamic loader reads LD_LIBRARY_PATH only when a process starts)."""
    paths = _cmeel_paths()
    if paths is None or os.environ.get(_MARK):
        return
    env = dict(os.environ)
    changed = False
    for var, path in (("LD_LIBRARY_PATH", paths[0]), ("PYTHONPATH", paths[1])):
        parts = [p for p in env.get(var, "").split(os.pathsep) if p]
        if str(path) not in parts:
            env[var] = os.pathsep.join([str(path), *parts])
            changed = True
    if not changed:
        return
    env[_MARK] = "1"
    argv = [sys.executable, *getattr(sys, "orig_argv", [sys.executable, *sys.argv])[1:]]
    os.execve(sys.executable, argv, env)


if __name__ == "__main__":
    _reexec_with_cmeel()

import argparse
import dataclasses
import json
import math
import platform
import statistics
import time
from importlib import metadata

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

from bench_stability import cpu_name

import stability
from stability.backends.fast import FastEngine
from stability.friction import cone_edges
from stability.generators import tilted
from stability.pieces import TooManyPieces

G = 9.81  # hpp's gravity is (0, 0, -9.81) in its frame
BAND = 1e-6  # |robustness| / (m g) below this: on the boundary, either answer is right
UNION_CAP = stability.MAX_PIECES  # candidate pieces of the union rule (the default cap, 20,000)
UNION_TIME_CAP_S = 3.0  # budget of one timing cell of the union rule
SIZES = (4, 8, 16, 32)

hcd = None  # hpp_centroidal_dynamics, imported in main()


# --------------------------------------------------------------------------------------------
# Cones and cases


def hpp_generators(normal: np.ndarray, mu: float, count: int) -> np.ndarray:
    """hpp's unit cone generators (count x 3): θ_j = π/4 + 2πj/count,
    g_j = normalize(μ sin θ_j t1 + μ cos θ_j t2 + n), t1 = n × ŷ (n × x̂ if that is ~0), t2 = n × t1."""
    t1 = np.cross(normal, [0.0, 1.0, 0.0])
    if np.linalg.norm(t1) < 1e-5:
        t1 = np.cross(normal, [1.0, 0.0, 0.0])
    t2 = np.cross(normal, t1)
    t1, t2 = t1 / np.linalg.norm(t1), t2 / np.linalg.norm(t2)
    theta = math.pi / 4 + 2 * math.pi * np.arange(count) / count
    g = normal[None, :] + mu * (np.sin(theta)[:, None] * t1 + np.cos(theta)[:, None] * t2)
    return g / np.linalg.norm(g, axis=1, keepdims=True)


def edge_angles_deg(edges: np.ndarray) -> list[float]:
    """Azimuths [deg] of cone edges (rows) about ẑ, sorted in [0, 360)."""
    return sorted(round(math.degrees(math.atan2(e[1], e[0])) % 360.0, 6) for e in edges)


@dataclasses.dataclass
class Case:
    """One query: contacts (world frame, as hpp takes them), the COM, μ, edges per cone, mass."""

    family: str
    points: np.ndarray  # (k, 3)
    normals: np.ndarray  # (k, 3), unit
    mu: float
    edges: int
    com: np.ndarray  # (3,)
    mass: float
    layout: int  # queries of one layout share hpp's setNewContacts


def graspless_problem(case: Case, rule: str = "rigid", matched: bool = False,
                      gravity: np.ndarray | None = None) -> stability.Problem:
    """The case as a graspless problem (positions relative to the COM); ``matched``: hpp's cone
    generators as frictionless contacts instead of graspless's own cones."""
    rel = case.points - case.com
    if matched:
        contacts = [stability.PointContact("environment", p, g, 0.0, 3)
                    for p, n in zip(rel, case.normals) for g in hpp_generators(n, case.mu, case.edges)]
    else:
        contacts = [stability.PointContact("environment", p, n, case.mu, case.edges) for p, n in zip(rel, case.normals)]
    force = np.array([0.0, 0.0, -case.mass * G]) if gravity is None else case.mass * gravity
    return stability.Problem.from_inertia(case.mass, case.mass * 0.05 * np.eye(3), [*force, 0.0, 0.0, 0.0],
                                          contacts=contacts, pieces=rule)


def unit_rows(a: np.ndarray) -> np.ndarray:
    return a / np.linalg.norm(a, axis=1, keepdims=True)


def box_cases(n: int) -> list[Case]:
    """(a) a box (footprint 0.3 x 0.2 m) on its 4 bottom corners, COM swept across and beyond the
    footprint on a grid of cell midpoints (no point on the footprint's edge)."""
    nx = max(2, round(math.sqrt(2 * n)))
    ny = max(1, n // nx)
    corners = np.array([[x, y, 0.0] for x in (-0.15, 0.15) for y in (-0.1, 0.1)])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    out = []
    for i in range(nx):
        for j in range(ny):
            com = np.array([-0.3 + 0.6 * (i + 0.5) / nx, -0.2 + 0.4 * (j + 0.5) / ny, 0.05])
            out.append(Case("a", corners, normals, 0.5, 4, com, 2.0, 0))
    return out


def box_edge_cases() -> list[Case]:
    """(a') the box with its COM exactly on the footprint's boundary (corners and edge points)."""
    corners = np.array([[x, y, 0.0] for x in (-0.15, 0.15) for y in (-0.1, 0.1)])
    normals = np.tile([0.0, 0.0, 1.0], (4, 1))
    coms = [(0.15, 0.0), (-0.15, 0.05), (0.0, 0.1), (0.075, -0.1),  # edges
            (0.15, 0.1), (-0.15, -0.1), (0.15, -0.1), (-0.15, 0.1)]  # corners
    return [Case("a_edge", corners, normals, 0.5, 4, np.array([x, y, 0.05]), 2.0, 0) for x, y in coms]


def random_cases(n: int, edges: int, rng: np.random.Generator, family: str) -> list[Case]:
    """(b), (c) random sets of 3 to 16 contacts below and around the COM (at the origin); normals
    near up (half the sets) or uniformly random; one μ per set in [0.1, 1]."""
    out = []
    for i in range(n):
        k = int(rng.integers(3, 17))
        p = np.column_stack([rng.uniform(-0.5, 0.5, k), rng.uniform(-0.5, 0.5, k), rng.uniform(-0.6, 0.1, k)])
        if i % 2 == 0:
            normals = unit_rows(np.array([0.0, 0.0, 1.0]) + 0.35 * rng.normal(size=(k, 3)))
        else:
            normals = unit_rows(rng.normal(size=(k, 3)))
        out.append(Case(family, p, normals, float(rng.uniform(0.1, 1.0)), edges, np.zeros(3), 1.0, i))
    return out


def rpy_matrix(r: float, p: float, y: float) -> np.ndarray:
    """Rx(r) Ry(p) Rz(y), as hpp's generate_rectangle_contacts composes them."""
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = np.array([[1, 0, 0], [0, cr, -sr], [0, sr, cr]])
    ry = np.array([[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]])
    rz = np.array([[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]])
    return rx @ ry @ rz


def hpp_grid_cases(layouts: int, grid: int, rng: np.random.Generator) -> list[Case]:
    """(d) hpp's test_static_equilibrium random grid: 2 rectangles (0.2172 x 0.138 m) at random
    positions in [0, 0.5]^3 (at least 0.3 m apart), roll and pitch in ±2 atan μ, yaw in ±π; 55 kg,
    μ = 0.3, 4 generators; COM on a grid x grid over the contacts' x-y box widened by 0.07 m."""
    mu, lx, ly = 0.3, 0.5 * 0.2172, 0.5 * 0.138
    gamma = math.atan(mu)
    local = np.array([[lx, ly, 0], [lx, -ly, 0], [-lx, -ly, 0], [-lx, ly, 0]])
    out = []
    for layout in range(layouts):
        pos = [rng.uniform(0.0, 0.5, 3)]
        while True:
            q = rng.uniform(0.0, 0.5, 3)
            if np.linalg.norm(q - pos[0]) >= 0.3:
                pos.append(q)
                break
        points, normals = [], []
        for c in pos:
            rot = rpy_matrix(*rng.uniform([-2 * gamma, -2 * gamma, -math.pi], [2 * gamma, 2 * gamma, math.pi]))
            points += list(c + local @ rot.T)
            normals += [rot[:, 2]] * 4
        points, normals = np.array(points), np.array(normals)
        lo, hi = points[:, :2].min(axis=0) - 0.07, points[:, :2].max(axis=0) + 0.07
        for x in np.linspace(lo[0], hi[0], grid):
            for y in np.linspace(lo[1], hi[1], grid):
                out.append(Case("d", points, normals, mu, 4, np.array([x, y, 0.0]), 55.0, layout))
    return out


# --------------------------------------------------------------------------------------------
# hpp


class Hpp:
    """hpp Equilibrium objects per (mass, generators), DLP and PP."""

    def __init__(self) -> None:
        self._eq: dict = {}

    def get(self, mass: float, edges: int, alg: str = "DLP"):
        key = (mass, edges, alg)
        if key not in self._eq:
            self._eq[key] = hcd.Equilibrium(f"{alg}_{edges}", float(mass), int(edges))
        return self._eq[key]

    @staticmethod
    def algorithm(alg: str):
        return getattr(hcd.EquilibriumAlgorithm, f"EQUILIBRIUM_ALGORITHM_{alg}")


def hpp_answer(eq, com: np.ndarray, acc: np.ndarray | None = None) -> tuple[bool | None, str, float]:
    """hpp DLP: (equilibrium or None on a solver error, status name, robustness)."""
    status, robustness = eq.computeEquilibriumRobustness(com, np.zeros(3) if acc is None else acc)
    if status == hcd.LP_status.LP_STATUS_OPTIMAL:
        return robustness >= 0.0, "optimal", float(robustness)
    if status == hcd.LP_status.LP_STATUS_UNBOUNDED:  # force closure: infinite robustness
        return True, "unbounded", math.inf
    if status == hcd.LP_status.LP_STATUS_INFEASIBLE:
        return False, "infeasible", -math.inf
    return None, str(status).rsplit(".", 1)[-1], math.nan


class _Silenced:
    """Silence the C++ library's prints on fd 1 and 2 (its error messages)."""

    def __enter__(self):
        sys.stdout.flush()
        sys.stderr.flush()
        self.saved = [os.dup(1), os.dup(2)]
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)
        return self

    def __exit__(self, *exc):
        for fd, saved in zip((1, 2), self.saved):
            os.dup2(saved, fd)
            os.close(saved)


def check_dlp_status(peer: Hpp) -> str:
    """What hpp 9.0.2's checkRobustEquilibrium returns with DLP (the status name)."""
    eq = peer.get(1.0, 4, "DLP_check")
    corners = np.array([[x, y, 0.0] for x in (-0.1, 0.1) for y in (-0.1, 0.1)])
    eq.setNewContacts(corners, np.tile([0.0, 0.0, 1.0], (4, 1)), 0.5, peer.algorithm("DLP"))
    with _Silenced():
        status, flag = eq.checkRobustEquilibrium(np.array([0.5, 0.0, 0.1]))  # far outside: not in equilibrium
    return f"{str(status).rsplit('.', 1)[-1]} (flag {flag} for a COM far outside the support)"


# --------------------------------------------------------------------------------------------
# Agreement


def agreement(cases: list[Case], peer: Hpp, with_pp: bool, eval_every: int) -> tuple[dict, list[dict]]:
    """Answers of hpp and graspless on ``cases`` (one family): counts and the disagreements."""
    row = {"case": cases[0].family, "queries": len(cases), "contacts": f"{min(len(c.points) for c in cases)}-"
           f"{max(len(c.points) for c in cases)}", "edges": cases[0].edges, "hpp_feasible": 0, "hpp_errors": 0,
           "hpp_force_closure": 0, "rigid_matched_agree": 0, "rigid_own_agree": 0, "union_agree": 0,
           "union_refused": 0, "union_feasible": 0, "union_no_where_hpp_yes": 0,
           "union_yes_where_hpp_no": 0, "union_equals_rigid_own": 0, "evaluate_checked": 0,
           "evaluate_equals_equilibrium": 0,
           "evaluate_agree_hpp": 0, "pp_checked": 0, "pp_agree": 0, "pp_setup_failed_layouts": 0}
    disagreements = []
    layout, eq, eq_pp = None, None, None
    start = time.perf_counter()
    for idx, c in enumerate(cases):
        if c.layout != layout:
            layout = c.layout
            eq = peer.get(c.mass, c.edges)
            if not eq.setNewContacts(c.points, c.normals, c.mu, peer.algorithm("DLP")):
                raise RuntimeError(f"hpp DLP setNewContacts failed on case {c.family} {idx}")
            eq_pp = None
            if with_pp:
                eq_pp = peer.get(c.mass, c.edges, "PP")
                with _Silenced():
                    ok = eq_pp.setNewContacts(c.points, c.normals, c.mu, peer.algorithm("PP"))
                if not ok:
                    eq_pp = None
                    row["pp_setup_failed_layouts"] += 1
        h, status, robustness = hpp_answer(eq, c.com)
        if h is None:
            row["hpp_errors"] += 1
            continue
        row["hpp_feasible"] += h
        row["hpp_force_closure"] += status == "unbounded"
        rel = robustness / (c.mass * G)
        own = graspless_problem(c)
        matched = graspless_problem(c, matched=True)
        a_matched = stability.equilibrium(matched)
        a_own = stability.equilibrium(own)
        try:
            a_union = stability.equilibrium(own, pieces="union", max_pieces=UNION_CAP)
        except TooManyPieces:
            a_union = None
            row["union_refused"] += 1
        row["rigid_matched_agree"] += a_matched == h
        row["rigid_own_agree"] += a_own == h
        if a_union is not None:
            row["union_agree"] += a_union == h
            row["union_feasible"] += a_union
            row["union_no_where_hpp_yes"] += h and not a_union
            row["union_yes_where_hpp_no"] += a_union and not h
            row["union_equals_rigid_own"] += a_union == a_own
        if eval_every and idx % eval_every == 0:
            e_own = stability.evaluate(own).feasible
            e_matched = stability.evaluate(matched).feasible
            row["evaluate_checked"] += 2
            row["evaluate_equals_equilibrium"] += (e_own == a_own) + (e_matched == a_matched)
            row["evaluate_agree_hpp"] += (e_own == h) + (e_matched == h)
        if eq_pp is not None:
            status_pp, flag = eq_pp.checkRobustEquilibrium(c.com)
            if status_pp == hcd.LP_status.LP_STATUS_OPTIMAL:
                row["pp_checked"] += 1
                row["pp_agree"] += bool(flag) == h
        if a_matched != h or a_own != h:
            if a_matched != h:
                why = "boundary" if abs(rel) < BAND else "UNEXPLAINED"
            else:
                why = "cone orientation" if abs(rel) >= BAND else "boundary"
            disagreements.append({"case": c.family, "index": idx, "contacts": len(c.points), "mu": c.mu,
                                  "edges": c.edges, "hpp": h, "hpp_status": status, "robustness_over_mg": rel,
                                  "rigid_matched": a_matched, "rigid_own": a_own, "union": a_union, "why": why})
    row["union_answered"] = row["queries"] - row["hpp_errors"] - row["union_refused"]
    row["seconds"] = time.perf_counter() - start
    return row, disagreements


def print_agreement(rows: list[dict]) -> None:
    print("| case | queries | contacts | edges | hpp feasible | rigid, matched cones | rigid, own cones | "
          "union (info) | evaluate().feasible | PP (info) |")
    print("|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        n = r["queries"] - r["hpp_errors"]
        refused = f", {r['union_refused']} refused" if r["union_refused"] else ""
        union = f"{r['union_agree']}/{r['union_answered']}{refused}"
        ev = (f"{r['evaluate_agree_hpp']}/{r['evaluate_checked']} (= equilibrium {r['evaluate_equals_equilibrium']})"
              if r["evaluate_checked"] else "-")
        pp = f"{r['pp_agree']}/{r['pp_checked']}" if r["pp_checked"] else "-"
        closure = f" ({r['hpp_force_closure']} force closure)" if r["hpp_force_closure"] else ""
        print(f"| {r['case']} | {r['queries']} | {r['contacts']} | {r['edges']} | {r['hpp_feasible']}{closure} | "
              f"{r['rigid_matched_agree']}/{n} | {r['rigid_own_agree']}/{n} | {union} | {ev} | {pp} |")


# --------------------------------------------------------------------------------------------
# Timing


def bowl_case(count: int, edges: int, seed: int = 5) -> Case:
    """A 1 kg body on ``count`` non-coplanar contacts on a bowl below its COM (radius 0.3 m), normals
    near the radii, μ 0.3: in equilibrium, deep inside."""
    rng = np.random.default_rng(seed)
    p = rng.normal(size=(count, 3))
    p[:, 2] = -np.abs(p[:, 2]) - 0.3
    p = 0.3 * unit_rows(p)
    normals = unit_rows(-p / 0.3 + 0.05 * rng.normal(size=(count, 3)) * [1, 1, 0])
    return Case("bowl", p, normals, 0.3, edges, np.zeros(3), 1.0, 0)


def median_us(times: list[float]) -> float:
    return statistics.median(times) * 1e6


def time_calls(setup, call, repeat: int, budget_s: float) -> tuple[float, int, object]:
    """Median [us] of ``call(setup())`` (setup not timed) over up to ``repeat`` runs within
    ``budget_s``; the runs made and the last answer."""
    times, out, spent = [], None, 0.0
    for _ in range(repeat):
        arg = setup()
        start = time.perf_counter()
        out = call(arg)
        dt = time.perf_counter() - start
        times.append(dt)
        spent += dt
        if spent > budget_s:
            break
    return median_us(times), len(times), out


def _fresh(problem: stability.Problem) -> stability.Problem:
    """An equal problem whose layout was never seen: the contacts' resolution, LP matrix and
    rays are computed again, as for a new contact set (stability.problem keeps resolved layouts
    by their contact objects)."""
    clear = getattr(stability.problem, "clear_layouts", None)
    if clear is not None:
        clear()
    return dataclasses.replace(problem)


def graspless_times(problem: stability.Problem, steps: list[stability.Problem], repeat: int,
                    budget_s: float) -> dict:
    """Cold and warm medians [us] of engine.equilibrium and engine.evaluate(...).feasible."""
    out: dict = {}
    for name, fn in (("equilibrium", lambda e, p: e.equilibrium(p)),
                     ("evaluate", lambda e, p: e.evaluate(p).feasible)):
        try:
            cold, runs, answer = time_calls(lambda: (FastEngine(), _fresh(problem)),
                                            lambda a, fn=fn: fn(a[0], a[1]), repeat, budget_s)
            engine = FastEngine()
            fn(engine, problem)
            times, answers, spent = [], [], 0.0
            for p in steps:
                start = time.perf_counter()
                answers.append(fn(engine, p))
                dt = time.perf_counter() - start
                times.append(dt)
                spent += dt
                if spent > budget_s:
                    break
            out[name] = {"cold_us": cold, "cold_runs": runs, "warm_us": median_us(times), "warm_runs": len(times),
                         "answer": bool(answer), "warm_answers": answers}
        except TooManyPieces as exc:
            out[name] = {"refused": f"refused ({exc.count} pieces)" if exc.count > exc.limit else
                         f"refused (more than {exc.limit} pieces)", "count": exc.count, "limit": exc.limit}
    return out


def timing(peer: Hpp, quick: bool, rng: np.random.Generator, edges: int) -> tuple[list[dict], list[dict]]:
    repeat, walk_steps = (7, 30) if quick else (51, 300)
    rows, construction = [], []
    for k in SIZES:
        case = bowl_case(k, edges)
        # hpp: set-up + query, and the query alone along the same walk of gravity as graspless's.
        eq = peer.get(case.mass, edges, f"DLP_t{k}")
        alg = peer.algorithm("DLP")

        def hpp_cold(_, eq=eq, case=case, alg=alg):
            eq.setNewContacts(case.points, case.normals, case.mu, alg)
            return hpp_answer(eq, case.com)[0]

        hpp_cold_us, _, hpp_cold_answer = time_calls(lambda: None, hpp_cold, repeat * 4, 5.0)
        base = {rule: graspless_problem(case, rule) for rule in ("rigid", "union")}
        steps, p = [], base["rigid"]
        for _ in range(walk_steps):
            p = tilted(p, rng)
            steps.append(p)
        gravities = [s.known_wrench[:3] / case.mass for s in steps]
        eq.setNewContacts(case.points, case.normals, case.mu, alg)
        times, hpp_walk = [], []
        for g in gravities:
            acc = np.array([0.0, 0.0, -G]) - g  # hpp's m (g_hpp - acc) = m g
            start = time.perf_counter()
            hpp_walk.append(hpp_answer(eq, case.com, acc)[0])
            times.append(time.perf_counter() - start)
        hpp_warm_us = median_us(times)
        # PP (information): double-description set-up, then a matrix-vector check.
        eq_pp = peer.get(case.mass, edges, f"PP_t{k}")
        start = time.perf_counter()
        with _Silenced():
            pp_ok = eq_pp.setNewContacts(case.points, case.normals, case.mu, peer.algorithm("PP"))
        pp_setup_us = (time.perf_counter() - start) * 1e6
        pp_query_us = (time_calls(lambda: None, lambda _, eq_pp=eq_pp, com=case.com: eq_pp.checkRobustEquilibrium(com),
                                  repeat * 4, 1.0)[0] if pp_ok else None)
        row = {"contacts": k, "edges": edges, "hpp_dlp_setup_and_query_us": hpp_cold_us,
               "hpp_dlp_query_us": hpp_warm_us,
               "hpp_answer": hpp_cold_answer, "hpp_pp_setup_us": pp_setup_us if pp_ok else None,
               "hpp_pp_query_us": pp_query_us, "hpp_pp_setup_ok": bool(pp_ok)}
        for rule in ("rigid", "union"):
            rule_steps = steps if rule == "rigid" else [dataclasses.replace(s, pieces="union") for s in steps]
            res = graspless_times(base[rule], rule_steps, repeat, UNION_TIME_CAP_S if rule == "union" else 30.0)
            eqm = res["equilibrium"]
            if "warm_answers" in eqm:
                eqm["walk_agrees_with_hpp"] = sum(a == b for a, b in zip(eqm["warm_answers"], hpp_walk))
                eqm["walk_feasible"] = sum(eqm["warm_answers"])
            for r in res.values():
                r.pop("warm_answers", None)
            row[rule] = res
        row["walk_steps"] = walk_steps
        row["walk_hpp_feasible"] = sum(bool(a) for a in hpp_walk)
        rows.append(row)
        # Construction of the problem (information).
        rel = case.points - case.com
        contacts = [stability.PointContact("environment", q, n, case.mu, edges) for q, n in zip(rel, case.normals)]
        wrench = [0.0, 0.0, -case.mass * G, 0.0, 0.0, 0.0]
        inertia = case.mass * 0.05 * np.eye(3)
        t_problem = time_calls(lambda: None, lambda _, m=case.mass, i=inertia, w=wrench, c=contacts:
                               stability.Problem.from_inertia(m, i, w, contacts=c, pieces="rigid"), repeat * 4, 5.0)[0]
        t_both = time_calls(lambda: None, lambda _, c=case: graspless_problem(c), repeat * 4, 5.0)[0]
        t_tilted = time_calls(lambda: None, lambda _, p=base["rigid"]: tilted(p, rng), repeat * 4, 5.0)[0]
        construction.append({"contacts": k, "edges": edges, "from_inertia_us": t_problem,
                             "point_contacts_and_from_inertia_us": t_both, "tilted_us": t_tilted})
        print(f"  {k:2d} contacts: hpp DLP {hpp_cold_us:7.1f} / {hpp_warm_us:6.1f} us, graspless rigid "
              f"{_fmt(row['rigid']['equilibrium'], 'cold_us')} / {_fmt(row['rigid']['equilibrium'], 'warm_us')} us, "
              f"union {_fmt(row['union']['equilibrium'], 'cold_us')} / {_fmt(row['union']['equilibrium'], 'warm_us')}",
              flush=True)
    return rows, construction


def _fmt(cell: dict, key: str) -> str:
    if "refused" in cell:
        return cell["refused"]
    v = cell[key]
    runs = cell[key.replace("_us", "_runs")]
    return f"{v:.1f}" + (f" ({runs} runs)" if runs < 5 else "")


def _ratio(a: dict, key: str, b: float | None) -> str:
    if "refused" in a or b is None:
        return "-"
    return f"{a[key] / b:.2f}"


def print_timing(rows: list[dict], construction: list[dict]) -> None:
    print("\nTimes per answer [us], medians (cold = set-up/fresh engine; warm = same contacts, gravity walk):")
    print("| contacts | rule | hpp DLP set+query | hpp DLP query | graspless eq. cold | graspless eq. warm | "
          "evaluate cold | evaluate warm | cold / hpp | warm / hpp | eq./evaluate cold | eq./evaluate warm |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        for rule in ("rigid", "union"):
            e, v = r[rule]["equilibrium"], r[rule]["evaluate"]
            print(f"| {r['contacts']} | {rule} | {r['hpp_dlp_setup_and_query_us']:.1f} | {r['hpp_dlp_query_us']:.1f} | "
                  f"{_fmt(e, 'cold_us')} | {_fmt(e, 'warm_us')} | {_fmt(v, 'cold_us')} | {_fmt(v, 'warm_us')} | "
                  f"{_ratio(e, 'cold_us', r['hpp_dlp_setup_and_query_us'])} | "
                  f"{_ratio(e, 'warm_us', r['hpp_dlp_query_us'])} | "
                  f"{_ratio(e, 'cold_us', None if 'refused' in v else v['cold_us'])} | "
                  f"{_ratio(e, 'warm_us', None if 'refused' in v else v['warm_us'])} |")
    print("\nhpp PP (information): double-description set-up, then a check per COM [us]:")
    print("| contacts | PP set-up | PP check |")
    print("|---|---|---|")
    for r in rows:
        setup = "failed" if not r["hpp_pp_setup_ok"] else f"{r['hpp_pp_setup_us']:.0f}"
        query = "-" if r["hpp_pp_query_us"] is None else f"{r['hpp_pp_query_us']:.2f}"
        print(f"| {r['contacts']} | {setup} | {query} |")
    print("\nProblem construction [us], medians:")
    print("| contacts | from_inertia (contacts built) | PointContacts + from_inertia | tilted(problem) |")
    print("|---|---|---|---|")
    for c in construction:
        print(f"| {c['contacts']} | {c['from_inertia_us']:.1f} | {c['point_contacts_and_from_inertia_us']:.1f} | "
              f"{c['tilted_us']:.1f} |")


# --------------------------------------------------------------------------------------------


def main() -> int:
    global hcd
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="about 1/20 of every case, for a smoke test (seconds)")
    parser.add_argument("--out", type=Path, default=ROOT / "benchmarks" / "results")
    args = parser.parse_args()
    try:
        import hpp_centroidal_dynamics
    except ImportError as exc:
        print(f"bench_peers: skipped: {exc}")
        return 0
    hcd = hpp_centroidal_dynamics
    try:
        hpp_version = metadata.version("hpp-centroidal-dynamics")
    except metadata.PackageNotFoundError:
        hpp_version = "unknown"
    start_all = time.perf_counter()
    rng = np.random.default_rng(2026)
    frac = 20 if args.quick else 1
    print(f"machine: {cpu_name()} ({platform.machine()}, {os.cpu_count()} cores), python {platform.python_version()}, "
          f"hpp-centroidal-dynamics {hpp_version}")
    peer = Hpp()
    dlp_check = check_dlp_status(peer)
    print(f"hpp checkRobustEquilibrium with DLP returns {dlp_check}: DLP answers come from "
          f"computeEquilibriumRobustness (optimal and >= 0, or unbounded)")
    up = np.array([0.0, 0.0, 1.0])
    cones = {str(s): {"graspless": edge_angles_deg(cone_edges(up, 0.5, s).T),
                      "hpp": edge_angles_deg(hpp_generators(up, 0.5, s))} for s in (4, 8)}
    for s, v in cones.items():
        print(f"cone edges for n = z, {s} edges: graspless at {v['graspless']} deg, hpp at {v['hpp']} deg")

    print("\nAgreement of feasibility (hpp DLP vs graspless stability.equilibrium):")
    families = [
        (box_cases(800 // frac), True),
        (box_edge_cases(), True),
        (random_cases(1400 // frac, 4, rng, "b"), False),
        (random_cases(1200 // frac, 8, rng, "c"), False),
        (hpp_grid_cases(max(1, 10 // frac), 10 if not args.quick else 7, rng), True),
    ]
    rows, disagreements = [], []
    for cases, with_pp in families:
        with _Silenced():  # hpp prints a debug line for every dual LP that is not optimal
            row, dis = agreement(cases, peer, with_pp, eval_every=10)
        rows.append(row)
        disagreements += dis
        print(f"  case {row['case']}: {row['queries']} queries in {row['seconds']:.1f} s, rigid matched "
              f"{row['rigid_matched_agree']}, own {row['rigid_own_agree']}, union {row['union_agree']}"
              f"/{row['union_answered']}", flush=True)
    print()
    print_agreement(rows)
    why = {w: sum(d["why"] == w for d in disagreements) for w in sorted({d["why"] for d in disagreements})}
    print(f"\nDisagreements: {len(disagreements)} ({', '.join(f'{v} {k}' for k, v in why.items()) or 'none'}); "
          f"'cone orientation': graspless with hpp's cone agrees with hpp, |robustness|/(m g) >= {BAND:g}")
    for d in disagreements[:12]:
        print(f"  {d['case']}[{d['index']}] {d['contacts']} contacts, mu {d['mu']:.2f}: hpp {d['hpp']} "
              f"({d['hpp_status']}, robustness/(m g) {d['robustness_over_mg']:+.2e}), matched {d['rigid_matched']}, "
              f"own {d['rigid_own']}: {d['why']}")
    own = [d for d in disagreements if d["why"] == "cone orientation"]
    finite = [abs(d["robustness_over_mg"]) for d in own if math.isfinite(d["robustness_over_mg"])]
    if finite:
        print(f"  own-cone disagreements: {len(finite)} with |robustness|/(m g) from {min(finite):.2e} to "
              f"{max(finite):.2e} (median {statistics.median(finite):.2e}), {len(own) - len(finite)} where hpp's "
              f"cones are in force closure and graspless's rotated ones are not")
    same = sum(r["union_equals_rigid_own"] for r in rows)
    answered = sum(r["union_answered"] for r in rows)
    print(f"  union (own cones) gave the rigid rule's answer on {same} of {answered} answered queries")

    print("\nTiming (bowl of non-coplanar contacts, 4-edge cones; graspless cold / warm):")
    t_rows, construction = timing(peer, args.quick, rng, 4)
    print_timing(t_rows, construction)
    total = time.perf_counter() - start_all
    print(f"\ntotal {total:.0f} s")

    args.out.mkdir(parents=True, exist_ok=True)
    result = {
        "machine": {"arch": platform.machine(), "cpu": cpu_name(), "python": platform.python_version(),
                    "cores": os.cpu_count()},
        "quick": args.quick,
        "peer": {"package": "hpp-centroidal-dynamics", "version": hpp_version, "algorithm": "EQUILIBRIUM_ALGORITHM_DLP",
                 "solver": "SOLVER_LP_QPOASES (default)", "gravity": G,
                 "checkRobustEquilibrium_with_DLP": dlp_check,
                 "answer": "computeEquilibriumRobustness(com, acc): optimal and robustness >= 0, or unbounded"},
        "cones": {"edge_azimuths_deg_for_normal_z": cones,
                  "matched": "graspless given hpp's generators as frictionless contacts at the same point",
                  "band_robustness_over_mg": BAND},
        "union_cap_pieces": UNION_CAP,
        "agreement": rows,
        "disagreements": disagreements,
        "timing": t_rows,
        "construction": construction,
        "total_s": total,
    }
    path = args.out / "peers.json"
    path.write_text(json.dumps(result, indent=2, default=float) + "\n")
    print(f"wrote {path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
