"""Every malformed field gives a GrasplessError naming the file and the field, and CLI exit 2."""

import copy
import json
import math

import pytest

import stability
from conftest import PAPER, set_field
from planner.cli import main

BASE = json.loads((PAPER / "two_point_push.json").read_text())
FORCE_FINGER = {"type": "force_finger", "position": [1, 0, 0], "normal": [-1, 0, 0], "friction": 0.2,
                "jacobian": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "torque": [-1, 0, 0]}


def _set(path, value):
    return lambda d: set_field(d, path, value)


CASES = [
    # (mutation, field named in the message, words of the message)
    (_set(["contacts", 0, "friction"], -0.2), "contacts[0].friction", "Expected a number >= 0, got -0.2"),
    (_set(["contacts", 0, "position"], [math.nan, 0, 0]), "contacts[0].position", "finite"),
    (_set(["contacts", 0, "normal"], [0, 0, 0]), "contacts[0].normal", "nonzero"),
    (_set(["contacts", 0, "normal"], KeyError), "contacts[0].normal", "Missing required field"),
    (_set(["contacts", 0, "type"], "gripper"), "contacts[0].type", "Expected one of"),
    (_set(["contacts", 0, "edges"], 2), "contacts[0].edges", "Expected an integer >= 3, got 2"),
    (_set(["contacts", 0, "edges"], 4.5), "contacts[0].edges", "Expected an integer"),
    (_set(["contacts", 0, "frction"], 0.2), "contacts[0].frction", "Unknown field"),
    (_set(["contacts", 1], "finger"), "contacts[1]", "Expected an object"),
    (_set(["contacts"], {"a": 1}), "contacts", "Expected a list"),
    (_set(["known_wrench"], [0, 0, -9.8, 0, 0]), "known_wrench", "Expected a vector with shape (6,), got (5,)"),
    (_set(["known_wrench"], KeyError), "known_wrench", "Expected the known wrench"),
    (_set(["twist"], [0, 0, 0]), "twist", "shape (6,), got (3,)"),
    (_set(["twist"], [0, 0, 1, 0, 0, 0]), "surfaces[0]", "keeps the contact"),
    (_set(["mass"], 0), "mass", "Expected a number > 0, got 0"),
    (_set(["mass"], "heavy"), "mass", "Expected a number"),
    (_set(["inertia"], [[1, 0, 0], [0, -1, 0], [0, 0, 1]]), "inertia", "positive-definite"),
    (_set(["inertia"], [[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "inertia", "symmetric"),
    (_set(["inertia"], [[1, 0], [0, 1]]), "inertia", "shape (3, 3), got (2, 2)"),
    (_set(["mass_matrix"], [[1] * 6] * 6), "mass_matrix", "either 'mass_matrix' or 'mass'"),
    (_set(["gravity"], 9.8), "gravity", "Unknown field"),
    (_set(["directions"], "paper77"), "directions", "Expected 'paper76'"),
    (_set(["directions"], {"sphere": 5}), "directions", "at least 12"),
    (_set(["directions"], [[1, 0, 0]]), "directions", "shape (n, 6), got (1, 3)"),
    (_set(["surfaces", 0, "polygon"], [[0, 0, -0.5], [1, 0, -0.5], [1, 1, -0.3]]), "surfaces[0].polygon", "one plane"),
    (_set(["surfaces", 0, "polygon"], [[0, 0, -0.5]]), "surfaces[0].polygon", "at least 2 vertices"),
    (_set(["surfaces", 0, "representation"], "corners"), "surfaces[0].representation", "Expected one of"),
    (_set(["surfaces", 0, "half_lines"], -1), "surfaces[0].half_lines", ">= 0"),
    (_set(["surfaces", 0, "type"], "force_finger"), "surfaces[0].type", "one point"),
    (_set(["contacts", 0], {**FORCE_FINGER, "jacobian": None}), "contacts[0].jacobian", "Expected a 3 x n Jacobian"),
    (_set(["contacts", 0], {k: v for k, v in FORCE_FINGER.items() if k != "torque"}), "contacts[0].torque", "got none"),
    (_set(["contacts", 0], {**FORCE_FINGER, "torque": [1, 2]}), "contacts[0].torque", "shape (3,), got (2,)"),
    (_set(["contacts", 0], {**FORCE_FINGER, "jacobian": [[1, 0], [0, 1]]}), "contacts[0].jacobian", "shape (3, n)"),
    (_set(["contacts", 0, "torque"], [1, 0, 0]), "contacts[0].torque", "force_finger only"),
    (_set(["contacts", 0, "friction"], 10**400), "contacts[0].friction", "magnitude at most 1e+12"),
    (_set(["known_wrench"], [0, 0, -(10**400), 0, 0, 0]), "known_wrench", "magnitude at most"),
    (_set(["contacts", 0, "position"], [1e17, 0, 0]), "contacts[0].position", "magnitude at most 1e+12, got 1e+17"),
    (_set(["contacts", 0, "position"], ["1", "0", "0"]), "contacts[0].position", "of numbers"),
    (_set(["contacts", 0, "position"], [True, False, False]), "contacts[0].position", "of numbers"),
    (_set(["contacts", 0, "position"], [[1, 2], [3]]), "contacts[0].position", "of numbers"),
    (_set(["contacts", 0, "edges"], 10**12), "contacts[0].edges", "Expected an integer <= 256"),
    (_set(["surfaces", 0, "half_lines"], 10**9), "surfaces[0].half_lines", "<= 256"),
    (_set(["directions"], {"sphere": 10**6}), "directions", "at most 10000"),
    (_set(["contacts", 0, "sliding_velocity"], [5, 0, 0]), "contacts[0].sliding_velocity", "tangent plane"),
    (_set(["inertia"], KeyError), "inertia", "got only 'mass'"),
]


@pytest.mark.parametrize("mutate, field, words", CASES, ids=[c[1] + ":" + c[2][:20] for c in CASES])
def test_bad_field(tmp_path, capsys, mutate, field, words):
    data = copy.deepcopy(BASE)
    mutate(data)
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))  # NaN is written as the JSON extension NaN, which Python reads
    with pytest.raises(stability.GrasplessError) as info:
        stability.load_problem(path)
    message = str(info.value)
    assert message.startswith(f"{path}: {field}: "), message
    assert words in message
    assert info.value.field == field and info.value.source == str(path)
    assert isinstance(info.value, ValueError)

    good = PAPER / "stationary.json"
    assert main(["z", str(good), str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == ""  # nothing written, not even the good file's result
    assert err.count("\n") == 1 and err.startswith("graspless: error: ") and field in err


@pytest.mark.parametrize(
    "name, text, words",
    [
        ("broken.json", '{"mass": 1,', "invalid JSON at line 1"),
        ("list.json", "[1, 2]", "Expected an object at the top level"),
        ("broken.toml", "mass = = 1", "invalid TOML"),
        ("binary.json", b"\xff\xfe\x00", "not UTF-8"),
        ("deep.json", "[" * 100000 + "]" * 100000, "nested too deeply"),
    ],
)
def test_malformed_files(tmp_path, capsys, name, text, words):
    path = tmp_path / name
    path.write_bytes(text if isinstance(text, bytes) else text.encode())
    with pytest.raises(stability.GrasplessError, match=words):
        stability.load_problem(path)
    assert main(["z", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and str(path) in err and words in err and err.count("\n") == 1


def test_missing_file(tmp_path, capsys):
    path = tmp_path / "nowhere.json"
    assert main(["z", str(path)]) == 2
    out, err = capsys.readouterr()
    assert out == "" and f"{path}: cannot read the file" in err


def test_bad_arguments_in_code():
    problem = stability.load_problem(PAPER / "stationary.json")
    with pytest.raises(stability.GrasplessError, match="method"):
        stability.evaluate(problem, method="simplex")
    with pytest.raises(stability.GrasplessError, match="Expected a stability.Problem"):
        stability.evaluate({"mass": 1})
    with pytest.raises(stability.GrasplessError, match=r"contacts\[0\]: Expected a PointContact"):
        stability.Problem(problem.mass_matrix, problem.known_wrench, contacts=[{"type": "environment"}])


@pytest.mark.parametrize("data", [[], "mass", 1.0, None])
def test_problem_from_dict_refuses_what_is_not_a_table(data):
    """The public builder of a problem from a file's keys says what it expected (it raised an
    AttributeError on a list)."""
    with pytest.raises(stability.GrasplessError, match="Expected a table of problem keys"):
        stability.problem_from_dict(data)


def test_a_one_point_pusher_ignores_a_spacing():
    """``spacing`` with ``placements = "auto"`` gave a one-point pusher two points (a review found
    it); like explicit placements, a one-point pusher has one point whatever the spacing."""
    import tomllib

    from conftest import ROOT
    from planner.scenarios.push import load_scenario

    data = tomllib.loads((ROOT / "examples/scenarios/paper_push.toml").read_text())
    data["pusher"].update(type="one_point", spacing=0.5, placements="auto")
    data["min_margin"] = 0.0
    scenario = load_scenario(data, name="one_point.toml")
    assert scenario.placements and all(len(p.points_in_object) == 1 for p in scenario.placements)
