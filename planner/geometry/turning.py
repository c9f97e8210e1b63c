"""A lower bound on the turning of push plans: the least total turning [rad] any planar path can
have between two poses (position, heading) among obstacles.

The turning of a path is the total variation of its heading, ``∫ |dθ|`` [rad]; the heading of a
push is the direction the object's COM moves (pushes only go forward: the pusher is behind), the
object's yaw plus the placement's heading offset. Dubins motions (straights and arcs of a radius
ρ) are planar paths with a curvature bound, so the least turning over *every* path, with point
turns allowed, bounds theirs from below.

**Free space.** The COM of a collision-free object keeps a distance of at least the object's
inscribed radius ``r`` about the COM (the least distance from the COM to a side face; half the
smallest horizontal side of a box) from every obstacle it cannot go over: the disc of radius
``r`` about the COM is inside the object's footprint. So the COM stays out of each obstacle
footprint ``F`` (its cross-section over the heights the object occupies, projected to the plane)
grown by ``r``, the Minkowski sum ``F ⊕ D(r)``, and inside the planning bounds (which bound the
COM itself, so they are not grown). Each grown footprint is replaced by the convex hull of points
on its boundary (the corners moved by ``r`` along normals sampled at most :data:`ARC_STEP` apart
across each corner's normal cone): a polygon inside ``F ⊕ D(r)``. Obstacles made smaller, or left
out, only enlarge the free space, and the least turning over a larger set of paths is smaller: the
bound stays a bound.

**Least turning.** Of a polyline with segment directions ``d_1 .. d_k`` from heading ``θ_0`` to
``θ_1`` the turning is ``|θ_0 - d_1| + Σ |d_i - d_{i+1}| + |d_k - θ_1|``, each term the angle
between two directions in [0, π]; a smooth path's inscribed polylines turn no more than the path.
A bend at a free point can be cut by a chord between its two segments without adding turning (the
chord's direction lies between theirs), so some least-turning polyline bends only at obstacle
corners (the free space's reflex vertices), at the start or at the goal. It is found exactly by
Dijkstra's algorithm over the states (corner, segment that arrives there) of the visibility graph,
the cost of a transition the angle between the arriving and the leaving segment, plus the turn
from the start heading onto the first segment and from the last segment onto the goal heading.

Everything is in metres and radians, in the world's x, y plane.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Iterable, Sequence
from typing import Any

import numpy as np
from scipy.spatial import ConvexHull, QhullError

#: [rad] the largest angle between two normals sampled across a grown corner: the grown polygon's
#: chords there lie within ``r (1 - cos(ARC_STEP / 2))`` = 0.019 r of the true arc, inside it.
ARC_STEP = math.pi / 8
#: Relative tolerance (of the scene's size) by which obstacles are shrunk for the visibility tests
#: (a segment may run along an obstacle's edge) and poses touching an obstacle are let through.
REL_TOL = 1e-9
#: Horizontal side faces of the object and inclined faces of obstacles: ``abs(n_z)`` within this of 0 or 1.
FACE_TOL = 1e-6

Pose = Sequence[float]  # (x [m], y [m], heading [rad])
Leg = tuple[Pose, Pose]  # (start pose, end pose) of a plan's piece between re-placements


def angle_between(a: float, b: float) -> float:
    """The angle [rad] from direction ``a`` to direction ``b`` [rad], unsigned: in [0, π]."""
    d = (b - a) % (2 * math.pi)
    return min(d, 2 * math.pi - d)


def grown_polygon(footprint: np.ndarray, radius: float, arc_step: float = ARC_STEP) -> np.ndarray:
    """The convex polygon (k x 2, counter-clockwise) inscribed in the convex ``footprint`` (m x 2
    [m], any order) grown by a disc of ``radius`` [m]: each corner ``v`` becomes the points
    ``v + radius·(cos φ, sin φ)`` for angles φ across the corner's normal cone, at most
    ``arc_step`` [rad] apart (both cone edges included, so the grown edges are exact)."""
    points = np.asarray(footprint, dtype=float)
    hull = ConvexHull(points)
    corners = points[hull.vertices]  # counter-clockwise for 2D hulls
    if radius <= 0:
        return corners
    out = []
    m = len(corners)
    for i in range(m):
        prev, v, nxt = corners[i - 1], corners[i], corners[(i + 1) % m]
        e_in, e_out = v - prev, nxt - v
        a0 = math.atan2(-e_in[0], e_in[1])  # outward normal of the edge into v (right of a CCW edge)
        a1 = math.atan2(-e_out[0], e_out[1])
        span = (a1 - a0) % (2 * math.pi)
        steps = max(1, math.ceil(span / arc_step))
        for s in range(steps + 1):
            phi = a0 + span * s / steps
            out.append(v + radius * np.array([math.cos(phi), math.sin(phi)]))
    return np.asarray(out)


def _halfplanes(polygon: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``(normals, offsets)`` of a counter-clockwise convex ``polygon``: its interior is
    ``normals @ x < offsets`` (outward unit normals)."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    lengths = np.linalg.norm(edges, axis=1)
    keep = lengths > 0
    normals = np.stack([edges[keep, 1], -edges[keep, 0]], axis=1) / lengths[keep, None]
    return normals, np.einsum("ij,ij->i", normals, polygon[keep])


def _blocked(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, tol: float) -> np.ndarray:
    """(n x n) whether the segment from ``points[i]`` to ``points[j]`` meets the interior of the
    convex polygon ``normals @ x < offsets - tol`` in more than a point."""
    f = points @ normals.T - (offsets - tol)  # (n, K): < 0 inside each half-plane
    a = f[:, None, :]  # at t = 0 (from i)
    b = f[None, :, :]  # at t = 1 (to j)
    both_in, both_out = (a < 0) & (b < 0), (a >= 0) & (b >= 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = np.where(both_in | both_out, 0.0, a / (a - b))
    lower = np.where(both_out, np.inf, np.where((a >= 0) & (b < 0), t, 0.0)).max(axis=2)
    upper = np.where(both_out, -np.inf, np.where((a < 0) & (b >= 0), t, 1.0)).min(axis=2)
    return upper - lower > 1e-12


def _inside(points: np.ndarray, normals: np.ndarray, offsets: np.ndarray, tol: float) -> np.ndarray:
    """(n,) whether each of ``points`` is in the polygon ``normals @ x < offsets - tol``."""
    return np.all(points @ normals.T < offsets - tol, axis=1)


def min_turning(start: Sequence[float], start_heading: float, goal: Sequence[float], goal_heading: float,
                obstacles: Iterable[np.ndarray] = (), bounds: np.ndarray | None = None) -> float:
    """The least total turning [rad] of a planar path from ``start`` (x, y) [m] with heading
    ``start_heading`` [rad] to ``goal`` with heading ``goal_heading``, outside the convex polygons
    ``obstacles`` (each k x 2 [m], any order, touching allowed) and inside ``bounds``
    ([[x_min, x_max], [y_min, y_max]] [m]; None: unbounded). Headings are directions of motion.

    Exact for polylines that bend only at the obstacles' corners (see the module): Dijkstra over
    (corner, arriving segment). An obstacle that holds the start or the goal in its interior is
    left out (the bound stays one), and the bounds are widened to hold both; ``math.inf`` when no
    path exists.
    """
    s, g = np.asarray(start, dtype=float)[:2], np.asarray(goal, dtype=float)[:2]
    polygons = [np.asarray(p, dtype=float)[ConvexHull(np.asarray(p, dtype=float)).vertices] for p in obstacles]
    span = [s, g, *polygons] + ([] if bounds is None else [np.asarray(bounds, dtype=float).T])
    scale = float(np.ptp(np.vstack(span), axis=0).max()) or 1.0
    tol = REL_TOL * scale
    planes = [_halfplanes(p) for p in polygons]
    keep = [not _inside(np.array([s, g]), n, c, tol).any() for n, c in planes]
    polygons = [p for p, k in zip(polygons, keep) if k]
    planes = [pl for pl, k in zip(planes, keep) if k]
    if np.linalg.norm(g - s) <= tol:
        return angle_between(start_heading, goal_heading)  # any loop turns at least π: see the tests
    corners = np.vstack(polygons) if polygons else np.zeros((0, 2))
    if bounds is not None:
        low = np.minimum(np.asarray(bounds, dtype=float)[:, 0], np.minimum(s, g)) - tol
        high = np.maximum(np.asarray(bounds, dtype=float)[:, 1], np.maximum(s, g)) + tol
        corners = corners[np.all((corners >= low) & (corners <= high), axis=1)]
    for n, c in planes:  # corners inside another obstacle are no bends
        corners = corners[~_inside(corners, n, c, tol)]
    points = np.vstack([s, g, corners])  # node 0 the start, node 1 the goal
    count = len(points)
    visible = ~np.eye(count, dtype=bool)
    for n, c in planes:
        visible &= ~_blocked(points, n, c, tol)
    delta = points[None, :, :] - points[:, None, :]
    direction = np.arctan2(delta[..., 1], delta[..., 0])  # (i, j): of the segment i -> j
    best = math.inf
    dist = np.full((count, count), math.inf)
    heap: list[tuple[float, int, int]] = []
    for j in np.flatnonzero(visible[0]):
        cost = angle_between(start_heading, direction[0, j])
        dist[0, j] = cost
        heap.append((cost, 0, int(j)))
    heapq.heapify(heap)
    while heap:
        cost, i, j = heapq.heappop(heap)
        if cost >= best:
            break
        if cost > dist[i, j]:
            continue
        if j == 1:
            best = min(best, cost + angle_between(direction[i, j], goal_heading))
        ks = np.flatnonzero(visible[j])
        turn = np.abs((direction[j, ks] - direction[i, j] + math.pi) % (2 * math.pi) - math.pi)
        new = cost + turn
        better = new < dist[j, ks]
        for k, c in zip(ks[better], new[better]):
            dist[j, k] = c
            heapq.heappush(heap, (float(c), j, int(k)))
    return best


def inscribed_radius(scenario: Any) -> float:
    """[m] The least distance from the COM of the ``scenario``'s object to its side faces (vertical
    faces in the object frame): the disc of this radius about the COM is inside the object's
    footprint; half the smallest horizontal side for a box."""
    shape = scenario.object.shape
    side = np.abs(shape.facet_normals[:, 2]) < FACE_TOL
    return float(max(0.0, (-shape.facet_offsets[side]).min()))


def _slab_footprint(vertices: np.ndarray, low: float, high: float) -> np.ndarray | None:
    """The projection to the plane (k x 2 [m]) of the convex hull of ``vertices`` (m x 3 [m], world)
    cut to the heights ``low`` .. ``high`` [m]; None where the cut is empty or flat."""
    z = vertices[:, 2]
    points = [vertices[(z >= low) & (z <= high)]]
    for level in (low, high):  # where the segments between two corners cross the cut's planes
        a, b = np.triu_indices(len(vertices), 1)
        za, zb = z[a], z[b]
        cross = (za - level) * (zb - level) < 0
        t = (level - za[cross]) / (zb[cross] - za[cross])
        points.append(vertices[a[cross]] + t[:, None] * (vertices[b[cross]] - vertices[a[cross]]))
    flat = np.vstack(points)[:, :2]
    if len(flat) < 3:
        return None
    try:
        return flat[ConvexHull(flat).vertices]
    except QhullError:  # the cut is a segment or a point: nothing blocks
        return None


def _world_vertices(obstacle: Any) -> np.ndarray:
    """The corners [m] (m x 3) of ``obstacle`` (a :class:`robots.environment.Obstacle`) in the world."""
    return obstacle.shape.vertices @ np.asarray(obstacle.pose.rotation).T + np.asarray(obstacle.pose.translation)


def passable(scenario: Any) -> list[bool]:
    """Whether the object may be on each obstacle of the ``scenario``'s environment (so the bound
    leaves it out). Only the live model (``stability = "live"``) puts the object on terrain; there
    an obstacle is passable when it has an inclined upward face (a ramp), when its top is at most
    the object's height above the table, or when it touches a passable obstacle whose top is at
    most the object's height below its own (a platform a ramp leads to), transitively. The z table
    collides with every obstacle: none is passable."""
    obstacles = scenario.environment.obstacles
    if scenario.stability != "live":
        return [False] * len(obstacles)
    table = scenario.environment.table.height
    height = float(np.ptp(scenario.object.shape.vertices[:, 2]))
    tops = [float(_world_vertices(o)[:, 2].max()) - table for o in obstacles]
    out = []
    for o, top in zip(obstacles, tops):
        nz = (o.shape.facet_normals @ np.asarray(o.pose.rotation).T)[:, 2]
        out.append(bool(np.any((nz > FACE_TOL) & (nz < 1 - FACE_TOL))) or top <= height)
    feet = [_slab_footprint(_world_vertices(o), -math.inf, math.inf) for o in obstacles]
    changed = True
    while changed:
        changed = False
        for i, (foot, top) in enumerate(zip(feet, tops)):
            if out[i] or foot is None:
                continue
            for j, other in enumerate(feet):
                if out[j] and other is not None and top <= tops[j] + height and _touch(foot, other, 1e-6 * height):
                    out[i] = changed = True
                    break
    return out


def _touch(a: np.ndarray, b: np.ndarray, tol: float) -> bool:
    """Whether the convex polygons ``a`` and ``b`` (k x 2 [m]) overlap or lie within ``tol`` [m]:
    no separating axis among their edges' normals (the test for convex polygons)."""
    for poly in (a, b):
        edges = np.roll(poly, -1, axis=0) - poly
        normals = np.stack([edges[:, 1], -edges[:, 0]], axis=1)
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        pa, pb = a @ normals.T, b @ normals.T
        if np.any((pa.min(axis=0) > pb.max(axis=0) + tol) | (pb.min(axis=0) > pa.max(axis=0) + tol)):
            return False
    return True


def obstacle_polygons(scenario: Any, arc_step: float = ARC_STEP) -> list[np.ndarray]:
    """The grown footprints (k x 2 [m] each, counter-clockwise) the COM of the ``scenario``'s object
    (a push :class:`planner.scenarios.push.Scenario`) can never enter: each obstacle it cannot be
    on (:func:`passable`), cut to the heights the upright object may occupy, projected to the plane
    and grown by :func:`inscribed_radius` (:func:`grown_polygon`, its corner arcs sampled every
    ``arc_step`` [rad]).

    The object on the table occupies the heights ``table .. table + h`` (h its height); raised onto
    passable terrain of top ``H`` above the table, up to ``table + H + h``: the cut is the heights
    every such pose occupies, ``table + H .. table + h``, and empty (the obstacle left out) when
    ``H >= h``.
    """
    table = scenario.environment.table.height
    height = float(np.ptp(scenario.object.shape.vertices[:, 2]))
    radius = inscribed_radius(scenario)
    obstacles = scenario.environment.obstacles
    over = passable(scenario)
    raised = max([float(_world_vertices(o)[:, 2].max()) - table for o, p in zip(obstacles, over) if p], default=0.0)
    raised = max(0.0, raised)
    if raised >= height:
        return []
    out = []
    for o, p in zip(obstacles, over):
        if p:
            continue
        foot = _slab_footprint(_world_vertices(o), table + raised, table + height)
        if foot is not None:
            out.append(grown_polygon(foot, radius, arc_step))
    return out


def heading(scenario: Any, yaw: float, placement: int) -> float:
    """[rad] The push heading (direction of motion) of the object at ``yaw`` [rad] pushed at the
    ``scenario``'s placement ``placement`` (an index): the yaw plus the placement's heading offset."""
    return float(yaw) + scenario.placements[placement].heading_offset


def plan_turning_bound(scenario: Any, legs: Iterable[Leg], polygons: list[np.ndarray] | None = None) -> float:
    """[rad] A lower bound on the turning of a push plan of the ``scenario`` that re-places the
    pusher where its ``legs`` meet: the sum over ``legs`` (each ((x, y, heading), (x, y, heading))
    [m, m, rad], its first and last pose with the push heading, :func:`plan_legs`) of
    :func:`min_turning` among the ``scenario``'s :func:`obstacle_polygons` (``polygons``: those,
    computed once by the caller) within its bounds. A re-placement at rest changes the heading
    without turning, so each leg is bounded on its own."""
    polygons = obstacle_polygons(scenario) if polygons is None else polygons
    return float(sum(min_turning(a[:2], a[2], b[:2], b[2], polygons, scenario.bounds) for a, b in legs))


def plan_legs(scenario: Any, segments: Iterable[Any]) -> list[Leg]:
    """The legs of a push plan: its push ``segments`` (objects with ``poses`` (k x 3: x, y, yaw),
    ``placement`` (an index) and ``replaced`` (the pusher re-placed at rest before it), as
    :class:`planner.models.push.PlanSegment`) cut where the pusher is re-placed, each leg its first
    and last pose as (x, y, heading) [m, m, rad] with the ``scenario``'s placement offsets."""
    legs: list[list[Any]] = []
    for s in segments:
        poses = np.asarray(s.poses, dtype=float)
        if not len(poses):
            continue
        first = (poses[0, 0], poses[0, 1], heading(scenario, poses[0, 2], s.placement))
        last = (poses[-1, 0], poses[-1, 1], heading(scenario, poses[-1, 2], s.placement))
        if not legs or s.replaced:
            legs.append([first, last])
        else:
            legs[-1][1] = last
    return [(tuple(map(float, a)), tuple(map(float, b))) for a, b in legs]


def plan_file_legs(data: dict) -> list[Leg]:
    """The legs (see :func:`plan_legs`) of a push plan file ``data`` (its JSON mapping): the
    ``"push"`` segments' poses ([x, y, z, qx, qy, qz, qw]; the yaw of the object's x axis in the
    plane), headings from each pusher's ``normal_in_object``, cut at ``replaced_at_rest_before``."""
    legs: list[list[tuple[float, float, float]]] = []
    for s in data.get("segments", []):
        if s.get("mode", "push") != "push" or not s.get("poses"):
            continue
        n = s["pusher"]["normal_in_object"]
        offset = math.atan2(n[1], n[0])
        first, last = (_file_pose(s["poses"][k], offset) for k in (0, -1))
        if not legs or s["pusher"].get("replaced_at_rest_before"):
            legs.append([first, last])
        else:
            legs[-1][1] = last
    return [(a, b) for a, b in legs]


def _file_pose(p: Sequence[float], offset: float) -> tuple[float, float, float]:
    """(x, y, heading) [m, m, rad] of a plan file's pose ``p`` ([x, y, z, qx, qy, qz, qw]): the yaw
    of the object's x axis in the plane plus the placement's heading ``offset`` [rad]."""
    qx, qy, qz, qw = p[3:7]
    yaw = math.atan2(2 * (qw * qz + qx * qy), 1 - 2 * (qy * qy + qz * qz))
    return (float(p[0]), float(p[1]), yaw + offset)
