"""The measure against a physics simulator (MuJoCo; the cases and the protocol are in
benchmarks/physics.py, the full bisection in benchmarks/bench_physics.py).

Each case's threshold along its disturbance, predicted under ``"union"`` and ``"rigid"``, is
checked in MuJoCo on both sides: the object stays at 0.99 of it and moves at 1.01 of it. MuJoCo's
friction cones are circles, so the prediction compared is the one with 256-edge cones (their
linearization 7.5e-5); the default 12-edge cones are inscribed and predict less, by at most
1 - cos(π/12) = 3.4 % of the friction force, which is up to 6.5 % of a threshold whose friction
is nearly at its limit before the disturbance (the 10° ramp's lateral force at μ 0.2).
"""

import math
import sys

import pytest

from conftest import ROOT

pytest.importorskip("mujoco", reason="MuJoCo (pip install mujoco) is missing: make test installs it")
sys.path.insert(0, str(ROOT / "benchmarks"))
import physics  # noqa: E402

CASES = physics.cases()
FINE = 256  # edges of the cone standing in for MuJoCo's circle
MARGIN = 0.01  # the simulator's side of the agreement: its soft contacts, its detection of motion


@pytest.mark.parametrize("case", CASES, ids=[c.name for c in CASES])
def test_the_simulator_agrees_with_union_and_rigid(case):
    sim = physics.Simulation(case)
    rules = ("rigid",) if case.group == "patch" else ("union", "rigid")
    checked = set()
    for rule in rules:
        circle, polygon = case.predicted(rule, FINE), case.predicted(rule)
        assert polygon <= circle * (1 + 1e-9) and polygon >= circle * (1 - 2 * physics.LINEARIZATION), rule
        if circle in checked:
            continue
        checked.add(circle)
        if circle == 0.0:  # the one-point push: z = 0, any lateral force turns the box away
            assert not sim.moves(0.0) and sim.moves(0.01 * 0.2 * physics.MASS * physics.G)
            continue
        assert not sim.moves((1 - MARGIN) * circle), (rule, circle)
        assert sim.moves((1 + MARGIN) * circle), (rule, circle)


@pytest.mark.parametrize("case", [c for c in CASES if c.group == "patch"], ids=lambda c: c.name)
def test_the_union_stays_below_the_simulator_on_a_patch(case):
    """Known gap: with two feet on ice the union's pieces (three feet each, the load on the two
    across the COM) resist at most half of what MuJoCo's box resists, which shares its load over
    all four feet as rigid statics does (see docs/measure.md)."""
    union = case.predicted("union", FINE)
    assert math.isfinite(union) and union > 0
    assert not physics.Simulation(case).moves(1.9 * union)


def test_a_push_with_two_feet_on_ice():
    """The union finds no piece that holds the push (infeasible); rigid statics and MuJoCo push it
    (drift under 0.3 % of the ground's speed, undisturbed)."""
    case = physics.pushed_on_ice()
    import stability

    assert not stability.evaluate(case.problem()).feasible
    assert stability.evaluate(case.problem(), pieces="rigid").feasible
    assert physics.Simulation(case).drift(0.0) < 3e-3
