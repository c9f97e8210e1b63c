"""Loading fingers by name: our own URDF, or real robots from ``example-robot-data-loaders``."""

from __future__ import annotations

import functools
import importlib.resources
from dataclasses import dataclass
from typing import Any

import pinocchio as pin

from stability.errors import GrasplessError

from .finger import Finger

@dataclass(frozen=True)
class RobotInfo:
    """Where a robot comes from and how its tip touches: the tip frame is the centre of a sphere
    of ``tip_radius`` [m]; the tip's link may overlap the object by ``tip_allowance`` [m] (mesh
    facets, or a gripper's pads around its TCP)."""

    source: str | None  # example-robot-data name, or None for the shipped URDF
    tip: str
    tip_radius: float
    tip_allowance: float


ROBOTS: dict[str, RobotInfo] = {
    "graspless_finger": RobotInfo(None, "tip", 0.010, 0.001),
    "finger_edu": RobotInfo("finger_edu", "finger_tip_link", 0.0095, 0.001),  # measured on its mesh
    "allegro_right_hand": RobotInfo("allegro_right_hand", "link_3.0_tip", 0.012, 0.001),  # its tip spheres
    "panda": RobotInfo("panda", "panda_hand_tcp", 0.0, 0.01),  # pushes with the TCP between the pads
}


@functools.lru_cache(maxsize=None)
def _full_models(name: str) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """The robot's kinematic model, its collision and its visual geometry."""
    source = ROBOTS[name].source
    if source is None:
        path = importlib.resources.files("robots") / "models" / f"{name}.urdf"
        with importlib.resources.as_file(path) as urdf:
            model = pin.buildModelFromUrdf(str(urdf))
            collision = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.COLLISION)
            visual = pin.buildGeomFromUrdf(model, str(urdf), pin.GeometryType.VISUAL)
        return model, collision, visual
    try:
        import example_robot_data
    except ImportError:
        raise GrasplessError(
            f"robot {name!r} needs the package example-robot-data-loaders: pip install example-robot-data-loaders",
            "robot",
        ) from None
    robot = example_robot_data.load(source)
    return robot.model, robot.collision_model, robot.visual_model


@functools.lru_cache(maxsize=None)
def _chain_models(name: str, tip: str) -> tuple[pin.Model, pin.GeometryModel, pin.GeometryModel]:
    """The model reduced to the joints that move ``tip`` (the others locked at neutral), with its
    collision and visual geometry."""
    model, collision, visual = _full_models(name)
    if not model.existFrame(tip):
        tips = ", ".join(f.name for f in model.frames if f.type in (pin.FrameType.BODY, pin.FrameType.OP_FRAME))
        raise GrasplessError(f"Unknown frame {tip!r} of robot {name!r}; its link frames are {tips}", "tip")
    chain = set(model.supports[model.frames[model.getFrameId(tip)].parentJoint])
    if chain <= {0}:
        raise GrasplessError(f"Expected a frame that a joint of {name!r} moves, got {tip!r} (fixed to its base)", "tip")
    locked = [j for j in range(1, model.njoints) if j not in chain]
    if not locked:
        return model, collision, visual
    reduced, (reduced_collision, reduced_visual) = pin.buildReducedModel(model, [collision, visual], locked,
                                                                         pin.neutral(model))
    return reduced, reduced_collision, reduced_visual


def finger_visuals(name: str, tip: str | None = None) -> tuple[pin.Model, pin.GeometryModel]:
    """The kinematic model of robot ``name`` (as :func:`load_finger` reduces it to the joints that
    move ``tip``, by default the robot's tip frame in :data:`ROBOTS`) and its visual geometry (URDF
    ``<visual>``: primitives and meshes), shared: do not modify them."""
    if not isinstance(name, str) or name not in ROBOTS:
        raise GrasplessError(f"Unknown robot {name!r}; expected one of {', '.join(sorted(ROBOTS))}", "robot")
    model, _, visual = _chain_models(name, ROBOTS[name].tip if tip is None else tip)
    return model, visual


def load_finger(name: str, base: Any = None, tip: str | None = None) -> Finger:
    """A finger by robot name, placed at ``base`` (``world_T_base``; see :func:`robots.poses.check_pose`).

    ``name`` is one of :data:`ROBOTS`: ``graspless_finger`` (shipped, 3 DoF), ``finger_edu``
    (3 DoF), ``allegro_right_hand`` (one finger of the hand, chosen by ``tip``: ``link_3.0_tip``,
    ``link_7.0_tip``, ``link_11.0_tip``, ``link_15.0_tip``) or ``panda`` (7 arm joints, tip
    ``panda_hand_tcp``, used as a pusher). Joints that do not move the tip are locked at neutral,
    and the links they carry stay in the collision model. Each finger gets its own model copy.
    """
    if not isinstance(name, str) or name not in ROBOTS:
        raise GrasplessError(f"Unknown robot {name!r}; expected one of {', '.join(sorted(ROBOTS))}", "robot")
    info = ROBOTS[name]
    tip = info.tip if tip is None else tip
    if not isinstance(tip, str):
        raise GrasplessError(f"Expected a frame name, got {type(tip).__name__}", "tip")
    model, collision, _ = _chain_models(name, tip)
    return Finger(name=name, model=pin.Model(model), tip=tip, base=base, collision_model=collision.copy(),
                  tip_radius=info.tip_radius, tip_allowance=info.tip_allowance)

