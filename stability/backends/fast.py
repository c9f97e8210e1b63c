"""The main path: the whole pruned min-max search in one call of the compiled kernel.

``z = min_i max_j z_ij`` needs the exact ``z_i`` only for directions that could be the minimum:
a direction is closed as soon as one piece reaches the running minimum U (``z_ij >= U``). The
kernel (``stability/_kernel.cpp``) runs that search, every LP of Eq. (12) included, in compiled
code: a dense revised simplex per LP (m = 6 + r rows, the columns of one piece), warm-started
from the bases of the same piece found before; admissibility certified by an equilibrium basis
or refuted by a Farkas ray, both shared between pieces; pieces skipped when an inequality of
their cone (an LP dual) bounds them below the direction's best. Every value it returns is
certified on a fresh factorization; an LP its simplex cannot settle (iteration cap, a singular
basis) is solved by HiGHS here, from scratch, as the brute force would.

The kernel keeps its caches per contact structure (points, edge counts, torque rows, the
number of directions), so the same geometry under another gravity direction, twist, torque or
inertia starts from the bases found before, while the certificates keep every value exact.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict

import numpy as np
from tqdm import tqdm

from .. import _kernel, highs
from ..contacts import ContactPoint
from ..directions import disturbance_directions
from ..errors import SolverError
from ..internal_force import InternalForceCheck
from ..pieces import MAX_PIECES, TooManyPieces, independent_bases, normal_wrenches, union_matrix
from ..problem import Problem
from ..result import Result, summarize
from ..scaling import LpScaling, normalize_columns

#: [s] An evaluation shows a progress bar (``progress=True``) once it has taken this long.
PROGRESS_DELAY_S = 3.0


@dataclasses.dataclass(eq=False)
class _Geometry:
    """What one contact structure keeps between evaluations: its pieces and their kernel."""

    members: list[tuple[int, ...]]  # each piece's contact points
    columns: list[np.ndarray]  # each piece's union columns
    kernel: _kernel.Kernel

    @classmethod
    def build(cls, points: list[ContactPoint], normals: np.ndarray, m: int, slices: list[slice], n_dir: int,
              max_pieces: int) -> _Geometry:
        env = [i for i, p in enumerate(points) if p.in_env]
        rob = tuple(i for i, p in enumerate(points) if not p.in_env)
        members = [tuple(env[b] for b in basis) + rob for basis in independent_bases(normals, max_pieces)]
        ranges = [np.arange(sl.start, sl.stop, dtype=np.int32) for sl in slices]
        columns = [np.concatenate([ranges[i] for i in mem]) if mem else np.zeros(0, np.int32) for mem in members]
        offsets = np.concatenate([[0], np.cumsum([len(c) for c in columns])]).astype(np.int32)
        flat = np.concatenate(columns) if columns else np.zeros(0, np.int32)
        n = slices[-1].stop if slices else 0
        return cls(members, columns, _kernel.Kernel(m, n, offsets, flat, n_dir))


def _structure_key(points: list[ContactPoint], n_dir: int) -> bytes:
    parts = [np.array([n_dir], float)]
    for p in points:
        parts.append(np.array([p.in_env, p.edges.shape[1], 0 if p.jacobian is None else p.jacobian.shape[1]], float))
        parts.append(p.normal_wrench)
    return np.concatenate(parts).tobytes()


class FastEngine:
    """The main evaluation path with its per-geometry caches (at most ``max_geometries``).

    Not thread-safe: use one engine per thread, or processes (``evaluate_many``) for parallelism.
    """

    def __init__(self, max_geometries: int = 64):
        self.max_geometries = max_geometries
        self._cache: OrderedDict[bytes, _Geometry] = OrderedDict()
        #: LPs of the last evaluation that the kernel handed to HiGHS.
        self.last_fallbacks = 0
        #: Simplex iterations of the last evaluation (all its LPs).
        self.last_iterations = 0

    def clear(self) -> None:
        """Forget every cached geometry: the next evaluation starts cold."""
        self._cache.clear()

    def evaluate(
        self, problem: Problem, *, threshold: float | None = None, per_direction: bool = False,
        max_pieces: int = MAX_PIECES, progress: bool = False,
    ) -> Result:
        memo = problem.memo
        if "fast" not in memo:
            points = problem.contact_points()
            a, tau, slices = union_matrix(points)
            directions = disturbance_directions(problem.directions, problem.mass_matrix)
            scaling = LpScaling.for_problem(points, problem.lever_scale, problem.known_wrench)
            rays, factors = scaling.direction(directions)
            scaled = (
                np.ascontiguousarray(normalize_columns(scaling.rows(a)).T),  # (n, m): columns contiguous
                scaling.rhs(np.concatenate([-problem.known_wrench, tau])),
                np.ascontiguousarray(rays),
                np.ascontiguousarray(factors, dtype=float),
            )
            memo["fast"] = (points, scaled, slices, directions, scaling.rhs_scale, _structure_key(points, len(directions)))
        points, (at, rhs, rays, factors), slices, directions, s, key = memo["fast"]
        geo = self._cache.get(key)
        if geo is None:
            normals = normal_wrenches(points, problem.lever_scale)
            geo = _Geometry.build(points, normals, len(rhs), slices, len(directions), max_pieces)
            self._cache[key] = geo
            if len(self._cache) > self.max_geometries:
                self._cache.popitem(last=False)
        else:
            if len(geo.members) > max_pieces:  # built under a larger cap
                raise TooManyPieces.found(len(geo.members), max_pieces, len(geo.members), 0, exact=True)
            self._cache.move_to_end(key)

        def fallback(kind: int, j: int, i: int) -> float:
            return _highs_fallback(at[geo.columns[j]].T, rhs, None if kind == 0 else rays[i])

        # A bar only for the rare evaluation that takes seconds (thousands of pieces).
        bar = (tqdm(total=len(geo.members) + len(directions), desc="z", unit="step", delay=PROGRESS_DELAY_S,
                    leave=False, disable=None) if progress else None)
        try:
            admissible, values, exact, meets, solves, fallbacks, iterations = geo.kernel.evaluate(
                at, rhs, rays, factors, math.nan if threshold is None else threshold / s, per_direction, fallback,
                None if bar is None else bar.update)
        finally:
            if bar is not None:
                bar.close()
        self.last_fallbacks, self.last_iterations = fallbacks, iterations
        if admissible.size == 0:
            result = summarize(np.zeros(0), directions, points, [], len(geo.members), InternalForceCheck(()), "fast",
                               solves)
            return result if threshold is None else _thresholded(result, threshold, False, True, result.z)
        values = values * s  # back from the unit-free LPs
        result = summarize(
            values,
            directions,
            points,
            [geo.members[j] for j in admissible],
            len(geo.members),
            InternalForceCheck(tuple(points)),
            "fast",
            solves,
            exact=exact,
        )
        if threshold is None:
            return result
        meets = bool(meets == 1)
        if exact.all():  # per_direction: the value itself answers
            return _thresholded(result, threshold, meets, True, result.z)
        return _thresholded(result, threshold, meets, False, float(np.nanmin(values)))


def _highs_fallback(a: np.ndarray, rhs: np.ndarray, ray: np.ndarray | None) -> float:
    """One LP of a piece (columns ``a``, unit-free) from scratch with HiGHS: whether the piece holds
    the equilibrium (``ray`` None, 1.0 or 0.0), else its ``z''`` (inf when unbounded)."""
    n = a.shape[1]
    full = np.zeros((len(rhs), n + 1))
    full[:, :n] = a
    if ray is not None:
        full[:6, n] = -ray
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    upper = np.full(n + 1, highs.INF)
    upper[n] = 0.0 if ray is None else highs.INF
    status = highs.Status.kUnboundedOrInfeasible
    for presolve in (True, False):
        h = highs.new_solver(presolve=presolve)
        highs.pass_lp(h, cost, full, rhs, rhs, np.zeros(n + 1), upper, maximize=True)
        status = highs.solve(h)
        if status != highs.Status.kUnboundedOrInfeasible:
            break
    if ray is None:
        if status not in (highs.Status.kOptimal, highs.Status.kInfeasible):
            raise SolverError("the equilibrium LP", status)
        return 1.0 if status == highs.Status.kOptimal else 0.0
    if status == highs.Status.kOptimal:
        return max(0.0, highs.objective(h))
    if status == highs.Status.kUnbounded:
        return math.inf
    if status == highs.Status.kInfeasible:  # admissible only within HiGHS's tolerance
        return 0.0
    raise SolverError("a ray LP", status)


def _thresholded(result: Result, threshold: float, meets: bool, exact: bool, z: float) -> Result:
    return dataclasses.replace(result, threshold=float(threshold), meets_threshold=meets, z_exact=exact, z=z)


_DEFAULT = FastEngine()


def clear_caches() -> None:
    """Make the process's default engine cold (a batch task that must not depend on earlier ones)."""
    _DEFAULT.clear()


def evaluate(
    problem: Problem, *, threshold: float | None = None, per_direction: bool = False, max_pieces: int = MAX_PIECES,
    progress: bool = False,
) -> Result:
    """Evaluate z on the process's default engine (its caches serve every call)."""
    return _DEFAULT.evaluate(problem, threshold=threshold, per_direction=per_direction, max_pieces=max_pieces,
                             progress=progress)
