"""Scene files (TOML or JSON): the object, the environment, the object's pose and motion, the fingers.

Example (``examples/scenes/paper_two_point_push.toml``)::

    [object]
    shape = "box"                # or "convex" with vertices = [[x, y, z], ...] (and optional faces)
    size = [2, 2, 1]             # [m]
    mass = 1.0                   # [kg], or density [kg/m^3]; inertia optional (else from the shape)
    [pose]                       # world_T_object, the object frame at its COM
    position = [0, 0, 0.5]
    rpy = [0, 0, 0]              # or quaternion = [qx, qy, qz, qw]; or rest = [x, y, yaw]: settled
                                 # on the terrain there (optional face = its outward normal)
    [motion]
    twist = [-1, 0, 0, 0, 0, 0]  # [m/s, rad/s], object frame at the COM
    follow = false               # true: the twist corrected to slide on the supports from below
    [environment]
    gravity = [0, 0, -9.8]
    table = { height = 0.0, friction = 0.2 }
    [[fingers]]                  # no robot: an ideal pusher point (position-controlled)
    contact = [1, 0.5, 0]        # [m], object frame
    friction = 0.2

Errors name the file and the field, e.g. ``scene.toml: fingers[0].robot: Unknown robot 'fingr'``.
"""

from __future__ import annotations

from dataclasses import dataclass
from os import PathLike
from typing import Any

import numpy as np
import pinocchio as pin

from stability import Problem
from stability.documents import check_description, check_keys, check_source, read_document
from stability.errors import GrasplessError
from stability.validation import check_vector, shown

from .contacts import ContactRequest
from .environment import Collision, Environment, Obstacle, Table, check_patch_count
from .finger_contact import FingerContact
from .loaders import load_finger
from .poses import check_pose
from .scene import Scene
from .scene_keys import TOP_KEYS, is_scene  # noqa: F401 (is_scene: part of this module's API)
from .shapes import RigidObject, Shape, box, convex
from .terrain import FrictionPatch

OBJECT_KEYS = {"shape", "size", "vertices", "faces", "mass", "density", "inertia"}
SHAPE_KEYS = {"shape", "size", "vertices", "faces"}
OBSTACLE_KEYS = SHAPE_KEYS | {"name", "pose", "friction"}
FINGER_KEYS = {"robot", "tip", "base", "contact", "control", "friction", "normal", "force", "torque", "q0", "edges"}
PATCH_KEYS = {"name", "polygon", "friction"}
MEASURE_KEYS = {"edges", "surface", "half_lines", "directions", "pieces", "contact_tolerance", "patch_tolerance"}
MOTION_KEYS = {"twist", "follow"}
REST_KEYS = {"rest", "face"}
ENVIRONMENT_KEYS = {"gravity", "table", "obstacles"}
TABLE_KEYS = {"height", "friction", "patches"}


@dataclass(eq=False)
class SceneSetup:
    """A scene file read and checked: the scene, the object's pose and twist, the finger contacts."""

    scene: Scene
    pose: pin.SE3
    twist: np.ndarray
    fingers: tuple[FingerContact, ...]
    description: str = ""
    source: str | None = None
    follow: bool = False  # the twist follows the supports from below (ContactRequest(follow=True))

    def problem(self) -> Problem:
        """The stability problem of this set-up (coal supports, IK of every finger).

        Raises when a finger link overlaps the object or the environment: z of a configuration
        the robot cannot be in means nothing.
        """
        try:
            problem = self.scene.contacts(self.pose, self.fingers, self.twist,
                                          request=ContactRequest(follow=self.follow))
            collisions = self.collisions()
            if collisions:
                c = collisions[0]
                raise GrasplessError(
                    f"Expected collision-free fingers, got {c.first} inside {c.second!r} by {c.depth:.3g} m", "fingers"
                )
        except GrasplessError as exc:
            raise exc.within(source=self.source) from None
        return problem

    def configurations(self) -> list[np.ndarray | None]:
        """Each finger's joint configuration (IK); ``None`` for pusher points."""
        return [self.scene.finger_configuration(self.pose, f) for f in self.fingers]

    def collisions(self) -> list[Collision]:
        """Overlaps of the object with the environment and of finger links with anything."""
        out = self.scene.object_collisions(self.pose)
        for f, q in zip(self.fingers, self.configurations()):
            if f.finger is not None:
                out += self.scene.finger_collisions(self.pose, f.finger, q)
        return out


def load_scene(source: str | PathLike | dict, *, name: str | None = None) -> SceneSetup:
    """Read the scene ``source``: a scene file's path (``.toml``, or JSON) or a dict with the same
    keys (``name``: the dict's file, for errors; a path names itself)."""
    return load_document(source, _setup, name)


def load_document(source: str | PathLike | dict, build, name: str | None = None):
    """``build(data, name)`` on the top-level mapping ``data`` of the file at path ``source`` (or on
    ``source`` itself when it is a dict), every error naming the file.

    ``build`` is a function of the mapping and the file's name; ``name`` is the file to name for a
    dict (``None``: none); for a path, the path names itself.
    """
    check_source(source)
    if name is not None and not isinstance(name, (str, PathLike)):
        raise GrasplessError(f"Expected the name of the dict's file (a path) or None, got {shown(name)}", "name")
    name = name if isinstance(source, dict) else str(source)
    data = source if isinstance(source, dict) else read_document(source)
    try:
        return build(data, name)
    except GrasplessError as exc:
        raise exc.within(source=name) from None


def document_header(data: dict, keys: set[str], required: tuple[str, ...]) -> str:
    """Check that the top-level mapping ``data`` of a document has only the keys ``keys`` and every
    table in ``required``; return its description ("" if none)."""
    check_keys(data, keys)
    for key in required:
        if key not in data:
            raise GrasplessError("Missing required table", key)
    return check_description(data)


def _setup(data: dict, source: str | None) -> SceneSetup:
    description = document_header(data, TOP_KEYS, ("object", "pose", "environment"))
    obj = nested(object_from_dict, expect_table(data["object"], "object"), "object")
    environment = nested(environment_from_dict, expect_table(data["environment"], "environment"), "environment")
    measure = nested(_measure, expect_table(data.get("measure", {}), "measure"), "measure")
    scene = nested(lambda m: Scene(obj, environment, **m), measure, "measure")
    pose = data["pose"]
    if isinstance(pose, dict) and "rest" in pose:
        pose = nested(lambda p: _rest_pose(p, scene), pose, "pose")
    else:
        pose = check_pose(pose, "pose")
    motion = expect_table(data.get("motion", {}), "motion")
    nested(lambda m: check_keys(m, MOTION_KEYS), motion, "motion")
    twist = check_vector(motion.get("twist", np.zeros(6)), "motion.twist", 6)
    follow = motion.get("follow", False)
    if not isinstance(follow, bool):
        raise GrasplessError(f"Expected true or false, got {shown(follow)}", "motion.follow")
    fingers = data.get("fingers", [])
    if not isinstance(fingers, list):
        raise GrasplessError(f"Expected a list of tables ([[fingers]]), got {type(fingers).__name__}", "fingers")
    contacts = tuple(nested(_finger, expect_table(f, f"fingers[{i}]"), f"fingers[{i}]") for i, f in enumerate(fingers))
    return SceneSetup(scene, pose, twist, contacts, description, source, follow)


def _rest_pose(value: dict, scene: Scene) -> pin.SE3:
    """``rest = [x, y, yaw]`` (optional ``face``: an outward normal in the object frame, default the
    face down): the object settled on the terrain there (:meth:`Scene.rest_pose`)."""
    check_keys(value, REST_KEYS)
    x, y, yaw = check_vector(value["rest"], "rest", 3)
    face = None
    if "face" in value:
        normal = check_vector(value["face"], "face", 3)
        norm = float(np.linalg.norm(normal))
        normals = scene.object.shape.facet_normals
        best = int(np.argmax(normals @ normal)) if norm > 0 else -1
        if best < 0 or normals[best] @ normal < (1 - 1e-6) * norm:
            raise GrasplessError(f"Expected the outward normal of one of the object's faces, got {normal.tolist()}",
                                 "face")
        face = best
    rest = scene.rest_pose(x, y, yaw, face)
    if rest.pose is None:
        raise GrasplessError(f"Expected a place where the object rests, got {rest.reason}", "rest")
    return rest.pose


def nested(build, value: Any, prefix: str):
    """``build(value)`` (``build`` a function of one argument, ``value`` its argument), with the
    field of any error nested under ``prefix``."""
    try:
        return build(value)
    except GrasplessError as exc:
        raise exc.within(prefix) from None


def expect_table(value: Any, field: str) -> dict:
    """``value`` if it is a table (a dict), else an error on ``field``."""
    if not isinstance(value, dict):
        raise GrasplessError(f"Expected a table, got {type(value).__name__}", field)
    return value


def _shape(data: dict) -> Shape:
    kind = data.get("shape")
    if kind == "box":
        if "size" not in data:
            raise GrasplessError("Missing required field (edge lengths [m] of the box)", "size")
        extra = sorted({"vertices", "faces"} & set(data))
        if extra:
            raise GrasplessError("Expected no vertices or faces for a box (use shape = \"convex\")", extra[0])
        return box(data["size"])
    if kind == "convex":
        if "vertices" not in data:
            raise GrasplessError("Missing required field (corner points [m])", "vertices")
        if "size" in data:
            raise GrasplessError("Expected no size for a convex shape (its vertices give it)", "size")
        return convex(data["vertices"], data.get("faces"))
    raise GrasplessError(f"Expected 'box' or 'convex', got {shown(kind)}", "shape")


def object_from_dict(data: dict) -> RigidObject:
    """The object of ``data``, the ``[object]`` table of a scene (or scenario) file."""
    check_keys(data, OBJECT_KEYS)
    return RigidObject.from_shape(_shape(data), data.get("mass"), data.get("density"), data.get("inertia"))


def environment_from_dict(data: dict) -> Environment:
    """The environment of ``data``, the ``[environment]`` table of a scene (or scenario) file."""
    check_keys(data, ENVIRONMENT_KEYS)
    table = None
    if "table" in data:
        t = expect_table(data["table"], "table")
        nested(lambda x: check_keys(x, TABLE_KEYS), t, "table")
        if "friction" not in t:
            raise GrasplessError("Missing required field", "table.friction")
        patches = t.get("patches", [])
        if not isinstance(patches, list):
            raise GrasplessError(f"Expected a list of tables ([[environment.table.patches]]), got "
                                 f"{type(patches).__name__}", "table.patches")
        nested(check_patch_count, len(patches), "table")  # before building them
        built = tuple(nested(_patch, expect_table(p, f"table.patches[{i}]"), f"table.patches[{i}]")
                      for i, p in enumerate(patches))
        table = nested(lambda x: Table(x["friction"], x.get("height", 0.0), built), t, "table")
    obstacles = data.get("obstacles", [])
    if not isinstance(obstacles, list):
        raise GrasplessError(f"Expected a list of tables ([[environment.obstacles]]), got {type(obstacles).__name__}",
                             "obstacles")
    built = tuple(nested(lambda o, i=i: _obstacle(o, i), expect_table(o, f"obstacles[{i}]"), f"obstacles[{i}]")
                  for i, o in enumerate(obstacles))
    return Environment(table, built, data.get("gravity", (0.0, 0.0, -9.81)))


def _patch(data: dict) -> FrictionPatch:
    check_keys(data, PATCH_KEYS)
    for key in ("name", "polygon", "friction"):
        if key not in data:
            raise GrasplessError("Missing required field", key)
    return FrictionPatch(data["name"], data["polygon"], data["friction"])


def _obstacle(data: dict, index: int) -> Obstacle:
    check_keys(data, OBSTACLE_KEYS)
    if "friction" not in data:
        raise GrasplessError("Missing required field", "friction")
    name = data.get("name", f"obstacle {index}")
    if not isinstance(name, str) or not name:
        raise GrasplessError(f"Expected a non-empty string, got {shown(name)}", "name")
    return Obstacle(name, _shape(data), check_pose(data.get("pose"), "pose"), data["friction"])


def _measure(data: dict) -> dict:
    check_keys(data, MEASURE_KEYS)
    return dict(data)


def _finger(data: dict) -> FingerContact:
    check_keys(data, FINGER_KEYS)
    if "contact" not in data:
        raise GrasplessError("Missing required field (the contact point [m] in the object frame)", "contact")
    if "friction" not in data:
        raise GrasplessError("Missing required field (the Coulomb coefficient at the fingertip)", "friction")
    finger = None
    if "robot" in data:
        finger = load_finger(data["robot"], check_pose(data.get("base"), "base"), data.get("tip"))
    else:
        extra = sorted({"tip", "base", "q0"} & set(data))
        if extra:
            raise GrasplessError("Expected a robot for this field (without one the finger is a pusher point)", extra[0])
    return FingerContact(
        data["contact"],
        finger,
        data.get("control", "position"),
        data["friction"],
        data.get("edges"),
        data.get("normal"),
        data.get("force"),
        data.get("torque"),
        data.get("q0"),
    )
