"""Scene files: every malformed field is a GrasplessError naming the file and the field; CLI exit 2."""

import copy
import json
import re
import tomllib

import pytest

import robots
from conftest import ROOT, set_field
from planner.cli import main
from stability import GrasplessError

SCENES = ROOT / "examples" / "scenes"
PUSH = tomllib.loads((SCENES / "paper_two_point_push.toml").read_text())
FORCE = tomllib.loads((SCENES / "finger_edu_force.toml").read_text())
L_SHAPE = [[0, 0, 0], [2, 0, 0], [2, 1, 0], [1, 1, 0], [1, 2, 0], [0, 2, 0],
           [0, 0, 1], [2, 0, 1], [2, 1, 1], [1, 1, 1], [1, 2, 1], [0, 2, 1]]
CUBE = [[x, y, z] for x in (0, 1) for y in (0, 1) for z in (0, 1)]


def _set(base, path, value):
    def mutate():
        data = copy.deepcopy(base)
        set_field(data, path, value)
        return data
    return mutate


CASES = [
    # (mutated scene, field named in the message, words of the message)
    (_set(PUSH, ["object"], KeyError), "object", "Missing required table"),
    (_set(PUSH, ["objekt"], {}), "objekt", "Unknown field"),
    (_set(PUSH, ["object", "shape"], "sphere"), "object.shape", "Expected 'box' or 'convex'"),
    (_set(PUSH, ["object", "size"], [2, 2]), "object.size", "shape (3,)"),
    (_set(PUSH, ["object", "size"], [2, -2, 1]), "object.size", "positive edge lengths"),
    (_set(PUSH, ["object", "density"], 3.0), "object.mass", "exactly one of 'mass'"),
    (_set(PUSH, ["object", "mass"], -1.0), "object.mass", "Expected a number > 0"),
    (_set(PUSH, ["object", "inertia"], [[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "object.inertia", "positive-definite"),
    (_set(PUSH, ["object"], {"shape": "convex", "vertices": L_SHAPE, "mass": 1.0}), "object.vertices[3]",
     "on the surface, not at a corner"),
    (_set(PUSH, ["object"], {"shape": "convex", "vertices": CUBE, "faces": [[0, 1, 7]], "mass": 1.0}),
     "object.faces[0]", "not convex"),
    (_set(PUSH, ["object"], {"shape": "convex", "vertices": CUBE[:4], "mass": 1.0}), "object.vertices",
     "spanning a volume"),
    (_set(PUSH, ["pose", "position"], [0, 0, "high"]), "pose.position", "strings"),
    (_set(PUSH, ["pose", "quaternion"], [0, 0, 0, 1]), "pose.quaternion", "'rpy' or 'quaternion', got both"),
    (_set(_set(PUSH, ["fingers"], [])(), ["pose", "position"], [3, 1, 2.5]), "pose", "touch something"),
    (_set(PUSH, ["pose", "position"], [3, 1, 0.4]), "pose", "not to overlap it: it is 0.1 m inside"),
    (_set(PUSH, ["motion", "twist"], [-1, 0, 0.5, 0, 0, 0]), "twist", "contact with 'table'"),
    (_set(PUSH, ["motion", "twist"], [1, 0, 0]), "motion.twist", "shape (6,)"),
    (_set(PUSH, ["environment", "table", "friction"], -0.2), "environment.table.friction", "Expected a number >= 0"),
    (_set(PUSH, ["environment", "table", "friction"], KeyError), "environment.table.friction", "Missing"),
    (_set(PUSH, ["environment", "gravity"], [0, 0, float("nan")]), "environment.gravity", "finite"),
    (_set(PUSH, ["environment", "obstacles"], [{"shape": "box", "size": [1, 1, 1]}]),
     "environment.obstacles[0].friction", "Missing"),
    (_set(PUSH, ["fingers", 0, "contact"], [1, 0.5, 2]), "fingers[0].contact", "on the object's surface"),
    (_set(PUSH, ["fingers", 0, "contact"], [1, 1, 0]), "fingers[0].contact", "on an edge or a vertex"),
    (_set(PUSH, ["fingers", 0, "friction"], KeyError), "fingers[0].friction", "Missing"),
    (_set(PUSH, ["fingers", 0, "control"], "force"), "fingers[0].robot", "Expected a robot"),
    (_set(PUSH, ["fingers", 0, "base"], {"position": [0, 0, 0]}), "fingers[0].base", "Expected a robot"),
    (_set(PUSH, ["fingers"], {"contact": [1, 0, 0]}), "fingers", "Expected a list"),
    (_set(FORCE, ["fingers", 0, "robot"], "trifinger"), "fingers[0].robot", "Unknown robot 'trifinger'"),
    (_set(FORCE, ["fingers", 0, "tip"], "finger_tip"), "fingers[0].tip", "Unknown frame 'finger_tip'"),
    (_set(FORCE, ["fingers", 0, "force"], KeyError), "fingers[0].force", "exactly one of 'force'"),
    (_set(FORCE, ["fingers", 0, "torque"], [0.1, 0.2]), "fingers[0].force", "exactly one of 'force'"),
    (_set(FORCE, ["fingers", 0, "base"], {"position": [2, 0, 0]}), "fingers[0].contact", "can reach"),
    (_set(FORCE, ["fingers", 0, "q0"], [0, 0]), "fingers[0].q0", "shape (3,)"),
    (_set(FORCE, ["measure", "surface"], "edges"), "measure.surface", "Expected one of"),
    (_set(FORCE, ["measure", "edges"], 2), "measure.edges", "Expected an integer >= 3"),
    (_set(FORCE, ["measure", "contact_tolerance"], 0), "measure.contact_tolerance", "Expected a number > 0"),
    (_set(FORCE, ["measure", "contact_tolerance"], 0.01), "measure.contact_tolerance", "at most 1 %"),
    (_set(FORCE, ["measure", "directions"], [[1, 0, 0, 0, 0]]), "measure.directions", "shape"),
    (_set(FORCE, ["fingers", 0, "tip"], "finger_base_link"), "fingers[0].tip", "that a joint of 'finger_edu' moves"),
    (_set(PUSH, ["object", "size"], [True, 2, 1]), "object.size", "boolean"),
    (_set(PUSH, ["object", "inertia"], [[1, 0, 0], [0, 1, 0], [0, 0, 3]]), "object.inertia", "I1 + I2 >= I3"),
    (_set(PUSH, ["object"], {"shape": "convex", "vertices": [[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, float("nan")]],
                             "mass": 1.0}), "object.vertices", "finite"),
    (_set(PUSH, ["object"], 3), "object", "Expected a table"),
    (_set(PUSH, ["fingers", 0], 3), "fingers[0]", "Expected a table"),
    (_set(PUSH, ["fingers", 0, "normal"], [1, 0, 0]), "fingers[0].normal", "pointing into the object"),
]


@pytest.mark.parametrize("mutate, field, words", CASES, ids=[c[1] + ":" + c[2][:20] for c in CASES])
def test_bad_scene_names_file_and_field(tmp_path, mutate, field, words):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(mutate()))
    with pytest.raises(GrasplessError, match=re.escape(words)) as info:
        robots.load_scene(path).problem()
    assert info.value.field == field
    assert info.value.source == str(path)


def test_error_messages_are_one_line(tmp_path):
    for mutate, _, _ in CASES:
        path = tmp_path / "scene.json"
        path.write_text(json.dumps(mutate()))
        with pytest.raises(GrasplessError) as info:
            robots.load_scene(path).problem()
        assert "\n" not in str(info.value)


def test_object_pose_as_a_matrix(tmp_path):
    data = copy.deepcopy(PUSH)
    data["pose"] = [[1, 0, 0, 3], [0, 1, 0, 1], [0, 0, 1, 0.5], [0, 0, 0, 1]]
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(data))
    assert robots.load_scene(path).pose.translation.tolist() == [3, 1, 0.5]


def test_malformed_toml(tmp_path):
    path = tmp_path / "scene.toml"
    path.write_text("[object\nshape = 'box'\n")
    with pytest.raises(GrasplessError, match="invalid TOML") as info:
        robots.load_scene(path)
    assert info.value.source == str(path)


@pytest.mark.parametrize("mutate, field, words", CASES[:3] + CASES[14:16] + CASES[27:29])
def test_cli_bad_scene_exits_2_with_one_line(tmp_path, capsys, mutate, field, words):
    path = tmp_path / "scene.json"
    path.write_text(json.dumps(mutate()))
    assert main(["z", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and f"{path}: {field}: " in err and "Traceback" not in err


def test_cli_evaluates_scene_files(capsys):
    files = [str(SCENES / f"{n}.toml") for n in ("paper_stationary", "paper_two_point_push", "finger_edu_force")]
    assert main(["z", "--json", *files]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [round(r["z"], 4) for r in rows[:2]] == [1.3208, 0.2642]
    assert rows[2]["feasible"] and rows[2]["z"] > 0
