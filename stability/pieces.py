"""The set A of applicable wrenches as a union of polyhedral cones (Eq. 6 and 7).

Each piece ``i`` takes a maximal subset of C_env whose normal wrenches ``(n_j, p_j × n_j)`` are
linearly independent, plus every force-controlled contact, and contributes::

    Q = W_i C_i k,   τ_i = J_iᵀ C_i k,   k >= 0.

How a ray ``t l_i`` is measured against the pieces is the rule :class:`Pieces`: each piece j
holds the ray on an interval ``[a_ij, b_ij]`` of t (convex: a piece is), and

- ``union``: ``z_i`` is the end of the chain of intervals that starts at 0 (Eq. 10 over A);
- ``admissible``: ``z_i = max b_ij`` over the pieces with ``a_ij = 0`` (the paper's LP (11)-(12),
  each piece on its own, with the admissibility rule);
- ``rigid``: one piece with every contact (the Minkowski sum of all their cones: rigid-body
  statics), ``z_i = b_i``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np

from .contacts import ContactPoint
from .errors import GrasplessError
from .scaling import LpScaling, normalize_columns
from .validation import check_enum, check_integer

#: Relative tolerance for linear independence of normal wrenches.
RANK_RTOL = 1e-9
#: Default cap on the candidate pieces of one problem (``evaluate(..., max_pieces=)``): the
#: pieces grow combinatorially with the contacts (a polygon of k vertices has C(k, 3)).
MAX_PIECES = 20_000
#: Largest ``max_pieces`` accepted: 10 million pieces take gigabytes and hours.
MAX_PIECES_LIMIT = 10_000_000


def check_max_pieces(value: object, field: str = "max_pieces") -> int:
    """``value`` as a cap on the candidate pieces: an integer from 1 to :data:`MAX_PIECES_LIMIT`;
    errors name the field ``field``."""
    return check_integer(value, field, minimum=1, maximum=MAX_PIECES_LIMIT)
#: Two intervals of a ray chain (``pieces = "union"``) when the entry of one is within this of
#: the reach of the other, relative to max(the LP's unit, the reach): the LPs settle each end to
#: about 1e-9 of that unit, so intervals that touch in exact arithmetic may miss by that much.
CHAIN_RTOL = 1e-8


class Pieces(str, Enum):
    """How a ray of Eq. (12) is measured against the pieces of A (see the module's docstring).

    ``UNION`` (the default) is Eq. (10) along each ray: exact, continuous in the pose, the value a
    physics simulator gives; ``ADMISSIBLE`` is today's rule of the paper's LP (11)-(12), kept bit
    for bit; ``RIGID`` puts every contact in one piece (rigid-body statics: one LP per ray, for
    any number of contacts).
    """

    UNION = "union"
    ADMISSIBLE = "admissible"
    RIGID = "rigid"

    @classmethod
    def parse(cls, value: object, field_name: str = "pieces") -> Pieces:
        """The rule named by ``value`` (a :class:`Pieces` or its string: ``"union"``,
        ``"admissible"`` or ``"rigid"``); any other value raises :class:`GrasplessError` naming the
        field ``field_name``."""
        return check_enum(cls, value, field_name)


def chain_ends(lo: np.ndarray, hi: np.ndarray, unit: np.ndarray | float = 1.0) -> np.ndarray:
    """``z_i`` of the union along each ray: the end of the chain of intervals from 0.

    ``lo`` and ``hi`` (P, N) hold each piece's interval ``[a_ij, b_ij]`` along each of N rays
    (nan where the ray misses the piece; ``hi`` inf where unbounded); ``unit`` (N,) or a scalar is
    the size the tolerance :data:`CHAIN_RTOL` is relative to (with the reach). Intervals are
    linked when ``a <= reach + CHAIN_RTOL · max(unit, reach)``; a ray that no interval holds at 0
    gives nan.
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    unit = np.broadcast_to(np.asarray(unit, float), lo.shape[1:])
    met = ~np.isnan(lo)
    start = (met & (lo <= CHAIN_RTOL * unit)).any(axis=0)
    reach = np.where(start, 0.0, np.nan)
    while True:
        slack = CHAIN_RTOL * np.maximum(unit, np.where(np.isfinite(reach), reach, 0.0))
        linked = met & (lo <= (reach + slack)[None, :])
        grown = np.fmax(reach, np.where(linked, hi, -np.inf).max(axis=0, initial=-np.inf))
        grown = np.where(start, grown, np.nan)
        if np.array_equal(grown, reach, equal_nan=True):
            return reach
        reach = grown


@dataclass(frozen=True, eq=False)
class Piece:
    """One cone of A: ``members`` index the contact points; columns are their cone edges."""

    members: tuple[int, ...]
    wrenches: np.ndarray  # (6, n): W_i C_i, unit-edge wrenches [force; moment about the COM]
    torque_map: np.ndarray  # (r, n): J_iᵀ C_i (zero columns for C_env members)
    torque: np.ndarray  # (r,) [N·m]: τ_i

    @property
    def size(self) -> int:
        """The number ``n`` of columns (unit cone edges) of the piece."""
        return self.wrenches.shape[1]


def normal_wrenches(points: list[ContactPoint], lever: float) -> np.ndarray:
    """The unit-free normal wrenches ``(n_j, p_j × n_j / L)`` of the C_env points (k, 6), ``L`` the
    lever scale [m]: the same ranks as ``(n_j, p_j × n_j)`` in any unit of length.

    ``points`` are the problem's contact points (the force fingers among them are skipped) and
    ``lever`` is ``L`` (:func:`stability.scaling.lever_scale`).
    """
    rows = np.array([p.normal_wrench for p in points if p.in_env]).reshape(-1, 6)
    rows[:, 3:] /= lever
    return rows


def rank_tolerance(vectors: np.ndarray) -> float:
    """Absolute tolerance for ranks of the rows of ``vectors`` (relative to the longest)."""
    scale = float(np.max(np.linalg.norm(vectors, axis=1))) if len(vectors) else 1.0
    return RANK_RTOL * scale


class TooManyPieces(GrasplessError):
    """The decomposition of C_env has more pieces than the cap allows (``count`` of them, or more
    when the search stopped early; ``limit``: the cap).

    ``message``, ``field`` and ``source`` are as for :class:`GrasplessError`; :meth:`found` builds
    the usual message.
    """

    def __init__(self, message: str, field: str | None = None, source: str | None = None, count: int = 0,
                 limit: int = 0):
        self.count, self.limit = count, limit
        super().__init__(message, field, source)

    @classmethod
    def found(cls, count: int, limit: int, points: int, rank: int, exact: bool) -> TooManyPieces:
        """The error for ``count`` pieces (``exact``), or for more than ``limit`` of up to C(points, rank).

        ``points`` is the number of C_env contact points and ``rank`` the rank of their normal
        wrenches (the size of every basis), which bound the pieces by C(``points``, ``rank``).
        """
        what = f"{count}" if exact else f"more than {limit} (up to C({points}, {rank}) = {math.comb(points, rank)})"
        return cls(
            f"Expected at most {limit} candidate pieces of A, got {what} from {points} environment contact points: "
            f"use fewer contact points (a support polygon of k vertices gives C(k, 3) pieces: 32 give 4960) or "
            f"raise the cap (max_pieces=, graspless z --max-pieces)",
            "contacts", None, count, limit,
        )

    def within(self, prefix: str | None = None, source: str | None = None) -> TooManyPieces:
        """A :class:`TooManyPieces` copy (same ``count`` and ``limit``) whose field is nested under
        ``prefix`` and whose source is ``source`` (see :meth:`GrasplessError.within`)."""
        plain = GrasplessError(self.message, self.field, self.source).within(prefix, source)
        return TooManyPieces(self.message, plain.field, plain.source, self.count, self.limit)

    def __reduce__(self):
        return TooManyPieces, (self.message, self.field, self.source, self.count, self.limit)


def independent_bases(vectors: np.ndarray, limit: int | None = None) -> np.ndarray:
    """All maximal linearly independent subsets of the rows of ``vectors`` (the bases of their
    matroid), in lexicographic order, as rows of row indices (P, rank).

    The compiled depth-first search (:func:`stability._kernel.independent_bases`: Gram-Schmidt
    residuals, a branch cut when the rows left cannot complete a basis) explores with a looser
    tolerance and keeps the sets whose smallest singular value exceeds the strict one
    (σ_min <= every Gram-Schmidt residual, so none is missed): ``matrix_rank``'s criterion, as in
    the exhaustive reference, also at the tolerance's edge. More than ``limit`` bases raise
    :class:`TooManyPieces` as soon as the search finds them.
    """
    from ._kernel import independent_bases as search

    m = len(vectors)
    if m == 0:
        return np.zeros((1, 0), dtype=np.intp)
    strict = rank_tolerance(vectors)
    # The loose search may find a few sets that the strict test drops: stop only well past the cap.
    budget = 2**62 if limit is None else 2 * limit + 64
    found, complete, rank = search(np.ascontiguousarray(vectors, dtype=float), -1, strict / 10.0, strict, budget)
    if not complete:
        raise TooManyPieces.found(budget, limit, m, rank, exact=False)
    if limit is not None and len(found) > limit:
        raise TooManyPieces.found(len(found), limit, m, rank, exact=True)
    return found.astype(np.intp)


def extends_to_basis(vectors: np.ndarray, chosen: list[int]) -> bool:
    """Whether the rows ``chosen`` of ``vectors`` extend to one of the bases that
    :func:`independent_bases` lists: a maximal independent set of the rows whose smallest singular
    value exceeds the same strict tolerance. The rows of a pivoted QR of what the chosen rows leave
    unexplained complete them; the set found is then checked by its singular values, so that a
    True is exact and a False only means "not shown" (the caller enumerates the bases)."""
    import scipy.linalg  # here: only an equilibrium query needs it

    if not len(vectors):
        return not chosen
    strict = rank_tolerance(vectors)
    sigma = np.linalg.svd(vectors, compute_uv=False)
    rank = int((sigma > strict).sum())
    if len(chosen) > rank:
        return False
    basis = list(chosen)
    if len(basis) < rank:
        rest = [k for k in range(len(vectors)) if k not in set(chosen)]
        residual = vectors[rest]
        if chosen:
            q, _ = np.linalg.qr(vectors[chosen].T)
            residual = residual - (residual @ q) @ q.T
        _, _, pivots = scipy.linalg.qr(residual.T, mode="economic", pivoting=True)
        basis += [rest[k] for k in pivots[:rank - len(chosen)]]
    return len(basis) == rank and bool(np.linalg.svd(vectors[basis], compute_uv=False).min() > strict)


def rigid_basis(points: list[ContactPoint]) -> tuple[int, ...]:
    """The one "basis" of ``pieces = "rigid"``: every C_env point (indices in the order they
    appear among the C_env points of ``points``), so that the single piece is the Minkowski sum
    of all the contacts' cones."""
    return tuple(range(sum(p.in_env for p in points)))


def build_pieces(points: list[ContactPoint], bases: list[tuple[int, ...]]) -> list[Piece]:
    """Assemble W_i C_i and J_iᵀ C_i of each basis of C_env together with all of C_rob.

    ``bases`` index the C_env points in the order they appear in ``points``.
    """
    env = [i for i, p in enumerate(points) if p.in_env]
    rob = [i for i, p in enumerate(points) if not p.in_env]
    rob_blocks = [points[i].jacobian.T @ points[i].edges for i in rob]
    rows = sum(b.shape[0] for b in rob_blocks)
    tau = np.concatenate([points[i].torque for i in rob]) if rob else np.zeros(0)
    pieces = []
    for basis in bases:
        members = tuple(env[j] for j in basis) + tuple(rob)
        wrenches = np.hstack([points[i].wrench_edges for i in members]) if members else np.zeros((6, 0))
        n_env = sum(points[i].edges.shape[1] for i in members[: len(basis)])
        torque_map = np.zeros((rows, wrenches.shape[1]))
        r, c = 0, n_env
        for block in rob_blocks:
            torque_map[r : r + block.shape[0], c : c + block.shape[1]] = block
            r, c = r + block.shape[0], c + block.shape[1]
        pieces.append(Piece(members, wrenches, torque_map, tau))
    return pieces


def ray_lp(
    piece: Piece, known_wrench: np.ndarray, direction: np.ndarray, scaling: LpScaling
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The LP of Eq. (12) for one piece and one ray ``l_i``, over ``x = (k, z')``::

        max z'   s.t.   R [W C; Jᵀ C] k − z' R [l_i; 0] = R [−Q_known; τ] / s,   k >= 0,  z' >= 0,

    scaled to be unit-free (:mod:`stability.scaling`): ``z_ij = s c_i z'``. Returns ``(cost, A, rhs)``
    with equality rows ``A x = rhs``.

    ``piece`` is the piece ``j`` (its ``W C``, ``Jᵀ C`` and ``τ``); ``known_wrench`` Q_known
    [N, N·m] (6,), in the object frame at the COM; ``direction`` the ray ``l_i`` (6,) of the
    disturbance direction; ``scaling`` the problem's :class:`stability.scaling.LpScaling` (``R``
    and ``s``).
    """
    n = piece.size
    a = np.zeros((6 + len(piece.torque), n + 1))
    a[:, :n] = normalize_columns(scaling.rows(np.vstack([piece.wrenches, piece.torque_map])))
    a[:6, n] = -scaling.direction(direction)[0]
    cost = np.zeros(n + 1)
    cost[n] = 1.0
    return cost, a, scaling.rhs(np.concatenate([-known_wrench, piece.torque]))


def union_matrix(points: list[ContactPoint]) -> tuple[np.ndarray, np.ndarray, list[slice]]:
    """The edges of every contact point side by side: ``A = [W C; Jᵀ C]`` (6 + r, n), with the
    torque rows of the force fingers, their torques τ (r,), and each point's column slice.

    ``points`` are the contact points, in the order of the columns.
    """
    rob = [p for p in points if not p.in_env]
    rows = 6 + sum(p.jacobian.shape[1] for p in rob)
    a = np.zeros((rows, sum(p.edges.shape[1] for p in points)))
    slices, col, row = [], 0, 6
    for p in points:
        s = p.edges.shape[1]
        a[:6, col : col + s] = p.wrench_edges
        if not p.in_env:
            r = p.jacobian.shape[1]
            a[row : row + r, col : col + s] = p.jacobian.T @ p.edges
            row += r
        slices.append(slice(col, col + s))
        col += s
    tau = np.concatenate([p.torque for p in rob]) if rob else np.zeros(0)
    return a, tau, slices
