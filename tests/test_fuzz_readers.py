"""Property-based test of the file readers (issue 13): the shipped example documents with one to
three fields set to hostile values (random nestings, types and sizes), deleted, wrapped or added,
their text edited at random, and random bytes as whole files. Every read either succeeds or raises a
one-line :class:`GrasplessError` naming the file: never another exception. Derandomized, 200
examples per test, about 15 s in all."""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import robots
import stability
from conftest import ROOT
from planner.cli import z as cli_z
from planner.scenarios.modes import is_mode_scenario, load_mode_scenario
from planner.scenarios.push import load_scenario
from robots.sweep import load_sweep
from stability.documents import read_document

EXAMPLES = ROOT / "examples"
FUZZ = settings(max_examples=200, deadline=None, derandomize=True, database=None,
                suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])


@dataclass(frozen=True)
class Raw:
    """Text written as is: what Python values cannot hold (integers of > 4300 digits, deep nesting)."""

    text: str


def _scenario(path: Path) -> Any:
    return (load_mode_scenario if is_mode_scenario(read_document(path)) else load_scenario)(path)


def _z(path: Path) -> Any:
    return cli_z.load(str(path))  # what `graspless z` reads (scenes: through their geometry)


def _scene(path: Path) -> Any:
    setup = robots.load_scene(path)
    setup.problem()  # coal and the IK: about 10 ms for the shipped scenes
    return setup


KINDS = {  # kind: (example files, readers)
    "problem": (sorted((EXAMPLES / "paper").glob("*.json")) + sorted((EXAMPLES / "problems").glob("*.toml")),
                (stability.load_problem, _z)),
    "scene": (sorted((EXAMPLES / "scenes").glob("*.toml")), (_scene,)),
    "scenario": (sorted((EXAMPLES / "scenarios").glob("*.toml")), (_scenario,)),
    "sweep": (sorted((EXAMPLES / "sweeps").glob("*.toml")), (load_sweep,)),
}


def _document(path: Path) -> dict:
    data = read_document(path)
    if isinstance(data.get("scene"), str):  # sweeps: the base scene found from any folder
        data["scene"] = str((path.parent / data["scene"]).resolve())
    return data


DOCUMENTS = {kind: [(p, _document(p)) for p in files] for kind, (files, _) in KINDS.items()}


def _words(value: Any, out: set) -> set:
    """Every string and key of a document: values the readers know, to reach past the first check."""
    if isinstance(value, dict):
        out.update(value)
        for v in value.values():
            _words(v, out)
    elif isinstance(value, list):
        for v in value:
            _words(v, out)
    elif isinstance(value, str):
        out.add(value)
    return out


WORDS = sorted(_words([d for docs in DOCUMENTS.values() for _, d in docs], set()) | {
    "", "auto", "box", "convex", "+x", "-z", "front", "deg", "rad", "*", "fingers.*.contact", "rotation",
    "vertices", "force", "position", "one_point", "line", "push", "tumble", "pivot", "environment", "paper76",
})
NUMBERS = st.one_of(
    st.integers(-5, 300),
    st.sampled_from([2**31 - 2, 2**31 - 1, 2**31, 2**63, 10**12, 10**13, 100_001, 10**400, -(10**400)]),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from([0.0, -0.0, 1e-300, 5e-324, 1e-9, 0.5, 1e12, 1.5e12, 1e308, math.nan, math.inf, -math.inf]),
)
RAW = st.one_of(
    st.integers(4301, 4600).map(lambda n: Raw("9" * n)),
    st.integers(4301, 4400).map(lambda n: Raw("-1" + "0" * n)),
    st.integers(1, 3000).map(lambda n: Raw("[" * n + "1" + "]" * n)),
    st.integers(60, 800).map(lambda n: Raw("[" * n + "]" * n)),
)
LEAVES = st.one_of(st.none(), st.booleans(), NUMBERS, st.text(max_size=6), st.sampled_from(WORDS), RAW)
VALUES = st.recursive(
    LEAVES,
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.sampled_from(WORDS) | st.text(max_size=4), inner,
                                                                 max_size=3),
    max_leaves=10,
)
VECTORS = st.lists(NUMBERS, min_size=0, max_size=7) | st.lists(st.lists(NUMBERS, max_size=4), max_size=4)


def _dump(value: Any, toml: bool, top: bool = False) -> str:
    """JSON or TOML text of ``value`` (TOML: inline tables; ``None`` left out, as TOML has no null)."""
    if isinstance(value, Raw):
        return value.text
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, int):
        return str(value)
    if isinstance(value, float):
        if math.isnan(value) or math.isinf(value):
            word = "nan" if math.isnan(value) else "inf"
            return ("-" if value < 0 else "") + (word if toml else {"nan": "NaN", "inf": "Infinity"}[word])
        return repr(value)
    if isinstance(value, str):
        return json.dumps(value, ensure_ascii=False)
    if value is None:
        return "null"
    if isinstance(value, list):
        return "[" + ", ".join(_dump(v, toml) for v in value if not (toml and v is None)) + "]"
    items = [(json.dumps(k, ensure_ascii=False), _dump(v, toml)) for k, v in value.items() if not (toml and v is None)]
    if toml and top:
        return "".join(f"{k} = {v}\n" for k, v in items)
    return "{" + ", ".join(f"{k} = {v}" if toml else f"{k}: {v}" for k, v in items) + "}"


def _paths(value: Any, path: tuple = ()) -> list[tuple]:
    """The path of every node of a document but the root."""
    items = value.items() if isinstance(value, dict) else enumerate(value) if isinstance(value, list) else ()
    out = []
    for key, v in items:
        out.append((*path, key))
        out.extend(_paths(v, (*path, key)))
    return out


def _mutate(data: Any, draw) -> dict:
    """A copy of ``data`` with one to three nodes replaced, deleted, wrapped, emptied or given an unknown key."""
    doc = json.loads(json.dumps(data))
    for _ in range(draw(st.integers(1, 3))):
        paths = _paths(doc)
        if paths:
            _mutate_at(doc, draw(st.sampled_from(paths)), draw)
    return doc


def _mutate_at(doc: dict, path: tuple, draw) -> None:
    *parents, last = path
    node = doc
    for key in parents:
        node = node[key]
    action = draw(st.sampled_from(["value", "value", "vector", "delete", "wrap", "empty", "extra"]))
    if action == "value":
        node[last] = draw(VALUES)
    elif action == "vector":
        node[last] = draw(VECTORS)
    elif action == "delete":
        del node[last]
    elif action == "wrap":
        node[last] = draw(st.sampled_from([[node[last]], {"x": node[last]}, [node[last], node[last]]]))
    elif action == "empty":
        node[last] = draw(st.sampled_from([[], {}, "", 0]))
    else:
        target = node[last] if isinstance(node[last], dict) else node
        if isinstance(target, dict):
            target[draw(st.sampled_from(WORDS) | st.text(max_size=4))] = draw(VALUES)


def _read(reader, path: Path) -> None:
    """The invariant: a result, or a one-line GrasplessError naming a file."""
    try:
        reader(path)
    except stability.GrasplessError as exc:
        assert exc.source, f"no file named: {exc!r}"
        assert "\n" not in str(exc), f"not one line: {exc!r}"


def _write(tmp_path: Path, suffix: str, text: str | bytes) -> Path:
    path = tmp_path / f"fuzz{suffix}"
    path.write_bytes(text if isinstance(text, bytes) else text.encode("utf-8", "surrogatepass"))
    return path


@pytest.mark.parametrize("kind", sorted(KINDS))
@FUZZ
@given(data=st.data())
def test_mutated_documents(tmp_path, kind, data):
    source, doc = data.draw(st.sampled_from(DOCUMENTS[kind]))
    toml = source.suffix == ".toml"
    mutated = _mutate(doc, data.draw)
    path = _write(tmp_path, source.suffix, _dump(mutated, toml, top=True))
    for reader in KINDS[kind][1]:
        _read(reader, path)


def test_dump_reads_back_as_the_examples(tmp_path):
    """The fuzzer's writer is faithful: every example, written by it, reads back equal."""
    for kind, docs in DOCUMENTS.items():
        for source, doc in docs:
            path = _write(tmp_path, source.suffix, _dump(doc, source.suffix == ".toml", top=True))
            assert read_document(path) == doc
            for reader in KINDS[kind][1]:
                reader(path)


@FUZZ
@given(data=st.data())
def test_edited_text(tmp_path, data):
    """Example files with a few characters inserted, deleted or replaced anywhere."""
    kind = data.draw(st.sampled_from(sorted(KINDS)))
    source, _ = data.draw(st.sampled_from(DOCUMENTS[kind]))
    text = source.read_text()
    text = text.replace('scene = "../scenes/', f'scene = "{EXAMPLES / "scenes"}/')
    for _ in range(data.draw(st.integers(1, 3))):
        at = data.draw(st.integers(0, len(text)))
        cut = data.draw(st.integers(0, 3))
        new = data.draw(st.sampled_from(["", "[", "]", "{", "}", '"', "'", "#", "=", ",", "\n", "0", "9" * 4400, "-",
                                          ".", "e", "nan", "[" * 700]) | st.text(max_size=3))
        text = text[:at] + new + text[at + cut:]
    path = _write(tmp_path, source.suffix, text)
    for reader in KINDS[kind][1]:
        _read(reader, path)


@FUZZ
@given(content=st.binary(max_size=64) | st.text(max_size=64), suffix=st.sampled_from([".json", ".toml", ".txt"]),
       kind=st.sampled_from(sorted(KINDS)))
def test_random_files(tmp_path, content, suffix, kind):
    path = _write(tmp_path, suffix, content)
    for reader in KINDS[kind][1]:
        _read(reader, path)


def test_pivot_finger_robot_of_the_wrong_type(tmp_path):
    """Found by the fuzzer: a list as robot was looked up in a dict (TypeError: unhashable)."""
    source = EXAMPLES / "scenarios" / "pivot_walk.toml"
    path = tmp_path / source.name
    path.write_text(source.read_text().replace('robot = "graspless_finger"', "robot = []", 1))
    with pytest.raises(stability.GrasplessError, match=r"pivot\.fingers\[0\]\.robot"):
        load_mode_scenario(path)
