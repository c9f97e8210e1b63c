"""The environment of a scene: the table (with its friction patches), the fixed obstacles and
gravity, and how deep two coal bodies overlap (:class:`Collision`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import coal
import numpy as np
import pinocchio as pin

from stability.errors import GrasplessError
from stability.validation import check_friction, check_number, check_vector

from .poses import check_pose, to_coal
from .shapes import Shape
from .terrain import FrictionPatch, polygons_overlap

#: [m] Friction patches may share an edge but not overlap by more than this.
PATCH_OVERLAP_TOL = 1e-9
#: Friction patches on one table: a support is cut by each patch its bounding box meets, and the
#: patches are checked pairwise for overlap.
MAX_PATCHES = 100


@dataclass(frozen=True)
class Table:
    """The table: the half-space below the plane z = ``height`` [m] of the world, Coulomb
    coefficient ``friction`` except on its friction ``patches`` (convex, not overlapping)."""

    friction: float
    height: float = 0.0
    patches: tuple[FrictionPatch, ...] = ()

    def __post_init__(self) -> None:
        object.__setattr__(self, "friction", check_friction(self.friction))
        object.__setattr__(self, "height", check_number(self.height, "height"))
        patches = tuple(self.patches)
        check_patch_count(len(patches))
        names: dict[str, int] = {}
        for j, patch in enumerate(patches):
            if not isinstance(patch, FrictionPatch):
                raise GrasplessError(f"Expected a FrictionPatch, got {type(patch).__name__}", f"patches[{j}]")
            if patch.name in names:
                raise GrasplessError(f"Expected distinct patch names, got {patch.name!r} twice", f"patches[{j}].name")
            names[patch.name] = j
        boxes = np.array([p._box for p in patches]).reshape(-1, 2, 2)
        for j, patch in enumerate(patches):
            # Polygons with disjoint bounding boxes are apart: only the others are tested edge by edge.
            near = np.all(boxes[:j, 0] <= patch._box[1], axis=1) & np.all(patch._box[0] <= boxes[:j, 1], axis=1)
            for i in np.flatnonzero(near).tolist():
                other = patches[i]
                if polygons_overlap(other.polygon_in_world, patch.polygon_in_world, PATCH_OVERLAP_TOL):
                    raise GrasplessError(
                        f"Expected friction patches that do not overlap (a support on both would have two "
                        f"coefficients), got {patch.name!r} overlapping {other.name!r} (patches[{i}])",
                        f"patches[{j}].polygon",
                    )
        object.__setattr__(self, "patches", patches)


def check_patch_count(count: int) -> None:
    """Refuse more than :data:`MAX_PATCHES` friction patches (``count``), on the field ``patches``."""
    if count > MAX_PATCHES:
        raise GrasplessError(f"Expected at most {MAX_PATCHES} friction patches, got {count}", "patches")


@dataclass(frozen=True, eq=False)
class Obstacle:
    """A fixed convex body: its shape, its placement ``world_T_obstacle`` and its friction coefficient."""

    name: str
    shape: Shape
    pose: pin.SE3
    friction: float

    def __post_init__(self) -> None:
        object.__setattr__(self, "pose", check_pose(self.pose, "pose"))
        object.__setattr__(self, "friction", check_friction(self.friction))

    def bounding_box(self) -> np.ndarray:
        """[[x, y, z]_min, [x, y, z]_max] [m] of the obstacle in the world."""
        world = self.shape.vertices @ np.asarray(self.pose.rotation).T + np.asarray(self.pose.translation)
        return np.array([world.min(axis=0), world.max(axis=0)])

    def planes(self) -> tuple[np.ndarray, np.ndarray]:
        """The obstacle as ``{x : normals @ x + offsets <= 0}`` in the world (outward unit normals)."""
        normals = self.shape.facet_normals @ np.asarray(self.pose.rotation).T
        return normals, self.shape.facet_offsets - normals @ np.asarray(self.pose.translation)


@dataclass(frozen=True, eq=False)
class Environment:
    """What the object may touch besides the fingers, and gravity [m/s²] in the world."""

    table: Table | None = None
    obstacles: tuple[Obstacle, ...] = ()
    gravity: Any = (0.0, 0.0, -9.81)

    def __post_init__(self) -> None:
        object.__setattr__(self, "obstacles", tuple(self.obstacles))
        object.__setattr__(self, "gravity", check_vector(self.gravity, "gravity", 3))
        names = [o.name for o in self.obstacles]
        if "table" in names or len(set(names)) != len(names):
            raise GrasplessError(f"Expected distinct obstacle names other than 'table', got {names}", "obstacles")
        bodies = [(o.name, o.shape.geometry, to_coal(o.pose), o.friction) for o in self.obstacles]
        normals = [o.shape.facet_normals @ np.asarray(o.pose.rotation).T for o in self.obstacles]
        if self.table is not None:
            plane = coal.Halfspace(np.array([0.0, 0.0, 1.0]), self.table.height)
            bodies.insert(0, ("table", plane, coal.Transform3s(), self.table.friction))
            normals.insert(0, np.array([[0.0, 0.0, 1.0]]))
        object.__setattr__(self, "_bodies", bodies)
        object.__setattr__(self, "_normals", normals)

    def bodies(self) -> list[tuple[str, coal.ShapeBase, coal.Transform3s, float]]:
        """(name, coal shape, placement, friction) of the table and each obstacle."""
        return list(self._bodies)

    def face_normals(self, index: int) -> np.ndarray:
        """Outward unit normals [world] of the faces of body ``index`` of :meth:`bodies`."""
        return self._normals[index]


@dataclass(frozen=True)
class Collision:
    """Two bodies overlapping by ``depth`` [m] (> the scene's contact tolerance)."""

    first: str
    second: str
    depth: float


def overlap(s1: coal.ShapeBase, t1: coal.Transform3s, s2: coal.ShapeBase, t2: coal.Transform3s) -> float:
    """How deep [m] coal shape ``s1`` placed at ``t1`` and ``s2`` placed at ``t2`` (world) overlap:
    coal's deepest penetration, 0 when they are apart."""
    request = coal.CollisionRequest()
    request.security_margin = 0.0
    result = coal.CollisionResult()
    coal.collide(s1, t1, s2, t2, request, result)
    if not result.isCollision():
        return 0.0
    return max(0.0, -min(result.getContact(k).penetration_depth for k in range(result.numContacts())))
