"""graspless.robots: fingers and pushers (Pinocchio), objects, scenes and contact geometry (coal).

::

    import robots
    scene = robots.load_scene("examples/scenes/paper_stationary.toml")
    problem = scene.problem()            # a stability.Problem built through coal's contact patches
    finger = robots.load_finger("finger_edu", base={"position": [0, 0, 0.1]})
    q = finger.ik([0.05, 0.0, 0.05]); finger.jacobian(q)
"""

from .finger import Finger
from .loaders import ROBOTS, load_finger
from .poses import check_pose, pose_vector
from .scene import Collision, Environment, FingerContact, Obstacle, Scene, Support, Table
from .scene_file import SceneSetup, load_scene
from .shapes import RigidObject, Shape, box, convex

__all__ = [
    "ROBOTS",
    "Collision",
    "Environment",
    "Finger",
    "FingerContact",
    "Obstacle",
    "RigidObject",
    "Scene",
    "SceneSetup",
    "Shape",
    "Support",
    "Table",
    "box",
    "check_pose",
    "convex",
    "load_finger",
    "load_scene",
    "pose_vector",
]
