"""Convex shapes (coal geometry plus the facets we need for normals) and rigid objects with mass."""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
from typing import Any

import coal
import numpy as np
from scipy.optimize import nnls
from scipy.spatial import ConvexHull, QhullError, cKDTree

from stability.errors import GrasplessError
from stability.validation import MAX_MAGNITUDE, check_array, check_number, check_positive_definite, check_vector

#: Relative tolerance (of the shape's size) for convexity and "on the surface" tests.
SHAPE_RTOL = 1e-7
MAX_VERTICES = 10000
#: [m] Smallest shape accepted (a box's edge, a convex shape's diameter): below, volumes (1e-36 m³
#: here) and inertias head for underflow, and a 1e-110 m box divided by a zero volume.
MIN_SIZE = 1e-12


@dataclass(frozen=True, eq=False)
class Shape:
    """A convex solid in its own frame.

    ``kind`` is ``"box"`` or ``"convex"``; ``geometry`` the coal collision shape; ``vertices``
    the corner points [m] (k x 3).

    ``facet_normals`` and ``facet_offsets`` bound the solid: it is
    ``{x : facet_normals @ x + facet_offsets <= 0}``; the normals are outward unit vectors.
    """

    kind: str
    geometry: coal.ShapeBase
    vertices: np.ndarray
    facet_normals: np.ndarray
    facet_offsets: np.ndarray

    @cached_property  # read per facet by the scene's contact search: once, not per call
    def size(self) -> float:
        """Diameter of the bounding box [m], the scale of the tolerances."""
        return float(np.linalg.norm(self.vertices.max(axis=0) - self.vertices.min(axis=0)))

    @property
    def volume(self) -> float:
        """[m³]"""
        return float(self.geometry.computeVolume())

    @property
    def centroid(self) -> np.ndarray:
        """Centre of mass of the uniform solid [m], shape frame."""
        return np.asarray(self.geometry.computeCOM(), dtype=float).copy()

    @property
    def unit_inertia(self) -> np.ndarray:
        """Inertia about the centroid of the solid of unit density [m⁵] (times density: kg·m²)."""
        inertia = np.asarray(self.geometry.computeMomentofInertiaRelatedToCOM(), dtype=float)
        return (inertia + inertia.T) / 2

    def surface_normal(self, p: np.ndarray, normal: np.ndarray | None = None, tolerance: float = 0.0,
                       field: str = "contact") -> np.ndarray:
        """The unit normal into the solid at the surface point ``p`` (shape frame).

        ``p`` must lie on the surface within ``tolerance`` [m] (plus a rounding margin). Inside a
        face the normal is the face's; on an edge or a vertex it is not defined, so ``normal`` must
        be given there, and it must lie in the cone of the inward normals of the faces that meet
        at ``p`` (a given normal is checked the same way everywhere, and returned as given).
        ``field`` names the point in the error when it is off the surface or on an edge without
        ``normal``.
        """
        tol = max(tolerance, SHAPE_RTOL * self.size)
        signed = self.facet_normals @ p + self.facet_offsets
        if abs(signed.max()) > tol:
            where = "outside" if signed.max() > 0 else "inside"
            raise GrasplessError(
                f"Expected a point on the object's surface, got {np.round(p, 6).tolist()}, at least "
                f"{abs(signed.max()):.3g} m {where} it",
                field,
            )
        inward = -self.facet_normals[signed >= -tol]
        if normal is None:
            if np.abs(inward - inward[0]).max() > 1e-9:
                raise GrasplessError(
                    f"Expected a point inside one face, got {np.round(p, 6).tolist()} on an edge or a vertex (the "
                    f"normal is not defined there: give 'normal')",
                    field,
                )
            return inward[0]
        _, residual = nnls(inward.T, normal)
        if residual > 1e-6:
            raise GrasplessError(
                f"Expected a normal pointing into the object at {np.round(p, 6).tolist()} (within the cone of the "
                f"inward normals of its faces there), got {np.round(normal, 6).tolist()}",
                "normal",
            )
        return normal


def box(size: Any, field: str = "size") -> Shape:
    """A box of edge lengths ``size`` = (lx, ly, lz) [m], centred on its frame's origin; ``field``
    names ``size`` in errors."""
    size = check_vector(size, field, 3)
    if np.any(size <= 0):
        raise GrasplessError(f"Expected positive edge lengths, got {size.tolist()}", field)
    if np.any(size < MIN_SIZE):
        raise GrasplessError(f"Expected edge lengths of at least {MIN_SIZE:g} m, got {size.tolist()}: its volume and "
                             f"inertia would underflow (give the size in metres)", field)
    half = size / 2
    vertices = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    normals = np.vstack([np.eye(3), -np.eye(3)])
    offsets = -np.concatenate([half, half])
    return Shape("box", coal.Box(*size), vertices, normals, offsets)


def convex(vertices: Any, faces: Any = None, field: str = "vertices") -> Shape:
    """The convex polyhedron with corner points ``vertices`` [m] (k x 3, shape frame, 4 to
    :data:`MAX_VERTICES` of them); ``field`` names them in errors.

    Without ``faces``, every vertex must be a corner of the convex hull (repeats allowed). With
    ``faces`` (lists of vertex indices of a mesh), vertices on faces or edges are allowed too, and
    the mesh must be convex: no vertex beyond a face plane. A non-convex shape is refused rather
    than silently replaced by its hull.
    """
    v = check_array(vertices, field, (None, 3), "a list of 3D vertices")
    if not 4 <= len(v) <= MAX_VERTICES:
        raise GrasplessError(f"Expected 4 to {MAX_VERTICES} vertices, got {len(v)}", field)
    try:
        hull = ConvexHull(v)
    except QhullError:
        raise GrasplessError("Expected vertices spanning a volume, got vertices in one plane or line", field) from None
    size = float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))
    if size < MIN_SIZE:
        raise GrasplessError(f"Expected a shape at least {MIN_SIZE:g} m across, got {size:.3g} m: its volume and "
                             f"inertia would underflow (give the vertices in metres)", field)
    tol = SHAPE_RTOL * size
    _check_thickness(v[hull.vertices], hull.equations, size, float(np.abs(v).max()), field)
    # A point strictly inside is never convex. A point on the hull's surface that is not a corner is
    # a mesh's extra vertex when the faces say the mesh is convex; without faces it may be the
    # inner corner of an L, so it is refused. Only the points that are not corners are measured.
    others = np.setdiff1d(np.arange(len(v)), hull.vertices)
    if others.size:
        signed = _max_signed(hull.equations, v[others])
        repeated = cKDTree(v[hull.vertices]).query(v[others], distance_upper_bound=tol * (1 + 1e-12))[0] <= tol
        bad = others[(signed < -tol) | ((faces is None) & ~repeated)]
        if bad.size:
            k = int(bad[0])
            depth = -signed[np.searchsorted(others, k)]
            where = f"{depth:.3g} m inside" if depth > tol else "on the surface, not at a corner, of"
            raise GrasplessError(
                f"Expected a convex polyhedron, got vertex {k} {np.round(v[k], 6).tolist()} {where} the convex hull "
                f"of the others (a non-convex shape, or a point that is not a corner: give 'faces' for a mesh)",
                f"{field}[{k}]",
            )
    if faces is not None:
        _check_convex_faces(v, faces, tol, field)
    v = v[np.sort(hull.vertices)]
    normals, offsets = _merged_facets(hull.equations, tol)
    points = coal.StdVec_Vec3s()
    for p in v:
        points.append(p)
    try:
        geometry = coal.Convex.convexHull(points, True, None)
    except RuntimeError as exc:  # coal keeps a corner's neighbours in 8 bits ("Too many neighbors")
        raise GrasplessError(
            f"Expected a polyhedron coal can hold (the collision library: at most 255 edges at a corner), got one it "
            f"refuses ({str(exc).strip().splitlines()[-1]}): use fewer corners on a face (a prism of n sides "
            f"needs n below about 250)",
            field,
        ) from None
    return Shape("convex", geometry, v, normals, offsets)


#: Thinnest solid :func:`convex` accepts, times its size: coal's hull (qhull inside, unchecked)
#: crashes the process below about 5e-8 (measured with coal 3.0), and the contact tolerances
#: (:data:`SHAPE_RTOL`) would span the whole thickness anyway.
MIN_THICKNESS = 1e-6
#: Thinnest solid, times its farthest coordinate from the frame's origin: qhull works in the
#: coordinates as given, and crashes when the thickness is about 1e-15 of them.
MIN_THICKNESS_OF_REACH = 1e-12
#: Facet-vertex products measured at a time (bounded memory: about 8 MB).
_CHUNK = 1 << 20


def _max_signed(equations: np.ndarray, points: np.ndarray) -> np.ndarray:
    """max over the facets of ``n · p + d`` for each of ``points`` (> 0 outside, < 0 inside), in
    chunks so that memory stays bounded for 10,000-vertex hulls."""
    step = max(1, _CHUNK // len(equations))
    return np.concatenate([
        (equations[:, :3] @ points[k:k + step].T + equations[:, 3:]).max(axis=0) for k in range(0, len(points), step)
    ])


def _check_thickness(corners: np.ndarray, equations: np.ndarray, size: float, reach: float, field: str) -> None:
    """Refuse a sliver: a solid thinner (its least width across a facet) than :data:`MIN_THICKNESS`
    of its ``size`` [m] or :data:`MIN_THICKNESS_OF_REACH` of its ``reach`` (farthest coordinate) [m].

    A ball inside the hull bounds every width from below (twice its radius), which settles most
    shapes with one product; the facet widths are measured only when it does not."""
    least = max(MIN_THICKNESS * size, MIN_THICKNESS_OF_REACH * reach)
    centre = corners.mean(axis=0)
    if -2 * (equations[:, :3] @ centre + equations[:, 3]).max() >= least:
        return
    step = max(1, _CHUNK // len(corners))
    width = min(
        float(-(corners @ equations[k:k + step, :3].T + equations[k:k + step, 3]).min(axis=0).max())
        for k in range(0, len(equations), step)
    )
    if width < least:
        why = (f"{MIN_THICKNESS:g} of its {size:.3g} m size" if least == MIN_THICKNESS * size else
               f"{MIN_THICKNESS_OF_REACH:g} of its farthest coordinate, {reach:.3g} m from the origin")
        raise GrasplessError(
            f"Expected a solid at least {least:.3g} m thick ({why}), got one {width:.3g} m thin: a sliver has no "
            f"well-defined faces (model it thicker)",
            field,
        )


def _check_convex_faces(v: np.ndarray, faces: Any, tol: float, field: str) -> None:
    """Refuse a mesh one of whose faces has vertices on both sides of its plane."""
    if not isinstance(faces, (list, tuple)) or not faces:
        raise GrasplessError("Expected a list of faces (lists of vertex indices)", "faces")
    centre = v.mean(axis=0)
    for i, face in enumerate(faces):
        if not isinstance(face, (list, tuple)) or len(face) < 3 or not all(
            isinstance(k, int) and not isinstance(k, bool) and 0 <= k < len(v) for k in face
        ):
            raise GrasplessError(f"Expected at least 3 vertex indices in 0..{len(v) - 1}, got {face!r}", f"faces[{i}]")
        p = v[list(face)]
        normal = np.cross(p[1] - p[0], p[2] - p[0])
        if np.linalg.norm(normal) <= tol * tol:
            raise GrasplessError("Expected a face with area, got collinear vertices", f"faces[{i}]")
        normal /= np.linalg.norm(normal)
        if normal @ (centre - p[0]) > 0:
            normal = -normal
        side = (v - p[0]) @ normal
        if side.max() > tol or np.abs((p - p[0]) @ normal).max() > tol:
            raise GrasplessError(
                f"Expected a convex mesh, got face {i} with vertices beyond its plane ({side.max():.3g} m): the mesh "
                f"is not convex",
                f"faces[{i}]",
            )


def _merged_facets(equations: np.ndarray, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """Qhull's triangles merged into one plane per face (so a face's interior has one normal): a
    facet joins the first earlier kept one whose plane agrees within the shape's tolerance (unit
    normals within :data:`SHAPE_RTOL`, offsets within ``tol`` [m]), as the convexity checks do; a
    face cut into triangles a rounding error apart is one face.

    Facets are first grouped by cells of that size (a cylinder's top of 5,000 coplanar triangles
    is one or two cells), so that the neighbour search runs on the cells, in bounded memory."""
    scale = SHAPE_RTOL / tol if tol > 0 else 1.0
    keys = np.column_stack([equations[:, :3], equations[:, 3] * scale])
    _, first = np.unique(np.floor(keys / SHAPE_RTOL), axis=0, return_index=True)
    order = np.argsort(first)  # cells in the order of their first facet
    reps = first[order]
    near = cKDTree(keys[reps]).query_ball_point(keys[reps], r=SHAPE_RTOL, p=np.inf)
    kept = np.zeros(len(reps), dtype=bool)
    for k, others in enumerate(near):
        kept[k] = not any(j < k and kept[j] for j in others)
    return equations[reps[kept], :3].copy(), equations[reps[kept], 3].copy()


@dataclass(frozen=True, eq=False)
class RigidObject:
    """The manipulated object: a convex shape in a frame at its centre of mass, its mass and inertia.

    Build with :meth:`from_shape`, which moves the frame to the COM.
    """

    shape: Shape
    mass: float  # [kg]
    inertia: np.ndarray  # [kg·m²] 3 x 3 about the COM, object axes
    com_offset: np.ndarray  # [m] COM in the coordinates the shape was given in

    @classmethod
    def from_shape(cls, shape: Shape, mass: Any = None, density: Any = None, inertia: Any = None) -> RigidObject:
        """The object of convex ``shape`` (its frame moved to the centre of mass), with mass from
        ``mass`` [kg] or ``density`` [kg/m³] (exactly one given).

        ``inertia`` [kg·m²] is the 3 x 3 inertia about the centre of mass in the object axes
        (symmetric positive definite, principal moments with I1 + I2 >= I3); ``None`` computes it
        from the geometry as a uniform solid.
        """
        if not isinstance(shape, Shape):
            raise GrasplessError(f"Expected a Shape (shapes.box, shapes.convex, ...), got {type(shape).__name__}",
                                 "shape")
        if (mass is None) == (density is None):
            raise GrasplessError("Expected exactly one of 'mass' [kg] and 'density' [kg/m^3]", "mass")
        mass = None if mass is None else check_number(mass, "mass", minimum=0.0, strict=True)
        density = None if density is None else check_number(density, "density", minimum=0.0, strict=True)
        com = np.zeros(3)
        if shape.kind == "convex":
            # coal sums the mass properties about the shape's origin: far from it (more than the
            # shape's size) they cancel, so they are taken about the corners' mean first.
            centre = shape.vertices.mean(axis=0)
            near = shape if np.linalg.norm(centre) <= shape.size else convex(shape.vertices - centre)
            com = near.centroid + (0 if near is shape else centre)
            if np.linalg.norm(com) > SHAPE_RTOL * shape.size:
                shape = convex(shape.vertices - com)
        if mass is None:
            mass = density * shape.volume
        if inertia is None:
            inertia = shape.unit_inertia * (mass / shape.volume)
            largest = float(np.abs(inertia).max())
            if largest > MAX_MAGNITUDE:
                raise GrasplessError(
                    f"Expected an object whose inertia (from its shape and mass) is at most {MAX_MAGNITUDE:g} kg·m², "
                    f"got {largest:.3g}: use smaller units (a {shape.size:.3g} m object of {mass:.3g} kg)",
                    "size" if shape.kind == "box" else "vertices",
                )
        else:
            inertia = check_positive_definite(inertia, "inertia", 3)
            moments = np.linalg.eigvalsh(inertia)
            if moments[0] + moments[1] < moments[2] * (1 - 1e-9):
                raise GrasplessError(
                    f"Expected the inertia of a rigid body (principal moments with I1 + I2 >= I3), got moments "
                    f"{np.round(moments, 9).tolist()}",
                    "inertia",
                )
        return cls(shape, float(mass), np.asarray(inertia, dtype=float), com)
