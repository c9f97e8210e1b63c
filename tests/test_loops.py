"""Loops cut out of a path (planner.plugin.loops): a full turn that removing vertices cannot take away."""

from __future__ import annotations

import math

import pytest

from planner.plugin.cost import MotionCost
from planner.plugin.loops import LOOP_EXCESS, SAMPLES_PER_MOTION, dense_path, turning_along, unloop


def lerp(a: tuple, b: tuple, t: float) -> tuple:
    """Straight-line interpolation, the heading turned the short way (a stand-in for the space's)."""
    return (a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]),
            a[2] + t * math.remainder(b[2] - a[2], 2 * math.pi), a[3])


def straight_check(a: tuple, b: tuple) -> tuple[bool, float, MotionCost]:
    """Every motion valid; it turns by its net change of heading."""
    return True, 1.0, MotionCost(math.dist(a[:2], b[:2]), abs(math.remainder(b[2] - a[2], 2 * math.pi)))


# along +x, then a full counter-clockwise circle of radius 0.1 back to (0.5, 0), then on to (1, 0)
LOOP = [(0.0, 0.0, 0.0, 0), (0.5, 0.0, 0.0, 0), (0.6, 0.1, math.pi / 2, 0), (0.5, 0.2, math.pi, 0),
        (0.4, 0.1, -math.pi / 2, 0), (0.5, 0.0, 0.0, 0), (1.0, 0.0, 0.0, 0)]


def total_turning(states):
    return turning_along([v for v, _ in dense_path(states, lerp)])[-1]


def test_the_dense_path_samples_each_motion_and_marks_the_vertices():
    dense = dense_path(LOOP, lerp)
    assert len(dense) == len(LOOP) + SAMPLES_PER_MOTION * (len(LOOP) - 1)
    assert [v for v, vertex in dense if vertex] == LOOP
    # a motion that changes the discrete value (a re-placement) is not sampled, and turns nothing
    replaced = dense_path([(0, 0, 0.0, 0), (1, 0, 1.0, 1)], lerp)
    assert len(replaced) == 2 and turning_along([v for v, _ in replaced]) == [0.0, 0.0]


def test_a_full_turn_is_cut_and_the_rest_of_the_path_kept():
    assert total_turning(LOOP) == pytest.approx(2 * math.pi)
    out = unloop(LOOP, lerp, straight_check)
    assert out is not None and out[0] == LOOP[0] and out[-1] == LOOP[-1]
    assert total_turning(out) < 1e-9  # the straight from (0.5, 0) is back
    assert all(s[1] == 0.0 for s in out)  # on the x axis: the loop is gone, nothing else moved


def test_a_path_without_loops_or_with_a_refused_cut_is_left_alone():
    straight = [(0.0, 0.0, 0.0, 0), (0.5, 0.0, 0.0, 0), (1.0, 0.5, math.pi / 2, 0)]  # a quarter turn: no loop
    assert unloop(straight, lerp, straight_check) is None
    assert unloop(LOOP, lerp, lambda a, b: (False, 0.0, MotionCost())) is None  # an obstacle in every cut
    calls = []

    def counted(a, b):
        calls.append((a, b))
        return False, 0.0, MotionCost()

    unloop(LOOP * 20, lerp, counted)
    assert 0 < len(calls) <= 48  # MAX_TRIES checks at most
    assert LOOP_EXCESS == pytest.approx(math.pi)
