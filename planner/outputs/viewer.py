"""A plan in 3D: one self-contained HTML file (three.js inline, no request leaves the page).

:func:`viewer_html` turns a plan file's dict and its scenario into the page: the table, friction
patches and obstacles, the object at every written pose coloured by z on one fixed scale, the
pusher spheres, the finger links (the robots' URDF visuals, placed with Pinocchio at the plan's
joint angles), the nominal contact forces at every pose, and at the weakest pose the limiting
disturbance (force and moment arrows, labelled in N and N·m). Play, pause, a timeline and a speed.

The page reads one JSON document (``<script id="plan-data">``); ``viewer.js`` draws it. The
three.js bundle (``viewer_assets/three.bundle.min.js``) is built from npm by ``make viewer-bundle``.
"""

from __future__ import annotations

import base64
import html
import importlib.resources
import json
import math
import re
from dataclasses import dataclass, field
from typing import Any

import coal
import numpy as np
import pinocchio as pin
from scipy.spatial import ConvexHull

from robots.loaders import finger_visuals
from robots.poses import pose7, pose_from_vector
from stability.errors import GrasplessError
from stability.result import z_from_json, z_to_json

#: Digits kept in the page's numbers (0.1 µm, 1e-6 of a quaternion).
DIGITS = 6


def _asset(name: str) -> str:
    return (importlib.resources.files("planner.outputs") / "viewer_assets" / name).read_text(encoding="utf-8")


def _hull(vertices: np.ndarray) -> dict[str, list]:
    """A convex body as triangles: its corners [m] and the faces of their hull (outward order)."""
    vertices = np.asarray(vertices, dtype=float)
    hull = ConvexHull(vertices)
    faces = []
    for simplex, equation in zip(hull.simplices, hull.equations):
        a, b, c = vertices[simplex]
        if np.cross(b - a, c - a) @ equation[:3] < 0:  # counter-clockwise seen from outside
            simplex = simplex[[0, 2, 1]]
        faces.append([int(i) for i in simplex])
    return {"vertices": np.round(vertices, DIGITS).tolist(), "faces": faces}


def _geometry(g: pin.GeometryObject) -> dict[str, Any]:
    """A visual geometry for three.js: a primitive by its sizes, or a mesh by its triangles."""
    shape = g.geometry
    colour = [round(float(c), 3) for c in np.asarray(g.meshColor)[:3]]
    if isinstance(shape, coal.Box):
        return {"kind": "box", "size": (2 * np.asarray(shape.halfSide)).round(DIGITS).tolist(), "colour": colour}
    if isinstance(shape, coal.Cylinder):
        return {"kind": "cylinder", "radius": float(shape.radius), "length": 2 * float(shape.halfLength),
                "colour": colour}
    if isinstance(shape, coal.Capsule):
        return {"kind": "capsule", "radius": float(shape.radius), "length": 2 * float(shape.halfLength),
                "colour": colour}
    if isinstance(shape, coal.Sphere):
        return {"kind": "sphere", "radius": float(shape.radius), "colour": colour}
    if isinstance(shape, coal.BVHModelBase):
        vertices = np.asarray(shape.vertices(), dtype=float).reshape(-1, 3)
        triangles = [[int(v) for v in (t[0], t[1], t[2])] for t in (shape.tri_indices(i) for i in range(shape.num_tris))]
        scale = np.asarray(g.meshScale, dtype=float)
        return {"kind": "mesh", "vertices": np.round(vertices * scale, DIGITS).tolist(), "faces": triangles,
                "colour": colour}
    if isinstance(shape, coal.ConvexBase):
        vertices = np.array([shape.points(i) for i in range(shape.num_points)], dtype=float)
        return {"kind": "mesh", **_hull(vertices * np.asarray(g.meshScale, dtype=float)), "colour": colour}
    raise GrasplessError(f"Expected a box, cylinder, capsule, sphere or mesh visual, got {type(shape).__name__}",
                         f"visual {g.name!r}")


class _Fingers:
    """The finger links of pivot segments: their geometries once, their placements per pose."""

    def __init__(self) -> None:
        self.geometries: list[dict[str, Any]] = []
        self._models: dict[str, tuple[pin.Model, pin.Data, pin.GeometryModel, pin.GeometryData, int]] = {}

    def _model(self, robot: str):
        if robot not in self._models:
            model, visual = finger_visuals(robot)
            first = len(self.geometries)
            self.geometries += [_geometry(g) for g in visual.geometryObjects]
            self._models[robot] = (model, model.createData(), visual, pin.GeometryData(visual), first)
        return self._models[robot]

    def placements(self, robot: str, base: pin.SE3, q: list[float]) -> list[list]:
        """[geometry index, world pose (x, y, z, qx, qy, qz, qw)] of each visual of ``robot`` at ``q``."""
        model, data, visual, gdata, first = self._model(robot)
        pin.forwardKinematics(model, data, np.asarray(q, dtype=float))
        pin.updateGeometryPlacements(model, data, visual, gdata)
        return [[first + k, pose7(base * gdata.oMg[k], DIGITS)] for k in range(len(visual.geometryObjects))]


def _sphere_centres(segment: dict, shape, radius: float) -> list[list[float]]:
    """The pusher spheres' centres in the object frame: a push's points moved out along their normal,
    a tumble's points out along the face they lie on."""
    if segment["mode"] == "push":
        p = np.asarray(segment["pusher"]["points_in_object"], dtype=float).reshape(-1, 3)
        n = np.asarray(segment["pusher"]["normal_in_object"], dtype=float)
        return np.round(p - radius * n, DIGITS).tolist()
    if segment["mode"] == "tumble":
        out = []
        for f in segment["fingers"]:
            p = np.asarray(f["p_in_object"], dtype=float)
            k = int(np.argmax(shape.facet_normals @ p + shape.facet_offsets))  # the face it lies on
            out.append(np.round(p + radius * shape.facet_normals[k], DIGITS).tolist())
        return out
    return []


@dataclass
class _Timeline:
    """The page's segments and frames in the plan's order, built segment by segment."""

    rests: list[dict]  # not shown yet: each goes before the segment that starts where it is
    shape: Any  # the object's shape (facets for the tumble fingers' spheres)
    pusher_radius: float  # [m]
    fingers: _Fingers = field(default_factory=_Fingers)
    segments: list[dict[str, Any]] = field(default_factory=list)
    frames: list[dict[str, Any]] = field(default_factory=list)
    weakest: dict[str, Any] | None = None  # its frame, z and limiting disturbance

    def add_rests(self, position: list[float]) -> None:
        """Each rest not shown yet at ``position`` (its first three: the COM [m]), as a segment of one frame."""
        for rest in [r for r in self.rests if np.allclose(r["pose"][:3], position[:3], atol=1e-6)]:
            self.rests.remove(rest)
            self.segments.append({"mode": "rest", "z": _json_z(z_from_json(rest.get("z"))), "label": "rest",
                                  "spheres": []})
            self.frames.append({"segment": len(self.segments) - 1, "pose": rest["pose"],
                                "z": z_from_json(rest.get("z")), "links": [], "forces": _forces(rest.get("forces"))})

    def add_segment(self, s: dict) -> None:
        """The plan file's segment dict ``s`` as a segment and a frame per pose; keeps the weakest pose."""
        poses = s["poses"]
        index = len(self.segments)
        self.segments.append({"mode": s["mode"], "z": _json_z(z_from_json(s.get("z"))), "label": _label(s),
                              "spheres": _sphere_centres(s, self.shape, self.pusher_radius)})
        pose_z = s.get("pose_z")
        forces = s.get("forces") or [None] * len(poses)
        phase_starts = [p["first_pose"] for p in s.get("phases", [])]
        for k, pose in enumerate(poses):
            links = self._links(s, k, phase_starts) if s["mode"] == "pivot" else []
            z = z_from_json(pose_z[k]) if pose_z is not None else z_from_json(s.get("z"))
            self.frames.append({"segment": index, "pose": pose, "z": z, "links": links, "forces": _forces(forces[k]),
                                "written": True})
        w = s.get("weakest")
        if w and w.get("limiting_disturbance_in_object") is not None and z_from_json(w.get("z")) is not None:
            z = z_from_json(w["z"])
            if self.weakest is None or z < self.weakest["z"]:
                self.weakest = {"frame": len(self.frames) - len(poses) + int(w["pose"]), "z": z,
                                "disturbance": w["limiting_disturbance_in_object"]}

    def _links(self, s: dict, k: int, phase_starts: list[int]) -> list[list]:
        """The finger links' placements at pose ``k`` of pivot segment ``s`` (its phases start at ``phase_starts``)."""
        phase = max(i for i, first in enumerate(phase_starts) if first <= k)
        links = []
        for i, f in enumerate(s["fingers"]):
            links += self.fingers.placements(f["robot"], pose_from_vector(s["phases"][phase]["finger_bases"][i]),
                                             f["q"][k])
        return links


def viewer_data(plan: dict, scenario, title: str, simulated: list | None = None) -> dict[str, Any]:
    """The page's JSON document (see the module) from a plan file's dict ``plan`` and its push
    ``scenario`` (for a mode plan: its ``base``), titled ``title``; ``simulated``: a second track,
    the simulated object's pose (x y z qx qy qz qw, or None where the trial had stopped) at each
    written pose of the plan, in order (``graspless simulate``)."""
    sc = scenario
    env = sc.environment
    table = env.table
    timeline = _Timeline(list(plan.get("rests", [])), sc.object.shape, sc.pusher_radius)
    for s in plan.get("segments", []):
        timeline.add_rests(s["poses"][0])
        timeline.add_segment(s)
    if plan.get("segments"):
        timeline.add_rests(plan["segments"][-1]["poses"][-1])  # a rest at the end
    frames, weakest = timeline.frames, timeline.weakest
    finite = [f["z"] for f in frames if f["z"] is not None and math.isfinite(f["z"]) and f["z"] > 0]
    return {
        "title": title,
        "min_z": _json_z(z_from_json(plan.get("min_z"))),
        "z_max": max(finite, default=1.0) or 1.0,
        "table": {"height": table.height, "bounds": np.asarray(sc.bounds).round(DIGITS).tolist(),
                  "patches": [{"name": p.name, "friction": p.friction,
                               "polygon": np.round(p.polygon_in_world, DIGITS).tolist()} for p in table.patches]},
        "obstacles": [{"name": o.name, **_hull(o.shape.vertices @ np.asarray(o.pose.rotation).T
                                                + np.asarray(o.pose.translation))} for o in env.obstacles],
        "object": _hull(sc.object.shape.vertices),
        "pusher_radius": sc.pusher_radius,
        "link_geometries": timeline.fingers.geometries,
        "segments": timeline.segments,
        "frames": _packed_frames(frames),
        "weakest": None if weakest is None else {**weakest, "z": _json_z(weakest["z"])},
        "simulated": None if simulated is None else _second_track(frames, simulated),
    }


def _second_track(frames: list[dict[str, Any]], simulated: list) -> list:
    """The ``simulated`` poses (one per written pose) per frame: a rest's frame shows the pose before it."""
    written = sum(1 for f in frames if f.get("written"))
    if len(simulated) != written:
        raise GrasplessError(f"Expected {written} simulated poses (one per written pose), got {len(simulated)}",
                             "simulated")
    out, k, last = [], 0, None
    for f in frames:
        if f.get("written"):
            last = simulated[k]
            k += 1
        out.append(None if last is None else [round(float(v), DIGITS) for v in last])
    return out


def _packed_frames(frames: list[dict[str, Any]]) -> dict[str, Any]:
    """The frames as little-endian typed arrays in base64 (a tenth of the size of JSON numbers): per
    frame its pose (7 float32), z (float32; NaN: none), segment (uint32), and offsets into the
    flat arrays of link placements (geometry uint16; pose 7 float16, in the object's frame: within
    its reach, 0.3 mm at 1 m) and forces (point and force, 6 float16, object frame: 1e-3 relative;
    the forces over ``force_scale`` [N], the largest, so that none overflows a half float)."""
    def packed(values, dtype) -> str:
        return base64.b64encode(np.asarray(values, dtype=dtype).astype(np.dtype(dtype).newbyteorder("<")).tobytes()
                                ).decode("ascii")

    links = []
    for f in frames:
        inverse = pose_from_vector(f["pose"]).inverse()
        links += [(g, pose7(inverse * pose_from_vector(p), DIGITS)) for g, p in f["links"]]
    forces = np.array([c for f in frames for c in f["forces"]], dtype=float).reshape(-1, 6)
    scale = float(np.abs(forces[:, 3:]).max(initial=0.0)) or 1.0
    forces[:, 3:] /= scale
    return {
        "count": len(frames),
        "pose": packed([f["pose"] for f in frames], np.float32),
        "z": packed([math.nan if f["z"] is None else f["z"] for f in frames], np.float32),
        "segment": packed([f["segment"] for f in frames], np.uint32),
        "link_start": packed(np.cumsum([0] + [len(f["links"]) for f in frames]), np.uint32),
        "link_geometry": packed([g for g, _ in links], np.uint16),
        "link_pose": packed([p for _, p in links], np.float16),
        "force_start": packed(np.cumsum([0] + [len(f["forces"]) for f in frames]), np.uint32),
        "force": packed(forces, np.float16),
        "force_scale": scale,
    }


def _json_z(z: float | None) -> float | str | None:
    """``z`` for the page's JSON (:func:`stability.result.z_to_json`), rounded to :data:`DIGITS`."""
    value = z_to_json(z)
    return round(value, DIGITS) if isinstance(value, float) else value


def _label(segment: dict) -> str:
    mode = segment["mode"]
    if mode == "push":
        return f"push ({segment['kind']}, {segment['pusher']['placement']})"
    if mode == "tumble":
        return f"tumble {segment['support']['from_face']} -> {segment['support']['to_face']}"
    return f"pivot on {segment['support']['face']}"


def _forces(field: dict | None) -> list[list[float]]:
    """[p (3), f (3)] per contact point, object frame [m, N], from a plan file's ``forces``."""
    if not field:
        return []
    return [[*p, *f] for c in field["contacts"] for p, f in zip(c["points_in_object"], c["forces_in_object"])]


#: What JSON inside a <script> element must not hold. "</script" ends the element, and "<!--" followed
#: by "<script" makes the HTML tokenizer skip the next "</script>" (the "script data double escaped"
#: state): no "<" at all. ">", "&" and U+2028/U+2029 (line ends in older JavaScript) for good measure.
_SCRIPT_ESCAPES = str.maketrans({"<": "\\u003c", ">": "\\u003e", "&": "\\u0026", "\u2028": "\\u2028",
                                 "\u2029": "\\u2029"})


def _script_json(value: Any) -> str:
    """``value`` as JSON that is inert inside a ``<script>`` element and parses back to ``value``
    (the escaped characters can only be inside JSON strings, where \\uXXXX means the same)."""
    return json.dumps(value, separators=(",", ":"), allow_nan=False).translate(_SCRIPT_ESCAPES)


def viewer_html(plan: dict, scenario, title: str, simulated: list | None = None) -> str:
    """The self-contained page (see the module) of the plan file's dict ``plan`` on its push
    ``scenario`` (for a mode plan: its ``base``), titled ``title`` (escaped in the page's title);
    ``simulated`` a second track (:func:`viewer_data`)."""
    parts = {"title": html.escape(title), "three": _asset("three.bundle.min.js"),
             "data": _script_json(viewer_data(plan, scenario, title, simulated)), "viewer": _asset("viewer.js")}
    return re.sub(r"\{\{(\w+)\}\}", lambda m: parts[m.group(1)], _asset("page.html"))  # one pass: inserts are not rescanned
