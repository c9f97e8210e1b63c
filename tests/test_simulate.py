"""Plans executed in MuJoCo and PyBullet (planner.simulation, ``graspless simulate``): the nominal
execution of a straight push tracks the plan, disturbances beyond what the contacts resist fail it
by kind, the statistics, the kinematic actors' velocities (a turn is not resisted by a pusher
MuJoCo sees at rest), PyBullet's quasi-static pushes (a tight arc MuJoCo fails), its object frame
and feet, the command's bad input and its page's second track in headless Chromium. The full
experiment is benchmarks/bench_execution.py."""

from __future__ import annotations

import json

import numpy as np
import pytest

from conftest import ROOT, offline_page
from planner.cli import main
from planner.scenarios.modes import load_any_scenario

pytest.importorskip("mujoco", reason="MuJoCo (pip install mujoco) is missing: make test installs it")

from planner.cli.simulate import settings_for  # noqa: E402
from planner.simulation import mjcf  # noqa: E402
from planner.simulation.experiment import simulate, wilson  # noqa: E402
from planner.simulation.trial import Disturbances, Execution  # noqa: E402

SCENARIOS = ROOT / "examples" / "scenarios"


def _planned(tmp_path_factory, name: str, budget: int) -> tuple:
    """The shipped scenario ``name`` planned by the CLI on ``budget``: (plan file, its dict, the scenario)."""
    path = tmp_path_factory.mktemp(f"simulate_{name}") / f"{name}.json"
    assert main(["plan", str(SCENARIOS / f"{name}.toml"), "--budget", str(budget), "-o", str(path)]) == 0
    return path, json.loads(path.read_text()), load_any_scenario(str(SCENARIOS / f"{name}.toml"))


@pytest.fixture(scope="module")
def straight(tmp_path_factory):
    """push_along_wall planned on a budget (one straight segment, 1 m along the wall), its file."""
    path, plan, scenario = _planned(tmp_path_factory, "push_along_wall", 300)
    assert len(plan["segments"]) == 1 and plan["cost"]["turning_rad"] == 0.0
    return path, plan, scenario


def test_nominal_execution_of_a_straight_push_tracks_the_plan(straight):
    """D = 0: the object follows the pusher along 1 m within the 2 cm tolerance (measured 1.4 cm at
    most: MuJoCo's soft contact leaves it about 5 mm behind, and it drifts up to 1 cm towards the
    wall and back), its yaw within 0.01 rad, flat, touching both pusher points, and it ends at the
    goal."""
    _, plan, scenario = straight
    execution = Execution(plan, scenario, pace=settings_for(scenario).pace)
    r = execution.run(keep_going=True)
    assert r.success and r.failure is None
    assert np.all(np.isfinite(r.errors))
    position, yaw, tilt, gap = r.errors.max(axis=0)
    assert position < 0.02 and yaw < 0.01 and tilt < 0.01 and gap <= 0.002
    assert r.final_position_error_m < 0.015
    assert 0.002 < np.median(r.errors[:, 0]) < 0.012  # the lag behind a soft contact and the drift, not zero
    # one trial of a 1 m push: 20 s simulated at 5 cm/s, 1 ms steps
    assert execution.steps == pytest.approx(21_000, abs=10)


def test_an_observer_sees_every_step_without_changing_the_trial(straight):
    """``run(observer=...)`` is called after each step, in order, and the trial it watches is the
    one run without it (the same poses, bit for bit)."""
    _, plan, scenario = straight
    execution = Execution(plan, scenario, pace=settings_for(scenario).pace)
    seen = []
    watched = execution.run(keep_going=True, observer=lambda k, world: seen.append((k, world.data.time)))
    plain = execution.run(keep_going=True)
    assert [k for k, _ in seen] == list(range(execution.steps))
    assert seen[-1][1] == pytest.approx(execution.steps * execution.dt)
    assert np.array_equal(watched.poses, plain.poses)


def test_large_disturbances_fail_by_kind_and_the_seed_repeats_them(straight):
    """At 6 times the plan's min z most trials fail, each with a kind; the same seed gives the same
    trials in one process or two."""
    _, plan, scenario = straight
    d = 6.0 * plan["min_z"]
    settings = settings_for(scenario, d, pulses=3)
    one = simulate(plan, scenario, settings, trials=6, seed=3, workers=1)
    two = simulate(plan, scenario, settings, trials=6, seed=3, workers=2)
    assert one.successes == two.successes and one.failures == two.failures and one.failed_at == two.failed_at
    assert one.successes <= 3
    assert sum(one.failures.values()) == 6 - one.successes
    assert set(k for k, v in one.failures.items() if v) <= {"lost_contact", "slipped_off_pusher", "tipped"}
    small = simulate(plan, scenario, settings_for(scenario, 0.5 * plan["min_z"]), trials=4, seed=3)
    assert small.successes == 4


def test_disturbances_have_the_size_asked_in_z_norm(straight):
    """Each pulse's wrench Q has sqrt(Qᵀ M⁻¹ Q) = D, and its directions spread over the sphere."""
    _, plan, scenario = straight
    execution = Execution(plan, scenario)
    obj = scenario.scene.object
    from stability import mass_matrix

    m_inv = np.linalg.inv(mass_matrix(obj.mass, obj.inertia))
    pulses = execution.pulses(Disturbances(2.5, pulses=200), np.random.default_rng(0))
    sizes = [float(np.sqrt(q @ m_inv @ q)) for _, _, q in pulses]
    assert np.allclose(sizes, 2.5, rtol=1e-12)
    units = np.array([np.linalg.cholesky(m_inv).T @ q / 2.5 for _, _, q in pulses])
    assert np.abs(units.mean(axis=0)).max() < 0.15  # uniform directions: mean near 0
    starts = [k0 for k0, _, _ in pulses]
    assert min(starts) * execution.dt >= execution.pace.settle_s
    assert max(starts) * execution.dt <= execution.end_s


def test_wilson_interval():
    """The Wilson score interval at 95 %: hand values."""
    assert wilson(0, 10) == pytest.approx((0.0, 0.27753), abs=1e-5)
    assert wilson(10, 10) == pytest.approx((0.72247, 1.0), abs=1e-5)
    assert wilson(50, 100) == pytest.approx((0.40383, 0.59617), abs=1e-5)
    assert wilson(180, 200) == pytest.approx((0.85059, 0.93433), abs=1e-5)


def test_kinematic_actors_carry_their_velocity(straight):
    """The actors are slide-jointed bodies whose velocity is set with their position: a pusher point
    moving along x at 5 cm/s has that joint velocity during the push (a mocap body would be seen at
    rest by MuJoCo's friction, which then resists every turn)."""
    _, plan, scenario = straight
    execution = Execution(plan, scenario)
    k = len(execution.times) // 2
    v = execution.velocity[k, 0]
    assert np.linalg.norm(v) == pytest.approx(0.05, rel=1e-6)
    assert "mocap" not in execution.xml


def test_the_object_touches_the_table_through_a_grid_of_spheres():
    """A box: 8 corner spheres shared with the face grids, 5 x 5 per face, each tangent to its face
    plane from inside."""
    from robots.shapes import box

    shape = box([0.2, 0.2, 0.1])
    centres = mjcf.foot_centres(shape)
    assert len(centres) == 6 * 25 - 12 * 5 + 8  # the edges of the face grids are shared, the corners by three
    signed = shape.facet_normals @ centres.T + shape.facet_offsets[:, None]
    assert np.all(signed <= -mjcf.FOOT_RADIUS + 1e-12)  # inside every face by at least the radius
    bottom = centres[np.isclose(centres[:, 2], -0.05 + mjcf.FOOT_RADIUS)]
    assert len(bottom) == 25
    assert np.allclose(np.sort(np.unique(bottom[:, 0].round(9))), np.linspace(-0.098, 0.098, 5))


def test_simulate_writes_the_result_and_a_page_with_a_second_track(straight, tmp_path, chromium):
    """``graspless simulate``: RESULT.json with the rate, its interval, failures and tracking; the
    page shows the simulated object beside the planned one (headless Chromium, offline)."""
    path, plan, _ = straight
    result, page_path = tmp_path / "result.json", tmp_path / "page.html"
    assert main(["simulate", str(path), "--trials", "2", "--workers", "1", "-o", str(result),
                 "--html", str(page_path)]) == 0
    data = json.loads(result.read_text())
    assert data["trials"] == 2 and data["successes"] == 2 and data["success_rate"] == 1.0
    assert data["interval_95"] == pytest.approx([0.34238, 1.0], abs=1e-6)
    assert data["failures"] == {}
    n = len(plan["segments"][0]["poses"])
    assert len(data["tracking"]["position_m"]["max"]) == n == len(data["first_trial_poses"])
    assert max(data["tracking"]["position_m"]["max"]) < 0.02
    with offline_page(chromium, 800, 600, "--use-angle=swiftshader", "--enable-unsafe-swiftshader") as (
            page, errors, requests):
        page.goto(page_path.as_uri() + "#frame=100")
        page.wait_for_function("window.graspless && window.graspless.ready", timeout=20_000)
        shown = page.evaluate("window.graspless.visible()")
    assert not errors and not requests, (errors, requests)
    assert shown["simulated"] is True


@pytest.mark.parametrize("args, field", [
    (["--trials", "0"], "--trials"),
    (["--disturbance", "-1"], "--disturbance"),
    (["--disturbance", "nan"], "--disturbance"),
    (["--duration", "0"], "--duration"),
    (["--speed", "inf"], "--speed"),
    (["--workers", "-1"], "--workers"),
    (["--seed", "-2"], "--seed"),
    (["--engine", "ode"], "--engine"),
])
def test_simulate_refuses_bad_options_in_one_line(straight, tmp_path, capsys, args, field):
    path, _, _ = straight
    out = tmp_path / "r.json"
    assert main(["simulate", str(path), "-o", str(out), *args]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and field in err and "Traceback" not in err
    assert not out.exists()


def test_simulate_refuses_bad_plan_files(tmp_path, capsys):
    bad = tmp_path / "bad.json"
    bad.write_text('{"segments": [')
    assert main(["simulate", str(bad), "-o", str(tmp_path / "r.json")]) == 2
    assert "bad.json" in capsys.readouterr().err
    empty = tmp_path / "empty.json"
    empty.write_text(json.dumps({"segments": [], "scenario": str(SCENARIOS / "push_along_wall.toml")}))
    assert main(["simulate", str(empty), "-o", str(tmp_path / "r.json")]) == 2
    assert "segments" in capsys.readouterr().err
    assert not (tmp_path / "r.json").exists()


# --- PyBullet -------------------------------------------------------------------------------------------

def _bullet():
    """BulletPhysics, or a skip without PyBullet (imported silently, as the package does)."""
    from planner.simulation.bullet import BulletPhysics, bullet_module
    from stability import GrasplessError

    try:
        bullet_module()
    except GrasplessError:
        pytest.skip("PyBullet (pip install pybullet) is missing: make test installs it")
    return BulletPhysics


def _arc_plan(scenario, placement, radius: float, turn: int, angle: float = np.pi / 2) -> dict:
    """A plan of one push along an arc of ``radius`` [m] turning ``turn`` (+1 left, -1 right) by
    ``angle`` [rad] with ``placement``, from the origin at yaw 0."""
    v = np.asarray(placement.normal_in_object, dtype=float)[:2]
    w = turn / radius
    yaw = np.linspace(0.0, angle, 60) * turn
    xy = np.column_stack([np.sin(yaw) * v[0] - (1 - np.cos(yaw)) * v[1],
                          (1 - np.cos(yaw)) * v[0] + np.sin(yaw) * v[1]]) / w
    poses = np.column_stack([xy, np.full(60, scenario.rest_height), np.zeros((60, 2)), np.sin(yaw / 2),
                             np.cos(yaw / 2)])
    return {"segments": [{"mode": "push", "poses": poses.tolist(),
                          "pusher": {"placement": placement.name,
                                     "points_in_object": placement.points_in_object.tolist(),
                                     "normal_in_object": list(placement.normal_in_object)}}]}


def test_bullet_pushes_straight_quasi_statically(straight):
    """PyBullet, D = 0: the box follows the pusher along 1 m of wall within 2 mm and 0.002 rad, flat,
    touching both pusher points (measured 0.4 mm: its rigid contacts leave no lag, and the feet's
    compliance sinks it 0.05 mm)."""
    _, plan, scenario = straight
    settings = settings_for(scenario, engine="bullet")
    assert isinstance(settings.physics, _bullet())
    execution = Execution(plan, scenario, settings.physics, settings.pace, settings.tolerances)
    r = execution.run(keep_going=True)
    assert r.success and np.all(np.isfinite(r.errors))
    position, yaw, tilt, gap = r.errors.max(axis=0)
    assert position < 0.002 and yaw < 0.002 and tilt < 0.002 and gap <= 0.0005
    assert r.final_position_error_m < 0.002


def test_bullet_turns_the_tightest_arc_that_mujoco_does_not():
    """push_around_wall's box, its narrower pusher (points 0.1 m apart), a quarter turn left of
    0.15 m radius (the planner's "auto" radius): the measure accepts it (z > 0) and a pressure linear
    over the bottom face needs 0.145 of the pusher's 0.5 friction (bench_push_arcs.py). PyBullet
    tracks it within 0.005 rad; MuJoCo's pushed box rattles and loses the pusher (docs/benchmarks.md:
    if this starts to succeed, the docs' account of MuJoCo is out of date)."""
    BulletPhysics = _bullet()
    scenario = load_any_scenario(str(SCENARIOS / "push_around_wall.toml"))
    placement = next(p for p in scenario.placements if p.name == "+x+0.000/0.100")
    plan = _arc_plan(scenario, placement, 0.15, +1)
    settings = settings_for(scenario)
    bullet = Execution(plan, scenario, BulletPhysics(), settings.pace, settings.tolerances).run(keep_going=True)
    assert bullet.success, bullet.failure
    assert bullet.errors[:, 1].max() < 0.005 and bullet.errors[:, 0].max() < 0.002
    mujoco = Execution(plan, scenario, settings.physics, settings.pace, settings.tolerances).run()
    assert mujoco.failure in ("lost_contact", "slipped_off_pusher")


def test_bullet_reads_the_object_frame_not_its_principal_axes():
    """PyBullet reports a body's principal (inertial) frame: with a full inertia turned off the
    object's axes, the world still reads back the object frame's pose it was made at, and every foot
    sphere exists (PyBullet keeps at most 16 shapes per compound: they are split into links)."""
    import dataclasses
    import types

    from planner.simulation.bullet import BulletWorld
    from planner.simulation.mjcf import foot_centres

    BulletPhysics = _bullet()
    scenario = load_any_scenario(str(SCENARIOS / "push_around_wall.toml"))
    obj = scenario.scene.object
    c, s_ = np.cos(0.4), np.sin(0.4)
    turn = np.array([[c, -s_, 0.0], [s_, c, 0.0], [0.0, 0.0, 1.0]]) @ np.array([[1.0, 0, 0], [0, c, -s_], [0, s_, c]])
    inertia = turn @ np.diag([0.002, 0.004, 0.005]) @ turn.T
    scene = dataclasses.replace(scenario.scene, object=dataclasses.replace(obj, inertia=inertia))
    pose = np.array([0.1, -0.2, scenario.rest_height, 0.0, 0.0, np.sin(0.3), np.cos(0.3)])
    ex = types.SimpleNamespace(physics=BulletPhysics(), scenario=types.SimpleNamespace(scene=scene,
                               bounds=scenario.bounds), pose=pose[None, :])
    world = BulletWorld(ex)
    try:
        assert np.allclose(world.object_pose()[:3], pose[:3], atol=1e-9)
        q = world.object_pose()[3:]
        assert min(np.abs(q - pose[3:]).max(), np.abs(q + pose[3:]).max()) < 1e-9
        shapes = sum(len(world.client.getCollisionShapeData(world.body, link)) for link in world.feet_links)
        assert shapes == len(foot_centres(obj.shape, BulletPhysics().feet_per_edge)) > 16
    finally:
        world.close()


def test_simulate_in_bullet_prints_one_line_and_says_which_simulator(straight, tmp_path, capfd):
    """``--engine bullet``: RESULT.json names PyBullet and its settings; PyBullet's banner at each
    connection (argv[0], written by C; its build time at import is silenced the same way) reaches
    neither stdout nor stderr."""
    _bullet()
    path, _, _ = straight
    result = tmp_path / "result.json"
    assert main(["simulate", str(path), "--engine", "bullet", "--trials", "1", "--workers", "1",
                 "-o", str(result)]) == 0
    out, err = capfd.readouterr()
    assert out.count("\n") == 1 and "1/1 trials succeeded" in out and err == ""
    physics = json.loads(result.read_text())["physics"]
    assert physics["simulator"] == "PyBullet" and physics["feet_per_edge"] == 5


@pytest.fixture(scope="module")
def turning(tmp_path_factory):
    """corridor_turn planned on a budget: a plan of arcs, its file."""
    path, plan, scenario = _planned(tmp_path_factory, "corridor_turn", 5000)
    assert plan["solved"] and plan["cost"]["turning_rad"] > 1.0
    return path, plan, scenario


def test_bullet_executes_a_planned_turning_push(turning):
    """A turning push plan as the planner makes it (corridor_turn on a budget: arcs of the "auto"
    radius one after the other) executes undisturbed in PyBullet within 2 mm and 0.005 rad and ends
    at the goal. Every written pose is judged, those that share a step too (the last of a segment
    and the first of the next: PyBullet's 2 ms steps hold several)."""
    BulletPhysics = _bullet()
    _, plan, scenario = turning
    settings = settings_for(scenario, engine="bullet")
    r = Execution(plan, scenario, BulletPhysics(), settings.pace, settings.tolerances).run(keep_going=True)
    assert r.success, (r.failure, r.failed_at)
    assert np.all(np.isfinite(r.errors))
    assert r.errors[:, 0].max() < 0.002 and r.errors[:, 1].max() < 0.005
