"""graspless.robots: fingers and pushers (Pinocchio), objects, scenes and contact geometry (coal).

::

    import robots
    scene = robots.load_scene("examples/scenes/paper_stationary.toml")
    problem = scene.problem()            # a stability.Problem built through coal's contact patches
    finger = robots.load_finger("finger_edu", base={"position": [0, 0, 0.1]})
    q = finger.ik([0.05, 0.0, 0.05]); finger.jacobian(q)
"""

from __future__ import annotations

import importlib

# The names are imported on first use: coal, Pinocchio and scipy take about a second, which a
# command that reads a problem file (no geometry) should not pay.
_EXPORTS = {
    "Finger": "finger",
    "ROBOTS": "loaders",
    "load_finger": "loaders",
    "check_pose": "poses",
    "pose_vector": "poses",
    "Collision": "environment",
    "ContactRequest": "contacts",
    "Leaving": "contacts",
    "Environment": "environment",
    "FingerContact": "finger_contact",
    "Obstacle": "environment",
    "Scene": "scene",
    "Support": "supports",
    "Table": "environment",
    "SceneSetup": "scene_file",
    "load_scene": "scene_file",
    "FrictionPatch": "terrain",
    "Rest": "terrain",
    "RestPose": "terrain",
    "RigidObject": "shapes",
    "Shape": "shapes",
    "box": "shapes",
    "convex": "shapes",
}

__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'robots' has no attribute {name!r}")
    value = getattr(importlib.import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
