"""The live stability model: z at every sampled pose in the whole scene, against the z table."""

from __future__ import annotations

import dataclasses
import math
import sys

import numpy as np
import pytest

import stability
from robots import ContactRequest, Leaving
from conftest import ROOT
from planner import load_scenario, plan
from planner.geometry.planar import se3
from planner.models.live import LiveStabilityModel
from planner.models.push import PushModel
from planner.plugin.model import RunContext
from stability.errors import GrasplessError

SCENARIOS = ROOT / "examples" / "scenarios"
Z_WALL, Z_OPEN = 1.3221669585, 1.1672035498  # straight push along the wall, and on the open table


@pytest.fixture(scope="module")
def paper():
    sc = load_scenario(SCENARIOS / "paper_push.toml")
    return sc, PushModel(sc), LiveStabilityModel(sc)


@pytest.fixture(scope="module")
def wall():
    sc = load_scenario(SCENARIOS / "push_along_wall.toml")
    return sc, LiveStabilityModel(sc)


def test_live_z_equals_the_table_on_a_flat_table(paper):
    """No obstacle: z does not depend on the planar pose, so every motion's live margin (the least
    z over its sampled poses) is its segments' table value, to rounding."""
    sc, table, live = paper
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(15):
        a = (*rng.uniform(sc.bounds[:, 0], sc.bounds[:, 1]), rng.uniform(-math.pi, math.pi), 0)
        b = (a[0] + rng.normal(0, 0.6), a[1] + rng.normal(0, 0.6), rng.uniform(-math.pi, math.pi), 0)
        expected = table.motion(a, b).margin
        motion = live.motion(a, b, RunContext().bound(live.min_margin))
        assert motion.margin == pytest.approx(expected, rel=1e-12)
        for segment, z in zip(motion.segments, live.pose_margins(motion, live.poses(motion))):  # at every pose
            assert z == pytest.approx(table.z_push[0, "SLR".index(segment.kind)], rel=1e-12)
        compared += 1
    assert compared == 15
    # On open flat ground every pose's problem is the same, bit for bit: one problem per kind was built
    # and measured (LiveStabilityModel.open_mask), the other poses took its z.
    assert live.live_evaluations <= 3 and live.pose_evaluations <= 3
    assert live.open_ground(np.array([[0.0, 0.0, 0.0], [5.0, -3.0, 2.0]]))
    assert live.pose_z(1.0, -2.0, 0.3, 0, None) == pytest.approx(table.z_hold[0], rel=1e-12)
    assert live.exact_levels  # no obstacle: the table's levels are every z


def test_the_wall_is_a_contact_of_the_measure(wall):
    """Pushed straight along the wall it touches, the box has z 1.3222 (the wall resists the
    disturbances towards it); 0.1 mm off the wall, the open table's 1.1672. An arc at the wall is
    refused (one end of the face would enter it); a push away from it drops the wall contact."""
    sc, model = wall
    assert model.pose_z(0.3, 0.0, 0.0, 0, "S") == pytest.approx(Z_WALL, rel=1e-9)
    assert model.pose_z(0.3, -1e-4, 0.0, 0, "S") == pytest.approx(Z_OPEN, rel=1e-9)
    assert float(model.z_push[0, 0]) == pytest.approx(Z_OPEN, rel=1e-9)  # the table ignores the wall
    assert model.pose_z(0.3, 0.0, 0.0, 0, "L") == -math.inf
    assert model.pose_z(0.3, 0.0, 0.0, 0, "R") == -math.inf
    problem = sc.scene.contacts(se3((0.3, 0.0, 0.0), sc.rest_height), twist=[0, -1, 0, 0, 0, 0],
                                request=ContactRequest(Leaving.DROP))
    assert len(problem.surfaces) == 1  # the table only: the wall's contact breaks at once
    with pytest.raises(GrasplessError, match="away from the touching body"):
        sc.scene.contacts(se3((0.3, 0.0, 0.0), sc.rest_height), twist=[0, -1, 0, 0, 0, 0])
    with pytest.raises(GrasplessError, match="leaving: Expected 'refuse' or 'drop'"):
        sc.scene.contacts(se3((0.3, 0.0, 0.0), sc.rest_height), request=ContactRequest(leaving="keep"))
    assert not model.exact_levels


def test_the_live_plan_pushes_along_the_wall_and_rechecks_from_scratch(wall):
    """The plan is the straight push along the wall at 1.3222, which the z table (1.1672) cannot
    see; every written pose evaluated again from the scene alone has at least its segment's z.
    Both on budgets (they were 2 s and 1 s): the straight push is the first path, in ~30 units."""
    sc, model = wall
    result = plan(sc, model=model, budget=300, seed=1)
    assert result.solved and [s.kind for s in result.segments] == ["S"]
    assert result.min_z == pytest.approx(Z_WALL, rel=1e-9)
    assert not result.search.certified  # a live model's z can exceed the table's levels
    table = plan(dataclasses.replace(sc, stability="table"), budget=2000, seed=1)
    assert table.min_z == pytest.approx(Z_OPEN, rel=1e-9)
    pusher = sc.placements[0]
    for seg in result.segments:
        for x, y, yaw in seg.poses[:: max(1, len(seg.poses) // 25)]:
            pushers = tuple(stability.PointContact(stability.ContactKind.POSITION_FINGER, p, pusher.normal_in_object,
                                                   sc.pusher_friction, sc.pusher_edges)
                            for p in pusher.points_in_object)
            problem = sc.scene.contacts(se3((x, y, yaw), sc.rest_height), twist=seg.twist,
                                        request=ContactRequest(Leaving.DROP, pushers))
            assert stability.evaluate(problem).z >= seg.z * (1 - 1e-9)


def test_a_hand_written_simple_setup_plans_with_the_live_model():
    sys.path.insert(0, str(ROOT / "examples"))
    try:
        from live_simple_setup import main
    finally:
        sys.path.remove(str(ROOT / "examples"))
    solved, min_z, states = main(seed=1, time_limit=20.0)
    assert solved and min_z == pytest.approx(Z_WALL, rel=1e-9)
    assert states[0][:2] == pytest.approx((0.0, 0.0)) and states[-1][0] == pytest.approx(1.0, abs=0.01)


def test_the_live_model_is_a_public_name():
    import planner

    assert planner.LiveStabilityModel is LiveStabilityModel and "LiveStabilityModel" in planner.__all__


def test_a_bad_stability_model_names_the_field():
    import tomllib

    doc = tomllib.loads((SCENARIOS / "push_along_wall.toml").read_text())
    doc["planning"]["stability"] = "tables"
    with pytest.raises(GrasplessError, match=r"planning\.stability.*'table', 'live'"):
        load_scenario(doc, name="bad.toml")
