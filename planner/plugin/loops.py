"""Loops cut out of a path: a full turn that removing vertices cannot take away.

A Dubins motion between two vertices can circle once to reach a state just beside its start, and
OMPL's ``PathSimplifier.simplify`` runs its shortcuts only on metric spaces (a Dubins space is
not one), so such loops survive simplification. Here the path is sampled densely along its
motions; wherever the heading turns, from sample i to sample j, more than
:data:`LOOP_EXCESS` beyond the net change of heading (``sum(abs(Δθ)) > abs(wrap(θ_j − θ_i)) +
LOOP_EXCESS``), the direct motion from i to j is tried, and kept when valid and turning less.
"""

from __future__ import annotations

import math
from collections.abc import Callable

from planner.plugin.cost import MotionCost

#: [rad] The turning beyond the net change of heading that makes a stretch of path a loop.
LOOP_EXCESS = math.pi
#: Samples per motion (besides its ends) where a loop may be cut.
SAMPLES_PER_MOTION = 8
#: The most direct motions one call tries (each is a motion check).
MAX_TRIES = 48


def _wrap(angle: float) -> float:
    return math.remainder(angle, 2 * math.pi)


def dense_path(states: list[tuple], interpolate: Callable[[tuple, tuple, float], tuple]) -> list[tuple[tuple, bool]]:
    """(state values, whether it is a vertex of the path) along ``states``: each vertex, then
    :data:`SAMPLES_PER_MOTION` states of the motion to the next where both ends share their
    discrete value (a placement or a hold; a motion that changes it is not sampled).
    ``interpolate``, called as ``interpolate(a, b, t)``, gives the state values at fraction ``t`` of
    the motion from ``a`` to ``b``."""
    out: list[tuple[tuple, bool]] = []
    for a, b in zip(states, states[1:]):
        out.append((a, True))
        if a[3] == b[3]:
            out += [(interpolate(a, b, m / (SAMPLES_PER_MOTION + 1)), False) for m in range(1, SAMPLES_PER_MOTION + 1)]
    out.append((states[-1], True))
    return out


def turning_along(dense: list[tuple]) -> list[float]:
    """[rad] The heading's turning (the sum of abs(Δθ)) from the first state of ``dense`` to each (a change of
    the discrete value, a re-placement, turns nothing)."""
    total, out = 0.0, [0.0]
    for a, b in zip(dense, dense[1:]):
        if a[3] == b[3]:
            total += abs(_wrap(b[2] - a[2]))
        out.append(total)
    return out


def unloop(states: list[tuple], interpolate: Callable[[tuple, tuple, float], tuple],
           check: Callable[[tuple, tuple], tuple[bool, float, MotionCost]]) -> list[tuple] | None:
    """``states`` with its loops cut (see the module), or None when none was. ``interpolate`` is as
    in :func:`dense_path`; ``check``, called as ``check(a, b)``, gives (valid, margin, cost terms)
    of the motion from ``a`` to ``b`` (the search's, under its floor); at most :data:`MAX_TRIES`
    are asked. The path keeps its vertices outside the loops; a cut adds
    its two ends as vertices (a Dubins motion's pieces are Dubins motions: the rest is unchanged)."""
    if len(states) < 2:
        return None
    dense = dense_path(states, interpolate)
    values = [v for v, _ in dense]
    turning = turning_along(values)
    cuts: dict[int, int] = {}
    i, tries = 0, 0
    while i < len(dense) - 1 and tries < MAX_TRIES:
        for j in range(len(dense) - 1, i + 1, -1):
            excess = turning[j] - turning[i] - abs(_wrap(values[j][2] - values[i][2]))
            if excess <= LOOP_EXCESS:
                continue
            tries += 1
            valid, _, terms = check(values[i], values[j])
            if valid and terms.turning < turning[j] - turning[i] - LOOP_EXCESS / 2:
                cuts[i] = j
                i = j
                break
            if tries >= MAX_TRIES:
                break
        else:
            i += 1
    if not cuts:
        return None
    out, m = [], 0
    while m < len(dense):
        if m in cuts:
            out.append(values[m])
            m = cuts[m]
            continue
        if dense[m][1] or (out and m in cuts.values() and out[-1] is not values[m]):
            out.append(values[m])
        m += 1
    return out
