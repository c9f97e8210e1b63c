"""Issue 13, the input readers: deep nesting, integers too long to read, ``description`` of problem
files, the seed's one rule. Each bad input: exit 2, one line naming the file and the field, nothing
written."""

import json

import pytest

import stability
from conftest import PAPER, ROOT
from planner.cli import main
from planner.plugin.problem import MAX_SEED, check_seed
from planner.scenarios.push import load_scenario
from stability.documents import DEEP, MAX_DEPTH
from stability.validation import check_array

SCENE = ROOT / "examples" / "scenes" / "paper_stationary.toml"
SCENARIO = ROOT / "examples" / "scenarios" / "paper_push.toml"
PROBLEM_TOML = ROOT / "examples" / "problems" / "two_point_push.toml"
LONG = "Expected a number of magnitude at most 1e+12, got an integer with more than 4300 digits"
SEED = "Expected a seed in 0 .. 2^31 - 2, got 2147483647"


def _nest(levels: int, inner: str = "1") -> str:
    return "[" * levels + inner + "]" * levels


def _edited(tmp_path, source, old, new, name=None):
    text = source.read_text()
    assert old in text
    path = tmp_path / (name or source.name)
    path.write_text(text.replace(old, new, 1))
    return path


def _json_with(tmp_path, key, value_text, name="bad.json"):
    """stationary.json with ``key`` (a top-level key) set to the raw JSON ``value_text``."""
    data = json.loads((PAPER / "stationary.json").read_text())
    data[key] = "@@"
    path = tmp_path / name
    path.write_text(json.dumps(data, indent=1).replace('"@@"', value_text))
    return path


def _sweep(tmp_path, values_text):
    path = tmp_path / "sweep.toml"
    path.write_text(f'scene = "{SCENE}"\n[[axes]]\nname = "mu"\nset = "environment.table.friction"\n'
                    f"values = {values_text}\n")
    return path


def _refused(capsys, argv, path, field, words, written=()):
    """``main(argv)`` exits 2 with one line ``graspless: error: PATH: FIELD: ...words...`` and writes nothing."""
    assert main([str(a) for a in argv]) == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert err.count("\n") == 1 and "Traceback" not in err, err
    prefix = f"graspless: error: {path}: {field}: " if path else f"graspless: error: {field}: "
    assert err.startswith(prefix), err
    assert words in err, err
    assert not any(p.exists() for p in written)


# 1. Deeply nested TOML: every command, one line.
@pytest.mark.parametrize("levels", [100, 500, 5000])
def test_deep_toml_scene(tmp_path, capsys, levels):
    path = _edited(tmp_path, SCENE, "mass = 1.0", f"mass = {_nest(levels)}")
    _refused(capsys, ["z", path], path, "object.mass", DEEP)
    with pytest.raises(stability.GrasplessError) as info:
        __import__("robots").load_scene(path)
    assert (info.value.source, info.value.field, info.value.message) == (str(path), "object.mass", DEEP)


@pytest.mark.parametrize("levels", [500, 5000])
def test_deep_toml_every_command(tmp_path, capsys, levels):
    deep = _nest(levels)
    problem = _edited(tmp_path, PROBLEM_TOML, "mass = 1.0", f"mass = {deep}")
    _refused(capsys, ["z", problem], problem, "mass", DEEP)
    scenario = _edited(tmp_path, SCENARIO, "mass = 1.0", f"mass = {deep}")
    plan = tmp_path / "plan.json"
    _refused(capsys, ["plan", scenario, "-o", plan], scenario, "object.mass", DEEP, [plan])
    bench = tmp_path / "bench"
    _refused(capsys, ["bench", scenario, "--planners", "RRTConnect", "--runs", "1", "--out", bench],
             scenario, "object.mass", DEEP, [bench])
    sweep = _sweep(tmp_path, deep)
    table = tmp_path / "t.csv"
    _refused(capsys, ["sweep", sweep, "-o", table], sweep, "axes[0].values", DEEP, [table])


def test_deep_inline_table_toml(tmp_path, capsys):
    path = _edited(tmp_path, SCENE, "table = { height = 0.0, friction = 0.2 }",
                   "table = " + "{ a = " * 600 + "1" + " }" * 600)
    _refused(capsys, ["z", path], path, "environment.table.a.a.a.a.a.a...", DEEP)


def test_brackets_in_strings_and_comments_are_not_nesting(tmp_path, capsys):
    deep = _nest(600)
    text = SCENE.read_text().replace("mass = 1.0", f'mass = {deep}  # "{"[" * 700}')
    text = text.replace('description = "', f'description = "{"[" * 700}\\" ')
    path = tmp_path / "scene.toml"
    path.write_text(text)
    _refused(capsys, ["z", path], path, "object.mass", DEEP)


# 2. Deeply nested JSON in a numeric field.
@pytest.mark.parametrize("levels", [65, 500, 985, 3000, 100_000])
@pytest.mark.parametrize("key", ["known_wrench", "mass", "twist"])
def test_deep_json_field(tmp_path, capsys, key, levels):
    path = _json_with(tmp_path, key, _nest(levels))
    _refused(capsys, ["z", PAPER / "stationary.json", path], path, key, DEEP)


def test_deep_json_inside_a_contact(tmp_path, capsys):
    data = json.loads((PAPER / "two_point_push.json").read_text())
    data["contacts"][1]["position"] = "@@"
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data).replace('"@@"', f"[1, 2, {_nest(900)}]"))
    _refused(capsys, ["z", path], path, "contacts[1].position", DEEP)


def test_nesting_cap_is_exact(tmp_path):
    """``MAX_DEPTH`` levels, counting the top-level table, pass the reader; one more is refused."""
    ok = _json_with(tmp_path, "mass", _nest(MAX_DEPTH - 1), "ok.json")
    with pytest.raises(stability.GrasplessError, match="mass: Expected a number, got") as info:
        stability.load_problem(ok)
    assert "nested too deeply" not in str(info.value)
    deep = _json_with(tmp_path, "mass", _nest(MAX_DEPTH), "deep.json")
    with pytest.raises(stability.GrasplessError, match="mass: Expected lists and tables nested at most 64 levels"):
        stability.load_problem(deep)


def test_boolean_check_is_iterative():
    """A dict from Python is not read from a file: the validators alone must not recurse."""
    value = 1
    for _ in range(10_000):
        value = [value]
    with pytest.raises(stability.GrasplessError, match=r"f: Expected a vector of numbers with shape \(6,\), got"):
        check_array(value, "f", (6,), "a vector")
    with pytest.raises(stability.GrasplessError, match="got a boolean in it"):
        check_array([[1, 2, 3], [[[[True]]]]], "f", (2, 3))
    data = json.loads((PAPER / "stationary.json").read_text())
    data["known_wrench"] = value
    with pytest.raises(stability.GrasplessError, match="known_wrench: Expected a vector"):
        stability.load_problem(data)


# 3. Integers of more than 4300 digits.
@pytest.mark.parametrize("literal", ["9" * 5000, "-" + "9" * 4301])
def test_long_integer_json(tmp_path, capsys, literal):
    path = _json_with(tmp_path, "mass", literal)
    _refused(capsys, ["z", path], path, "mass", LONG)
    nested = _json_with(tmp_path, "inertia", f"[[1, 0, 0], [0, {literal}, 0], [0, 0, 1]]", "nested.json")
    _refused(capsys, ["z", nested], nested, "inertia[1][1]", LONG)


@pytest.mark.parametrize("literal", ["9" * 5000, "1_" + "0" * 5000, "+" + "1" * 4400])
def test_long_integer_toml(tmp_path, capsys, literal):
    path = _edited(tmp_path, SCENE, "mass = 1.0", f"mass = {literal}")
    _refused(capsys, ["z", path], path, "object.mass", LONG)
    scenario = _edited(tmp_path, SCENARIO, "seed = 1", f"seed = {literal}")
    plan = tmp_path / "plan.json"
    _refused(capsys, ["plan", scenario, "-o", plan], scenario, "seed", LONG, [plan])
    sweep = _sweep(tmp_path, f"[0.1, {literal}]")
    _refused(capsys, ["sweep", sweep], sweep, "axes[0].values[1]", LONG)


def test_long_floats_are_read(tmp_path):
    """Only integers have the digit limit: a float of 5000 digits is an ordinary number."""
    path = _json_with(tmp_path, "mass", "1." + "0" * 5000 + "1")
    assert stability.load_problem(path).mass_matrix[0, 0] == 1.0


# 4. ``description`` of problem files: the rule of scene files.
@pytest.mark.parametrize("kind", ["json", "toml", "scene"])
def test_description_must_be_a_string(tmp_path, capsys, kind):
    if kind == "json":
        path = _json_with(tmp_path, "description", "42")
    else:
        source = SCENE if kind == "scene" else PROBLEM_TOML
        text = source.read_text()
        start = text.index('description = "')
        end = text.index("\n", start)
        path = tmp_path / source.name
        path.write_text(text[:start] + "description = 42" + text[end:])
    _refused(capsys, ["z", path], path, "description", "Expected a string, got int")


# 5. The seed: one rule (0 .. 2^31 - 2), one message.
def test_scenario_seed_above_the_rule(tmp_path, capsys):
    path = _edited(tmp_path, SCENARIO, "seed = 1", "seed = 2147483647")
    plan = tmp_path / "plan.json"
    _refused(capsys, ["plan", path, "--time", "0.5", "-o", plan], path, "seed", SEED, [plan])
    bench = tmp_path / "bench"
    _refused(capsys, ["bench", path, "--planners", "RRTConnect", "--runs", "1", "--out", bench], path, "seed", SEED,
             [bench])


def test_seed_option_has_the_same_rule(tmp_path, capsys):
    plan = tmp_path / "plan.json"
    _refused(capsys, ["plan", SCENARIO, "--seed", "2147483647", "-o", plan], None, "--seed", SEED, [plan])


def test_largest_seed_is_accepted(tmp_path):
    path = _edited(tmp_path, SCENARIO, "seed = 1", f"seed = {MAX_SEED}")
    assert load_scenario(path).seed == MAX_SEED == 2**31 - 2
    assert check_seed(MAX_SEED, "--seed") == MAX_SEED
    for bad in (-1, MAX_SEED + 1, 1.5, True, "1"):
        with pytest.raises(stability.GrasplessError, match=r"Expected a seed in 0 \.\. 2\^31 - 2, got"):
            check_seed(bad, "seed")
