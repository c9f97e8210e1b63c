"""Where the object touches the environment (:class:`Support`): the support polygons, edges and
vertices coal's contact patches give on each body at a pose, cut by the table's friction patches.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import coal
import numpy as np
import pinocchio as pin

from stability.errors import GrasplessError

from .live import LiveScene
from .terrain import split_by_patches


@dataclass(frozen=True, eq=False)
class Support:
    """Where the object touches one environment body, in the object frame.

    ``points_in_object`` [m] are 1 point (vertex contact), 2 (edge: a line contact) or the
    vertices of the support polygon in order; ``normal_in_object`` points into the object.
    """

    body: str
    points_in_object: np.ndarray
    normal_in_object: np.ndarray
    friction: float


def find_supports(live: LiveScene, pose: pin.SE3) -> list[Support]:
    """:meth:`robots.Scene.supports` of the scene of ``live`` at a checked ``pose`` (``world_T_object``);
    the polygons may be the memo's own arrays (do not modify them).

    Raises when the object overlaps a body by more than the contact tolerance.
    """
    rotation = np.asarray(pose.rotation)
    translation = np.asarray(pose.translation)
    flat = live.flat_on_table(rotation, translation)
    if flat is not None:
        support = Support("table", *live.face_polygon(live.bottom), live.environment.table.friction)
        if not flat:
            return []
        if live.friction_patches:
            return patch_supports(live, support.points_in_object, support.normal_in_object, rotation, translation,
                                  support.friction)
        return [support]
    tf = coal.Transform3s(rotation, translation)
    shape = live.geometry
    result, snapped, patches = live.result, live.snapped, live.patches
    inward = None
    out = []
    for name, body, body_tf, friction, faces in live.bodies:
        result.clear()
        coal.collide(body, body_tf, shape, tf, live.request, result)
        if not result.isCollision():
            continue
        contacts = [result.getContact(k) for k in range(result.numContacts())]
        depth = -min(c.penetration_depth for c in contacts)
        if depth > live.contact_tolerance:
            raise GrasplessError(
                f"Expected the object to touch {name!r}, not to overlap it: it is {depth:.3g} m inside", "pose"
            )
        # coal's normal between two polytopes is GJK/EPA-accurate (~1e-5 rad), and the patch is cut
        # along it: snap it to a face normal of either body first, then ask for the patch.
        if inward is None:
            inward = live.outward_negated @ rotation.T
        faces[: live.facets] = inward  # faces: [the object's inward normals; the body's], a buffer of LiveScene
        snapped.clear()
        facet = None
        for c in contacts:
            normal = np.asarray(c.normal, dtype=float)
            normal = normal / math.sqrt(normal @ normal)  # np.linalg.norm is sqrt(x.dot(x))
            best = int((faces @ normal).argmax())
            if faces[best] @ normal > live.cos_snap:
                normal = faces[best]
                facet = best if best < live.facets else None
            snapped.addContact(coal.Contact(body, shape, c.b1, c.b2, c.pos, normal, c.penetration_depth))
        patches.set(live.patch_request)
        coal.computeContactPatch(body, body_tf, shape, tf, snapped, live.patch_request, patches)
        for k in range(patches.numContactPatches()):
            patch = patches.getContactPatch(k)
            world = np.array([patch.getPoint(i) for i in range(patch.size())])
            points = (world - translation) @ rotation
            normal = rotation.T @ np.asarray(patch.getNormal(), dtype=float)
            normal /= math.sqrt(normal @ normal)
            if facet is not None:  # the object's own face: put the points exactly on its plane
                f, d = live.facet_normals[facet], live.facet_offsets[facet]
                # points - np.outer(points @ f + d, f), elementwise in floats (the same roundings)
                f0, f1, f2 = f.tolist()
                points = np.array([[x - s * f0, y - s * f1, z - s * f2]
                                   for (x, y, z), s in zip(points.tolist(), (points @ f + d).tolist())])
            polygon = live.polygon(points, normal)
            if facet is not None:  # the object's whole face: its exact corners (the same bits at every pose)
                polygon, normal = live.canonical(facet, polygon, normal)
            if name == "table" and live.friction_patches:
                out += patch_supports(live, polygon, normal, rotation, translation, friction)
            else:
                out.append(Support(name, polygon, normal, friction))
    return out


def patch_supports(live: LiveScene, polygon: np.ndarray, normal: np.ndarray, rotation: np.ndarray,
                   translation: np.ndarray, friction: float) -> list[Support]:
    """A support on the table of the scene of ``live`` cut by its friction patches, each piece with its
    own μ (body ``"table:<patch>"`` inside a patch): ``polygon`` [m] and unit ``normal`` (into the
    object) in the object frame, the object at ``rotation`` and ``translation`` [m]
    (``world_T_object``), ``friction`` the table's coefficient."""
    xy = (polygon @ rotation.T + translation)[:, :2]
    low, high = xy.min(axis=0), xy.max(axis=0)
    if not any(np.all(low <= b[1]) and np.all(b[0] <= high) for b in live.friction_patches):
        return [Support("table", polygon, normal, friction)]
    table = live.environment.table
    pieces = split_by_patches(xy, table.patches, friction, live.polygon_tol)
    if len(pieces) == 1:  # wholly on one patch (or on none): the polygon as it was, bit for bit
        _, mu, patch = pieces[0]
        return [Support("table" if patch is None else f"table:{patch}", polygon, normal, mu)]
    out = []
    for piece, mu, patch in pieces:
        world = np.column_stack([piece, np.full(len(piece), table.height)])
        out.append(Support("table" if patch is None else f"table:{patch}", (world - translation) @ rotation,
                           normal, mu))
    return out
