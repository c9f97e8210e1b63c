"""Support polygons from coal's contact-patch points: a vertex, a segment or a convex polygon in
order, with the slivers of near-aligned faces dropped, bit for bit the numpy computation's result
in plain floats where that is faster.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

#: Support-polygon corners nearer than this (times the object's size) to a straight boundary are dropped.
POLYGON_RTOL = 1e-5


def patch_polygon(points: np.ndarray, normal: np.ndarray, tol: float) -> np.ndarray:
    """Patch ``points`` (m x 3) as a vertex, a segment or a convex polygon in order, in the plane of
    the patch (``normal``: its unit normal).

    Corners within ``POLYGON_RTOL`` of the object's size of their neighbours' chord are
    dropped: coal cuts near-aligned faces into polygons with slivers that make the LPs
    degenerate, and such a corner changes the support by less than that (``tol`` [m]: the larger
    of it and the contact tolerance).
    """
    if len(points) == 2:
        return _segment(points, normal, tol)
    centre = points.mean(axis=0)
    t1, t2 = _tangent_basis(normal)
    uv = np.column_stack([(points - centre) @ t1, (points - centre) @ t2])
    if len(uv) == 1 or np.abs(uv).max() <= tol:
        return centre[None]
    if _clearly_wide(uv, tol):  # the SVD's s[1] > tol for sure, and its vectors are not needed
        uv = _simplify(uv[ConvexHull(uv).vertices], tol)
        return centre + uv[:, :1] * t1 + uv[:, 1:] * t2
    _, s, vt = np.linalg.svd(uv - uv.mean(axis=0))
    if len(uv) > 2 and s[1] > tol:
        uv = _simplify(uv[ConvexHull(uv).vertices], tol)
    if len(uv) == 2 or s[1] <= tol:
        along = uv @ vt[0]
        uv = uv[[np.argmin(along), np.argmax(along)]]
    return centre + uv[:, :1] * t1 + uv[:, 1:] * t2


def _clearly_wide(uv: np.ndarray, tol: float) -> bool:
    """True when the second singular value of the centred points (m x 2, m >= 3) is at least about
    twice ``tol``, far beyond the rounding of either way of computing it; False means: ask the SVD.

    The smaller eigenvalue of the 2 x 2 Gram matrix [[a, b], [b, c]] has an absolute error of a
    few ε (a + c); it is trusted only when above 4 tol² and well above that error.
    """
    rows = uv.tolist()
    count = len(rows)
    mu = sum(r[0] for r in rows) / count
    mv = sum(r[1] for r in rows) / count
    a = b = c = 0.0
    for u, v in rows:
        du, dv = u - mu, v - mv
        a, b, c = a + du * du, b + du * dv, c + dv * dv
    smallest = ((a + c) - math.sqrt((a - c) ** 2 + 4.0 * b * b)) / 2.0
    return smallest > 4.0 * tol * tol and smallest > 1e-10 * (a + c)


def _tangent_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`stability.friction.tangent_basis`, bit for bit, in a tenth of its time here.

    ``axis @ normal`` of a unit axis is that entry of the normal exactly, and the cross product is
    elementwise, so both are plain floats; only the norm's dot product goes through numpy (BLAS
    may round a dot product differently from a sum of products).
    """
    n0, n1, n2 = normal.tolist()
    if abs(n0) > 0.9:  # axis ŷ: axis - (axis @ n) n
        t = [0.0 - n1 * n0, 1.0 - n1 * n1, 0.0 - n1 * n2]
    else:  # axis x̂
        t = [1.0 - n0 * n0, 0.0 - n0 * n1, 0.0 - n0 * n2]
    t1 = np.array(t)
    t1 /= math.sqrt(t1 @ t1)
    a0, a1, a2 = t1.tolist()
    return t1, np.array([n1 * a2 - n2 * a1, n2 * a0 - n0 * a2, n0 * a1 - n1 * a0])


def _segment(points: np.ndarray, normal: np.ndarray, tol: float) -> np.ndarray:
    """:func:`patch_polygon` of 2 patch points (an edge on the table), bit for bit: the elementwise
    steps in plain floats, the products (``@``, which BLAS may round differently) and the SVD
    through numpy."""
    (a0, a1, a2), (b0, b1, b2) = points.tolist()
    c0, c1, c2 = (a0 + b0) / 2, (a1 + b1) / 2, (a2 + b2) / 2  # points.mean(axis=0)
    t1, t2 = _tangent_basis(normal)
    rel = np.array([[a0 - c0, a1 - c1, a2 - c2], [b0 - c0, b1 - c1, b2 - c2]])
    (u0, u1), (v0, v1) = (rel @ t1).tolist(), (rel @ t2).tolist()
    if max(abs(u0), abs(u1), abs(v0), abs(v1)) <= tol:
        return np.array([[c0, c1, c2]])
    mu, mv = (u0 + u1) / 2, (v0 + v1) / 2
    _, _, vt = np.linalg.svd(np.array([[u0 - mu, v0 - mv], [u1 - mu, v1 - mv]]))
    w0, w1 = vt[0].tolist()
    # argmin and argmax of uv @ vt[0]: the two ends are at least tol apart along it, so rounding cannot swap them
    first = 0 if u0 * w0 + v0 * w1 <= u1 * w0 + v1 * w1 else 1
    (p0, p1, p2), (q0, q1, q2) = t1.tolist(), t2.tolist()
    ends = ((u0, v0), (u1, v1)) if first == 0 else ((u1, v1), (u0, v0))
    return np.array([[c0 + u * p0 + v * q0, c1 + u * p1 + v * q1, c2 + u * p2 + v * q2] for u, v in ends])


def _simplify(polygon: np.ndarray, tol: float) -> np.ndarray:
    """Drop corners closer than ``tol`` to the chord of their neighbours (until none is), keeping 3.

    In plain floats, bit for bit what the numpy form (np.roll, np.linalg.norm(chord, axis=1), ...)
    gives: every step is elementwise, and a norm over 2 entries is ``sqrt(x² + y²)`` either way.
    """
    poly = polygon.tolist()
    if len(poly) <= 3:
        return polygon
    dropped = False
    while len(poly) > 3:
        best, k = math.inf, -1
        count = len(poly)
        for i in range(count):
            (ax, ay), (px, py), (bx, by) = poly[i - 1], poly[i], poly[(i + 1) % count]
            cx, cy = bx - ax, by - ay
            offset = abs(cx * (py - ay) - cy * (px - ax)) / max(math.sqrt(cx * cx + cy * cy), 1e-300)
            if k < 0 or offset < best:  # the first smallest, as np.argmin
                best, k = offset, i
        if best > tol:
            break
        del poly[k]
        dropped = True
    return np.array(poly) if dropped else polygon



def hull_boundary_distance(points_xy: np.ndarray, p: np.ndarray) -> float:
    """The distance [m] from the point ``p`` (x, y) to the boundary of the convex hull of
    ``points_xy`` (k x 2), inside or outside it; a hull of one point or of collinear points is
    that point or segment (its boundary is all of it). inf for no points."""
    pts = np.unique(np.asarray(points_xy, dtype=float).reshape(-1, 2), axis=0)
    if not len(pts):
        return math.inf
    p = np.asarray(p, dtype=float)
    if len(pts) == 1:
        return float(np.linalg.norm(p - pts[0]))
    corners = _monotone_hull(pts)
    edges = list(zip(corners, np.roll(corners, -1, axis=0))) if len(corners) > 2 else [(corners[0], corners[-1])]
    best = math.inf
    for a, b in edges:
        ab = b - a
        t = min(max(float((p - a) @ ab) / max(float(ab @ ab), 1e-300), 0.0), 1.0)
        best = min(best, float(np.linalg.norm(p - (a + t * ab))))
    return best


def _monotone_hull(pts: np.ndarray) -> np.ndarray:
    """The convex hull's corners of the distinct, sorted points ``pts`` (k x 2, k >= 2),
    counter-clockwise (Andrew's monotone chain); the two extremes for collinear points."""
    def half(seq):
        out: list = []
        for q in seq:
            while len(out) >= 2 and ((out[-1][0] - out[-2][0]) * (q[1] - out[-2][1])
                                     - (out[-1][1] - out[-2][1]) * (q[0] - out[-2][0])) <= 0.0:
                out.pop()
            out.append(q)
        return out
    seq = [tuple(q) for q in pts.tolist()]
    lower, upper = half(seq), half(seq[::-1])
    return np.array(lower[:-1] + upper[:-1])
