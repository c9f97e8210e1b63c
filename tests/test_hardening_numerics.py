"""Issue 13: answers that were silently wrong in odd units, and work that had no bound.

Every case compares with a value known independently: the same problem in other units (z scales
as L·√M), the limit the measure converges to, the brute force, or a hand count of pieces.
"""

import copy
import dataclasses
import json
import math
import pickle
import tomllib

import numpy as np
import pytest

import robots
import stability
from conftest import PAPER, ROOT
from planner.cli import main
from stability.backends.fast import FastEngine
from stability.problem_file import problem_from_dict

TWO_POINT = json.loads((PAPER / "two_point_push.json").read_text())
STATIONARY = json.loads((PAPER / "stationary.json").read_text())
Z_TWO_POINT = 0.26416383676218724  # Section 6, the brute force on the paper's units
Z_STATIONARY = 1.3208191838109364


def _both(problem: stability.Problem) -> tuple[stability.Result, stability.Result]:
    return FastEngine().evaluate(problem), stability.evaluate(problem, method="brute_force")


def _scaled(data: dict, length: float) -> dict:
    """The problem with every length times ``length`` (positions, inertia, moments, twist), forces
    unchanged: z = sqrt(Qᵀ M⁻¹ Q) is the same."""
    d = copy.deepcopy(data)
    d["inertia"] = (np.array(d["inertia"]) * length**2).tolist()
    d["known_wrench"] = (np.array(d["known_wrench"]) * np.array([1, 1, 1, length, length, length])).tolist()
    d["twist"] = (np.array(d.get("twist", [0] * 6)) * np.array([length] * 3 + [1] * 3)).tolist()
    for c in d.get("contacts", []):
        c["position"] = (np.array(c["position"]) * length).tolist()
    for s in d.get("surfaces", []):
        s["polygon"] = (np.array(s["polygon"]) * length).tolist()
    return d


@pytest.mark.parametrize("length", [1e-9, 2e-9, 1e-6, 1e3, 1e6])
def test_a_nanometre_box_has_the_metre_box_z(length):
    """Item 10: 2 x 2 x 1 nm was infeasible (0/8 pieces): the rank test had an absolute floor."""
    problem = problem_from_dict(_scaled(TWO_POINT, length))
    for result in _both(problem):
        assert result.feasible and (len(result.pieces), result.candidate_pieces) == (2, 4)
        assert result.z == pytest.approx(Z_TWO_POINT, rel=1e-9)


@pytest.mark.parametrize("factor", [1e-3, 1e-9, 1e-12, 1e-15])
def test_a_vanishing_mass_gives_the_limit_of_z(factor):
    """Item 11: a tiny mass with the inertia and the known wrench unchanged gave z = 0 at 1e-18.
    As m -> 0 the force parts of the rays vanish and z tends to what the moment directions allow
    (2.2098, reached already at m = 1e-3)."""
    d = copy.deepcopy(STATIONARY)
    d["mass"] *= factor
    for result in _both(problem_from_dict(d)):
        assert result.feasible and result.z == pytest.approx(2.2097735630950255, rel=1e-9)


@pytest.mark.parametrize("factor", [1e-3, 1e-9, 1e-15])
def test_a_vanishing_inertia_keeps_the_equilibrium(factor):
    """Item 11: a tiny inertia made a feasible problem infeasible, but the equilibrium does not
    depend on M (only the rays do); the limit here equals the paper's 1.3208."""
    d = copy.deepcopy(STATIONARY)
    d["inertia"] = (np.array(d["inertia"]) * factor).tolist()
    for result in _both(problem_from_dict(d)):
        assert result.feasible and result.z == pytest.approx(Z_STATIONARY, rel=1e-9)


@pytest.mark.parametrize("key", ["mass", "inertia"])
def test_a_mass_matrix_beyond_what_the_lps_resolve_is_refused_with_the_reason(key):
    """Item 11's cases, mass or inertia x 1e-18 (a cond(M) of 1e18 that units do not explain):
    radii of gyration 6e8 m (or 8e-10 m) for contacts 1.5 m from the COM. The rays' force and moment
    parts then differ by more than HiGHS resolves (it drops coefficients below 1e-9)."""
    d = copy.deepcopy(STATIONARY)
    d[key] = (np.array(d[key]) * 1e-18).tolist()
    with pytest.raises(stability.GrasplessError, match=r"radii of gyration .* within a factor 1e\+08 .* check the "
                                                       r"units of the mass and the inertia") as info:
        problem_from_dict(d)
    assert info.value.field == "mass_matrix"


def test_contacts_all_near_the_com_are_refused_with_the_reason():
    """A pin 1e-12 m from the COM of the cuboid: its moments are below what the LPs resolve next to
    the rays' (radii of gyration 0.6 m); refused, not answered from rounding errors."""
    pin = {"type": "position_finger", "position": [0, 0, -1e-12], "normal": [0, 0, 1], "friction": 0.5}
    with pytest.raises(stability.GrasplessError, match=r"lever arm \(1e-12 m\).*the contact positions"):
        problem_from_dict({**STATIONARY, "surfaces": [], "contacts": [pin]})
    at_com = {**pin, "position": [0, 0, 0]}  # exactly at the COM: no moments at all
    assert _both(problem_from_dict({**STATIONARY, "surfaces": [], "contacts": [at_com]}))[0].z == 0.0


def test_directions_of_very_different_lengths_each_get_their_value():
    """Found by review: rays scaled by one common factor made the short one vanish (z = inf)."""
    d = copy.deepcopy(TWO_POINT)
    d["directions"] = [[0, 0, 1e10, 0, 0, 0], [0, 1, 0, 0, 0, 0]]  # pressing (unbounded), sideways
    for result in _both(problem_from_dict(d)):
        assert result.z == pytest.approx(0.392, rel=1e-9)
    d["directions"] = [[0, 1e12, 0, 0, 0, 0], [1, 0, 0, 0, 0, 0]]
    for result in _both(problem_from_dict(d)):
        assert result.direction_values[0] == pytest.approx(0.392e-12, rel=1e-9)
        assert result.direction_values[1] == pytest.approx(1.96, rel=1e-9)


@pytest.mark.parametrize("magnitude", [1.0, 1e6, 1e11, 1e12])
def test_long_explicit_directions_scale_z_down_whatever_was_evaluated_before(magnitude):
    """Item 12: [[0, 1e12, 0, 0, 0, 0]] gave 2.48e-13 (3.92e-13 is right), and the answer changed
    with the problems the same engine had seen before."""
    d = copy.deepcopy(TWO_POINT)
    d["directions"] = [[0, magnitude, 0, 0, 0, 0]]
    problem = problem_from_dict(d)
    engine = FastEngine()
    for other in (1.0, 1e-3):  # the same structure with other directions first
        engine.evaluate(problem_from_dict({**d, "directions": [[0, other, 0, 0, 0, 0]]}))
    for result in (engine.evaluate(problem), *_both(problem)):
        assert result.z == pytest.approx(0.392 / magnitude, rel=1e-9)


def _scene(length: float) -> dict:
    d = tomllib.loads((ROOT / "examples" / "scenes" / "paper_two_point_push.toml").read_text())
    d["object"]["size"] = [x * length for x in d["object"]["size"]]
    d["pose"]["position"] = [x * length for x in d["pose"]["position"]]
    d["motion"]["twist"] = [x * length for x in d["motion"]["twist"][:3]] + d["motion"]["twist"][3:]
    d["environment"]["gravity"] = [x * length for x in d["environment"]["gravity"]]
    for f in d["fingers"]:
        f["contact"] = [x * length for x in f["contact"]]
    return d


@pytest.mark.parametrize("length", [1e-6, 1e-3, 1e5, 1e6])
def test_scenes_in_any_unit_of_length(length):
    """Item 13: a scene scaled by 1e5 was refused ("overlap ... 5e-06 m inside"): the contact
    tolerance is now 1e-6 of the object's size by default."""
    setup = robots.load_scene(_scene(length), name="scaled.toml")
    assert setup.scene.contact_tolerance == pytest.approx(3e-6 * length)
    assert stability.evaluate(setup.problem()).z == pytest.approx(Z_TWO_POINT * length, rel=1e-9)


def test_a_box_too_large_for_its_units_is_refused_at_its_size():
    """Small item: a 1e8 m box was reported under measure.inertia."""
    with pytest.raises(stability.GrasplessError, match=r"inertia \(from its shape and mass\) is at most") as info:
        robots.load_scene(_scene(1e8), name="huge.toml")
    assert (info.value.source, info.value.field) == ("huge.toml", "object.size")


@pytest.mark.parametrize("speed", [1e-12, 1e-10, 1e-9, 1.0, 1e6])
def test_slow_and_fast_pushes_slide_alike(speed):
    """Item 14: a push slower than 1e-9 m/s counted as sticking (z = 1.3208 instead of 0.2642)."""
    d = copy.deepcopy(TWO_POINT)
    d["twist"] = [-speed, 0, 0, 0, 0, 0]
    for result in _both(problem_from_dict(d)):
        assert result.z == pytest.approx(Z_TWO_POINT, rel=1e-9)


def _polygon(vertices: int) -> dict:
    d = copy.deepcopy(STATIONARY)
    angles = 2 * np.pi * np.arange(vertices) / vertices
    d["surfaces"][0]["polygon"] = [[math.cos(a), math.sin(a), -0.5] for a in angles]
    return d


def test_a_support_of_64_vertices_is_refused_with_the_count_and_the_way_out(tmp_path, capsys):
    """Item 15: 64 vertices (41,664 pieces) ran for minutes; the cap refuses it while enumerating."""
    problem = problem_from_dict(_polygon(64))
    for method in ("fast", "brute_force"):
        with pytest.raises(stability.TooManyPieces, match=r"at most 20000 candidate pieces .* C\(64, 3\) = 41664|"
                                                          r"got 41664") as info:
            stability.evaluate(problem, method=method)
        assert info.value.field == "contacts" and info.value.limit == stability.MAX_PIECES
    path = tmp_path / "cylinder.json"
    path.write_text(json.dumps(_polygon(64)))
    assert main(["z", str(path)]) == 2
    captured = capsys.readouterr()
    assert captured.out == ""
    (line,) = captured.err.strip().splitlines()
    assert line.startswith(f"graspless: error: {path}: contacts: Expected at most 20000 candidate pieces")
    assert "--max-pieces" in line


def test_the_cap_is_an_option(tmp_path, capsys):
    problem = problem_from_dict(_polygon(12))  # C(12, 3) = 220 pieces
    assert stability.evaluate(problem).candidate_pieces == 220
    with pytest.raises(stability.TooManyPieces, match="at most 100 candidate pieces"):
        stability.evaluate(problem, max_pieces=100)
    engine = FastEngine()  # a geometry cached under a larger cap is refused all the same
    assert engine.evaluate(problem).z == pytest.approx(Z_STATIONARY, rel=1e-9)
    with pytest.raises(stability.TooManyPieces, match="got 220"):
        engine.evaluate(problem, max_pieces=100)
    path = tmp_path / "dodecagon.json"
    path.write_text(json.dumps(_polygon(12)))
    assert main(["z", str(path), "--max-pieces", "100"]) == 2
    assert "at most 100 candidate pieces" in capsys.readouterr().err
    assert main(["z", str(path), "--max-pieces", "0"]) == 2
    assert capsys.readouterr().err.strip() == "graspless: error: --max-pieces: Expected at least 1 piece, got 0"
    assert main(["z", str(path), "--max-pieces", "220"]) == 0
    assert "1.3208" in capsys.readouterr().out


def test_too_many_pieces_travels_to_and_from_worker_processes():
    error = stability.TooManyPieces.found(30000, 20000, 64, 3, exact=True).within(source="c.json")
    copy_ = pickle.loads(pickle.dumps(error))
    assert (str(copy_), copy_.count, copy_.limit) == (str(error), 30000, 20000)


def test_duplicated_contacts_are_merged_and_said(tmp_path, capsys):
    """Item 16: contacts repeated 50,000 times ran without end. Identical C_env contacts add
    nothing to A: they are merged (z and the pieces as with one copy), and the CLI says so."""
    contact = {"type": "environment", "position": [0.5, 0.5, -0.5], "normal": [0, 0, 1], "friction": 0.2}
    once = problem_from_dict({**STATIONARY, "contacts": [contact]})
    many = problem_from_dict({**STATIONARY, "contacts": [contact] * 5000})
    assert (once.merged_points, many.merged_points) == (0, 4999)
    a, b = FastEngine().evaluate(once), FastEngine().evaluate(many)
    assert (a.z, a.candidate_pieces, len(a.points)) == (b.z, b.candidate_pieces, len(b.points))
    assert (a.z, a.candidate_pieces, len(a.points)) == (pytest.approx(Z_STATIONARY, rel=1e-9), 9, 5)
    # A contact at a vertex of the support polygon, with its cone, is that vertex.
    vertex = {**contact, "position": [1, 1, -0.5]}
    assert problem_from_dict({**STATIONARY, "contacts": [vertex]}).merged_points == 1
    # Not merged: -0.0 is 0.0; two sliding contacts with one edge but different normals differ.
    signed = {**vertex, "position": [1, 1, -0.5], "normal": [-0.0, 0, 1]}
    assert problem_from_dict({**STATIONARY, "contacts": [signed]}).merged_points == 1
    # Force fingers are never merged: two identical ones push twice as hard.
    finger = {"type": "force_finger", "position": [1, 0, 0], "normal": [-1, 0, 0], "friction": 0.2,
              "jacobian": [[1, 0, 0], [0, 1, 0], [0, 0, 1]], "torque": [-1, 0, 0]}
    assert problem_from_dict({**STATIONARY, "contacts": [finger, finger]}).merged_points == 0
    path = tmp_path / "dup.json"
    path.write_text(json.dumps({**STATIONARY, "contacts": [contact] * 5000}))
    assert main(["z", str(path)]) == 0
    captured = capsys.readouterr()
    assert captured.err.strip() == (f"graspless: note: {path}: merged 4999 duplicate contact points (same place, "
                                    f"cone and motion as an earlier one)")
    assert "1.3208" in captured.out


def test_progress_does_not_change_the_answer():
    problem = problem_from_dict(_polygon(8))
    quiet = FastEngine().evaluate(problem)
    shown = FastEngine().evaluate(dataclasses.replace(problem), progress=True)
    assert (shown.z, shown.pieces) == (quiet.z, quiet.pieces)


def test_an_infeasible_start_says_infeasible(tmp_path, capsys):
    """Small item: the start read "got z = -inf"."""
    text = (ROOT / "examples" / "scenarios" / "paper_push.toml").read_text()
    path = tmp_path / "slide.toml"
    path.write_text(text.replace("gravity = [0, 0, -9.8]", "gravity = [5, 0, -9.8]"))
    assert main(["plan", str(path), "--time", "0.1"]) == 2
    (line,) = capsys.readouterr().err.strip().splitlines()
    assert "got infeasible (no equilibrium): pushing it cannot start" in line and "-inf" not in line
