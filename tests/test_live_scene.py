"""The live chain ``scene.contacts(pose, fingers, twist)`` gives the same problems as before it was made fast.

For seeded poses and twists, ``RECORDED`` holds z and the force fingers' Jacobians and torques
written by the code before the speed-up (commit bd24e37), and ``tests/data/live_scene_problems.json``
the problems' contents (contact positions, normals, friction, cone edges, support polygons,
gravity, twist). Until 2026-12-23 the contents were compared bit for bit, as digests, on the
machine that recorded them. On another CPU (an AMD EPYC without AVX-512), coal's support points
differ by about 1e-11 m, so 2 of the 30 samples had other bits, with z equal to 6e-15. The
contents were then written out on that machine by the current code, which matched the old
digests bit for bit in the other 28 samples. Geometry must now agree to 1e-9; the Jacobians of
force fingers, which come from an IK solved to rounding, must agree to 1e-12, and so must z.

One change was made on purpose: since the terrain work, a support that is a whole face of the
object is that face's exact corners (the same bits at every pose, so that the live model can
reuse the z of a bit-identical problem). The 9 samples whose surfaces changed this way were
recorded again: their coal polygons were within the polygon tolerance of the corners, and their
z still match the original recording to 1e-12 (worst 2.7e-13)."""

from __future__ import annotations

import dataclasses
import json
import math

import numpy as np
import pinocchio as pin
import pytest

import robots
import stability
from conftest import ROOT
from stability import GrasplessError

SCENES = ROOT / "examples" / "scenes"


# --- the seeded cases ---------------------------------------------------------------------------------


def push_samples(count: int = 8, seed: int = 11):
    """The paper's two-point push: the pose moved along the sliding direction (and yawed every
    other sample), a new planar twist each time."""
    setup = robots.load_scene(SCENES / "paper_two_point_push.toml")
    rng = np.random.default_rng(seed)
    rotation = np.asarray(setup.pose.rotation)
    slide = rotation @ (setup.twist[:3] / np.linalg.norm(setup.twist[:3]))
    samples = []
    for k in range(count):
        yaw = rng.uniform(-0.3, 0.3) if k % 2 else 0.0
        pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, yaw) @ rotation,
                       np.asarray(setup.pose.translation) + rng.uniform(-0.2, 0.2) * slide)
        twist = np.array([-rng.uniform(0.5, 1.5), rng.uniform(-0.2, 0.2), 0.0, 0.0, 0.0, rng.uniform(-0.3, 0.3)])
        samples.append((pose, tuple(setup.fingers), twist))
    return setup.scene, samples


def pivot_model(samples: int = 2):
    """The pivot walk's hold on its first bottom edge (two graspless_finger robots, the front one
    force-controlled), built the way the planner builds it."""
    from planner.geometry import faces as fc
    from planner.scenarios.modes import load_mode_scenario
    from planner.models.pivot import PivotModel
    from planner.geometry.edges import bottom_edges

    ms = load_mode_scenario(ROOT / "examples" / "scenarios" / "pivot_walk.toml")
    base = ms.base
    table_only = robots.Environment(base.environment.table, (), base.environment.gravity)
    fobj = fc.face_object(base.object, ms.start_face)
    scene = dataclasses.replace(base.scene, object=fobj, environment=table_only)
    height = base.environment.table.height
    edge = bottom_edges(scene, fc.pose3(fobj, (0.0, 0.0, 0.0), height))[0]
    return PivotModel(scene, edge, ms.pivot_fingers, height, ms.pivot_tilt, ms.pivot_max_turn, samples)


def pivot_samples(model, torques: dict[str, list], count: int = 6, seed: int = 12):
    """Turns about end A (``"A+"``) and tilts up, with the phase's constant torques ``torques[kind]``
    (recorded: they come from an IK too), a new pose and a rescaled twist each time."""
    from planner.models.tumble import FACE_CLEARANCE

    rng = np.random.default_rng(seed)
    samples = []
    for kind, low, high in (("A+", 0.0, model.max_turn), ("tilt_up", FACE_CLEARANCE, model.tilt)):
        taus = [None if t is None else np.array(t) for t in torques[kind]]
        fingers = tuple(model.finger_contacts(model.pose(kind, low), taus))
        for _ in range(count):
            pose = model.pose(kind, rng.uniform(low, high))
            samples.append((pose, fingers, model.twist(kind, pose) * rng.uniform(0.5, 2.0)))
    return model.scene, samples


def finger_edu_samples(count: int = 4, seed: int = 13):
    """The box pressed by a force-controlled finger_edu (τ = Jᵀ f): small moves of the box."""
    setup = robots.load_scene(SCENES / "finger_edu_force.toml")
    rng = np.random.default_rng(seed)
    samples = []
    for _ in range(count):
        pose = pin.SE3(pin.rpy.rpyToMatrix(0.0, 0.0, rng.uniform(-0.05, 0.05)),
                       np.asarray(setup.pose.translation) + np.array([rng.uniform(-0.004, 0.004),
                                                                      rng.uniform(-0.004, 0.004), 0.0]))
        samples.append((pose, tuple(setup.fingers), np.zeros(6)))
    return setup.scene, samples


def geometry_samples():
    """Supports of every kind at rest: faces, an edge, a vertex, an octagon, an overhang, a convex prism."""
    corners = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-0.5, 0.5)])
    obj = robots.RigidObject.from_shape(robots.box([2, 2, 1]), mass=1.0)
    table = robots.Scene(obj, robots.Environment(robots.Table(0.2), gravity=(0, 0, -9.8)), surface="rotation")

    def resting(rpy, x=0.3, y=-0.2):
        rotation = pin.rpy.rpyToMatrix(np.array(rpy, dtype=float))
        return pin.SE3(rotation, np.array([x, y, -(corners @ rotation.T)[:, 2].min()]))

    block = robots.Obstacle("block", robots.box([2, 2, 1]), {"position": [0, 0, -0.5]}, 0.3)
    on_block = robots.Scene(obj, robots.Environment(None, (block,), (0, 0, -9.8)))
    prism = robots.RigidObject.from_shape(
        robots.convex([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 0, 0.7], [1, 0, 0.7], [0, 1, 0.7]]), density=100.0)
    lowest = -prism.shape.vertices[:, 2].min()
    prism_scene = robots.Scene(prism, robots.Environment(robots.Table(0.4), gravity=(0, 0, -9.8)))
    return [
        (table, [(resting([0, 0, 0.7]), (), None), (resting([0.3, 0, 0.2]), (), None),
                 (resting([0.3, 0.4, 0]), (), None)]),
        (on_block, [(pin.SE3(pin.rpy.rpyToMatrix(0, 0, np.pi / 4), np.array([0.0, 0.0, 0.5])), (), None),
                    (pin.SE3(np.eye(3), np.array([1.5, 0.3, 0.5])), (), None)]),
        (prism_scene, [({"position": [0.2, 0.1, lowest], "rpy": [0, 0, 0.4]}, (), None)]),
    ]


def cases(model=None) -> dict[str, tuple]:
    """name -> (scene, [(pose, fingers, twist), ...])."""
    model = pivot_model() if model is None else model
    out = {"push": push_samples(), "pivot": pivot_samples(model, RECORDED_TORQUES), "finger_edu": finger_edu_samples()}
    for k, (scene, samples) in enumerate(geometry_samples()):
        out[f"geometry{k}"] = (scene, samples)
    return out


# --- what is compared -----------------------------------------------------------------------------------


def contents(problem: stability.Problem) -> dict:
    """What is compared, as JSON: the contacts' kind, position, normal, friction, cone edges and
    sliding velocity; the surfaces' kind, polygon, normal, friction, edges, representation,
    half-lines and relative twist; gravity, twist, M and the directions."""

    def values(x):
        return None if x is None else (np.asarray(x, dtype=float) + 0.0).tolist()  # + 0.0: -0.0 is 0.0

    return {
        "contacts": [[c.kind.value, values(c.p_in_object), values(c.normal), c.friction, c.edges,
                      values(c.sliding_velocity)] for c in problem.contacts],
        "surfaces": [[s.kind.value, values(s.polygon), values(s.normal), s.friction, s.edges, s.representation.value,
                      s.half_lines, values(s.relative_twist)] for s in problem.surfaces],
        "known_wrench": values(problem.known_wrench),
        "twist": values(problem.twist),
        "mass_matrix": values(problem.mass_matrix),
        "directions": problem.directions if isinstance(problem.directions, (str, dict)) else values(problem.directions),
    }


def assert_same(got, want, where: str) -> None:
    """Equal structure, strings and integers; floats within GEOMETRY_ATOL."""
    if isinstance(want, dict):
        assert isinstance(got, dict) and got.keys() == want.keys(), f"{where}: {got!r} against {want!r}"
        for key in want:
            assert_same(got[key], want[key], f"{where}.{key}")
    elif isinstance(want, list):
        assert isinstance(got, list) and len(got) == len(want), f"{where}: {got!r} against {want!r}"
        for k, (g, w) in enumerate(zip(got, want)):
            assert_same(g, w, f"{where}[{k}]")
    elif isinstance(want, float):
        assert isinstance(got, float) and abs(got - want) <= GEOMETRY_ATOL, f"{where}: {got!r} against {want!r}"
    else:
        assert got == want and type(got) is type(want), f"{where}: {got!r} against {want!r}"


def summary(problem: stability.Problem) -> tuple:
    """(the problem's contents, z, [(i, J, τ)] of the force fingers)."""
    forces = [(i, c.jacobian.tolist(), c.torque.tolist())
              for i, c in enumerate(problem.contacts) if c.jacobian is not None]
    return contents(problem), stability.evaluate(problem).z, forces


def record(model=None) -> dict:
    return {name: [summary(scene.contacts(*sample)) for sample in samples]
            for name, (scene, samples) in cases(model).items()}


def bad_inputs(scene, fingers):
    """(label, pose, fingers, twist) that the public scene.contacts refuses."""
    good = pin.SE3(np.eye(3), np.array([3.0, 1.0, 0.5]))
    return [
        ("pose not a rotation", np.diag([2.0, 1.0, 1.0, 1.0]), fingers, None),
        ("pose bad last row", np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), fingers, None),
        ("pose unknown key", {"position": [3, 1, 0.5], "yaw": 1}, fingers, None),
        ("pose both rpy and quaternion", {"rpy": [0, 0, 0], "quaternion": [0, 0, 0, 1]}, fingers, None),
        ("pose nan", {"position": [3, float("nan"), 0.5]}, fingers, None),
        ("pose zero quaternion", {"position": [3, 1, 0.5], "quaternion": [0, 0, 0, 0]}, fingers, None),
        ("pose string", "here", fingers, None),
        ("twist short", good, fingers, [1, 0, 0]),
        ("twist nan", good, fingers, [float("nan"), 0, 0, 0, 0, 0]),
        ("twist booleans", good, fingers, [True, 0, 0, 0, 0, 0]),
        ("twist breaks the table contact", good, fingers, [0, 0, 1, 0, 0, 0]),
        ("finger not a FingerContact", good, [fingers[0], "finger"], None),
        ("pose in the air", {"position": [3, 1, 2.0]}, (), None),
        ("pose inside the table", {"position": [3, 1, 0.3]}, fingers, None),
    ]


def record_errors() -> list:
    setup = robots.load_scene(SCENES / "paper_two_point_push.toml")
    out = []
    for label, pose, fingers, twist in bad_inputs(setup.scene, setup.fingers):
        with pytest.raises(GrasplessError) as info:
            setup.scene.contacts(pose, fingers, twist)
        out.append((label, info.value.field, info.value.message))
    return out


# --- the tests ------------------------------------------------------------------------------------------

#: [m, N, ...] Geometry agrees to this: coal's support points differ by ~1e-11 from one CPU to another.
GEOMETRY_ATOL = 1e-9
#: The problems' contents, per case and sample (see the module's docstring for where they come from).
RECORDED_PROBLEMS: dict[str, list[dict]] = json.loads((ROOT / "tests" / "data" / "live_scene_problems.json").read_text())

# z and the force fingers written by the code of commit bd24e37 (before the speed-up).
nan = math.nan
RECORDED_TORQUES: dict[str, list] = {'A+': [None, [0.0, -0.027797346179645622, 0.04262984428250907]],
 'tilt_up': [None, [0.0, -0.059780030036664024, 0.006364864415949672]]}
# name -> per sample: (z, force fingers)
RECORDED: dict[str, list[tuple]] = {
    'push': [
        (0.24304585972239126, []),
        (nan, []),
        (0.26940590315286383, []),
        (0.1948182539462239, []),
        (0.030244400751754115, []),
        (0.21970448988438718, []),
        (0.12217134249943547, []),
        (0.2820228126059996, []),
    ],
    'pivot': [
        (0.13770220390758342, [
            (1, [[-0.022036722159720672, 0.0266640401532759, -0.0382629182844583],
                 [-0.2059691627612609, -0.006623905233531261, 0.0023802484646195336],
                 [-0.0033305248088994466, 0.21355100240282152, 0.11303525595379588]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (0.13477285746365564, [
            (1, [[-0.016599068679058516, 0.027011096502394933, -0.0394269666903749],
                 [-0.2052196923618699, -0.005022307831867007, 0.0019038575243337076],
                 [-0.002508703864374124, 0.21232410191583012, 0.11263452376118004]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (0.14356094206648579, [
            (1, [[-0.030828621379359933, 0.026015281790023076, -0.03626269299393825],
                 [-0.20689126536951757, -0.00916851470876165, 0.002986086422984751],
                 [-0.004659290414606181, 0.21552953909207773, 0.11367808093787932]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (0.1795090395311887, [
            (1, [[-0.05940714997558704, 0.023212498541984608, -0.02871456424675305],
                 [-0.20745233316043676, -0.017065261463019836, 0.0033769787680077916],
                 [-0.008978512565782186, 0.22191911410556578, 0.11568496251356851]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (0.240108353198572, [
            (1, [[-0.0794729683403732, 0.020659758563460518, -0.022269275277904482],
                 [-0.20562352240484877, -0.022279407829878146, 0.0018655617180234354],
                 [-0.012011164399862285, 0.22637152780241535, 0.11694521241631713]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (0.12816905129769288, [
            (1, [[-0.00024601687134642345, 0.02778884647302577, -0.042586311001048816],
                 [-0.20212382407371207, -7.591376676047356e-05, 3.294949280990547e-05],
                 [-3.718181349696123e-05, 0.20861925953615545, 0.1114219069009632]],
             [0.0, -0.027797346179645622, 0.04262984428250907]),
        ]),
        (2.135053680244699, [
            (1, [[0.0, 0.056286182113167736, -0.010814462239568863],
                 [-0.21796959611281272, 0.0, 0.0],
                 [0.0, 0.21895330417758835, 0.11946710650450633]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
        (1.8790741993990765, [
            (1, [[0.0, 0.046242840671666015, -0.02278038403096966],
                 [-0.2124309267679217, 0.0, 0.0],
                 [0.0, 0.21577738863888116, 0.11761530608329625]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
        (1.8302038164650865, [
            (1, [[0.0, 0.044597259420069923, -0.024648726053862192],
                 [-0.21151662120586298, 0.0, 0.0],
                 [0.0, 0.2152078686131986, 0.11720279988844347]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
        (2.034872416932784, [
            (1, [[0.0, 0.05134668936276695, -0.016831989557704794],
                 [-0.21525441075543272, 0.0, 0.0],
                 [0.0, 0.21745510557020176, 0.11870457270754213]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
        (1.6427790111466587, [
            (1, [[0.0, 0.03814352177274696, -0.03177529864258384],
                 [-0.2079118108420591, 0.0, 0.0],
                 [0.0, 0.21283683180368773, 0.11531063762115684]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
        (1.417683061918426, [
            (1, [[0.0, 0.030202115909834536, -0.04016339571704214],
                 [-0.2034332240851377, 0.0, 0.0],
                 [0.0, 0.20960997116771238, 0.11240557428419744]],
             [0.0, -0.059780030036664024, 0.006364864415949672]),
        ]),
    ],
    'finger_edu': [
        (0.5801073478412934, [
            (0, [[-0.00922733205331829, -0.24632847049260292, -0.10163324244008902],
                 [-0.25283167590944017, -0.008006777875929053, -0.0301749137916405],
                 [-0.004311770600020526, 0.06500849045647514, 0.12959846435996525]],
             [0.00922733205331829, 0.24632847049260292, 0.10163324244008902]),
        ]),
        (0.5801073478412929, [
            (0, [[0.006034834635834409, -0.24548475099596265, -0.0977442366413144],
                 [-0.2529280149981754, -0.023714766454246184, -0.03531916723078423],
                 [-0.002379071177197646, 0.07119238404505768, 0.13150886853181684]],
             [-0.006034834635834409, 0.24548475099596265, 0.0977442366413144]),
        ]),
        (0.5801073478412989, [
            (0, [[-0.0028788676539551867, -0.2461155372197322, -0.09868899809469746],
                 [-0.2529836202623207, -0.015706096355674406, -0.032825986613165485],
                 [-0.00385220360119729, 0.07163034983257871, 0.13139927921219918]],
             [0.0028788676539551867, 0.2461155372197322, 0.09868899809469746]),
        ]),
        (0.5801073478415593, [
            (0, [[-0.012260723786256969, -0.24645755459354904, -0.1004985627709117],
                 [-0.25270273970069246, -0.006406955634886888, -0.02970384419968556],
                 [-0.004932356926259298, 0.06938465521742401, 0.13064824709154305]],
             [0.012260723786256969, 0.24645755459354904, 0.1004985627709117]),
        ]),
    ],
    'geometry0': [
        (1.3208191838109336, []),
        (nan, []),
        (nan, []),
    ],
    'geometry1': [
        (1.981228775716414, []),
        (nan, []),
    ],
    'geometry2': [
        (15.628143340947888, []),
    ],
}
RECORDED_ERRORS: list[tuple[str, str, str]] = [
    ('pose not a rotation', 'pose', 'Expected a rotation matrix (orthonormal, det +1) in the upper-left 3 x 3 block'),
    ('pose bad last row', 'pose', 'Expected the last row [0, 0, 0, 1], got [0.0, 0.0, 1.0, 1.0]'),
    ('pose unknown key', 'pose.yaw', 'Unknown field; expected one of position, quaternion, rpy'),
    ('pose both rpy and quaternion', 'pose.quaternion', "Expected 'rpy' or 'quaternion', got both"),
    ('pose nan', 'pose.position', 'Expected finite numbers, got [3.  nan 0.5]'),
    ('pose zero quaternion', 'pose.quaternion', 'Expected a non-zero quaternion [qx, qy, qz, qw], got zero'),
    ('pose string',
     'pose',
     'Expected a homogeneous transform (a pose mapping or a 4 x 4 matrix) with shape (4, 4), got str'),
    ('twist short', 'twist', 'Expected a vector with shape (6,), got (3,)'),
    ('twist nan', 'twist', 'Expected finite numbers, got [nan  0.  0.  0.  0.  0.]'),
    ('twist booleans', 'twist', 'Expected a vector of numbers with shape (6,), got a boolean in it'),
    ('twist breaks the table contact',
     'twist',
     'Expected a motion that keeps the contact at [-1.0, -1.0, -0.5], but the twist moves the object away from the '
     "touching body at 1 m/s along the normal (the contact with 'table')"),
    ('finger not a FingerContact', 'fingers[1]', 'Expected a FingerContact, got str'),
    ('pose in the air',
     'pose',
     "Expected the object to touch something at this pose, got no contact: the nearest body is 'table', 1.5 m away"),
    ('pose inside the table', 'pose', "Expected the object to touch 'table', not to overlap it: it is 0.2 m inside"),
]


@pytest.fixture(scope="module")
def model():
    return pivot_model()


@pytest.fixture(scope="module")
def now(model):
    return record(model)


@pytest.mark.parametrize("name", ["push", "pivot", "finger_edu", "geometry0", "geometry1", "geometry2"])
def test_same_problems_as_before(now, name):
    assert len(now[name]) == len(RECORDED[name]) == len(RECORDED_PROBLEMS[name])
    samples = zip(now[name], RECORDED[name], RECORDED_PROBLEMS[name])
    for k, ((problem, z, forces), (want_z, want_forces), want_problem) in enumerate(samples):
        assert_same(problem, want_problem, f"{name} sample {k}")
        assert [f[0] for f in forces] == [f[0] for f in want_forces], f"{name} sample {k}: force fingers"
        for (_, jacobian, torque), (_, want_jacobian, want_torque) in zip(forces, want_forces):
            np.testing.assert_allclose(jacobian, want_jacobian, rtol=0, atol=1e-12, err_msg=f"{name} sample {k}: J")
            np.testing.assert_allclose(torque, want_torque, rtol=0, atol=1e-12, err_msg=f"{name} sample {k}: torque")
        if math.isnan(want_z):
            assert math.isnan(z), f"{name} sample {k}: infeasible before, z = {z} now"
        else:
            assert z == pytest.approx(want_z, rel=0, abs=1e-12), f"{name} sample {k}: z"


def test_phase_torques_as_before(model):
    """τ₀ = J(q₀)ᵀ f of the pivot phases: the IK behind them lands on the same configuration."""
    for kind, taus in RECORDED_TORQUES.items():
        for got, want in zip(model.torques[kind], taus):
            assert (got is None) == (want is None)
            if want is not None:
                np.testing.assert_allclose(got, want, rtol=0, atol=1e-12)


def test_bad_input_raises_the_same_errors():
    assert record_errors() == RECORDED_ERRORS


def test_the_scene_may_be_reused_after_an_error():
    """An error in the middle of a call leaves no half-built state behind."""
    scene, samples = push_samples(2)
    pose, fingers, twist = samples[0]
    first = summary(scene.contacts(pose, fingers, twist))
    with pytest.raises(GrasplessError):
        scene.contacts(pose, fingers, [0, 0, 1, 0, 0, 0])
    with pytest.raises(GrasplessError):
        scene.contacts({"position": [3, 1, 0.3]}, fingers, twist)
    assert summary(scene.contacts(pose, fingers, twist)) == first


def test_inputs_are_not_modified():
    scene, samples = push_samples(1)
    pose, fingers, twist = samples[0]
    pose_before, twist_before = pin.SE3(pose), twist.copy()
    problem = scene.contacts(pose, fingers, twist)
    assert pose == pose_before and np.array_equal(twist, twist_before)
    twist[0] = 5.0  # the problem keeps its own copy
    assert problem.twist[0] != 5.0


# --- the exact fast paths against plain references ------------------------------------------------------


def _same_bits(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a, b) and np.array_equal(np.signbit(a), np.signbit(b))


def _plain_polygon(points: np.ndarray, normal: np.ndarray, tol: float) -> np.ndarray:
    """robots.polygons.patch_polygon as it was (commit bd24e37), with stability's tangent basis."""
    from scipy.spatial import ConvexHull

    from stability.friction import tangent_basis

    def _simplify(polygon: np.ndarray, tol: float) -> np.ndarray:
        poly = polygon
        while len(poly) > 3:
            prev, nxt = np.roll(poly, 1, axis=0), np.roll(poly, -1, axis=0)
            chord = nxt - prev
            length = np.maximum(np.linalg.norm(chord, axis=1), 1e-300)
            offset = np.abs(chord[:, 0] * (poly - prev)[:, 1] - chord[:, 1] * (poly - prev)[:, 0]) / length
            k = int(np.argmin(offset))
            if offset[k] > tol:
                break
            poly = np.delete(poly, k, axis=0)
        return poly

    centre = points.mean(axis=0)
    t1, t2 = tangent_basis(normal)
    uv = np.column_stack([(points - centre) @ t1, (points - centre) @ t2])
    if len(uv) == 1 or np.abs(uv).max() <= tol:
        return centre[None]
    _, s, vt = np.linalg.svd(uv - uv.mean(axis=0))
    if len(uv) > 2 and s[1] > tol:
        uv = _simplify(uv[ConvexHull(uv).vertices], tol)
    if len(uv) == 2 or s[1] <= tol:
        along = uv @ vt[0]
        uv = uv[[np.argmin(along), np.argmax(along)]]
    return centre + uv[:, :1] * t1 + uv[:, 1:] * t2


def _random_normal(rng: np.random.Generator, k: int) -> np.ndarray:
    n = rng.normal(size=3)
    if k % 3 == 0:
        n[rng.integers(3)] = 0.0
    if k % 5 == 0:
        n[rng.integers(3)] = -0.0
    if k % 7 == 0:  # near an axis
        n = np.eye(3)[rng.integers(3)] * rng.choice([-1.0, 1.0]) + rng.normal(size=3) * rng.choice([0.0, 1e-12, 1e-3])
    if k % 11 == 0:  # at the switch of the reference axis
        n[0] = 0.9 * rng.choice([-1.0, 1.0])
    return n / np.linalg.norm(n)


def test_tangent_basis_has_the_bits_of_stability_s():
    from robots.polygons import _tangent_basis
    from stability.friction import tangent_basis

    rng = np.random.default_rng(21)
    for k in range(20000):
        n = _random_normal(rng, k)
        for got, want in zip(_tangent_basis(n), tangent_basis(n)):
            assert _same_bits(got, want), n.tolist()


def _patch_points(rng: np.random.Generator, k: int, tol: float) -> np.ndarray:
    """Planar points (uv) of every kind patch_polygon meets: 1 or 2 points, convex polygons, corners within
    a few tol of their neighbours' chord (slivers), nearly collinear sets (second singular value near
    tol or 2 tol), and tiny patches."""
    family = k % 6
    if family == 0:
        return rng.normal(size=(int(rng.integers(1, 3)), 2)) * rng.choice([1e-7, 1e-3, 1.0])
    if family in (1, 2):  # convex polygon, with points inserted near its edges
        count = int(rng.integers(3, 9))
        angles = np.sort(rng.uniform(0, 2 * np.pi, count))
        uv = np.column_stack([np.cos(angles), np.sin(angles) * rng.uniform(0.2, 1.0)]) * rng.uniform(0.01, 10)
        if family == 2:
            out = []
            for p, q in zip(uv, np.roll(uv, -1, axis=0)):
                out.append(p)
                edge = q - p
                side = np.array([edge[1], -edge[0]]) / np.linalg.norm(edge)
                out.append(p + rng.uniform(0.2, 0.8) * edge + side * rng.uniform(0.0, 3.0) * tol)
            uv = np.array(out)
        return uv
    if family in (3, 4):  # nearly collinear: the width across the line about tol .. 4 tol
        count = int(rng.integers(3, 7))
        along = rng.uniform(-1, 1, count) * rng.uniform(0.01, 5)
        across = rng.uniform(-1, 1, count) * rng.uniform(0.5, 4.0) * tol * (1 if family == 3 else 2)
        turn = rng.uniform(0, 2 * np.pi)
        c, s = np.cos(turn), np.sin(turn)
        return np.column_stack([c * along - s * across, s * along + c * across])
    return rng.normal(size=(int(rng.integers(3, 9)), 2)) * rng.choice([1e-7, 1e-3, 1.0, 10.0])


def test_support_polygons_have_the_bits_of_the_plain_path():
    from robots.polygons import patch_polygon

    rng = np.random.default_rng(22)
    sizes = set()
    for k in range(3000):
        n = _random_normal(rng, k)
        t1, t2 = np.linalg.svd(np.eye(3) - np.outer(n, n))[0][:, :2].T
        tol = float(rng.choice([1e-6, 1e-5]))
        uv = _patch_points(rng, k, tol)
        points = rng.normal(size=3) * rng.choice([0.0, 1.0, 100.0]) + uv[:, :1] * t1 + uv[:, 1:] * t2
        points = points + rng.normal(size=points.shape) * 1e-12
        try:
            want = _plain_polygon(points, n, tol)
        except Exception as exc:  # qhull on a degenerate sample: the fast path must fail alike
            with pytest.raises(type(exc)):
                patch_polygon(points, n, tol)
            continue
        assert _same_bits(patch_polygon(points, n, tol), want), (points.tolist(), n.tolist(), tol)
        sizes.add((len(points), len(want)))
    assert any(m > w > 2 for m, w in sizes)  # slivers dropped
    assert any(m > 2 and w == 2 for m, w in sizes)  # nearly collinear: a segment
    assert any(w == 1 for m, w in sizes)  # tiny: a point


def test_jacobian_has_the_bits_of_the_np_cross_path():
    finger = robots.load_finger("graspless_finger", base={"position": [0.1, -0.05, 0.02], "rpy": [0.1, -0.2, 0.3]})
    rng = np.random.default_rng(23)
    for _ in range(200):
        q = rng.uniform(finger.lower, finger.upper)
        offset = rng.normal(size=3) * 0.01
        rotation = pin.rpy.rpyToMatrix(rng.uniform(-np.pi, np.pi, 3))
        j6 = pin.computeFrameJacobian(finger.model, finger.data, q, finger.tip_id, pin.LOCAL_WORLD_ALIGNED)
        base = np.asarray(finger.base.rotation)
        want = rotation.T @ (base @ j6[:3] - np.cross(offset, (base @ j6[3:]).T).T)
        assert _same_bits(finger.jacobian(q, pin.SE3(rotation, np.zeros(3)), offset), want)


@pytest.mark.parametrize("name, base", [("graspless_finger", {"position": [0.1, 0, 0]}),
                                        ("finger_edu", {"position": [0.12, 0, 0]})])
def test_newton_ik_lands_where_least_squares_does(name, base):
    """From the same start, on reachable targets: the same configuration (least squares stops at a tip
    error of up to ~1e-12 m, Newton at rounding), or Newton gives up and least squares decides."""
    finger = robots.load_finger(name, base=base)
    rng = np.random.default_rng(24)
    converged = 0
    for k in range(60):
        q_true = rng.uniform(finger.lower, finger.upper)
        target = finger.forward(q_true) + rng.normal(scale=0.002, size=3)
        q0 = None if k % 3 == 0 else np.clip(q_true + rng.normal(scale=0.3, size=3), finger.lower, finger.upper)
        newton = finger._newton(target, q0, 1e-6)
        if newton is None:
            continue
        converged += 1
        reference = finger._ik_least_squares(target, q0, 0, 1e-6)
        assert np.abs(newton - reference).max() < 1e-9
        assert np.linalg.norm(finger.forward(newton) - target) < 1e-15
        assert finger.within_limits(newton, 0.0)
        np.testing.assert_array_equal(finger.ik(target, q0), newton)
    assert converged >= 20


@pytest.mark.parametrize("twist", [np.array([1.0, -0.0, 0, 0, 0, 2.5]), np.array([np.nan, 0, 0, 0, 0, 0]),
                                   np.array([np.inf, 0, 0, 0, 0, 0]), np.array([2e12, 0, 0, 0, 0, 0]),
                                   np.arange(6), np.zeros(5), [1, 0, 0, 0, 0, 0], np.zeros((6, 1))])
def test_twist_check_is_check_vector(twist):
    from robots.contacts import check_twist
    from stability.validation import check_vector

    try:
        want = check_vector(twist, "twist", 6)
    except GrasplessError as exc:
        with pytest.raises(GrasplessError) as info:
            check_twist(twist)
        assert (info.value.field, info.value.message) == (exc.field, exc.message)
        return
    got = check_twist(twist)
    assert _same_bits(got, want) and got.dtype == want.dtype
    assert got is not twist


def test_scene_cache_follows_the_scene():
    """Replacing a tolerance or copying / pickling a scene rebuilds its cached coal objects."""
    import copy
    import pickle

    scene, samples = push_samples(2)
    pose, fingers, twist = samples[0]
    first = summary(scene.contacts(pose, fingers, twist))
    assert summary(pickle.loads(pickle.dumps(scene)).contacts(pose, fingers, twist)) == first
    assert summary(copy.deepcopy(scene).contacts(pose, fingers, twist)) == first
    assert summary(scene.contacts(pose, pickle.loads(pickle.dumps(fingers)), twist)) == first  # memos included
    looser = dataclasses.replace(scene, contact_tolerance=1e-3)
    scene.contact_tolerance = 1e-3  # a mutable dataclass: changed in place
    assert scene._live().contact_tolerance == 1e-3
    assert summary(scene.contacts(pose, fingers, twist)) == summary(looser.contacts(pose, fingers, twist))
