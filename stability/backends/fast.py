"""The main path: a pruned min-max search, simplex-basis certificates, one HiGHS model per geometry.

``z = min_i max_j z_ij`` needs the exact ``z_i`` only for directions that could be the minimum:
a direction is dropped as soon as one piece reaches the running minimum U (``z_ij >= U``).

Every LP of Eq. (12), ``max z s.t. A k − z [l_i; 0] = [−Q_known; τ], k, z >= 0``, has an
optimal simplex basis of m = 6 + r columns. A basis found once is a candidate for the same piece
under another direction, known wrench, torques or sliding directions, and is *certified* in
numpy, batched, without an LP: with ``B`` its columns it is optimal when it is primal feasible
(``x_B = B⁻¹ rhs >= 0``) and dual feasible (``y = B⁻ᵀ e_z`` gives every column of the piece a
reduced cost ``−yᵀ a_k <= 0``); then ``z_ij = x_B[z]`` is the LP's exact value. Equilibrium
(admissibility) is certified by ``B⁻¹ rhs >= 0`` for a basis of the z = 0 LP and refuted by a
Farkas ray ``yᵀ A_j >= 0, yᵀ rhs < 0``. Only what no certificate settles goes to HiGHS, whose
single model holds the columns of every contact point (a piece selects its columns by bounds),
so each solve warm-starts from the last.

The caches depend only on the contact structure (points, edge counts, torque rows) and the
number of directions, so the same geometry under another gravity direction, twist, torque or
inertia reuses them, while the certificates keep every value exact.
"""

from __future__ import annotations

import dataclasses
import math
from collections import OrderedDict

import numpy as np
from tqdm import tqdm

from .. import highs
from ..contacts import ContactPoint
from ..directions import disturbance_directions
from ..internal_force import InternalForceCheck
from ..pieces import MAX_PIECES, TooManyPieces, independent_bases, normal_wrenches, union_matrix
from ..problem import Problem
from ..scaling import LpScaling, normalize_columns
from ..errors import SolverError
from ..result import Result, summarize

#: [s] An evaluation shows a progress bar (``progress=True``) once it has taken this long.
PROGRESS_DELAY_S = 3.0
#: Relative tolerances of the certificates.
PRIMAL_TOL = 1e-9
DUAL_TOL = 1e-9
#: How many of a piece's known bases are tried on every open direction.
RECENT_BASES = 8
#: New bases of a solved direction tried on the open ones: those of its best pieces.
PROPAGATED = 4
#: Directions (lowest last time) whose upper bounds a threshold query checks first.
LIKELY_MINIMA = 4
#: How many valid inequalities (LP duals) each piece keeps for upper bounds.
FACETS_PER_PIECE = 48


class _Geometry:
    """What one contact structure keeps between evaluations: pieces, the model, the bases."""

    def __init__(self, points: list[ContactPoint], normals: np.ndarray, a: np.ndarray, slices: list[slice], n_dir: int,
                 max_pieces: int):
        env = [i for i, p in enumerate(points) if p.in_env]
        rob = tuple(i for i, p in enumerate(points) if not p.in_env)
        self.bases = independent_bases(normals, max_pieces)  # indices into the C_env points
        self.n_env = len(env)
        self.members = [tuple(env[b] for b in basis) + rob for basis in self.bases]
        self.m, self.n = a.shape
        n_pieces = len(self.members)
        self.columns = np.zeros((n_pieces, self.n), bool)  # the union columns each piece may use
        for j, members in enumerate(self.members):
            for i in members:
                self.columns[j, slices[i]] = True
        # Members as point indices padded with a dummy point (len(points)), and each point's first
        # column: per-point reductions then per-piece gathers are cheap when pieces are many.
        width = max((len(mem) for mem in self.members), default=0)
        self.member_points = np.full((n_pieces, max(width, 1)), len(points), dtype=np.intp)
        for j, members in enumerate(self.members):
            self.member_points[j, : len(members)] = members
        self.point_starts = np.array([sl.start for sl in slices], dtype=np.intp)
        none = -np.ones(self.m, dtype=np.intp)
        self.eq_basis = np.tile(none, (n_pieces, 1))  # a basis of the z = 0 LP, -1: none
        self.farkas = np.full((n_pieces, self.m), np.nan)  # a ray refuting the equilibrium
        self.ray_basis = np.tile(none, (n_dir, n_pieces, 1))  # an optimal basis per (direction, piece)
        self.piece_basis = np.tile(none, (n_pieces, 1))  # the latest optimal basis of each piece
        # Factorizations, valid while A and the directions stay: B⁻¹ of ray_basis and whether it is
        # dual feasible (which does not depend on the known wrench or τ), B⁻¹ of eq_basis.
        self.ray_inv = np.zeros((n_dir, n_pieces, self.m, self.m))
        self.ray_inv_ok = np.zeros((n_dir, n_pieces), bool)
        self.ray_dual_ok = np.zeros((n_dir, n_pieces), bool)
        self.eq_inv = np.zeros((n_pieces, self.m, self.m))
        self.eq_inv_ok = np.zeros(n_pieces, bool)
        self.eq_key = b""  # rhs of the last admissibility answer (reset with A)
        self.eq_admissible = np.zeros(0, dtype=np.intp)
        self.unbounded = np.zeros((n_dir, n_pieces), bool)  # (direction, piece) pairs with z_ij = inf
        # Valid inequalities yᵀ x >= 0 of each piece (yᵀ a_k >= 0 on its columns), from LP duals:
        # z_ij <= rhsᵀy / (−l_iᵀ y) whenever −l_iᵀ y > 0, for every direction and rhs.
        self.facets = np.zeros((n_pieces, FACETS_PER_PIECE, self.m))
        self.n_facets = np.zeros(n_pieces, dtype=np.intp)
        self.dirs_key = b""
        self.winner = -np.ones(n_dir, dtype=np.intp)  # the piece that gave z_i last time
        self.latest = -1
        self.rank = np.arange(n_dir) + n_dir  # order of the z_i last time (small first)
        self.a_key = b""
        self.model = None
        self.model_piece = -1
        self.model_direction: np.ndarray | None = None
        self.model_z_fixed: bool | None = None
        self.model_rhs: np.ndarray | None = None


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
            scaled = (
                normalize_columns(scaling.rows(a)),
                scaling.rhs(np.concatenate([-problem.known_wrench, tau])),
                *scaling.direction(directions),
            )
            key = _structure_key(points, len(directions))
            memo["fast"] = (points, scaled, slices, directions, scaling.rhs_scale, key)
        points, (a, rhs, rays, factors), slices, directions, s, key = memo["fast"]
        geo = self._cache.get(key)
        if geo is None:
            normals = normal_wrenches(points, problem.lever_scale)
            geo = self._cache[key] = _Geometry(points, normals, a, slices, len(directions), max_pieces)
            if len(self._cache) > self.max_geometries:
                self._cache.popitem(last=False)
        else:
            if len(geo.members) > max_pieces:  # built under a larger cap
                raise TooManyPieces.found(len(geo.members), max_pieces, geo.n_env, 0, exact=True)
            self._cache.move_to_end(key)
        # A bar only for the rare evaluation that takes seconds (thousands of pieces); none at all
        # otherwise (a disabled tqdm costs 30 us, a fifth of a warm evaluation).
        bar = (tqdm(total=len(geo.members) + len(directions), desc="z", unit="step", delay=PROGRESS_DELAY_S,
                    leave=False, disable=None) if progress else _NoBar())
        with bar:
            run = _Run(geo, a, rhs, rays, factors, bar)
            admissible = run.admissible_pieces()
            bar.n = len(geo.members)
            if admissible.size:
                values, exact, meets = run.search(admissible, None if threshold is None else threshold / s,
                                                  per_direction)
        if admissible.size == 0:
            result = summarize(np.zeros(0), directions, points, [], len(geo.members), InternalForceCheck(()), "fast", run.solves)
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
            run.solves,
            exact=exact,
        )
        if threshold is None:
            return result
        if exact.all():  # per_direction: the value itself answers
            return _thresholded(result, threshold, meets, True, result.z)
        return _thresholded(result, threshold, meets, False, float(np.nanmin(values)))


class _NoBar:
    """What :class:`_Run` asks of a progress bar, doing nothing."""

    n = 0

    def update(self, n: int = 1) -> None:
        pass

    def __enter__(self) -> _NoBar:
        return self

    def __exit__(self, *exc: object) -> None:
        pass


def _thresholded(result: Result, threshold: float, meets: bool, exact: bool, z: float) -> Result:
    return dataclasses.replace(result, threshold=float(threshold), meets_threshold=meets, z_exact=exact, z=z)


class _Run:
    """One evaluation against a cached geometry: the current (unit-free) A, rhs and rays.

    Each ray is scaled to a largest entry of 1 (``factors`` c_i: the LP of direction i gives
    ``z / (s c_i)``); every value leaves the LP code as ``z / s`` (times c_i), so that values of
    different directions compare.
    """

    def __init__(self, geo: _Geometry, a: np.ndarray, rhs: np.ndarray, directions: np.ndarray,
                 factors: np.ndarray, bar: tqdm | _NoBar):
        self.geo, self.a, self.rhs, self.dirs, self.factors, self.bar = geo, a, rhs, directions, factors, bar
        self.solves = 0
        self.fresh: list[int] = []  # pieces whose LP just gave a new basis
        self.last_values: dict[int, float] = {}  # their z_ij
        self.scale = max(1.0, float(np.max(np.abs(rhs))))
        self.a_scale = max(1.0, float(np.abs(a).max(initial=0.0)))
        key = a.tobytes()
        if key != geo.a_key:  # new coefficients (another twist or torque map): rebuild the model
            geo.a_key, geo.model = key, None
            geo.ray_inv_ok[:] = False
            geo.eq_inv_ok[:] = False
            geo.eq_key = b""
            geo.unbounded[:] = False  # unboundedness does not depend on rhs, but on A and l
            geo.n_facets[:] = 0  # the inequalities were valid for the old A
        key = directions.tobytes()
        if key != geo.dirs_key:
            geo.dirs_key = key
            geo.ray_inv_ok[:] = False
            geo.unbounded[:] = False

    # -- HiGHS -----------------------------------------------------------------------------

    def _model(self):
        geo = self.geo
        if geo.model is None:
            h = highs.new_solver(presolve=False)
            full = np.hstack([self.a, np.zeros((geo.m, 1))])
            full[:6, geo.n] = -self.dirs[0]
            cost = np.zeros(geo.n + 1)
            cost[geo.n] = 1.0
            upper = np.full(geo.n + 1, highs.INF)
            highs.pass_lp(h, cost, full, self.rhs, self.rhs, np.zeros(geo.n + 1), upper, maximize=True)
            geo.model, geo.model_piece, geo.model_z_fixed = h, -1, False
            geo.model_direction, geo.model_rhs = full[:6, geo.n].copy(), self.rhs.copy()
        if not np.array_equal(geo.model_rhs, self.rhs):
            geo.model.changeRowsBounds(geo.m, np.arange(geo.m, dtype=np.int32), self.rhs, self.rhs)
            geo.model_rhs = self.rhs.copy()
        return geo.model

    def _select(self, h, j: int, z_fixed: bool, direction: np.ndarray | None) -> None:
        geo = self.geo
        if geo.model_piece != j:
            upper = np.where(geo.columns[j], highs.INF, 0.0)
            h.changeColsBounds(geo.n, np.arange(geo.n, dtype=np.int32), np.zeros(geo.n), upper)
            geo.model_piece = j
        if geo.model_z_fixed != z_fixed:
            h.changeColBounds(geo.n, 0.0, 0.0 if z_fixed else highs.INF)
            geo.model_z_fixed = z_fixed
        if direction is not None and not np.array_equal(geo.model_direction, -direction):
            for row in range(6):
                h.changeCoeff(row, geo.n, -float(direction[row]))
            geo.model_direction = -direction

    def _set_basis(self, h, basis: np.ndarray) -> None:
        geo = self.geo
        status = np.full(geo.n + 1, highs.LOWER, dtype=object)
        status[basis] = highs.BASIC
        hb = highs.highspy.HighsBasis()
        hb.col_status = list(status)
        hb.row_status = [highs.LOWER] * geo.m
        hb.valid = True
        h.setBasis(hb)

    def _basis(self, h, j: int, with_z: bool) -> np.ndarray | None:
        """The optimal basis as m columns of piece j (and z when ``with_z``), sorted.

        A degenerate optimum can leave rows basic; their places go to nonbasic columns (at zero,
        so the solution is unchanged) that keep the basis nonsingular. None if that fails.
        """
        geo = self.geo
        _, variables = h.getBasicVariables()  # column indices; rows appear as -1 - row
        variables = np.asarray(variables)
        # Columns of other pieces sit at their bound 0 but may be basic (degenerate): they must
        # not enter a certificate, which would then use contacts the piece does not have.
        basic = sorted(int(c) for c in variables if 0 <= c < geo.n and geo.columns[j, c] or (c == geo.n and with_z))
        if len(basic) == geo.m:
            return np.array(basic, dtype=np.intp)
        full = np.hstack([self.a, np.zeros((geo.m, 1))])
        full[:6, geo.n] = geo.model_direction
        q = np.zeros((0, geo.m))
        for c in basic:
            q = _extend(q, full[:, c])
            if q is None:
                return None
        for c in np.flatnonzero(geo.columns[j]):
            if len(basic) == geo.m:
                break
            if c not in basic:
                extended = _extend(q, full[:, c])
                if extended is not None:
                    q, basic = extended, [*basic, int(c)]
        return np.array(sorted(basic), dtype=np.intp) if len(basic) == geo.m else None

    # -- admissibility ---------------------------------------------------------------------

    def admissible_pieces(self) -> np.ndarray:
        """Indices of the pieces that hold the undisturbed equilibrium."""
        geo = self.geo
        key = self.rhs.tobytes()
        if geo.eq_key == key:  # same A (else the key was reset) and same rhs: same answer
            return geo.eq_admissible
        status = np.zeros(len(geo.members), np.int8)  # 1 admissible, -1 not, 0 unknown
        has = np.flatnonzero(geo.eq_basis[:, 0] >= 0)
        if has.size:
            status[has[self._certify_feasible(has)]] = 1
        has = np.flatnonzero((status == 0) & ~np.isnan(geo.farkas[:, 0]))
        if has.size:
            status[has[self._refutes(geo.farkas[has], has)]] = -1
        self._share_all(status)
        for j in np.flatnonzero(status == 0):
            if status[j] != 0:  # settled meanwhile by another piece's certificate
                continue
            if self._lp_equilibrium(int(j)):
                status[j] = 1
                self._share_equilibrium(int(j), status)
            else:
                status[j] = -1
                self._share_farkas(int(j), status)
            self.bar.update(int(np.count_nonzero(status)) - self.bar.n)
        geo.eq_key, geo.eq_admissible = key, np.flatnonzero(status == 1)
        return geo.eq_admissible

    def _share_all(self, status: np.ndarray) -> None:
        """Settle open pieces with the certificates of settled ones: a feasible equilibrium basis
        whose columns an open piece has, or a Farkas ray valid on the open piece's columns."""
        geo = self.geo
        open_ = np.flatnonzero(status == 0)
        good = np.flatnonzero((status == 1) & (geo.eq_basis[:, 0] >= 0))
        if open_.size and good.size:
            good = good[self._certify_feasible(good)]  # only bases proven feasible for this rhs
        if open_.size and good.size:
            bases = geo.eq_basis[good]  # (B, m)
            inside = geo.columns[open_][:, bases].all(axis=2)  # (open, B)
            hit = inside.any(axis=1)
            for j, b in zip(open_[hit], np.argmax(inside[hit], axis=1)):
                geo.eq_basis[j], geo.eq_inv[j], geo.eq_inv_ok[j] = bases[b], geo.eq_inv[good[b]], True
            status[open_[hit]] = 1
        open_ = np.flatnonzero(status == 0)
        bad = np.flatnonzero((status == -1) & ~np.isnan(geo.farkas[:, 0]))
        if open_.size and bad.size:
            rays = np.unique(geo.farkas[bad], axis=0)
            jj, rr = np.repeat(open_, len(rays)), np.tile(np.arange(len(rays)), open_.size)
            refuted = self._refutes(rays[rr], jj).reshape(open_.size, len(rays))
            for j, r in zip(open_[refuted.any(axis=1)], np.argmax(refuted[refuted.any(axis=1)], axis=1)):
                geo.farkas[j], status[j] = rays[r], -1

    def _share_equilibrium(self, j: int, status: np.ndarray) -> None:
        """The equilibrium basis of piece j holds in every open piece that has all its columns."""
        geo = self.geo
        basis = geo.eq_basis[j]
        if basis[0] < 0:
            return
        others = np.flatnonzero((status == 0) & geo.columns[:, basis].all(axis=1))
        if others.size:
            geo.eq_basis[others], geo.eq_inv_ok[others] = basis, False
            status[others[self._certify_feasible(others)]] = 1

    def _share_farkas(self, j: int, status: np.ndarray) -> None:
        """The Farkas ray of piece j refutes every open piece on whose columns it is valid."""
        geo = self.geo
        y = geo.farkas[j]
        if np.isnan(y[0]):
            return
        others = np.flatnonzero(status == 0)
        if others.size:
            refuted = others[self._refutes(np.tile(y, (others.size, 1)), others)]
            geo.farkas[refuted] = y
            status[refuted] = -1

    def _certify_feasible(self, js: np.ndarray) -> np.ndarray:
        """Whether ``eq_basis[j]`` is primal feasible for the current rhs, for each j in js."""
        geo = self.geo
        # A basis must use the piece's own columns (a shared or older one might not).
        inside = np.take_along_axis(geo.columns[js], np.maximum(geo.eq_basis[js], 0), axis=1).all(axis=1)
        inside &= geo.eq_basis[js, 0] >= 0
        out = np.zeros(len(js), bool)
        sub = js[inside]
        stale = sub[~geo.eq_inv_ok[sub]]
        if stale.size:
            inv, ok = _invert(self.a[:, geo.eq_basis[stale]].transpose(1, 0, 2))
            geo.eq_inv[stale], geo.eq_inv_ok[stale] = inv, ok
        x = geo.eq_inv[sub] @ self.rhs
        out[inside] = geo.eq_inv_ok[sub] & np.all(x >= -PRIMAL_TOL * np.maximum(1.0, np.abs(x).max(axis=1, keepdims=True)), axis=1)
        return out

    def _refutes(self, ys: np.ndarray, js: np.ndarray) -> np.ndarray:
        """Whether each ray y proves its piece infeasible: yᵀ A_j >= 0 on the piece, yᵀ rhs < 0."""
        g = np.where(self.geo.columns[js], ys @ self.a, 0.0)
        size = np.abs(ys).max(axis=1)
        return (g.min(axis=1, initial=0.0) >= -DUAL_TOL * size * self.a_scale) & (ys @ self.rhs < -1e-7 * size * self.scale)

    def _lp_equilibrium(self, j: int) -> bool:
        geo = self.geo
        h = self._model()
        self._select(h, j, True, None)
        self.solves += 1
        status = highs.solve(h)
        for retry in (True, False):
            if status != highs.Status.kOptimal:
                break
            basis = self._basis(h, j, with_z=False)
            geo.eq_basis[j] = -1 if basis is None else basis  # never keep a basis of older data
            geo.eq_inv_ok[j] = False
            if not retry or basis is None or self._certify_feasible(np.array([j]))[0]:
                return True
            # Warm-started at a tipping point, HiGHS can end on a basis infeasible by ~1e-8 (its
            # internal scaling): decide from scratch, as a cold evaluation and the reference do.
            h.clearSolver()
            self.solves += 1
            status = highs.solve(h)
        if status == highs.Status.kInfeasible:
            _, has_ray, ray = h.getDualRay()
            if has_ray:
                y = np.asarray(ray, float)
                for cand in (y, -y):
                    if self._refutes(cand[None], np.array([j]))[0]:
                        geo.farkas[j] = cand
                        break
            return False
        raise SolverError("the equilibrium LP", status)

    # -- rays ------------------------------------------------------------------------------

    def _certify_rays(self, dirs: np.ndarray, js: np.ndarray, bases: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Pairs (direction dirs[k], piece js[k]) with candidate bases (K, m): (certified, z).

        A pair known to be unbounded is certified with z = inf. The factorization of a
        certified basis is kept, so a new known wrench or τ costs a matrix-vector product.
        """
        geo = self.geo
        same = geo.ray_inv_ok[dirs, js] & np.all(geo.ray_basis[dirs, js] == bases, axis=1)
        inv = geo.ray_inv[dirs, js]
        inv_ok = same.copy()
        dual = geo.ray_dual_ok[dirs, js] & same
        stale = np.flatnonzero(~same)
        if stale.size:
            d, j, basis = dirs[stale], js[stale], bases[stale]
            zpos = basis == geo.n
            b = self.a[:, np.where(zpos, 0, basis)].transpose(1, 0, 2).copy()  # (K, m, m)
            rows, cols = np.nonzero(zpos)
            b[rows, :6, cols] = -self.dirs[d[rows]]
            b[rows, 6:, cols] = 0.0
            inv_s, ok_s = _invert(b)
            ok_s &= zpos.any(axis=1)
            # Dual feasibility: y = B⁻ᵀ e_z is the row of B⁻¹ at z's position; yᵀ a_k >= 0 on the piece.
            y = np.einsum("kc,kcr->kr", zpos.astype(float), inv_s)
            tol = DUAL_TOL * np.maximum(1.0, np.abs(y).max(axis=1)) * self.a_scale
            dual_s = ok_s & np.all(np.where(geo.columns[j], y @ self.a, 0.0) >= -tol[:, None], axis=1)
            inv[stale], inv_ok[stale], dual[stale] = inv_s, ok_s, dual_s
        x = inv @ self.rhs  # (K, m)
        ok = inv_ok & dual & np.all(x >= -PRIMAL_TOL * np.maximum(1.0, np.abs(x).max(axis=1, keepdims=True)), axis=1)
        # Only the piece's own columns (and z) may carry the certificate.
        own = np.take_along_axis(geo.columns[js], np.minimum(bases, geo.n - 1), axis=1) | (bases == geo.n)
        ok &= own.all(axis=1)
        z = np.maximum(np.sum(np.where(bases == geo.n, x, 0.0), axis=1), 0.0)
        keep = stale[ok[stale]]  # newly certified: remember the basis and its factorization
        geo.ray_basis[dirs[keep], js[keep]] = bases[keep]
        geo.ray_inv[dirs[keep], js[keep]] = inv[keep]
        geo.ray_inv_ok[dirs[keep], js[keep]] = True
        geo.ray_dual_ok[dirs[keep], js[keep]] = True
        unbounded = geo.unbounded[dirs, js]
        z = np.where(unbounded, math.inf, np.where(ok, z * self.factors[dirs], np.nan))
        return ok | unbounded, z

    def _lp_ray(self, i: int, j: int) -> float:
        geo = self.geo
        h = self._model()
        self._select(h, j, False, self.dirs[i])
        start = geo.ray_basis[i, j] if geo.ray_basis[i, j, 0] >= 0 else geo.piece_basis[j]
        if start[0] >= 0:  # start from a basis known optimal for other data: a few pivots away
            self._set_basis(h, start)
        self.solves += 1
        status = highs.solve(h)
        if status == highs.Status.kOptimal:
            basis = self._basis(h, j, with_z=True)
            if basis is not None:
                geo.ray_basis[i, j] = geo.piece_basis[j] = basis
                geo.ray_inv_ok[i, j] = False
            self._add_facet(j, np.asarray(h.getSolution().row_dual, float))
            return max(0.0, h.getObjectiveValue()) * float(self.factors[i])
        if status in (highs.Status.kUnbounded, highs.Status.kUnboundedOrInfeasible):
            geo.unbounded[i, j] = True  # z = 0 is feasible (the piece is admissible): unbounded
            return math.inf
        if status == highs.Status.kInfeasible:  # admissible only within HiGHS's tolerance
            return 0.0
        raise SolverError("a ray LP", status)

    def _add_facet(self, j: int, y: np.ndarray) -> None:
        """Keep the LP dual y of piece j (the sign that makes it valid there) as an inequality of
        every piece on whose columns it is valid: pieces share most of their contacts."""
        geo = self.geo
        size = float(np.abs(y).max(initial=0.0))
        if size == 0.0:
            return
        y = y / size
        g = y @ self.a
        tol = DUAL_TOL * self.a_scale
        if np.where(geo.columns[j], g, 0.0).min(initial=0.0) < -tol:
            y, g = -y, -g
        if geo.point_starts.size:  # the smallest yᵀ a_k of each point, then of each piece
            per_point = np.append(np.minimum.reduceat(g, geo.point_starts), np.inf)
            valid = per_point[geo.member_points].min(axis=1) >= -tol
        else:
            valid = np.ones(len(geo.members), bool)
        if not valid[j]:
            return
        ks = np.flatnonzero(valid)
        geo.facets[ks, geo.n_facets[ks] % FACETS_PER_PIECE] = y
        geo.n_facets[ks] += 1

    def _upper_bounds(self, i: int, js: np.ndarray) -> np.ndarray:
        """min over each piece's inequalities of rhsᵀy / (−l_iᵀ y): z_ij <= this (inf if none)."""
        geo = self.geo
        y = geo.facets[js]  # (K, F, m)
        used = np.arange(FACETS_PER_PIECE)[None, :] < geo.n_facets[js][:, None]
        rate = -(y[..., :6] @ self.dirs[i])  # (K, F)
        reach = y @ self.rhs
        usable = used & (rate > 1e-12 * np.abs(y).max(axis=2))
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(usable, reach / np.where(usable, rate, 1.0), math.inf)
        return np.maximum(bound.min(axis=1, initial=math.inf), 0.0) * self.factors[i]

    def _upper_bounds_all_pieces(self, dirs: np.ndarray, admissible: np.ndarray) -> np.ndarray:
        """max_j of each piece's inequality bound for the directions ``dirs``: z_i <= this."""
        geo = self.geo
        y = geo.facets[admissible]  # (P, F, m)
        used = np.arange(FACETS_PER_PIECE)[None, :] < geo.n_facets[admissible][:, None]
        if not used.any(axis=1).all():
            return np.full(len(dirs), math.inf)  # a piece without inequalities bounds nothing
        rate = -np.einsum("pfc,nc->pfn", y[..., :6], self.dirs[dirs])
        usable = used[..., None] & (rate > 1e-12)
        with np.errstate(divide="ignore", invalid="ignore"):
            bound = np.where(usable, (y @ self.rhs)[..., None] / np.where(usable, rate, 1.0), math.inf)
        return np.maximum(bound.min(axis=1), 0.0).max(axis=0) * self.factors[dirs]

    def _lower_bounds(self, dirs: np.ndarray, admissible: np.ndarray) -> np.ndarray:
        """Certified z_ij (lower bounds on z_i) for the directions ``dirs``: each direction's last
        winner with its own basis; where that fails, the latest winner with each of its recent
        bases; 0 (always true) where nothing certifies."""
        geo = self.geo
        ok_piece = np.zeros(len(geo.members), bool)
        ok_piece[admissible] = True
        lb = np.zeros(len(self.dirs))  # z = 0 is feasible in every admissible piece
        own = geo.winner[dirs]
        keep = (own >= 0) & ok_piece[np.maximum(own, 0)]
        if keep.any():
            basis = geo.ray_basis[dirs[keep], own[keep]]
            missing = basis[:, 0] < 0
            basis[missing] = geo.piece_basis[own[keep][missing]]
            self._record(lb, dirs[keep], own[keep], basis)
        rest = dirs[lb[dirs] == 0.0]
        if rest.size and geo.latest >= 0 and ok_piece[geo.latest]:
            known = geo.ray_basis[:, geo.latest]
            known = np.unique(known[known[:, 0] >= 0], axis=0)[:RECENT_BASES]
            if geo.piece_basis[geo.latest, 0] >= 0:
                known = np.vstack([geo.piece_basis[geo.latest][None], known])
            if len(known):
                ii = np.repeat(rest, len(known))
                self._record(lb, ii, np.full(len(ii), geo.latest), np.tile(known, (len(rest), 1)))
        return lb[dirs]

    def _record(self, lb: np.ndarray, ii: np.ndarray, jj: np.ndarray, bases: np.ndarray) -> None:
        """Certify the pairs and raise ``lb`` (and the winners) where they hold."""
        keep = bases[:, 0] >= 0
        ii, jj, bases = ii[keep], jj[keep], bases[keep]
        if not ii.size:
            return
        ok, z = self._certify_rays(ii, jj, bases)
        ii, jj, z = ii[ok], jj[ok], z[ok]
        better = z > lb[ii]
        ii, jj, z = ii[better], jj[better], z[better]
        order = np.argsort(z)  # the largest value wins when a direction has several
        lb[ii[order]] = z[order]
        self.geo.winner[ii[order]] = jj[order]

    def _bulk_bounds(self, dirs: np.ndarray, admissible: np.ndarray) -> np.ndarray:
        """Certified max_j z_ij over all pieces with a candidate basis, for each of ``dirs`` (0 if none)."""
        geo = self.geo
        ii = np.repeat(dirs, len(admissible))
        jj = np.tile(admissible, len(dirs))
        lb = np.zeros(len(self.dirs))
        bases = geo.ray_basis[ii, jj]
        missing = bases[:, 0] < 0
        bases[missing] = geo.piece_basis[jj[missing]]
        self._record(lb, ii, jj, bases)
        return lb[dirs]

    def _direction_value(self, i: int, admissible: np.ndarray, bound: float) -> tuple[float, bool]:
        """max_j z_ij for direction i, or stop once it reaches ``bound``: (value, exact)."""
        geo = self.geo
        bases = geo.ray_basis[i, admissible]
        missing = bases[:, 0] < 0
        bases[missing] = geo.piece_basis[admissible[missing]]
        has = bases[:, 0] >= 0
        values = np.full(len(admissible), -math.inf)
        known = np.zeros(len(admissible), bool)
        if has.any():
            ok, z = self._certify_rays(np.full(int(has.sum()), i), admissible[has], bases[has])
            idx = np.flatnonzero(has)[ok]
            values[idx], known[idx] = z[ok], True
        best = values.max(initial=-math.inf)
        if best < bound:
            todo = np.flatnonzero(~known)
            if todo.size:
                # Inequalities bound the open pieces: those that cannot beat the best need no LP, and
                # one bounded by 0 is exactly 0 (z = 0 is feasible in an admissible piece).
                ub = self._upper_bounds(i, admissible[todo])
                zero = ub <= 1e-12 * self.scale * self.factors[i]
                values[todo[zero]] = 0.0
                best = values.max(initial=-math.inf)
                skip = ub <= best
                known[todo[skip]] = True
                todo, ub = todo[~skip], ub[~skip]
                # The last winner first, then by decreasing bound.
                todo = todo[np.lexsort((-ub, admissible[todo] != geo.winner[i]))]
            for t in todo:
                values[t] = self._lp_ray(i, int(admissible[t]))
                known[t] = True
                self.fresh.append(int(admissible[t]))
                self.last_values[int(admissible[t])] = values[t]
                if values[t] > best:
                    best = values[t]
                    if best >= bound:
                        break
        geo.winner[i] = admissible[int(np.argmax(values))]
        return best, bool(known.all() or best == math.inf)

    def search(self, admissible: np.ndarray, threshold: float | None, per_direction: bool):
        """z_i for every direction: exact, or (pruned) a certified lower bound >= the minimum.

        Loop: certify each open direction's likely winner in one batch; close the directions
        whose bound reaches the running minimum U; solve the lowest open one exactly.
        Returns (values, exact, meets_threshold).
        """
        geo = self.geo
        n_dir = len(self.dirs)
        values = np.full(n_dir, math.nan)  # nan: not visited (the threshold was answered first)
        exact = np.zeros(n_dir, bool)
        upper = math.inf if threshold is None else float(threshold)
        if threshold is not None and not per_direction:
            # The pieces' inequalities bound z_i from above: for the directions that were lowest last
            # time, one bound below t answers "no" at once.
            likely = np.argsort(geo.rank)[:LIKELY_MINIMA]
            ub = self._upper_bounds_all_pieces(likely, admissible)
            k = int(np.argmin(ub))
            if ub[k] < threshold:
                values[likely[k]] = ub[k]
                return values, exact, False
        open_dirs = np.arange(n_dir)
        lb = self._lower_bounds(open_dirs, admissible)
        bulk_done = False
        while open_dirs.size:
            if not per_direction:
                done = lb >= upper
                values[open_dirs[done]], exact[open_dirs[done]] = lb[done], np.isinf(lb[done])
                open_dirs, lb = open_dirs[~done], lb[~done]
                if not open_dirs.size:
                    break
            # The direction that was lowest last time is the likely minimum: solving it first sets U
            # low early, so that the others close on their certified bounds.
            pick = int(np.lexsort((lb, geo.rank[open_dirs]))[0])
            i = int(open_dirs[pick])
            self.bar.update(len(geo.members) + n_dir - open_dirs.size - self.bar.n)
            open_dirs, lb = np.delete(open_dirs, pick), np.delete(lb, pick)
            self.fresh = []
            values[i], exact[i] = self._direction_value(i, admissible, math.inf if per_direction else upper)
            if self.fresh and open_dirs.size and not per_direction:
                # Bases the LPs just found often hold for neighbouring directions too.
                below = open_dirs[lb < max(upper, values[i]) if math.isfinite(upper) else np.ones(len(lb), bool)]
                # The new bases of the pieces that reached highest here (likely winners nearby).
                fresh = sorted((j for j in self.fresh if geo.ray_basis[i, j, 0] >= 0), key=lambda j: -self.last_values[j])
                fresh = np.array(fresh[:PROPAGATED], dtype=np.intp)
                if below.size and fresh.size:
                    full = np.full(len(self.dirs), -math.inf)
                    full[open_dirs] = lb
                    jj = np.tile(fresh, below.size)
                    self._record(full, np.repeat(below, fresh.size), jj, geo.ray_basis[i, jj])
                    lb = full[open_dirs]
            if geo.latest != geo.winner[i]:  # a new likely winner: retry the open directions with it
                geo.latest = int(geo.winner[i])
                lb = np.maximum(lb, self._lower_bounds(open_dirs, admissible))
            if exact[i] and values[i] < upper:
                upper = float(values[i])
                if threshold is not None and upper < threshold and not per_direction:
                    return values, exact, False  # z <= z_i < threshold
            if not per_direction and not bulk_done and math.isfinite(upper) and open_dirs.size:
                # Once U is set, every open direction below it against every piece, in one batch.
                below = lb < upper
                lb[below] = np.maximum(lb[below], self._bulk_bounds(open_dirs[below], admissible))
                bulk_done = True
        geo.rank = np.argsort(np.argsort(np.where(exact, values, math.inf), kind="stable"))
        if threshold is None:
            return values, exact, None
        return values, exact, bool(np.nanmin(values) >= threshold)


def _extend(q: np.ndarray, v: np.ndarray) -> np.ndarray | None:
    """Add ``v`` to the orthonormal rows ``q`` (Gram-Schmidt), or None if it is dependent."""
    r = v - q.T @ (q @ v)
    norm = float(np.linalg.norm(r))
    if norm <= 1e-9 * max(1.0, float(np.linalg.norm(v))):
        return None
    return np.vstack([q, r / norm])


def _invert(b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched inverses of (K, m, m): (inverses, ok), ok False (inverse 0) where near singular."""
    k, m, _ = b.shape
    if k == 0:
        return np.zeros((0, m, m)), np.zeros(0, bool)
    # Singular candidates are common (a basis borrowed from another direction): leave them out
    # by their determinant, relative to the product of column norms, before inverting the batch.
    det = np.abs(np.linalg.det(b))
    regular = det > 1e-13 * np.prod(np.maximum(np.linalg.norm(b, axis=1), 1e-300), axis=1)
    inv = np.zeros_like(b)
    try:
        inv[regular] = np.linalg.inv(b[regular])
    except np.linalg.LinAlgError:  # one slipped through: invert one by one
        for t in np.flatnonzero(regular):
            try:
                inv[t] = np.linalg.inv(b[t])
            except np.linalg.LinAlgError:
                pass
    # Accept only well-conditioned bases: ‖B‖·‖B⁻¹‖ (max-norms) below 1e10.
    cond = np.abs(b).max(axis=(1, 2)) * np.abs(inv).max(axis=(1, 2))
    ok = np.isfinite(cond) & (cond > 0) & (cond < 1e10)
    inv[~ok] = 0.0
    return inv, ok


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
