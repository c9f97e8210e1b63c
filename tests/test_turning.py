"""The turning lower bound (planner.geometry.turning): hand-derived cases, the grown footprints of
the shipped scenarios, and the bound against the turning of real plans (planned on budgets)."""

import dataclasses
import itertools
import math

import numpy as np
import pytest
from conftest import ROOT

from planner import build_model, load_any_scenario, plan
from planner.geometry.turning import (
    angle_between,
    grown_polygon,
    inscribed_radius,
    min_turning,
    obstacle_polygons,
    passable,
    plan_file_legs,
    plan_legs,
    plan_turning_bound,
)

SCENARIOS = ROOT / "examples" / "scenarios"
WALL = np.array([[0.9, -1.0], [1.1, -1.0], [1.1, 1.0], [0.9, 1.0]])  # a thin wall across the x axis at x = 1


def rounded_corner_route(start, corner, radius):
    """The direction [rad] from ``start`` of the line tangent (on its far side) to the circle of
    ``radius`` about ``corner``: the heading of a taut path round a grown corner."""
    dx, dy = corner[0] - start[0], corner[1] - start[1]
    return math.atan2(abs(dy), dx) + math.asin(radius / math.hypot(dx, dy))


def polyline_turning(points, start_heading, goal_heading):
    """The turning [rad] of the polyline through ``points`` between the two headings."""
    d = [math.atan2(b[1] - a[1], b[0] - a[0]) for a, b in itertools.pairwise(points)]
    return sum(angle_between(a, b) for a, b in zip([start_heading, *d], [*d, goal_heading]))


def test_angle_between():
    assert angle_between(0.0, 0.0) == 0.0
    assert angle_between(0.1, -0.1) == pytest.approx(0.2)
    assert angle_between(math.pi - 0.1, -math.pi + 0.1) == pytest.approx(0.2)  # across ±π
    assert angle_between(0.0, math.pi) == pytest.approx(math.pi)
    assert angle_between(0.0, 5 * math.pi / 2) == pytest.approx(math.pi / 2)


@pytest.mark.parametrize("goal, heading, expected", [
    ((1, 0), 0.0, 0.0),  # straight ahead
    ((1, 0), math.pi, math.pi),  # straight on, then turned round: π
    ((-1, 0), 0.0, 2 * math.pi),  # behind, the same heading: a half turn out and back
    ((2, 1), 0.0, 2 * math.atan2(1, 2)),  # a lateral offset: onto the chord and off it again
    ((2, -1), 0.0, 2 * math.atan2(1, 2)),
    ((0, 1), math.pi / 2, math.pi / 2),  # to the left, arriving heading left
    ((0, 1), -math.pi / 2, 3 * math.pi / 2),  # to the left, arriving heading right: π/2 then π
])
def test_no_obstacles(goal, heading, expected):
    assert min_turning((0, 0), 0.0, goal, heading) == pytest.approx(expected, abs=1e-12)


def test_same_point_turns_in_place():
    assert min_turning((0.3, 0.4), 0.2, (0.3, 0.4), -2.0) == pytest.approx(2.2)
    assert min_turning((0.3, 0.4), 3.0, (0.3, 0.4), -3.0) == pytest.approx(2 * math.pi - 6.0)


def test_wall_forces_four_bends():
    """Round the wall's top (or bottom: symmetric): onto the line to its corner (0.9, 1) at α =
    atan2(1, 0.9), α back to 0 along its top, α down from (1.1, 1) and α back onto heading 0."""
    alpha = math.atan2(1.0, 0.9)
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [WALL]) == pytest.approx(4 * alpha)
    # arriving turned round: the last bend π - α instead of α
    assert min_turning((0, 0), 0.0, (2, 0), math.pi, [WALL]) == pytest.approx(3 * alpha + math.pi - alpha)
    # the wall's corners given in any order, with a point inside: the same polygon
    mixed = np.vstack([WALL[[2, 0, 3, 1]], [[1.0, 0.0]]])
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [mixed]) == pytest.approx(4 * alpha)


def test_bounds_cut_the_shorter_way_round():
    """A wall reaching up to y = 0.5 only: over its top 4·atan2(0.5, 0.9); with the bounds' top at
    y = 0.4 the top route leaves the bounds and the path goes under, 4·atan2(1, 0.9); bounds
    that the wall spans leave no path."""
    wall = WALL.copy()
    wall[2:, 1] = 0.5
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [wall]) == pytest.approx(4 * math.atan2(0.5, 0.9))
    bounds = np.array([[-1.0, 3.0], [-2.0, 0.4]])
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [wall], bounds) == pytest.approx(4 * math.atan2(1.0, 0.9))
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [WALL], np.array([[-1.0, 3.0], [-0.9, 0.9]])) == math.inf
    # a bound the whole way along the path (the path on the boundary) is no obstacle
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [], np.array([[0.0, 2.0], [0.0, 1.0]])) == 0.0


def test_touching_and_holding_obstacles():
    """A path along an obstacle's edge is free; an obstacle holding the start is left out."""
    below = np.array([[0.0, -1.0], [2.0, -1.0], [2.0, 0.0], [0.0, 0.0]])  # its top edge is the path
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [below]) == 0.0
    holding = np.array([[-0.5, -0.5], [0.5, -0.5], [0.5, 0.5], [-0.5, 0.5]])
    assert min_turning((0, 0), 0.0, (2, 0), 0.0, [holding]) == 0.0


def test_bound_below_random_free_polylines():
    """Every collision-free polyline with two random bends round the wall turns at least the bound."""
    bound = min_turning((0, 0), 0.0, (2, 0), 0.3, [WALL])
    rng = np.random.default_rng(7)
    seen = 0
    for _ in range(4000):
        a, b = rng.uniform([-1, -2], [3, 2], size=(2, 2))
        points = [(0.0, 0.0), tuple(a), tuple(b), (2.0, 0.0)]
        if any(_crosses_wall(p, q) for p, q in itertools.pairwise(points)):
            continue
        seen += 1
        assert polyline_turning(points, 0.0, 0.3) >= bound - 1e-12
    assert seen > 100


def _crosses_wall(p, q, n=200):
    t = np.linspace(0, 1, n)[:, None]
    x = np.asarray(p) + t * (np.asarray(q) - np.asarray(p))
    return bool(np.any((x[:, 0] > 0.9) & (x[:, 0] < 1.1) & (x[:, 1] > -1) & (x[:, 1] < 1)))


def test_grown_polygon_is_inside_the_minkowski_sum():
    """Its corners are exactly r from the square; its area is the grown square's (a² + 4ar + πr²)
    less the chords' segments, and its edges along the square's sides are the exact offsets."""
    square = np.array([[0, 0], [1, 0], [1, 1], [0, 1]], dtype=float)
    r = 0.2
    grown = grown_polygon(square, r)
    distance = np.hypot(np.clip(grown[:, 0], 0, 1) - grown[:, 0], np.clip(grown[:, 1], 0, 1) - grown[:, 1])
    assert np.allclose(distance, r, atol=1e-12)
    area = 0.5 * abs(np.dot(grown[:, 0], np.roll(grown[:, 1], -1)) - np.dot(grown[:, 1], np.roll(grown[:, 0], -1)))
    exact = 1 + 4 * r + math.pi * r * r
    chords = 4 * 4 * 0.5 * r * r * (math.pi / 8 - math.sin(math.pi / 8))  # 4 corners of 4 chords each
    assert area == pytest.approx(exact - chords, rel=1e-12)
    assert grown[:, 0].min() == pytest.approx(-r) and grown[:, 1].max() == pytest.approx(1 + r)


def test_push_around_wall_footprint_and_bound():
    """The 0.2 m box keeps its COM 0.1 m off the wall (x 0.45 .. 0.55, y ±0.5): grown to x 0.35 ..
    0.65, y ±0.6 with rounded corners. Straight ahead from (0, 0) to (1, 0): four tangent turns
    round the corner circles of radius 0.1 about (0.45, ±0.5), 4·(atan2(0.5, 0.45) + asin(0.1 / d))
    = 3.9488 rad exactly, a little less on the grown polygon's chords."""
    sc = load_any_scenario(SCENARIOS / "push_around_wall.toml")
    assert inscribed_radius(sc) == pytest.approx(0.1) and passable(sc) == [False]
    (grown,) = obstacle_polygons(sc)
    assert np.allclose(grown.min(axis=0), [0.35, -0.6]) and np.allclose(grown.max(axis=0), [0.65, 0.6])
    exact = 4 * rounded_corner_route((0, 0), (0.45, 0.5), 0.1)
    assert exact == pytest.approx(3.94877, abs=1e-5)
    bound = plan_turning_bound(sc, [((0, 0, 0), (1, 0, 0))])
    assert exact - 0.02 <= bound <= exact
    # the placement on +x pushes along -x: from yaw 0 the box is pushed away from the goal, turned round twice
    assert plan_turning_bound(sc, [((0, 0, math.pi), (1, 0, math.pi))]) == pytest.approx(2 * math.pi)


def test_push_around_wall_plan_turns_at_least_the_bound():
    sc = load_any_scenario(SCENARIOS / "push_around_wall.toml")
    model = build_model(sc)
    for strategy in ("bottleneck", "length"):
        result = plan(sc, model=model, seed=1, budget=3000, time_limit=30.0, strategy=strategy)
        assert result.solved
        legs = plan_legs(sc, result.segments)
        written = np.array(plan_file_legs(result.to_dict()))  # the plan file's poses, rounded to 1e-9
        assert written.shape == np.array(legs).shape
        assert np.allclose(np.array(legs)[..., :2], written[..., :2], atol=1e-6)
        assert all(angle_between(a, b) < 1e-6 for a, b in zip(np.ravel(np.array(legs)[..., 2]), np.ravel(written[..., 2])))
        assert legs[0][0][:2] == pytest.approx(sc.start[:2])
        bound = plan_turning_bound(sc, legs)
        assert 0.0 <= bound <= result.terms.turning + 1e-9


def test_push_up_ramp_terrain_is_passable_live_and_an_obstacle_on_the_table():
    """Live, the ramps and the platform are terrain the box goes over: no obstacle, bound 0 for the
    straight route. On the z table they are obstacles (x 0.6 .. 2.09, y ±0.35, grown by 0.1), and the
    route round them turns at least twice the tangent angles at their near and far corners."""
    live = load_any_scenario(SCENARIOS / "push_up_ramp.toml")
    assert passable(live) == [True, True, True] and obstacle_polygons(live) == []
    assert plan_turning_bound(live, [((0, 0, 0), (2.5, 0, 0))]) == pytest.approx(0.0, abs=1e-12)
    table = dataclasses.replace(live, stability="table")
    assert passable(table) == [False] * 3 and len(obstacle_polygons(table)) == 3
    exact = 2 * rounded_corner_route((0, 0), (0.6, 0.35), 0.1) + 2 * rounded_corner_route((0, 0), (0.409321, 0.35), 0.1)
    assert exact == pytest.approx(3.13348, abs=1e-5)
    bound = plan_turning_bound(table, [((0, 0, 0), (2.5, 0, 0))])
    assert exact - 0.02 <= bound <= exact
    result = plan(table, model=build_model(table), seed=1, budget=2000, time_limit=30.0)
    assert result.solved and bound <= plan_turning_bound(table, plan_legs(table, result.segments)) + 1e-9
    assert plan_turning_bound(table, plan_legs(table, result.segments)) <= result.terms.turning


def test_legs_cut_at_replacements():
    """Two legs where the pusher is re-placed: each bounded on its own, headings from the placement."""
    sc = load_any_scenario(SCENARIOS / "narrow_gap.toml")  # placements -x (heading +x), -y (+y), +y (-y)
    segment = dataclasses.make_dataclass("S", ["poses", "placement", "replaced"])
    legs = plan_legs(sc, [segment(np.array([[0, 0, 0], [0.5, 0, 0]]), 0, False),
                          segment(np.array([[0.5, 0, 0], [0.6, 0, 0]]), 0, False),
                          segment(np.array([[0.6, 0, 0], [0.6, 0.3, 0]]), 1, True)])
    assert legs == [((0, 0, 0), (0.6, 0, 0)), ((0.6, 0, math.pi / 2), (0.6, 0.3, math.pi / 2))]
