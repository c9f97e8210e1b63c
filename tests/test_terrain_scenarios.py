"""Push scenarios that start, end or cross terrain (issue 30): a goal on a platform, a band of ice
at 45°, a ridge across the table; starts and goals wherever the object rests; tips over creases.

Plans are searched on a ``budget`` (work units), not on time: ``time_limit`` is only a generous
cap. Measured on this project's 2-core machine (budget 200, seed 1): goal_on_platform 1.30 m
straight at z 0.8130 (86 motion checks, 1.0 s), ice_band 1.60 m straight at 0.1653 (80, 4.8 s),
ridge 1.40 m straight at 0.7475 (74, 0.7 s).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from conftest import ROOT
from planner import load_scenario, plan
from planner.models.live import MAX_TIP_ANGLE, LiveStabilityModel
from planner.models.push import PushModel
from planner.plugin.model import RunContext
from planner.plugin.problem import problem
from stability.errors import GrasplessError

SCENARIOS = ROOT / "examples" / "scenarios"
BUDGET, SEED, TIME_CAP = 200, 1, 60.0  # work units; the cap [s] only guards a hung search
PLATFORM_TOP = 0.105796  # [m] the platform's height (goal_on_platform.toml)
Z_CREST = 0.8129987867  # z pushed straight 0.4 mm before the ramp's top, the pusher 2 cm above the bottom
Z_ICE = 0.1652708698  # a straight push with the box's whole face on the ice (as icy_patch_wall_to_wall)
Z_RIDGE_DOWN = 0.7475030087  # a straight push down the ridge's 5.7° far face
ICE_BAND = (0.55, 1.05)  # [m] the band lies where x - y is between these (ice_band.toml)


@pytest.fixture(scope="module")
def platform():
    sc = load_scenario(SCENARIOS / "goal_on_platform.toml")
    return sc, LiveStabilityModel(sc)


def _poses(result) -> np.ndarray:
    """The written (x, y, yaw) poses of a push plan, in order."""
    return np.vstack([s.poses for s in result.segments])


def _heights(model: LiveStabilityModel, poses: np.ndarray) -> np.ndarray:
    """The COM's height [m] at each of ``poses`` where the object settles."""
    return np.array([float(model.pose3(float(x), float(y), float(yaw)).translation[2]) for x, y, yaw in poses])


# --- starts and goals on terrain ------------------------------------------------------------------

def test_a_goal_on_the_platform_and_a_start_on_the_ramp_are_endpoints(platform):
    """The live model accepts a goal on the platform (the object rests on its top, the pusher
    clear) and a start on the ramp; the z table, for which every obstacle is a collision, still
    refuses the goal on the platform with its message."""
    sc, model = platform
    found = problem(model, RunContext())
    assert found.goals == [(1.5, 0.0, 0.0, 0)]
    assert float(model.pose3(1.5, 0.0, 0.0).translation[2]) == pytest.approx(PLATFORM_TOP + 0.1, abs=1e-9)
    assert not model.terrain  # no z-table warm start: the table model has no plan to this goal
    on_ramp = dataclasses.replace(sc, start=np.array([0.9, 0.0, 0.0]))
    ramp_model = LiveStabilityModel(on_ramp)
    assert problem(ramp_model, RunContext()).starts == [(0.9, 0.0, 0.0, 0)]
    assert ramp_model.rest(0.9, 0.0, 0.0).bodies == ("ramp up",)
    with pytest.raises(GrasplessError, match=r"^goal: Expected a goal pose where the object is collision-free"):
        problem(PushModel(dataclasses.replace(sc, stability="table")), RunContext())


def test_a_goal_inside_the_platforms_side_is_still_refused(platform):
    """A goal whose box would overlap the platform's side by 5 cm: on the floor it collides, and
    the only rest there is on the platform's top with the COM off it (no equilibrium): refused,
    naming the goal, by the live model and by the z table."""
    sc, _ = platform
    inside = dataclasses.replace(sc, goal=np.array([1.5, -0.4, 0.0]))
    model = LiveStabilityModel(inside)
    assert model.rest_z(1.5, -0.4, 0.0) == -math.inf
    with pytest.raises(GrasplessError, match=r"^goal: Expected a goal pose where the object rests \(on the table or "
                                             r"on terrain\) stable.*inside an obstacle") as caught:
        problem(model, RunContext())
    assert caught.value.field == "goal"
    with pytest.raises(GrasplessError, match=r"^goal: Expected a goal pose where the object is collision-free"):
        problem(PushModel(dataclasses.replace(inside, stability="table")), RunContext())


# --- tips over creases, steps still refused -----------------------------------------------------

def test_the_ramps_top_is_a_tip_and_the_platforms_side_a_step(platform):
    """Over the ramp's top the rest turns by 10° with the COM at its balance point on both sides:
    a tip, the motion free (z 0.813 there); pushed into the platform's 10.6 cm side the rest jumps
    with the COM well inside its support: a step, refused."""
    sc, model = platform
    bound = RunContext(threshold=0.0).bound(model.min_margin)
    up = model.motion((0.9, 0.0, 0.0, 0), (1.5, 0.0, 0.0, 0), bound)
    assert model.motion_is_free(up) and up.margin == pytest.approx(Z_CREST, rel=1e-6)
    assert model.tips((1.1995902, 0.0, 0.0), (1.2004, 0.0, 0.0))
    side = model.motion((1.5, -0.55, math.pi / 2, 0), (1.5, -0.2, math.pi / 2, 0), bound)
    assert not model.motion_is_free(side)
    assert not model.tips((1.5, -0.5, math.pi / 2), (1.5, -0.44, math.pi / 2))
    assert math.degrees(MAX_TIP_ANGLE) == pytest.approx(20.0)


def test_a_pusher_5_cm_up_cannot_hold_the_cube_over_the_crest(platform):
    """With the pusher 5 cm above the bottom face (push_up_ramp's) the push tips the cube over the
    ramp's top: no equilibrium there, so the shipped scenario pushes 2 cm above it."""
    sc, _ = platform
    high = dataclasses.replace(sc, placements=tuple(dataclasses.replace(
        p, points_in_object=p.points_in_object + [0.0, 0.0, 0.03]) for p in sc.placements))
    model = LiveStabilityModel(high)
    bound = RunContext(threshold=0.0).bound(model.min_margin)
    assert model.motion((0.9, 0.0, 0.0, 0), (1.5, 0.0, 0.0, 0), bound).margin == -math.inf


# --- the three scenarios, planned on a budget ---------------------------------------------------

def test_goal_on_platform_is_reached_up_the_ramp(platform):
    """Solved up the ramp and onto the platform: the plan ends at the goal on the platform's top,
    its least z the crest's (measured 0.8130: every route onto the platform crosses the ramp's top),
    1.30 m straight (the shortest possible)."""
    sc, model = platform
    result = plan(sc, model=model, seed=SEED, budget=BUDGET, time_limit=TIME_CAP)
    assert result.solved
    assert result.min_z == pytest.approx(Z_CREST, abs=0.02)
    poses = _poses(result)
    assert poses[-1, :2] == pytest.approx([1.5, 0.0], abs=sc.position_tolerance)
    heights = _heights(model, poses)
    assert heights[0] == pytest.approx(0.1, abs=1e-9) and heights[-1] == pytest.approx(PLATFORM_TOP + 0.1, abs=1e-6)
    assert heights.max() < PLATFORM_TOP + 0.1 + 0.002  # tilted on the ramp's top at most 1.5 mm higher
    assert poses[(poses[:, 0] > 0.6) & (poses[:, 0] < 1.2)][:, 1] == pytest.approx(0.0, abs=0.25)  # on the ramp
    assert 1.3 - 1e-6 <= result.terms.length <= 1.6 and result.terms.turning <= 1.0
    assert result.motion_checks <= BUDGET


def test_ice_band_is_crossed():
    """The band spans the bounds: the plan crosses it, the box wholly on the ice at some pose,
    where a straight push has z 0.1653 (measured: the plan's least z, a straight 1.60 m)."""
    sc = load_scenario(SCENARIOS / "ice_band.toml")
    model = LiveStabilityModel(sc)
    result = plan(sc, model=model, seed=SEED, budget=BUDGET, time_limit=TIME_CAP)
    assert result.solved
    assert result.min_z == pytest.approx(Z_ICE, rel=1e-5)
    poses = _poses(result)
    across = poses[:, 0] - poses[:, 1]
    assert across[0] < ICE_BAND[0] and across[-1] > ICE_BAND[1]
    # wholly on the ice at yaw 0: the face spans x - y ± 0.2
    assert np.any((across > ICE_BAND[0] + 0.2) & (across < ICE_BAND[1] - 0.2) & (np.abs(poses[:, 2]) < 1e-9))
    assert poses[-1, :2] == pytest.approx([1.6, 0.0], abs=sc.position_tolerance)
    assert 1.6 - 1e-6 <= result.terms.length <= 2.0
    assert result.motion_checks <= BUDGET


def test_ridge_is_pushed_over():
    """The ridge spans the bounds: the plan pushes the cube over it (lifted by 3 cm on its top),
    its least z the push down the far face (measured 0.7475), 1.40 m straight."""
    sc = load_scenario(SCENARIOS / "ridge.toml")
    model = LiveStabilityModel(sc)
    result = plan(sc, model=model, seed=SEED, budget=BUDGET, time_limit=TIME_CAP)
    assert result.solved
    assert 0.70 <= result.min_z <= Z_RIDGE_DOWN * (1 + 1e-6)
    poses = _poses(result)
    heights = _heights(model, poses)
    top = np.argmax(heights)
    assert heights[top] == pytest.approx(0.1305, abs=0.001) and poses[top, 0] == pytest.approx(0.9, abs=0.05)
    assert heights[-1] == pytest.approx(0.1, abs=1e-9)
    assert poses[-1, :2] == pytest.approx([1.6, 0.0], abs=sc.position_tolerance)
    assert 1.4 - 1e-6 <= result.terms.length <= 1.8
    assert result.motion_checks <= BUDGET
