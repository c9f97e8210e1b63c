"""The faces an object can rest on, the face frames, and tumbling between faces.

A *face frame* of face ``f`` is the object frame turned by ``R_f``, the smallest rotation that
brings the face's outward normal to −z (180° about x for the normal +z). A planar pose
``(x, y, yaw)`` on face ``f`` means ``world_R_object = Rz(yaw) R_f`` with the COM at ``(x, y)``
and the face on the table. Tumbling about a bottom edge is a rigid motion that commutes with
planar motions, so it maps a planar pose ``s`` on ``f`` to ``s ∘ T`` on the landing face, one
fixed planar transform ``T`` per edge.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from robots import RigidObject, box, convex
from robots.shapes import Shape
from stability.errors import GrasplessError

from planner.geometry.planar import se3
from planner.geometry.edges import TumbleEdge, bottom_edges, tumble_pose

#: ``|n · m|`` above this: two face normals are the same direction.
SAME = 1 - 1e-9


@dataclass(frozen=True)
class Face:
    """A face of the object: its index among the shape's facets, a label, its outward normal
    (object frame) and ``rotation`` = ``R_f`` (object frame -> face frame)."""

    index: int
    label: str
    normal_in_object: np.ndarray
    rotation: np.ndarray


def face_label(shape: Shape, k: int) -> str:
    """The label of facet ``k`` of ``shape``: ``"-z"``, ``"+x"`` ... for a box's faces, ``"face k"``
    otherwise."""
    n = shape.facet_normals[k]
    if shape.kind == "box":
        axis = int(np.argmax(np.abs(n)))
        return ("+" if n[axis] > 0 else "-") + "xyz"[axis]
    return f"face {k}"


def faces(shape: Shape) -> list[Face]:
    """Every face of ``shape`` (one per facet, in the facets' order), with its face frame."""
    out = []
    down = np.array([0.0, 0.0, -1.0])
    for k, n in enumerate(shape.facet_normals):
        if n @ down > SAME:
            rotation = np.eye(3)
        elif n @ down < -SAME:
            rotation = np.diag([1.0, -1.0, -1.0])  # 180° about x
        else:
            rotation = pin.Quaternion.FromTwoVectors(n, down).toRotationMatrix()
        out.append(Face(k, face_label(shape, k), n.copy(), _clean(rotation)))
    return out


def find_face(shape: Shape, value, field: str) -> Face:
    """The face of ``shape`` named by ``value``: a label (``"-z"``, ``"face 3"``) or an outward
    normal [x, y, z] in the object frame (any length); errors name ``field``."""
    all_faces = faces(shape)
    if isinstance(value, str):
        for f in all_faces:
            if f.label == value:
                return f
        raise GrasplessError(f"Unknown face {value!r}; the object's faces are {', '.join(f.label for f in all_faces)}",
                             field)
    try:
        n = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        n = np.zeros(0)
    if n.shape != (3,) or not np.all(np.isfinite(n)) or np.linalg.norm(n) == 0:
        raise GrasplessError(f"Expected a face label or an outward normal with shape (3,), got {value!r}", field)
    n = n / np.linalg.norm(n)
    best = max(all_faces, key=lambda f: f.normal_in_object @ n)
    if best.normal_in_object @ n < SAME:
        raise GrasplessError(f"Expected the outward normal of a face, got {n.round(6).tolist()} (nearest: face "
                             f"{best.label!r} {best.normal_in_object.round(6).tolist()})", field)
    return best


def face_object(obj: RigidObject, face: Face) -> RigidObject:
    """The object ``obj`` expressed in the face frame of ``face`` (a box stays a box with its sizes
    permuted)."""
    r = face.rotation
    vertices = obj.shape.vertices @ r.T
    if obj.shape.kind == "box" and np.allclose(np.abs(r), np.round(np.abs(r)), atol=1e-12):
        shape = box(np.ptp(vertices, axis=0))
    else:
        shape = convex(vertices)
    return RigidObject(shape, obj.mass, r @ obj.inertia @ r.T, obj.com_offset)


def pose3(face_obj: RigidObject, planar, table_height: float) -> pin.SE3:
    """``world_T_faceframe`` of the planar pose ``planar`` (x, y, yaw) [m, m, rad] with the face on
    the table at ``table_height`` [m]; ``face_obj`` is the object in the face frame
    (:func:`face_object`)."""
    return se3(planar, table_height - float(face_obj.shape.vertices[:, 2].min()))


@dataclass(frozen=True)
class Tumble:
    """Tumbling from face ``source`` about ``edge`` (in the source face frame) onto face ``target``:
    a planar pose ``s`` on the source lands at ``s ∘ transform`` on the target."""

    source: int
    target: int
    edge: TumbleEdge
    transform: np.ndarray  # (x, y, yaw) [m, m, rad]


def tumbles(obj: RigidObject, all_faces: list[Face], source: Face, table_height: float) -> list[Tumble]:
    """The tumbles from face ``source`` about each of its bottom edges, on a table at
    ``table_height`` [m]: ``obj`` is the object (in the object frame) and ``all_faces`` its faces
    (:func:`faces`), among which the landing face is found."""
    from robots import Environment, Scene, Table

    fobj = face_object(obj, source)
    scene = Scene(fobj, Environment(Table(0.0, table_height)))
    rest = pose3(fobj, (0.0, 0.0, 0.0), table_height)
    out = []
    for edge in bottom_edges(scene, rest):
        landed = tumble_pose(rest, edge, edge.landing)
        side = source.rotation.T @ edge.side_normal_in_object  # object frame
        target = max(all_faces, key=lambda f: f.normal_in_object @ side)
        # world_R_object = landed.R @ R_source = Rz(yaw) @ R_target
        rz = np.asarray(landed.rotation) @ source.rotation @ target.rotation.T
        if abs(rz[2, 2] - 1) > 1e-9:
            raise GrasplessError(f"Expected face {target.label!r} down after tumbling about {edge.name}", "object")
        yaw = math.atan2(rz[1, 0], rz[0, 0])
        out.append(Tumble(source.index, target.index, edge, np.array([landed.translation[0], landed.translation[1], yaw])))
    return out


def _clean(r: np.ndarray) -> np.ndarray:
    """Round the 1e-17s of exact axis rotations to zero (face labels and box sizes stay exact)."""
    r = np.where(np.abs(r) < 1e-14, 0.0, r)
    return r


