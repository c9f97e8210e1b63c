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

Under ``pieces = "union"`` a direction whose admissible pieces stop short of U goes on along the
chain: each piece that does not hold the equilibrium is bounded by its kept inequalities (LP
duals and Farkas rays: an entry ``a_ij`` above the reach, or an exit ``b_ij`` below it, skips it),
else its entry LP (min t, the ray's z free in phase 1) and, when it links, its exit LP (max t,
from the entry's basis) extend the reach. Under ``"rigid"`` the one piece is every contact.

The kernel keeps its caches per contact structure (points, edge counts, torque rows, the
number of directions) and rule, so the same geometry under another gravity direction, twist,
torque or inertia starts from the bases found before, while the certificates keep every value exact.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict
from collections.abc import Callable
from typing import NamedTuple

import numpy as np
from tqdm import tqdm

from .. import _kernel, highs
from ..contacts import ContactPoint
from ..directions import disturbance_directions, sqrt_psd
from ..errors import SolverError
from ..internal_force import InternalForceCheck
from ..pieces import (MAX_PIECES, Pieces, TooManyPieces, check_max_pieces, extends_to_basis, independent_bases,
                      normal_wrenches, rigid_basis, union_matrix)
from ..problem import Problem, check_problem, clear_layouts
from ..result import BatchResult, Result, summarize
from ..validation import check_flag, check_integer, check_threshold, check_wrenches
from ..scaling import LpScaling, normalize_columns

#: [s] An evaluation shows a progress bar (``progress=True``) once it has taken this long.
PROGRESS_DELAY_S = 3.0


@dataclasses.dataclass(eq=False)
class _Geometry:
    """What one contact structure keeps between evaluations: its pieces and their kernel."""

    members: np.ndarray  # (P, w): each piece's contact points
    n_env: int
    kernel: _kernel.Kernel
    _admitted: dict = dataclasses.field(default_factory=dict)  # admissible indices' bytes -> piece tuples

    @classmethod
    def build(cls, points: list[ContactPoint], lever: float, m: int, slices: list[slice], n_dir: int,
              max_pieces: int, rule: Pieces) -> _Geometry:
        env = np.array([i for i, p in enumerate(points) if p.in_env], dtype=np.intp)
        rob = np.array([i for i, p in enumerate(points) if not p.in_env], dtype=np.intp)
        if rule is Pieces.RIGID:
            bases = np.array([rigid_basis(points)], dtype=np.intp).reshape(1, len(env))
        else:
            bases = independent_bases(normal_wrenches(points, lever), max_pieces)
        members = np.hstack([env[bases], np.broadcast_to(rob, (len(bases), len(rob)))])
        point_starts = np.array([sl.start for sl in slices] + [slices[-1].stop if slices else 0], dtype=np.int32)
        kernel = _kernel.Kernel(m, members.astype(np.int32), point_starts, n_dir)
        return cls(members, len(env), kernel)

    def piece_columns(self, j: int) -> np.ndarray:
        return self.kernel.piece_columns(j)

    def admissible_pieces(self, admissible: np.ndarray) -> tuple[tuple[int, ...], ...]:
        """The contact points of the pieces ``admissible`` (indices), as a Result lists them;
        the last few sets asked for are kept (consecutive states admit the same pieces)."""
        if len(admissible) > 64:  # thousands of pieces: a new set at every state, not worth keeping
            return tuple(tuple(row) for row in self.members[admissible].tolist())
        key = admissible.tobytes()
        hit = self._admitted.get(key)
        if hit is None:
            if len(self._admitted) >= 16:
                self._admitted.clear()
            hit = self._admitted[key] = tuple(tuple(row) for row in self.members[admissible].tolist())
        return hit


@dataclasses.dataclass(frozen=True, eq=False)
class _Lp:
    """The unit-free LP data of one set of contact points and lever scale, all but the right-hand side."""

    at: np.ndarray  # (n, m): the columns of R A, normalized, each contiguous
    torque_rows: np.ndarray  # (r,): the scaling of the force fingers' torque rows
    slices: list[slice]
    structure: bytes  # what the pieces depend on (see _structure_key)
    torque: np.ndarray  # (r,): the force fingers' torques τ, scaled by torque_rows
    torque_list: list = dataclasses.field(default_factory=list)  # torque as floats
    # per point: its index among the C_env points, -1 for a force finger
    env_index: np.ndarray = dataclasses.field(default_factory=lambda: np.zeros(0, np.intp))
    n_env: int = 0  # C_env points
    keys: dict = dataclasses.field(default_factory=dict)  # (directions, rule) -> the geometry's cache key

    @classmethod
    def build(cls, points: list[ContactPoint], lever: float) -> _Lp:
        a, _, slices = union_matrix(points)
        scaling = LpScaling.for_problem(points, lever, np.zeros(6))
        at = np.ascontiguousarray(normalize_columns(scaling.rows(a)).T)
        tau = [p.torque for p in points if not p.in_env]
        torque = np.concatenate(tau) * scaling.torque_rows if tau else np.zeros(0)
        env_index, n_env = [], 0
        for p in points:
            env_index.append(n_env if p.in_env else -1)
            n_env += p.in_env
        return cls(at, scaling.torque_rows, slices, _structure_key(points), torque, torque.tolist(),
                   np.array(env_index, dtype=np.intp), n_env)


def _content_key(points: list[ContactPoint], lever: float) -> bytes:
    """Everything the LP data depend on (the matrix and the torques τ): two problems with the
    same key share them."""
    parts = [np.float64(lever).tobytes()]
    for p in points:
        parts += (b"e" if p.in_env else b"f", p.p_in_object.tobytes(), p.normal.tobytes(), p.edges.tobytes())
        if p.jacobian is not None:
            parts += (p.jacobian.tobytes(), p.torque.tobytes())
    return b"".join(parts)


def _directions_key(spec: object, mass_matrix: np.ndarray, lever: float) -> bytes | None:
    if isinstance(spec, str):
        head = spec.encode()
    elif isinstance(spec, dict) and isinstance(spec.get("sphere"), int):
        head = f"sphere{spec['sphere']}".encode()
    else:
        return None  # explicit directions: computed each time
    return head + mass_matrix.tobytes() + np.float64(lever).tobytes()


def _structure_key(points: list[ContactPoint]) -> bytes:
    """What the pieces depend on: the points' kinds, edge and torque counts and normal wrenches."""
    parts = []
    for p in points:
        parts.append(np.array([p.in_env, p.edges.shape[1], 0 if p.jacobian is None else p.jacobian.shape[1]], float))
        parts.append(p.normal_wrench)
    return np.concatenate(parts).tobytes() if parts else b""


def _geometry_key(lp: _Lp, n_dir: int, rule: Pieces) -> bytes:
    """The engine's cache key of a geometry: the structure, the number of directions and the rule
    (one kernel per rule: its kept bases and inequalities are its own, so that a rule's values do
    not depend on what another rule evaluated before); kept on ``lp``, so that the same bytes
    object, its hash computed once, serves every lookup."""
    key = lp.keys.get((n_dir, rule))
    if key is None:
        key = lp.keys[n_dir, rule] = lp.structure + n_dir.to_bytes(8, "little") + rule.value.encode()
    return key


#: At most this many C_env points, an equilibrium query tries the pieces (at most C(6, 3) = 20 of
#: them) rather than the rigid LP first: its basis often uses dependent points (4 corners of a face).
FEW_POINTS = 6

#: The direction of the kernels that answer equilibria alone (never used: no ray LP is solved).
_ONE_RAY, _ONE_FACTOR = np.eye(6)[:1].copy(), np.ones(1)

#: Largest ``max_iterations`` of a :class:`FastEngine` (2^31 - 1: the kernel's C int).
MAX_ITERATIONS = 2**31 - 1

#: Most LP matrices and direction sets an engine keeps (a planner's live states make new ones).
MAX_LPS = 256


class _Call(NamedTuple):
    """What one kernel call on a problem needs (:meth:`FastEngine._prepared`)."""

    points: list  # the contact points
    directions: np.ndarray  # (N, 6) the rays l_i [N, N·m]
    rays: np.ndarray  # (N, 6) unit-free
    factors: np.ndarray  # (N,) c_i
    at: np.ndarray  # the LP's matrix
    rhs: np.ndarray  # unit-free
    scale: float  # of rhs
    geo: _Geometry
    fallback: Callable[[int, int, int], float]  # the kernel's HiGHS fallback


class FastEngine:
    """The main evaluation path with its per-geometry caches (at most ``max_geometries``).

    Not thread-safe: use one engine per thread, or processes (``evaluate_many``) for parallelism.
    """

    def __init__(self, max_geometries: int = 64, *, max_iterations: int | None = None):
        """``max_iterations``: simplex pivots allowed per LP (default 50 (m + n_j) + 100, n_j the
        piece's columns); an LP that needs more is solved by HiGHS (0: every LP the kernel cannot
        certify from a kept basis, as the fallback's tests do)."""
        self.max_geometries = check_integer(max_geometries, "max_geometries", minimum=1)
        # The kernel holds it in a C int.
        self.max_iterations = (None if max_iterations is None else
                               check_integer(max_iterations, "max_iterations", 0, MAX_ITERATIONS))
        self._cache: OrderedDict[bytes, _Geometry] = OrderedDict()
        self._lps: OrderedDict[bytes, _Lp] = OrderedDict()
        self._directions: OrderedDict[bytes, tuple[np.ndarray, np.ndarray, np.ndarray]] = OrderedDict()
        #: What the kernel did in the last evaluation: ``lp_solves`` (``equilibrium_lps`` +
        #: ``ray_lps``), ``certified_rays`` (answered by a kept basis inverse, no LP),
        #: ``shared_certificates`` (pieces settled by another piece's basis or Farkas ray),
        #: ``iterations`` (simplex pivots) and ``fallbacks`` (LPs handed to HiGHS).
        self.last_stats: dict[str, int] = {}

    def clear(self) -> None:
        """Forget every cached geometry: the next evaluation starts cold."""
        self._cache.clear()
        self._lps.clear()
        self._directions.clear()

    def _lp(self, points: list[ContactPoint], lever: float) -> _Lp:
        key = _content_key(points, lever)
        lp = self._lps.get(key)
        if lp is None:
            lp = self._lps[key] = _Lp.build(points, lever)
            if len(self._lps) > MAX_LPS:
                self._lps.popitem(last=False)
        return lp

    def _layout(self, problem: Problem) -> tuple[tuple[ContactPoint, ...], _Lp,
                                                 tuple[np.ndarray, np.ndarray, np.ndarray]]:
        """The contact points, LP data and rays of ``problem``'s layout, looked up once per layout:
        the problems of :meth:`Problem.with_known_wrench` share them (``layout_memo``)."""
        memo = problem.layout_memo
        hit = memo.get("fast")
        if hit is None:
            points, lp = self._points_lp(problem)
            hit = memo["fast"] = (points, lp, self._rays(problem))
        return hit

    def _points_lp(self, problem: Problem) -> tuple[tuple[ContactPoint, ...], _Lp]:
        """:meth:`_layout` without the rays (what an equilibrium needs)."""
        memo = problem.layout_memo
        hit = memo.get("fast_lp")
        if hit is None:
            points = problem.contact_points()
            hit = memo["fast_lp"] = (tuple(points), self._lp(points, problem.lever_scale))
        return hit

    def _rays(self, problem: Problem) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The directions l_i [N, N·m] and their unit-free rays and factors c_i."""
        key = _directions_key(problem.directions, problem.mass_matrix, problem.lever_scale)
        out = None if key is None else self._directions.get(key)
        if out is None:
            directions = disturbance_directions(problem.directions, problem.mass_matrix)
            rays, factors = LpScaling.for_problem([], problem.lever_scale, np.zeros(6)).direction(directions)
            for array in (directions, rays, factors):  # shared by every later result: read-only
                array.setflags(write=False)
            out = (directions, rays, factors)
            if key is not None:
                self._directions[key] = out
                if len(self._directions) > MAX_LPS:
                    self._directions.popitem(last=False)
        return out

    def evaluate(
        self, problem: Problem, *, pieces: Pieces | str | None = None, threshold: float | None = None,
        per_direction: bool = False, max_pieces: int = MAX_PIECES, progress: bool = False,
    ) -> Result:
        """The measure z of ``problem`` by the pruned search of the kernel, reusing this engine's
        caches (see :func:`stability.evaluate` for the options).

        ``pieces`` is how each ray is measured (:class:`stability.Pieces`; None: the problem's).
        ``threshold`` asks "z >= threshold?" and stops as soon as that is known (taken as given:
        :func:`stability.evaluate` first relaxes it by ``THRESHOLD_RTOL``); None for z itself.
        ``per_direction`` computes every ``z_i`` exactly; more candidate pieces than
        ``max_pieces`` are refused (:class:`stability.pieces.TooManyPieces`); ``progress`` shows
        a progress bar once the evaluation has taken :data:`PROGRESS_DELAY_S`.
        """
        check_problem(problem)
        return self._evaluate(problem, None if pieces is None else Pieces.parse(pieces), check_threshold(threshold),
                              check_flag(per_direction, "per_direction"), check_max_pieces(max_pieces), progress)

    def equilibrium(self, problem: Problem, *, pieces: Pieces | str | None = None,
                    max_pieces: int = MAX_PIECES) -> bool:
        """Whether the undisturbed motion of ``problem`` is possible: some piece holds its
        equilibrium (``evaluate(problem).feasible``, without a ray LP), reusing this engine's caches
        (the piece that held last time is tried first, then kept bases and Farkas rays, then one
        phase-1 LP per piece until one holds). ``pieces`` and ``max_pieces`` are as for
        :meth:`evaluate`."""
        check_problem(problem)
        return self._equilibrium(problem, problem.pieces if pieces is None else Pieces.parse(pieces),
                                 check_max_pieces(max_pieces))

    def _equilibrium(self, problem: Problem, rule: Pieces, max_pieces: int) -> bool:
        """:meth:`equilibrium` on checked arguments.

        Where this engine has evaluated the layout under ``rule`` its kernel answers, from its kept
        bases. Otherwise no direction is computed: one LP over every contact (the rigid piece)
        answers first. Infeasible there, no piece holds (each piece's cone lies in it). Feasible,
        the points of its basis, if their normal wrenches are independent, extend to a basis of
        the matroid: a piece, which holds with the same weights. Only when neither settles it are
        the pieces enumerated (and refused past ``max_pieces``)."""
        if "fast" in problem.layout_memo:  # evaluated before: the rule's own kernel, if kept (and within the cap)
            points, lp, (directions, rays, factors) = self._layout(problem)
            geo = self._cache.get(_geometry_key(lp, len(directions), rule))
            if geo is not None and len(geo.members) <= max_pieces:
                call = self._prepared(problem, rule, max_pieces)
                return bool(call.geo.kernel.equilibrium(call.at, call.rhs, call.rays, call.factors, call.fallback))
        points, lp = self._points_lp(problem)
        lever = problem.lever_scale
        rhs, _ = _scaled_rhs(problem.known_wrench, lever, lp)
        if rule is not Pieces.RIGID and lp.n_env <= FEW_POINTS:  # few pieces: try them
            return self._held(points, lp, lever, rule, max_pieces, rhs) is not None
        held = self._held(points, lp, lever, Pieces.RIGID, 1, rhs)
        if rule is Pieces.RIGID or held is None:
            return held is not None
        chosen = tuple(k for k in lp.env_index[held].tolist() if k >= 0)
        extends = problem.layout_memo.setdefault("extends_to_basis", {})  # a function of the layout's normals
        hit = extends.get(chosen)
        if hit is None:
            hit = extends[chosen] = held.size > 0 and extends_to_basis(normal_wrenches(points, lever), list(chosen))
        return hit or self._held(points, lp, lever, rule, max_pieces, rhs) is not None

    def _held(self, points: tuple[ContactPoint, ...], lp: _Lp, lever: float, rule: Pieces, max_pieces: int,
              rhs: np.ndarray) -> np.ndarray | None:
        """Whether some piece of ``rule`` holds the equilibrium of ``rhs`` (unit-free), on a kernel
        of one dummy direction: None if none does, else the contact points (indices into
        points) of the basis that held under ``"rigid"`` (empty: the fallback answered, or another rule)."""
        geo = self._geometry(points, lp, lever, 1, rule, max_pieces)
        at = lp.at

        def fallback(kind: int, j: int, i: int) -> float:
            return _highs_fallback(at[geo.piece_columns(j)].T, rhs, None, EQUILIBRIUM)

        if not geo.kernel.equilibrium(at, rhs, _ONE_RAY, _ONE_FACTOR, fallback):
            return None
        return geo.kernel.held_points() if rule is Pieces.RIGID else np.zeros(0, np.intp)

    def _geometry(self, points: list[ContactPoint], lp: _Lp, lever: float, n_dir: int, rule: Pieces,
                  max_pieces: int) -> _Geometry:
        """The pieces and kernel of a contact structure under ``rule`` with ``n_dir`` directions,
        cached; refuses more than ``max_pieces`` pieces."""
        structure = _geometry_key(lp, n_dir, rule)
        geo = self._cache.get(structure)
        if geo is None:
            geo = _Geometry.build(points, lever, 6 + len(lp.torque), lp.slices, n_dir, max_pieces, rule)
            if self.max_iterations is not None:
                geo.kernel.max_iterations = self.max_iterations
            self._cache[structure] = geo
            if len(self._cache) > self.max_geometries:
                self._cache.popitem(last=False)
        else:
            if len(geo.members) > max_pieces:  # built under a larger cap
                raise TooManyPieces.found(len(geo.members), max_pieces, geo.n_env, 0, exact=True)
            self._cache.move_to_end(structure)
        return geo

    def evaluate_batch(self, problem: Problem, known_wrenches: np.ndarray, *, pieces: Pieces | str | None = None,
                       threshold: float | None = None, max_pieces: int = MAX_PIECES) -> BatchResult:
        """z of ``problem`` under each known wrench of ``known_wrenches`` (B, 6) [N, N·m] in one
        kernel call, reusing this engine's caches: what :meth:`evaluate` of
        ``problem.with_known_wrench(q)`` answers for each row in turn (see
        :func:`stability.evaluate_batch`; ``pieces``, ``threshold`` and ``max_pieces`` as for
        :meth:`evaluate`, ``threshold`` taken as given)."""
        check_problem(problem)
        return self._batch(problem, check_wrenches(known_wrenches), problem.pieces if pieces is None
                           else Pieces.parse(pieces), check_threshold(threshold), check_max_pieces(max_pieces), False)

    def equilibrium_batch(self, problem: Problem, known_wrenches: np.ndarray, *, pieces: Pieces | str | None = None,
                          max_pieces: int = MAX_PIECES) -> np.ndarray:
        """:meth:`equilibrium` of ``problem`` under each known wrench of ``known_wrenches`` (B, 6)
        [N, N·m] in one kernel call: a (B,) bool array (``pieces`` and ``max_pieces`` as for
        :meth:`evaluate`: the batch runs on :meth:`evaluate`'s pieces, so past ``max_pieces`` it is
        refused where :meth:`equilibrium` may answer by the rigid LP)."""
        check_problem(problem)
        return self._batch(problem, check_wrenches(known_wrenches), problem.pieces if pieces is None
                           else Pieces.parse(pieces), None, check_max_pieces(max_pieces), True).feasible

    def _batch(self, problem: Problem, known_wrenches: np.ndarray, rule: Pieces, threshold: float | None,
               max_pieces: int, equilibrium_only: bool) -> BatchResult:
        """:meth:`evaluate_batch` (or, ``equilibrium_only``, the feasibility alone) on checked arguments."""
        points, lp, (directions, rays, factors) = self._layout(problem)
        at, lever = lp.at, problem.lever_scale
        geo = self._geometry(points, lp, lever, len(directions), rule, max_pieces)
        rows = np.empty((len(known_wrenches), 6 + len(lp.torque)))
        rows[:, :3] = known_wrenches[:, :3]
        rows[:, 3:6] = known_wrenches[:, 3:] / lever
        rows[:, :6] *= -1.0
        rows[:, 6:] = lp.torque
        scales = np.abs(rows).max(axis=1) if len(rows) else np.zeros(0)
        scales[scales == 0.0] = 1.0
        rows /= scales[:, None]
        kernel = geo.kernel

        def fallback(kind: int, j: int, i: int) -> float:
            return _highs_fallback(at[geo.piece_columns(j)].T, kernel.current_rhs(),
                                   None if kind == EQUILIBRIUM else rays[i], kind)

        limits = np.full(len(rows), math.nan) if threshold is None else threshold / scales
        feasible, z, exact, meets, stats = kernel.batch(at, rows, rays, factors, limits, rule is Pieces.UNION,
                                                         equilibrium_only, fallback)
        self.last_stats = stats
        return BatchResult(z=z * scales, feasible=feasible, exact=exact,
                           meets_threshold=None if threshold is None else meets == 1, lp_solves=stats["lp_solves"])

    def _prepared(self, problem: Problem, rule: Pieces, max_pieces: int) -> _Call:
        """What an evaluation of ``problem`` under ``rule`` needs: its contact points, directions,
        unit-free rays and factors, the LP's matrix ``at``, the scaled rhs and its scale, the
        geometry (cached per contact structure, number of directions and rule) and the kernel's
        HiGHS fallback."""
        points, lp, (directions, rays, factors) = self._layout(problem)
        at = lp.at
        rhs, s = _scaled_rhs(problem.known_wrench, problem.lever_scale, lp)
        geo = self._geometry(points, lp, problem.lever_scale, len(directions), rule, max_pieces)

        def fallback(kind: int, j: int, i: int) -> float:
            return _highs_fallback(at[geo.piece_columns(j)].T, rhs, None if kind == EQUILIBRIUM else rays[i], kind)

        return _Call(points, directions, rays, factors, at, rhs, s, geo, fallback)

    def _evaluate(self, problem: Problem, pieces: Pieces | None, threshold: float | None, per_direction: bool,
                  max_pieces: int, progress: bool) -> Result:
        """:meth:`evaluate` on checked arguments."""
        rule = problem.pieces if pieces is None else pieces
        points, directions, rays, factors, at, rhs, s, geo, fallback = self._prepared(problem, rule, max_pieces)

        # A bar only for the rare evaluation that takes seconds (thousands of pieces).
        bar = (tqdm(total=len(geo.members) + len(directions), desc="z", unit="step", delay=PROGRESS_DELAY_S,
                    leave=False, disable=None) if progress else None)
        try:
            admissible, values, exact, meets, stats, limit = geo.kernel.evaluate(
                at, rhs, rays, factors, math.nan if threshold is None else threshold / s, per_direction,
                rule is Pieces.UNION, fallback, None if bar is None else bar.update)
        finally:
            if bar is not None:
                bar.close()
        self.last_stats = stats
        solves = stats["lp_solves"]
        if admissible.size == 0:
            result = summarize(np.zeros(0), directions, points, [], len(geo.members), InternalForceCheck(()), "fast",
                               solves, rule=rule)
            return result if threshold is None else _thresholded(result, threshold, False, True, result.z)
        values = values * s  # back from the unit-free LPs
        result = summarize(
            values,
            directions,
            points,
            geo.admissible_pieces(admissible),
            len(geo.members),
            InternalForceCheck(points),
            "fast",
            solves,
            exact=exact,
            rule=rule,
            limit=limit if threshold is None and limit >= 0 else None,
        )
        if threshold is None:
            return result
        meets = bool(meets == 1)
        if exact.all():  # per_direction: the value itself answers
            return _thresholded(result, threshold, meets, True, result.z)
        return _thresholded(result, threshold, meets, False, float(np.nanmin(values)))


def _scaled_rhs(known_wrench: np.ndarray, lever: float, lp: _Lp) -> tuple[np.ndarray, float]:
    """The right-hand side [−Q_known; τ], scaled as the matrix (stability.scaling), over its size s; and s."""
    fx, fy, fz, mx, my, mz = known_wrench.tolist()  # plain floats: six numbers cost less than numpy calls
    rhs = [-fx, -fy, -fz, -mx / lever, -my / lever, -mz / lever, *lp.torque_list]
    s = max(map(abs, rhs))
    if s > 0.0:
        return np.array([v / s for v in rhs]), s
    return np.array(rhs), 1.0


class PieceRays:
    """Each piece's interval ``[a_ij, b_ij]`` along any direction ``l = M^½ u``: what the
    stability radius needs (each piece's value, not only the best). One kernel of its own, one
    direction per call, each LP warm-started from the piece's previous optimal basis (the radius
    asks for nearby directions in turn) and certified as in :meth:`FastEngine.evaluate`.

    Built for ``problem``, refusing more than ``max_pieces`` candidate pieces
    (:class:`stability.pieces.TooManyPieces`), under the rule ``pieces`` (None: the problem's):
    the pieces are the admissible ones (``a_ij = 0``), or under ``"union"`` every candidate.
    """

    def __init__(self, problem: Problem, max_pieces: int = MAX_PIECES, pieces: Pieces | str | None = None):
        self.rule = problem.pieces if pieces is None else Pieces.parse(pieces)
        points = problem.contact_points()
        lp = _Lp.build(points, problem.lever_scale)
        self._at = lp.at
        self._rhs, self._scale = _scaled_rhs(problem.known_wrench, problem.lever_scale, lp)
        geo = _Geometry.build(points, problem.lever_scale, len(self._rhs), lp.slices, 1, max_pieces, self.rule)
        self._kernel = geo.kernel
        self._columns = geo.piece_columns
        self._sqrt_m = sqrt_psd(problem.mass_matrix)
        self._scaling = LpScaling.for_problem([], problem.lever_scale, np.zeros(6))
        self._ray = np.zeros(6)
        admissible, *_ = self._kernel.evaluate(self._at, self._rhs, np.eye(6)[:1], np.ones(1), math.nan, True, False,
                                               self._fallback, None)
        keep = (np.arange(len(geo.members)) if self.rule is Pieces.UNION and admissible.size
                else np.asarray(admissible, dtype=np.intp))
        #: Which of the pieces hold the undisturbed equilibrium (``a_ij = 0`` for every direction).
        self.held = np.isin(keep, admissible)
        self._pieces = np.ascontiguousarray(keep, dtype=np.int32)
        #: The pieces' contact points (P, w), in the order of the values.
        self.members = geo.members[keep]

    def _fallback(self, kind: int, j: int, i: int) -> float:
        return _highs_fallback(self._at[self._columns(j)].T, self._rhs, None if kind == EQUILIBRIUM else self._ray, kind)

    def unit(self, u: np.ndarray) -> float:
        """The LPs' unit along the unit direction ``u`` (what :data:`stability.pieces.CHAIN_RTOL` is relative to)."""
        return self._scale * self._scaling.direction(self._sqrt_m @ u)[1]

    def __call__(self, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``(lo, hi)`` (P,) each: the pieces' intervals along the unit direction ``u`` (6,) of the
        M⁻¹-weighted space (hi inf: unbounded; nan, nan: the ray misses the piece)."""
        ray, factor = self._scaling.direction(self._sqrt_m @ u)
        self._ray = ray
        lo, hi = self._kernel.intervals(self._at, self._rhs, ray[None, :], np.array([factor]), self._pieces,
                                        self.held, self._fallback)
        return lo[:, 0] * self._scale, hi[:, 0] * self._scale


#: The kernel's fallback LPs, by the kind it passes: the equilibrium, an admissible piece's ray,
#: a ray's entry into a piece (min t) and its exit (max t) for a piece that need not hold the equilibrium.
EQUILIBRIUM, RAY, ENTRY, EXIT = 0, 1, 2, 3


def _highs_fallback(a: np.ndarray, rhs: np.ndarray, ray: np.ndarray | None, kind: int = RAY) -> float:
    """One LP of a piece (columns ``a``, unit-free) from scratch with HiGHS: whether the piece holds
    the equilibrium (``kind`` :data:`EQUILIBRIUM`, ``ray`` None: 1.0 or 0.0), else its ``z''`` along
    ``ray`` (inf when unbounded): the largest (:data:`RAY`, :data:`EXIT`) or the smallest
    (:data:`ENTRY`); nan when an entry or exit LP finds that the ray misses the piece."""
    n = a.shape[1]
    full = np.zeros((len(rhs), n + 1))
    full[:, :n] = a
    if ray is not None:
        full[:6, n] = -ray
    cost = np.zeros(n + 1)
    cost[n] = -1.0 if kind == ENTRY else 1.0
    status, value = highs.solve_fresh(cost, full, rhs, z_upper=0.0 if ray is None else highs.INF)
    if kind in (ENTRY, EXIT):
        if status == highs.Status.kInfeasible:
            return math.nan
        if status == highs.Status.kUnbounded and kind == EXIT:
            return math.inf
        if status != highs.Status.kOptimal:
            raise SolverError("a ray's entry LP" if kind == ENTRY else "a ray's exit LP", status)
        return max(0.0, -value if kind == ENTRY else value)
    if ray is None:
        if status not in (highs.Status.kOptimal, highs.Status.kInfeasible):
            raise SolverError("the equilibrium LP", status)
        return 1.0 if status == highs.Status.kOptimal else 0.0
    if status == highs.Status.kOptimal:
        return max(0.0, value)
    if status == highs.Status.kUnbounded:
        return math.inf
    if status == highs.Status.kInfeasible:  # admissible only within HiGHS's tolerance
        return 0.0
    raise SolverError("a ray LP", status)


def _thresholded(result: Result, threshold: float, meets: bool, exact: bool, z: float) -> Result:
    return dataclasses.replace(result, threshold=float(threshold), meets_threshold=meets, z_exact=exact, z=z)


_DEFAULT = FastEngine()


def equilibrium(problem: Problem, *, pieces: Pieces | None = None, max_pieces: int = MAX_PIECES) -> bool:
    """:meth:`FastEngine.equilibrium` of ``problem`` on the process's default engine; ``pieces`` and
    ``max_pieces`` as there, already checked (:func:`stability.equilibrium` checks them)."""
    return _DEFAULT._equilibrium(problem, problem.pieces if pieces is None else pieces, max_pieces)


def clear_caches() -> None:
    """Make the process's default engine cold, and forget the layouts problems resolved (a batch
    task that must not depend on earlier ones)."""
    _DEFAULT.clear()
    clear_layouts()


def evaluate(
    problem: Problem, *, pieces: Pieces | str | None = None, threshold: float | None = None,
    per_direction: bool = False, max_pieces: int = MAX_PIECES, progress: bool = False,
) -> Result:
    """Evaluate z on the process's default engine (its caches serve every call).

    ``problem``, ``pieces``, ``threshold``, ``per_direction``, ``max_pieces`` and ``progress`` are as
    for :meth:`FastEngine.evaluate`, already checked (:func:`stability.evaluate` checks them).
    """
    return _DEFAULT._evaluate(problem, None if pieces is None else Pieces.parse(pieces), threshold, per_direction,
                              max_pieces, progress)


def evaluate_batch(problem: Problem, known_wrenches: np.ndarray, *, pieces: Pieces, threshold: float | None,
                   max_pieces: int) -> BatchResult:
    """:meth:`FastEngine.evaluate_batch` on the process's default engine, its arguments (``problem``,
    ``known_wrenches``, ``pieces``, ``threshold``, ``max_pieces``) already checked."""
    return _DEFAULT._batch(problem, known_wrenches, pieces, threshold, max_pieces, False)


def equilibrium_batch(problem: Problem, known_wrenches: np.ndarray, *, pieces: Pieces, max_pieces: int) -> np.ndarray:
    """:meth:`FastEngine.equilibrium_batch` on the process's default engine, its arguments
    (``problem``, ``known_wrenches``, ``pieces``, ``max_pieces``) already checked."""
    return _DEFAULT._batch(problem, known_wrenches, pieces, None, max_pieces, True).feasible
