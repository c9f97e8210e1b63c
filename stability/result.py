"""What an evaluation of the stability measure returns."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .contacts import ContactPoint
from .internal_force import InternalForceCheck
from .pieces import Pieces


def z_to_json(z: float | None) -> float | str | None:
    """``z`` for JSON: a number, ``"inf"`` / ``"-inf"``, or None (nan or None: not evaluated or
    infeasible). :func:`z_from_json` reads it back."""
    if z is None or math.isnan(z):
        return None
    if math.isinf(z):
        return "inf" if z > 0 else "-inf"
    return float(z)


def z_from_json(value: float | str | None) -> float | None:
    """``value``, a JSON z (a number, ``"inf"``, ``"-inf"`` or None), as a float; None stays None."""
    if value is None:
        return None
    if value == "inf":
        return math.inf
    return -math.inf if value == "-inf" else float(value)


@dataclass(frozen=True, eq=False)
class BatchResult:
    """What :func:`stability.evaluate_batch` answers for B known wrenches of one layout, row by row.

    ``z`` (B,) is each row's z (nan where infeasible; inf where unbounded); under a threshold it is
    exact only where ``exact`` says so, else a bound that answered the query: at most z when
    ``meets_threshold`` is False, at least the threshold when True. ``feasible`` (B,) is whether the
    undisturbed motion is possible; ``meets_threshold`` (B,) is None without a threshold;
    ``lp_solves`` counts the kernel's LPs over the whole batch.
    """

    z: np.ndarray
    feasible: np.ndarray
    exact: np.ndarray
    meets_threshold: np.ndarray | None
    lp_solves: int

    def __len__(self) -> int:
        return len(self.z)


@dataclass(frozen=True, eq=False)
class Result:
    """The stability measure z of a problem and how it was reached.

    ``z`` is ``min_i z_i`` (Eq. 11): the M⁻¹-weighted radius of the largest disturbance the
    contacts resist without changing the motion, ``z_i`` measured along each ray by the rule
    ``pieces_rule``; ``math.inf`` when every direction is unbounded, ``nan`` when infeasible.
    ``feasible`` is False when no piece holds the undisturbed equilibrium: quasi-static
    manipulation is impossible even with no disturbance.

    ``direction_values`` are the ``z_i`` per disturbance direction (N,), ``inf`` where unbounded
    (``nan`` when infeasible). They are exact where the (N,) bools ``direction_exact`` are True;
    elsewhere a lower bound that the pruned search proved to be at least z (ask
    ``evaluate(..., per_direction=True)`` for every value). ``directions`` are the rays
    ``l_i = M^½ u_i`` (N, 6) [N, N·m]; ``limiting_direction`` is the index ``i`` of the smallest
    ``z_i`` (None when infeasible or unbounded), and ``limiting_disturbance`` the disturbing
    wrench ``Q_dist = −z l_i`` [N, N·m] at the limit (Eq. 9), or None.

    ``points`` are the contact points the LPs use (surfaces expanded into representative
    points); ``pieces`` the admissible pieces (those holding the equilibrium), as indices into
    ``points``; ``candidate_pieces`` how many pieces the decomposition of C_env produced before
    the equilibrium test (1 under ``"rigid"``). ``pieces_rule`` is how each ray was measured:
    :class:`stability.Pieces` ``UNION``, ``ADMISSIBLE`` or ``RIGID``. ``method`` is the backend
    that computed it (``"fast"`` or ``"brute_force"``), ``lp_solves`` the number of LP solves.

    ``threshold`` and ``meets_threshold``, for ``evaluate(problem, threshold=t)``, are t and
    whether z >= t. The search then stops as soon as the answer is known, so ``z`` is exact only
    when ``z_exact`` says so: when the answer is no, ``z`` is the value of a direction with
    z_i < t (an upper bound on z); when yes, it is a proven lower bound >= t. ``z_exact`` is
    whether ``z`` is the exact measure (always, without a threshold).

    ``internal_force_unbounded`` (computed on first access) is True when the contacts admit a
    nonzero ``k >= 0`` with ``W C k = 0`` and ``Jᵀ C k = 0``: they can squeeze the object with
    an unbounded internal force (the paper's "excessive internal force").
    """

    z: float
    feasible: bool
    direction_values: np.ndarray
    directions: np.ndarray
    limiting_direction: int | None
    limiting_disturbance: np.ndarray | None
    points: tuple[ContactPoint, ...]
    pieces: tuple[tuple[int, ...], ...]
    candidate_pieces: int
    method: str
    lp_solves: int
    direction_exact: np.ndarray
    pieces_rule: Pieces = Pieces.UNION
    threshold: float | None = None
    meets_threshold: bool | None = None
    z_exact: bool = True
    internal_force_check: Callable[[], bool] = field(default=InternalForceCheck(()), repr=False)

    @cached_property
    def internal_force_unbounded(self) -> bool:
        """Whether the contacts admit an unbounded internal (squeezing) force."""
        return bool(self.internal_force_check())

    @property
    def unbounded(self) -> bool:
        """True when z = +inf (e.g. force closure)."""
        return self.feasible and math.isinf(self.z)

    def to_dict(self) -> dict:
        """A JSON-ready summary (``z`` is a number, ``"inf"``, or None when infeasible)."""

        return {
            "feasible": self.feasible,
            "z": z_to_json(self.z),
            "limiting_direction": self.limiting_direction,
            "limiting_disturbance": None
            if self.limiting_disturbance is None
            else [float(x) for x in self.limiting_disturbance],
            "direction_values": [z_to_json(float(x)) for x in self.direction_values],
            "direction_exact": [bool(x) for x in self.direction_exact],
            "pieces": len(self.pieces),
            "candidate_pieces": self.candidate_pieces,
            "pieces_rule": self.pieces_rule.value,
            "points": len(self.points),
            "internal_force_unbounded": self.internal_force_unbounded,
            "method": self.method,
            "lp_solves": self.lp_solves,
            **(
                {}
                if self.threshold is None
                else {"threshold": self.threshold, "meets_threshold": self.meets_threshold, "z_exact": self.z_exact}
            ),
        }


def summarize(
    values: np.ndarray,
    directions: np.ndarray,
    points: list[ContactPoint],
    pieces: list[tuple[int, ...]],
    candidate_pieces: int,
    internal_force_check: Callable[[], bool],
    method: str,
    lp_solves: int,
    exact: np.ndarray | None = None,
    rule: Pieces = Pieces.UNION,
    limit: int | None = None,
) -> Result:
    """Build a :class:`Result` from the per-direction values ``z_i`` (empty ``pieces``: infeasible).

    ``exact``, (N,) bools, flags which ``values`` are exact (default: all); z is their minimum,
    which the caller guarantees to be the minimum over all directions.

    ``values`` are the ``z_i`` per direction (N,), ``inf`` where unbounded (ignored when
    infeasible), and ``directions`` the rays ``l_i`` (N, 6) [N, N·m]; ``points`` are the contact
    points the LPs used, ``pieces`` the admissible pieces as tuples of indices into ``points``,
    and ``candidate_pieces`` how many pieces the decomposition of C_env produced.
    ``internal_force_check`` is the deferred check behind :attr:`Result.internal_force_unbounded`;
    ``method`` the backend's name (``"fast"`` or ``"brute_force"``); ``lp_solves`` the number of
    LP solves; ``rule`` how the rays were measured (:class:`stability.Pieces`, default
    ``UNION``); ``limit``, when the caller knows it, the index of the least exact value (the first
    of equals), else it is found here.
    """
    feasible = bool(pieces)
    exact = np.ones(len(directions), bool) if exact is None else exact
    if not feasible:
        values = np.full(len(directions), math.nan)
        z, limit, disturbance = math.nan, None, None
    elif not exact.any():  # a threshold query answered by bounds alone
        z, limit, disturbance = math.nan, None, None
    else:
        if limit is None:
            limit = int(np.argmin(np.where(exact, values, math.inf)))
        z = float(values[limit])
        if math.isinf(z):
            limit, disturbance = None, None
        else:
            disturbance = -z * directions[limit] + 0.0  # + 0.0: no negative zeros in reports
    return Result(
        z=z,
        feasible=feasible,
        direction_values=values,
        directions=directions,
        limiting_direction=limit,
        limiting_disturbance=disturbance,
        points=tuple(points),
        pieces=tuple(pieces),
        candidate_pieces=candidate_pieces,
        method=method,
        lp_solves=lp_solves,
        direction_exact=exact,
        pieces_rule=rule,
        internal_force_check=internal_force_check,
    )
