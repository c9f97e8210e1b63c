"""Issue 28, hardening round 3: slivers that crashed coal, answers that depended on what was
evaluated before, solver errors that became tracebacks, friction beyond what the LPs resolve,
10,000-vertex shapes, the kernel's own checks and the API's edges.

Every accepted input is compared with a value known independently (the thickness times the area,
the same problem on a fresh engine, the brute force); every refused one must fail with one
:class:`GrasplessError` naming its field.
"""

import copy
import dataclasses
import json
import pickle
import subprocess
import sys
import tracemalloc

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy.spatial import ConvexHull
from scipy.spatial.transform import Rotation

import stability
from conftest import PAPER, ROOT
from planner.cli import main
from robots import shapes
from stability import GrasplessError, SolverError
from stability.backends.fast import FastEngine
from stability.generators import random_problem, tilted
from stability.validation import MAX_FRICTION

STATIONARY = json.loads((PAPER / "stationary.json").read_text())
Z_STATIONARY_NO_SLIP = 6.604095919054682  # the cuboid at rest once friction no longer limits it (μ >= 10)


def _slab(thickness: float, size: float = 1.0) -> np.ndarray:
    return np.array([[x, y, z * thickness] for x in (0, size) for y in (0, size) for z in (0, 1)], float)


def _wedge(height: float) -> np.ndarray:
    """A 1 m ramp rising to ``height`` (tilted by ``height`` rad, about)."""
    return np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [1, 0, height], [1, 1, height]], float)


# -- 1. slivers: refused before coal's hull (which crashed the process below ~5e-8 of the size) --

_CRASHERS = {"slab 1e-8": _slab(1e-8), "slab 1e-12": _slab(1e-12), "ramp 1e-7 deg": _wedge(np.radians(1e-7))}


@pytest.mark.parametrize("name", sorted(_CRASHERS))
def test_a_sliver_is_refused_in_a_process_that_survives(name):
    """Item 1: these crashed inside coal.Convex.convexHull (exit 139). In a child process, so that
    a regression fails this test rather than the run."""
    code = (f"import numpy as np\nfrom robots import shapes\nv = np.array({_CRASHERS[name].tolist()!r})\n"
            "try:\n    shapes.convex(v)\nexcept shapes.GrasplessError as e:\n    print(e)\n")
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, cwd=ROOT, timeout=120)
    assert done.returncode == 0, done.stderr[-500:]
    assert "Expected a solid at least" in done.stdout and "thin" in done.stdout, done.stdout


def test_a_sliver_obstacle_in_a_scene_file_is_one_line(tmp_path, capsys):
    scene = (ROOT / "examples" / "scenes" / "box_on_a_ramp_foot.toml").read_text()
    heights = scene.split("vertices = ")[1].split("\n")[0]
    flat = heights.replace("0.105796", "1e-9")
    (tmp_path / "flat.toml").write_text(scene.replace(heights, flat))
    assert main(["z", str(tmp_path / "flat.toml")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1
    assert "environment.obstacles[0].vertices" in err and "thick" in err, err


@settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(exponent=st.floats(-12, -1), size=st.sampled_from([1e-3, 1.0, 1e3]), seed=st.integers(0, 2**31),
       offset=st.sampled_from([0.0, 1.0, 100.0]))
def test_near_degenerate_slabs_are_refused_or_exact(exponent, size, seed, offset):
    """A box 10^exponent of its size thin, turned and moved: either refused as a sliver, or a
    shape whose volume is its thickness times its area (to the tolerance of the hull)."""
    thickness = 10.0**exponent * size
    v = Rotation.random(random_state=seed).apply(_slab(thickness, size)) + offset * size
    try:
        shape = shapes.convex(v)
    except GrasplessError as exc:
        assert exc.field == "vertices" and "thick" in exc.message
        assert thickness < shapes.MIN_THICKNESS * shape_size(v) * (1 + 1e-6) or offset > 0
        return
    assert thickness >= shapes.MIN_THICKNESS * shape_size(v) * (1 - 1e-6)
    assert shape.volume == pytest.approx(thickness * size**2, rel=1e-6)
    assert len(shape.facet_normals) == 6


def shape_size(v: np.ndarray) -> float:
    return float(np.linalg.norm(v.max(axis=0) - v.min(axis=0)))


def test_a_thin_but_not_sliver_plate_is_kept():
    """10 µm on a metre (1e-5 of its size): above the limit, its six faces and its volume."""
    shape = shapes.convex(_slab(1e-5))
    assert shape.volume == pytest.approx(1e-5, rel=1e-9) and len(shape.facet_normals) == 6


def test_far_from_the_origin_the_limit_follows_the_coordinates():
    """Qhull works in the coordinates as given: 0.1 mm thick 1e9 m away is refused (10 µm, 1e10 m
    away crashed)."""
    with pytest.raises(GrasplessError, match="farthest coordinate, 1e[+]09 m from the origin"):
        shapes.convex(_slab(1e-4) + 1e9)


@pytest.mark.parametrize("offset", [0.0, 1e3, 1e6, 1e9])
def test_an_object_given_far_from_its_origin_has_its_own_mass_properties(offset):
    """coal sums the mass properties about the origin: at 1e9 m the volume came out 0."""
    v = np.array([[x, y, z] for x in (0, 1) for y in (0, 2) for z in (0, 0.5)], float) + offset
    body = shapes.RigidObject.from_shape(shapes.convex(v), density=1000.0)
    assert body.mass == pytest.approx(1000.0, rel=1e-9)
    assert np.diag(body.inertia) == pytest.approx(np.array([4.25, 1.25, 5.0]) / 12 * 1000, rel=1e-6)
    assert body.com_offset - offset == pytest.approx([0.5, 1.0, 0.25], abs=1e-6)


# -- 8. the 10,000-vertex limit, in bounded memory --

def _sphere(n: int, radius: float = 0.1) -> np.ndarray:
    rng = np.random.default_rng(0)
    v = rng.normal(size=(n, 3))
    return radius * v / np.linalg.norm(v, axis=1)[:, None]


def test_ten_thousand_vertices_in_bounded_memory():
    """Item 8: a 10⁴ x 10⁴ distance matrix took 6.4 GB. Now under 200 MB of numpy arrays, as a
    shape and as an object (which builds the shape again about its COM)."""
    v = _sphere(shapes.MAX_VERTICES)
    tracemalloc.start()
    try:
        shape = shapes.convex(v)
        body = shapes.RigidObject.from_shape(shape, mass=1.0)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200e6, peak
    assert len(shape.vertices) == shapes.MAX_VERTICES
    # 2V - 4 triangles, but for the few pairs coplanar within the tolerance (merged into one face)
    assert 2 * shapes.MAX_VERTICES - 14 <= len(shape.facet_normals) <= 2 * shapes.MAX_VERTICES - 4
    assert body.shape.volume == pytest.approx(ConvexHull(v).volume, rel=1e-9)  # scipy's, independent of coal


@pytest.mark.parametrize("nm", [0.1, 1.0, 2.0, 10.0, 100.0])
def test_a_corner_a_few_nanometres_off_its_face_keeps_the_face(tmp_path, capsys, nm):
    """Review of issue 28: a 20 cm cube with one bottom corner 1-2 nm low was one face cut into two
    triangles (merged only within 1e-9 in the normal, against 1e-7 of the size everywhere else),
    so it stood on three corners: z = 0 instead of 3.3054."""
    low = -0.1 - nm * 1e-9
    corners = [[x, y, z] for x in (-0.1, 0.1) for y in (-0.1, 0.1) for z in (-0.1, 0.1)]
    corners[0][2] = low
    (tmp_path / "cube.toml").write_text(
        f'[object]\nshape = "convex"\nvertices = {corners!r}\nmass = 1.0\n[pose]\nposition = [0, 0, 0.1]\n'
        '[environment]\ntable = { friction = 0.5 }\n')
    assert main(["z", "--json", str(tmp_path / "cube.toml")]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["z"] == pytest.approx(3.3054, abs=1e-4) and result["pieces"] == 4


def test_a_cylinder_of_ten_thousand_vertices_is_refused_in_bounded_memory():
    """Its top and bottom are 5,000 coplanar triangles each: the neighbour lists of the facet merge
    took 2.5 GB before coal refused the shape. Now the cells are merged, not the triangles."""
    a = np.linspace(0, 2 * np.pi, 5000, endpoint=False)
    ring = np.column_stack([np.cos(a), np.sin(a), np.zeros(5000)]) * 0.1
    tracemalloc.start()
    try:
        with pytest.raises(GrasplessError, match="at most 255 edges"):
            shapes.convex(np.vstack([ring, ring + [0, 0, 0.1]]))
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 200e6, peak


def test_merged_facets_still_merge_a_box_made_of_triangles():
    shape = shapes.convex([[x, y, z] for x in (0, 2) for y in (0, 1) for z in (0, 3)])
    assert len(shape.facet_normals) == 6
    assert sorted(np.round(-shape.facet_offsets, 9)) == sorted([0, 0, 0, 2, 1, 3])


# -- 2. the order of evaluations never changes an answer --

def _with_friction(problem: stability.Problem, scale: float) -> stability.Problem:
    return dataclasses.replace(
        problem,
        contacts=tuple(dataclasses.replace(c, friction=c.friction * scale) for c in problem.contacts),
        surfaces=tuple(dataclasses.replace(s, friction=s.friction * scale) for s in problem.surfaces),
    )


def _z(engine: FastEngine, problem: stability.Problem, rule: str) -> float:
    result = engine.evaluate(problem, pieces=rule)
    return result.z if result.feasible else -1.0


def test_kept_chain_inequalities_are_dropped_with_their_matrix():
    """Item 2: under the union, an entry LP's duals kept for one friction were used for another
    (the same structure, another matrix): μ x 1 after μ x 100 gave 1.8128 instead of 2.0163."""
    base = random_problem(594300)
    engine = FastEngine()
    values = [_z(engine, _with_friction(base, s), "union") for s in (3.0, 1.0, 100.0, 1.0)]
    alone = stability.evaluate(_with_friction(base, 1.0), method="brute_force", pieces="union").z
    assert values[1] == values[3] == pytest.approx(alone, rel=1e-12)
    assert alone == pytest.approx(2.016258915184486, rel=1e-12)


@settings(max_examples=25, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(seeds=st.lists(st.integers(0, 10**6), min_size=2, max_size=2),
       steps=st.lists(st.tuples(st.integers(0, 1), st.integers(0, 2), st.sampled_from([0.01, 0.3, 1.0, 10.0, 100.0])),
                      min_size=3, max_size=6),
       rule=st.sampled_from(["union", "admissible", "rigid"]))
def test_a_sequence_through_one_engine_gives_each_problem_its_own_z(seeds, steps, rule):
    """Problems of two structures, under other frictions and gravities, through one engine: each
    z equals the problem's alone on a fresh engine, to 1e-12."""
    bases = [random_problem(s) for s in seeds]
    rng = np.random.default_rng(seeds[0])
    problems = []
    for which, change, scale in steps:
        p = bases[which]
        p = _with_friction(p, scale) if change == 1 else tilted(p, rng, 0.05) if change == 2 else p
        problems.append(p)
    engine = FastEngine()
    for p in problems:
        assert _z(engine, p, rule) == pytest.approx(_z(FastEngine(), p, rule), rel=1e-12, abs=1e-12)


def test_the_issue_files_in_one_command_give_each_its_own_answer(tmp_path, capsys):
    """``graspless z a.json b.json`` with μ = 10 then 1e3 (1e6 is refused now): b's line is b's alone."""
    paths = []
    for mu in (10, 1e3):
        data = copy.deepcopy(STATIONARY)
        data["surfaces"][0]["friction"] = mu
        paths.append(tmp_path / f"mu{mu:g}.json")
        paths[-1].write_text(json.dumps(data))
    assert main(["z", "--json", *map(str, paths)]) == 0
    together = [json.loads(line)["z"] for line in capsys.readouterr().out.splitlines()]
    alone = []
    for path in paths:
        assert main(["z", "--json", str(path)]) == 0
        alone.append(json.loads(capsys.readouterr().out)["z"])
    assert together == alone and alone[1] == pytest.approx(Z_STATIONARY_NO_SLIP, rel=1e-9)


# -- 3. solver errors keep their status and reach the CLI as one line --

def test_a_nested_solver_error_keeps_its_status_and_pickles():
    error = SolverError("a ray LP", "kUnknown", "contacts[1]").within("scene", "f.json")
    assert isinstance(error, SolverError) and (error.what, error.status) == ("a ray LP", "kUnknown")
    assert str(error).startswith("f.json: scene.contacts[1]: the LP solver (HiGHS) failed on a ray LP")
    again = pickle.loads(pickle.dumps(error))
    assert type(again) is SolverError and again.status == "kUnknown" and str(again) == str(error)
    too_many = stability.TooManyPieces("too many", "contacts", count=9, limit=3).within("x", "g.json")
    assert (too_many.count, too_many.limit, too_many.source) == (9, 3, "g.json")


def test_a_solver_error_in_the_cli_is_one_line(monkeypatch, capsys):
    def fails(*args, **kwargs):
        raise SolverError("a ray LP", "kUnknown")

    monkeypatch.setattr(stability, "evaluate", fails)
    assert main(["z", str(PAPER / "stationary.json")]) == 2
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err
    assert "stationary.json: the LP solver (HiGHS) failed on a ray LP with status kUnknown" in err


@pytest.mark.parametrize("eps", [1e-12, 1e-9, -1e-9, 1e-7])
def test_a_com_on_the_support_edge_is_an_answer(eps):
    """A box on four corners with its COM eps·L beyond the edge of support (the issue saw a
    SolverError here): inside or within the LPs' tolerance, z ~ 0; clearly outside, infeasible."""
    contacts = [stability.PointContact("environment", [x, y, -1.0], [0, 0, 1], 0.5, 4)
                for x in (-2 - eps, -eps) for y in (-1.0, 1.0)]
    problem = stability.Problem(stability.mass_matrix(1.0, np.eye(3) * 4 / 6), [0, 0, -9.8, 0, 0, 0], contacts)
    for method in ("fast", "brute_force"):
        result = stability.evaluate(problem, method=method)
        if eps >= 1e-7:
            assert not result.feasible
        else:
            assert result.feasible and result.z == pytest.approx(max(-eps, 0) * 6.604096, abs=1e-10)


# -- 4. friction: right up to a documented bound, refused past it --

@pytest.mark.parametrize("mu", [10.0, 100.0, MAX_FRICTION])
def test_large_friction_up_to_the_bound_is_no_slip(mu):
    data = copy.deepcopy(STATIONARY)
    data["surfaces"][0]["friction"] = mu
    problem = stability.problem_from_dict(data)
    for method in ("fast", "brute_force"):
        result = stability.evaluate(problem, method=method)
        assert (len(result.pieces), result.candidate_pieces) == (4, 4)
        assert result.z == pytest.approx(Z_STATIONARY_NO_SLIP, rel=1e-9)


@pytest.mark.parametrize("mu", [1e3 * (1 + 1e-9), 1e8, 1e9, 1e12])
def test_friction_past_the_bound_is_refused_with_the_reason(tmp_path, capsys, mu):
    data = copy.deepcopy(STATIONARY)
    data["surfaces"][0]["friction"] = mu
    (tmp_path / "p.json").write_text(json.dumps(data))
    assert main(["z", str(tmp_path / "p.json")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "surfaces[0].friction: Expected a friction coefficient of at most 1000" in err


def test_scene_friction_has_the_same_bound(tmp_path, capsys):
    scene = (ROOT / "examples" / "scenes" / "paper_stationary.toml").read_text()
    assert "friction = " in scene
    (tmp_path / "s.toml").write_text(scene.replace("friction = 0.2", "friction = 5e3", 1))
    assert main(["z", str(tmp_path / "s.toml")]) == 2
    assert "friction: Expected a friction coefficient of at most 1000" in capsys.readouterr().err


@settings(max_examples=40, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
@given(exponent=st.floats(-9, 12), seed=st.integers(0, 200), rule=st.sampled_from(["union", "rigid"]))
def test_friction_from_1e_minus9_to_1e12_is_right_or_refused(exponent, seed, rule):
    mu = 10.0**exponent
    base = random_problem(seed, fingers=1)
    try:
        problem = _with_friction(base, mu / max(c.friction for c in (*base.contacts, *base.surfaces)))
    except GrasplessError as exc:
        assert mu > MAX_FRICTION and "at most 1000" in exc.message
        return
    assert mu <= MAX_FRICTION * (1 + 1e-9)
    fast = stability.evaluate(problem, pieces=rule)
    brute = stability.evaluate(problem, method="brute_force", pieces=rule)
    assert fast.feasible == brute.feasible
    if fast.feasible:
        assert fast.z == pytest.approx(brute.z, rel=1e-6, abs=1e-9)


# -- 12. the kernel checks its arguments --

def _kernel(m=6, members=((0,),), starts=(0, 4), n_dir=3):
    return stability._kernel.Kernel(m, np.array(members, np.int32), np.array(starts, np.int32), n_dir)


@pytest.mark.parametrize("kwargs, message", [
    (dict(starts=(0, 5, 3)), "non-decreasing"), (dict(starts=(1, 4)), "start at 0"), (dict(m=-6), "m must be"),
    (dict(n_dir=0), "n_dir"), (dict(members=((1,),)), "out of range"),
])
def test_the_kernel_refuses_what_would_read_out_of_bounds(kwargs, message):
    with pytest.raises(ValueError, match=message):
        _kernel(**kwargs)


def test_the_kernel_returns_nan_not_garbage_when_nothing_is_admissible():
    kernel = _kernel()
    at = np.zeros((4, 6))
    at[:, 2] = 1.0  # every column pushes up; the known wrench needs a pull
    admissible, values, exact, meets, _, limit = kernel.evaluate(at, np.array([0, 0, -1.0, 0, 0, 0]), np.eye(6)[:3],
                                                                 np.ones(3), np.nan, True, False, None, None)
    assert admissible.size == 0 and np.isnan(values).all() and not exact.any() and meets == -1 and limit == -1
    with pytest.raises(ValueError, match="finite"):
        kernel.evaluate(at * np.nan, np.zeros(6), np.eye(6)[:3], np.ones(3), np.nan, True, False, None, None)


# -- 13. the API's edges --

@pytest.mark.parametrize("call, field", [
    (lambda p: stability.evaluate(p, max_pieces=10**30), "max_pieces"),
    (lambda p: stability.evaluate(p, threshold=-1), "threshold"),
    (lambda p: stability.evaluate(p, method=["fast"]), "method"),
    (lambda p: stability.radius(p, method=["fast"]), "method"),
    (lambda p: stability.radius(p, formulation=["facets"]), "formulation"),
    (lambda p: FastEngine().evaluate(p, threshold=-1), "threshold"),
    (lambda p: FastEngine().evaluate(p, max_pieces=0), "max_pieces"),
    (lambda p: FastEngine(max_geometries=-1), "max_geometries"),
    (lambda p: FastEngine(max_iterations=-1), "max_iterations"),
    (lambda p: FastEngine().evaluate("p"), "problem"),
])
def test_api_edges_are_one_error_naming_the_argument(call, field):
    with pytest.raises(GrasplessError) as info:
        call(stability.problem_from_dict(STATIONARY))
    assert info.value.field == field


def test_a_zero_threshold_is_still_a_question():
    result = stability.evaluate(stability.problem_from_dict(STATIONARY), threshold=0)
    assert result.meets_threshold is True


# -- 5, 6, 11: devices, pipes and standard output --

SCENARIO = ROOT / "examples" / "scenarios" / "paper_push.toml"
SWEEP = ROOT / "examples" / "sweeps" / "friction.toml"
GRASPLESS = ROOT / ".venv" / "bin" / "graspless"


@pytest.fixture(scope="module")
def a_plan(tmp_path_factory):
    from conftest import PLAN_BUDGETS, write_plan

    path = tmp_path_factory.mktemp("plan") / "plan.json"
    write_plan("paper_push", path, budget=PLAN_BUDGETS["paper_push"])
    return path


def _one_line(capsys, *words):
    out, err = capsys.readouterr()
    assert out == "" and err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, (word, err)
    return err


@pytest.mark.parametrize("device", ["/dev/zero", "/dev/urandom"])
@pytest.mark.parametrize("command", ["z", "plan", "view", "sweep", "view --scenario"])
def test_a_device_as_an_input_is_refused_before_reading(capsys, tmp_path, a_plan, device, command):
    """Item 6: /dev/zero grew to gigabytes, then a MemoryError traceback."""
    argv = {"z": ["z", device], "plan": ["plan", device, "--time", "1"], "sweep": ["sweep", device],
            "view": ["view", device, "-o", str(tmp_path / "p.html")],
            "view --scenario": ["view", str(a_plan), "--scenario", device, "-o", str(tmp_path / "p.html")]}[command]
    assert main(argv) == 2
    _one_line(capsys, device, "it is a character device, not a file")
    assert list(tmp_path.iterdir()) == []


def test_a_pipe_is_read_up_to_the_cap(tmp_path, capsys):
    """A pipe is an input (``<(cat f)``), read to its end, or refused past MAX_FILE_BYTES."""
    import os
    import threading

    from stability.documents import MAX_FILE_BYTES

    fifo = tmp_path / "in.json"
    os.mkfifo(fifo)

    def write(data: bytes) -> None:
        with open(fifo, "wb") as f:
            try:
                f.write(data)
            except BrokenPipeError:  # the reader stopped at the cap
                pass

    for data, ok in [((PAPER / "stationary.json").read_bytes(), True), (b" " * (MAX_FILE_BYTES + 10), False)]:
        writer = threading.Thread(target=write, args=(data,))
        writer.start()
        status = main(["z", str(fifo)])
        writer.join(timeout=60)
        out, err = capsys.readouterr()
        if ok:
            assert status == 0 and "1.3208" in out
        else:
            assert status == 2 and "larger than 64 MB" in err and err.count("\n") == 1


@pytest.mark.parametrize("kind", ["character device", "pipe", "socket"])
@pytest.mark.parametrize("option", ["-o", "--plot", "--html"])
def test_an_output_that_is_not_a_file_is_never_replaced(capsys, tmp_path, kind, option):
    """Item 5: -o onto /dev/full or a FIFO replaced it with a regular file."""
    import os
    import socket
    import stat

    if kind == "character device":
        target = "/dev/null"
    elif kind == "pipe":
        target = str(tmp_path / "fifo")
        os.mkfifo(target)
    else:
        target = str(tmp_path / "sock")
        server = socket.socket(socket.AF_UNIX)
        server.bind(target)
    before = os.stat(target).st_mode
    assert main(["plan", str(SCENARIO), "--time", "1", option, target]) == 2
    _one_line(capsys, target, option.lstrip("-") if option != "-o" else "--output", f"it is a {kind}, not a file")
    assert os.stat(target).st_mode == before and not stat.S_ISREG(os.stat(target).st_mode)


def test_a_full_standard_output_is_one_line():
    """Item 11: ``> /dev/full`` gave an OSError traceback."""
    with open("/dev/full", "w") as full:
        done = subprocess.run([str(GRASPLESS), "z", str(PAPER / "stationary.json")], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 2
    assert done.stderr == "graspless: error: cannot write to standard output: No space left on device\n"


def test_a_closed_standard_output_is_one_line():
    """Item 11: a closed stdout gave an AttributeError traceback in stability/highs.py."""
    done = subprocess.run(f"exec {GRASPLESS} z {PAPER / 'stationary.json'} >&-", shell=True,
                          stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.returncode == 2 and done.stderr.count("\n") == 1, done.stderr
    assert "standard output is closed" in done.stderr


def test_a_closed_pipe_is_one_line():
    done = subprocess.run(f"{GRASPLESS} z {' '.join([str(PAPER / 'stationary.json')] * 200)} | head -c 10 >/dev/null",
                          shell=True, stderr=subprocess.PIPE, text=True, timeout=120)
    assert done.stderr in ("", "graspless: error: cannot write to standard output: Broken pipe\n"), done.stderr
    assert "Traceback" not in done.stderr


def test_highs_keeps_quiet_with_descriptor_1_closed():
    """The banner's silencing must not fail (or leak /dev/null onto another file) when fd 1 is closed."""
    code = ("import os; os.close(1)\nimport stability\n"
            "r = stability.evaluate(stability.load_problem('examples/paper/stationary.json'))\n"
            "import sys; sys.stderr.write(f'{r.z:.4f} {r.internal_force_unbounded}')\n")
    done = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 0 and done.stderr == "1.3208 False", done.stderr


def test_a_face_with_more_corners_than_coal_holds_is_one_error():
    """coal keeps a corner's neighbours in 8 bits: a 260-sided prism raised its RuntimeError."""
    def prism(n):
        a = np.linspace(0, 2 * np.pi, n, endpoint=False)
        ring = np.column_stack([np.cos(a), np.sin(a), np.zeros(n)])
        return np.vstack([ring, ring + [0, 0, 1]])

    assert len(shapes.convex(prism(200)).facet_normals) == 202
    with pytest.raises(GrasplessError, match="at most 255 edges at a corner") as info:
        shapes.convex(prism(260))
    assert info.value.field == "vertices"


# -- review findings: API and CLI edges --

from robots.scene_file import load_scene


def _link(tmp_path, name, to):
    import os

    os.symlink(to, tmp_path / name)
    return tmp_path / name


def test_a_symlinked_output_is_written_through_the_link(tmp_path, capsys, a_plan):
    """A: the rename onto the link replaced it with a regular file and left its target untouched."""
    real = tmp_path / "real"
    real.mkdir()
    names = ["table.csv", "sweep.png", "view.html", "plan.json", "plan.png", "plan.html"]
    for name in names:
        (real / name).write_text("old")
        _link(tmp_path, name, f"real/{name}")  # relative, as ln -s makes them
    t = {name: str(tmp_path / name) for name in names}
    assert main(["sweep", str(SWEEP), "-o", t["table.csv"], "--plot", t["sweep.png"]]) == 0
    assert main(["view", str(a_plan), "-o", t["view.html"]]) == 0
    assert main(["plan", str(SCENARIO), "--budget", "1000", "-o", t["plan.json"], "--plot", t["plan.png"],
                 "--html", t["plan.html"]]) == 0  # a budget: solved on any machine (it was 1 s, solved or not)
    capsys.readouterr()
    for name in names:
        assert (tmp_path / name).is_symlink() and (tmp_path / name).readlink().as_posix() == f"real/{name}"
        assert (real / name).is_file() and not (real / name).is_symlink() and (real / name).read_bytes() != b"old"
    assert (real / "table.csv").read_text().startswith("table_friction,pusher_friction,")
    assert json.loads((real / "plan.json").read_text())["planner"]
    assert sorted(p.name for p in real.iterdir()) == sorted(names)  # no temporary left
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*names, "real"])


def test_a_dangling_link_is_written_when_its_folder_exists(tmp_path, capsys):
    (tmp_path / "real").mkdir()
    link = _link(tmp_path, "new.csv", "real/made.csv")
    assert main(["sweep", str(SWEEP), "-o", str(link)]) == 0
    capsys.readouterr()
    assert link.is_symlink() and (tmp_path / "real" / "made.csv").read_text().startswith("table_friction,")


@pytest.mark.parametrize("to, words", [
    ("missing/made.csv", ["it is a link to 'missing/made.csv', whose folder does not exist"]),
    ("loop.csv", ["it is a link that cannot be followed"]),
])
def test_a_link_that_cannot_be_written_through_is_refused(tmp_path, capsys, to, words):
    link = _link(tmp_path, "loop.csv", to)
    assert main(["sweep", str(SWEEP), "-o", str(link)]) == 2
    _one_line(capsys, str(link), "--output", *words)
    assert link.is_symlink() and sorted(p.name for p in tmp_path.iterdir()) == ["loop.csv"]


def test_a_link_to_a_pipe_is_refused_and_both_are_kept(tmp_path, capsys):
    """What ``-o /dev/stdout`` is (a link to /proc/self/fd/1, a pipe), made in tmp_path."""
    import os
    import stat

    os.mkfifo(tmp_path / "fifo")
    link = _link(tmp_path, "out.csv", "fifo")
    assert main(["sweep", str(SWEEP), "-o", str(link)]) == 2
    _one_line(capsys, "it is a pipe, not a file")
    assert link.is_symlink() and stat.S_ISFIFO(os.stat(tmp_path / "fifo").st_mode)


@pytest.mark.parametrize("command", ["sweep -o", "sweep --plot", "view -o", "plan -o", "plan --html"])
def test_an_output_path_ending_in_a_slash_is_refused(tmp_path, capsys, a_plan, command):
    """B: ``-o newdir/`` wrote a file called newdir."""
    name, option = command.split()
    target = f"{tmp_path}/newdir/"
    argv = {"sweep": ["sweep", str(SWEEP)], "view": ["view", str(a_plan)],
            "plan": ["plan", str(SCENARIO), "--time", "1"]}[name]
    assert main([*argv, option, target]) == 2
    _one_line(capsys, "Expected a file path, got a folder path ending in '/'")
    assert list(tmp_path.iterdir()) == []


def test_with_stderr_closed_the_error_goes_nowhere(tmp_path):
    """C: print(file=None) wrote the error line into stdout."""
    for args in ["z nope.json", "z --no-such-option", f"sweep {SWEEP} -o {tmp_path}/x/"]:
        out = tmp_path / "out.txt"
        done = subprocess.run(f"exec {GRASPLESS} {args} 2>&- >{out}", shell=True, cwd=tmp_path, timeout=120,
                              check=False)
        assert done.returncode == 2 and out.read_text() == "", args


def test_with_stderr_none_in_process_the_status_stays(monkeypatch, capsys):
    monkeypatch.setattr(sys, "stderr", None)
    assert main(["z", "nope.json"]) == 2
    assert main(["z", str(PAPER / "stationary.json")]) == 0
    assert sys.stderr is None
    out, _ = capsys.readouterr()
    assert "error" not in out and "1.3208" in out


_PROBLEM = stability.problem_from_dict(STATIONARY)


@pytest.mark.parametrize("call, field", [
    *[(lambda v=v: stability.evaluate(_PROBLEM, per_direction=v), "per_direction") for v in ("x", [], {}, b"", 1)],
    (lambda: stability.evaluate(_PROBLEM, method="brute_force", per_direction="x"), "per_direction"),
    (lambda: FastEngine().evaluate(_PROBLEM, per_direction="x"), "per_direction"),
    (lambda: FastEngine(max_iterations=2**63), "max_iterations"),
    (lambda: FastEngine(max_iterations=2**31), "max_iterations"),
    (lambda: stability.Problem(_PROBLEM.mass_matrix, _PROBLEM.known_wrench, contacts=None), "contacts"),
    (lambda: stability.Problem(_PROBLEM.mass_matrix, _PROBLEM.known_wrench, contacts=5), "contacts"),
    (lambda: stability.Problem(_PROBLEM.mass_matrix, _PROBLEM.known_wrench, surfaces=5), "surfaces"),
    (lambda: stability.Problem(_PROBLEM.mass_matrix, _PROBLEM.known_wrench, contacts="ab"), "contacts"),
    (lambda: stability.evaluate_many(5), "problems"),
    (lambda: stability.evaluate_many(_PROBLEM), "problems"),
    (lambda: stability.load_problem(5), "source"),
    (lambda: stability.load_problem(None), "source"),
    (lambda: stability.load_problem(b"x"), "source"),
    (lambda: load_scene(5), "source"),
    (lambda: load_scene({}, name=5), "name"),
    (lambda: stability.sphere("x"), "directions"),
    (lambda: stability.sphere(None), "directions"),
    (lambda: stability.sphere([12]), "directions"),
    (lambda: stability.sphere(12.0), "directions"),
    (lambda: shapes.RigidObject.from_shape(None, mass=1), "shape"),
])
def test_wrong_types_are_one_error_naming_the_argument(call, field):
    """D: these raised TypeError or AttributeError (a pybind signature dump, "not iterable")."""
    with pytest.raises(GrasplessError) as info:
        call()
    assert info.value.field == field


def test_flags_and_caps_that_are_right_are_kept():
    assert stability.evaluate(_PROBLEM, per_direction=np.bool_(True)).z == pytest.approx(1.3208, abs=1e-4)
    engine = FastEngine(max_iterations=2**31 - 1)
    assert engine.evaluate(_PROBLEM, per_direction=False).z == pytest.approx(1.3208, abs=1e-4)
    assert len(stability.sphere(np.int64(12))) == 12
    again = stability.Problem(_PROBLEM.mass_matrix, _PROBLEM.known_wrench, surfaces=iter(_PROBLEM.surfaces))
    assert again.surfaces == _PROBLEM.surfaces and stability.evaluate(again).z == pytest.approx(1.3208, abs=1e-4)
    assert len(stability.evaluate_many(p for p in [_PROBLEM])) == 1


@pytest.mark.parametrize("value, call, shown", [
    (MAX_FRICTION + 1e-10, lambda v: stability.validation.check_friction(v), "got 1000.0000000001"),
    (np.nextafter(1e12, 2e12), lambda v: stability.validation.check_number(v, "x"), "got 1000000000000.0001"),
    (0.49999999999, lambda v: stability.validation.check_number(v, "x", minimum=0.5), "got 0.49999999999"),
    (0.0, lambda v: stability.validation.check_number(v, "x", minimum=0.0, strict=True), "got 0"),
    (1e8, lambda v: stability.validation.check_friction(v), "got 1e+08"),
])
def test_a_refused_value_is_never_shown_rounded_onto_its_bound(value, call, shown):
    """F: "Expected a friction coefficient of at most 1000, got 1000"."""
    with pytest.raises(GrasplessError) as info:
        call(value)
    assert shown + ":" in str(info.value) or str(info.value).endswith(shown), str(info.value)


def test_with_stdout_full_the_files_are_complete(tmp_path):
    """G (documented, docs/errors.md): the table is written before the summary that fails."""
    with open("/dev/full", "w") as full:
        done = subprocess.run([str(GRASPLESS), "sweep", str(SWEEP), "-o", str(tmp_path / "full.csv")], stdout=full,
                              stderr=subprocess.PIPE, text=True, timeout=120, check=False)
    assert done.returncode == 2 and "cannot write to standard output" in done.stderr
    subprocess.run([str(GRASPLESS), "sweep", str(SWEEP), "-o", str(tmp_path / "ok.csv")], check=True,
                   capture_output=True, timeout=120)
    assert (tmp_path / "full.csv").read_text() == (tmp_path / "ok.csv").read_text()


# -- review findings: sizes and directions --

@pytest.mark.parametrize("length", [1e-110, 1e-13])
def test_a_shape_below_the_smallest_size_is_refused(tmp_path, capsys, length):
    """A 1e-110 m tetrahedron or box divided its mass by a zero volume (ZeroDivisionError)."""
    tetra = (np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * length).tolist()
    for obj in (f'shape = "convex"\nvertices = {tetra!r}', f'shape = "box"\nsize = {[length] * 3!r}'):
        (tmp_path / "s.toml").write_text(f"[object]\n{obj}\nmass = 1.0\n[pose]\nposition = [0, 0, 1]\n"
                                         "[environment]\ntable = { friction = 0.5 }\n")
        assert main(["z", str(tmp_path / "s.toml")]) == 2
        _one_line(capsys, "object.", "at least 1e-12 m")


def test_the_smallest_size_is_accepted():
    body = shapes.RigidObject.from_shape(shapes.convex(np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 1]]) * 1e-12),
                                         mass=1.0)
    assert body.shape.volume == pytest.approx(1e-36 / 6, rel=1e-9)


def test_explicit_directions_are_capped():
    """4,000,000 explicit directions (a 61 MB file, under the input cap) took 18 s and 3.4 GB."""
    from stability.directions import MAX_DIRECTIONS

    data = copy.deepcopy(STATIONARY)
    data["directions"] = [[1, 0, 0, 0, 0, 0]] * (MAX_DIRECTIONS + 1)
    with pytest.raises(GrasplessError, match="at most 100000 directions, got 100001") as info:
        stability.problem_from_dict(data)
    assert info.value.field == "directions"
    data["directions"] = [[1, 0, 0, 0, 0, 0]] * MAX_DIRECTIONS
    assert stability.evaluate(stability.problem_from_dict(data)).feasible


@pytest.mark.parametrize("argv, field, words", [
    (["plan", str(SCENARIO), "--time", "1e6"], "--time", "at most 86400 s"),
    (["bench", str(SCENARIO), "--planners", "RRTstar", "--runs", "1000000000", "--out", "OUT"], "--runs",
     "1 to 10000 runs"),
])
def test_a_run_of_years_is_refused(tmp_path, capsys, argv, field, words):
    """The review: plan --time 1e300 (now above 1e12 anyway) and bench --runs 1e9 ran for years."""
    argv = [str(tmp_path / "out") if a == "OUT" else a for a in argv]
    assert main(argv) == 2
    _one_line(capsys, field, words)
    assert list(tmp_path.iterdir()) == []


def test_a_scenario_time_of_more_than_a_day_is_refused(tmp_path, capsys):
    text = SCENARIO.read_text()
    assert "\ntime = " in text
    (tmp_path / "s.toml").write_text("\n".join("time = 1e5" if line.startswith("time = ") else line
                                               for line in text.splitlines()))
    assert main(["plan", str(tmp_path / "s.toml")]) == 2
    _one_line(capsys, "s.toml: time: Expected a planning time of at most 86400 s")
