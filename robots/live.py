"""The live data of a scene (:class:`LiveScene`): what its queries read on every call and what
depends only on the scene (coal requests and results, the object's facets, the environment's
bodies, the support polygons of whole faces, the memos of support polygons and contacts).
"""

from __future__ import annotations

import coal
import numpy as np

from stability import PointContact, SurfaceContact
from stability.cache import BoundedCache

from .environment import Environment, overlap
from .polygons import POLYGON_RTOL, patch_polygon
from .shapes import SHAPE_RTOL, RigidObject
from .terrain import Settler, face_rotation, support_planes

#: Angle [rad] within which a contact normal is taken to be the face normal of either body.
NORMAL_SNAP = 1e-3


#: Entries of each memo of :class:`LiveScene` (a :class:`stability.cache.BoundedCache`: emptied when full).
MEMO_SIZE = 256


class LiveScene:
    """What :meth:`robots.Scene.contacts` reads on every call and depends only on the scene: its
    object ``obj`` (a :class:`RigidObject`), its ``environment``, its ``contact_tolerance`` [m]
    and its ``patch_tolerance`` [m].

    The coal requests and results are reused (cleared before each use), so a scene is not
    thread-safe (its fingers' Pinocchio data were not either). The memos map the exact bits of
    their input to their output: a hit returns what the computation would.
    """

    def __init__(self, obj: RigidObject, environment: Environment, contact_tolerance: float,
                 patch_tolerance: float) -> None:
        self.object, self.environment = obj, environment
        self.contact_tolerance, self.patch_tolerance = contact_tolerance, patch_tolerance
        shape = obj.shape
        self.geometry = shape.geometry
        self.facet_normals, self.facet_offsets = shape.facet_normals, shape.facet_offsets
        self.outward_negated = -shape.facet_normals
        self.facets = len(shape.facet_normals)
        self.polygon_tol = max(contact_tolerance, POLYGON_RTOL * shape.size)
        env = environment
        # each body's last entry: a buffer for the object's inward normals (set per pose) above the body's
        self.bodies = [(name, body, tf, friction, np.vstack([np.zeros((self.facets, 3)), env.face_normals(i)]))
                       for i, (name, body, tf, friction) in enumerate(env.bodies())]
        self.cos_snap = np.cos(NORMAL_SNAP)
        self.request = coal.CollisionRequest()
        self.request.security_margin = contact_tolerance
        self.result = coal.CollisionResult()
        self.snapped = coal.CollisionResult()
        # The tolerance must go through the constructor: setting the attribute has no effect.
        self.patch_request = coal.ContactPatchRequest(1, 6, patch_tolerance)
        self.patches = coal.ContactPatchResult(self.patch_request)
        self._polygons: BoundedCache[np.ndarray] = BoundedCache(MEMO_SIZE)
        #: The environment contacts of supports seen before (:func:`robots.contacts.support_contact`).
        self.support_contacts: BoundedCache[PointContact | SurfaceContact] = BoundedCache(MEMO_SIZE)
        self._face_polygons: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self.bottom = int(np.argmin(shape.facet_normals[:, 2]))
        self.bottom_depth = float(-shape.facet_offsets[self.bottom])  # [m] from the COM to the bottom face
        self.radius = float(np.linalg.norm(shape.vertices, axis=1).max())
        self.obstacle_planes = [o.planes() for o in env.obstacles]
        table = env.table
        self.friction_patches = [] if table is None else [
            (p.polygon_in_world.min(axis=0), p.polygon_in_world.max(axis=0)) for p in table.patches]
        self._settlers: dict[int | None, Settler] = {}
        # Per finger contact, by identity (the contact kept beside its value, so that an id is not
        # reused): its inward normal on this object, and (a position finger) its point contact per
        # cone size (robots.finger_contact).
        self.finger_normals: BoundedCache[tuple] = BoundedCache(MEMO_SIZE)
        self.finger_points: BoundedCache[tuple] = BoundedCache(MEMO_SIZE)
        #: (key, wrench) of the last rotation's gravity wrench (a push along a line keeps it).
        self.wrench: tuple | None = None

    def face_polygon(self, facet: int) -> tuple[np.ndarray, np.ndarray]:
        """Facet ``facet``'s support polygon when the whole face touches: (corners, inward normal), object
        frame; built on first use (an object of 10,000 vertices has 20,000 facets, few of them touching)."""
        hit = self._face_polygons.get(facet)
        if hit is None:
            shape = self.object.shape
            n, d = shape.facet_normals[facet], shape.facet_offsets[facet]
            corners = shape.vertices[np.abs(shape.vertices @ n + d) <= SHAPE_RTOL * shape.size]  # as merged
            polygon, inward = patch_polygon(corners, -n, self.polygon_tol), -n
            polygon.setflags(write=False)  # shared by every pose's supports (and RestPose.supports)
            inward.setflags(write=False)
            hit = self._face_polygons[facet] = (polygon, inward)
        return hit

    def canonical(self, facet: int, polygon: np.ndarray, normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A support on the object's face ``facet``: the face's own corners and normal when ``polygon``
        is the whole face (every corner within the polygon tolerance of one of the face's), else
        ``polygon`` and ``normal`` as given."""
        corners, inward = self.face_polygon(facet)
        if len(polygon) != len(corners):
            return polygon, normal
        gaps = np.linalg.norm(polygon[:, None, :] - corners[None, :, :], axis=2)
        if gaps.min(axis=1).max() <= self.polygon_tol and gaps.min(axis=0).max() <= self.polygon_tol:
            return corners, inward
        return polygon, normal

    def flat_on_table(self, rotation: np.ndarray, translation: np.ndarray) -> bool | None:
        """Whether the object at ``rotation`` (3 x 3) and ``translation`` [m] (``world_T_object``) stands
        on its bottom face on the table (True: touching; False: above it, not touching) with no
        obstacle within its reach, so that the table supports it by that whole face and coal need not
        be asked; None where it cannot tell so quickly (ask coal)."""
        table = self.environment.table
        if table is None or rotation[2, 2] < 1.0 - 1e-15 or self.facet_normals[self.bottom, 2] > -1.0 + 1e-15:
            return None
        for normals, offsets in self.obstacle_planes:
            if (normals @ translation + offsets).max() <= self.radius + self.contact_tolerance:
                return None  # a face plane of the obstacle does not keep the object's sphere out
        gap = translation[2] - self.bottom_depth - table.height
        if gap < -self.contact_tolerance:
            return None  # overlapping: coal says by how much
        return gap <= self.contact_tolerance

    def settler(self, face: int | None) -> Settler:
        """The data of :func:`robots.terrain.settle` for face ``face`` down (built once per face)."""
        hit = self._settlers.get(face)
        if hit is None:
            env, shape = self.environment, self.object.shape
            k = int(np.argmin(shape.facet_normals[:, 2])) if face is None else face
            bodies = env.bodies()
            table = env.table

            def body_overlap(rotation: np.ndarray, centre: np.ndarray, body: int) -> float:
                _, geometry, tf, _ = bodies[body]
                return overlap(self.geometry, coal.Transform3s(rotation, centre), geometry, tf)

            hit = self._settlers[face] = Settler(
                planes=support_planes(bodies, list(env.obstacles), None if table is None else table.height),
                vertices=shape.vertices,
                face_rotation=face_rotation(shape.facet_normals[k]),
                face_distance=float(-shape.facet_offsets[k]),
                body_planes=([None] if table is not None else []) + [o.planes() for o in env.obstacles],
                table_height=None if table is None else table.height,
                tolerance=self.contact_tolerance,
                overlap=body_overlap,
                names=[b[0] for b in bodies],
                body_boxes=([None] if table is not None else []) + [o.bounding_box() for o in env.obstacles],
            )
        return hit

    def polygon(self, points: np.ndarray, normal: np.ndarray) -> np.ndarray:
        """:func:`robots.polygons.patch_polygon` of these patch ``points`` with unit ``normal``,
        memoized on their bits."""
        key = (points.shape[0], points.tobytes(), normal.tobytes())
        hit = self._polygons.get(key)
        if hit is None:
            hit = self._polygons.put(key, patch_polygon(points, normal, self.polygon_tol))
        return hit
