"""The live model's motion checks evaluate the poses of one layout in one kernel call (issue 31):
the margins must be those of evaluating every pose on its own, in turn, as before.

The reference is the same model with :meth:`LiveStabilityModel._batch_z` replaced by one
``pose_z`` per pose (the old path); both are asked the same seeded random motions on terrain
(a ramp, friction patches, a wall), under no bound and under a bound that fails some of them."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from planner import load_scenario
from planner.models.live import LiveStabilityModel

ROOT = Path(__file__).resolve().parent.parent


class OnePoseAtATime(LiveStabilityModel):
    """The reference: every unknown pose evaluated alone (stability.evaluate), in order."""

    def _batch_z(self, placement, poses):
        for x, y, yaw, kind in poses:
            yield self.pose_z(x, y, yaw, placement, kind)


def motions(scenario, seed: int, count: int) -> list[tuple]:
    rng = np.random.default_rng(seed)
    b = scenario.bounds
    out = []
    for _ in range(count):
        a = (float(rng.uniform(*b[0])), float(rng.uniform(*b[1])), float(rng.uniform(-math.pi, math.pi)), 0)
        d, turn = rng.uniform(0.02, 0.3), rng.uniform(-math.pi, math.pi)
        out.append((a, (a[0] + d * math.cos(turn), a[1] + d * math.sin(turn), float(rng.uniform(-math.pi, math.pi)),
                        0)))
    return out


@pytest.mark.parametrize("name", ["push_up_ramp", "icy_patch", "push_along_wall"])
def test_batched_margins_are_the_margins_pose_by_pose(name):
    scenario = load_scenario(ROOT / "examples" / "scenarios" / f"{name}.toml")
    batched, reference = LiveStabilityModel(scenario), OnePoseAtATime(scenario)
    cases = motions(scenario, 11, 30)
    margins = [reference.motion(a, b, -math.inf).margin for a, b in cases]
    finite = sorted(m for m in margins if math.isfinite(m) and m > 0)
    # halfway between two margins apart by more than rounding, near the median: the two paths may
    # settle a z 1e-16 apart (other warm starts), which decides nothing away from a tie
    gaps = [(abs(k - len(finite) / 2), 0.5 * (lo + hi)) for k, (lo, hi) in enumerate(zip(finite, finite[1:]))
            if hi - lo > 1e-6 * hi]
    bound = min(gaps)[1] if gaps else 0.0
    valid = invalid = 0
    for a, b in cases:
        for level in (-math.inf, bound):
            got = batched.motion(a, b, level).margin
            want = OnePoseAtATime(scenario).motion(a, b, level).margin  # fresh: no other motion's caches
            assert (got >= level) is (want >= level), (a, b, level)
            if level == -math.inf:  # every pose evaluated: the least z itself
                assert got == pytest.approx(want, rel=1e-9, abs=1e-12), (a, b)
            valid += got >= level
            invalid += got < level
    assert valid >= 10 and invalid >= 5
    # poses of one layout shared a kernel call on the terrain (a motion across the ramp's face)
    assert batched.batched_poses > 0


def test_a_turn_on_the_ramp_is_one_kernel_call_per_segment():
    """Turning on the ramp's face, every pose of an arc has the same supports in the object frame
    (the whole bottom face) and the same twist, but gravity turns in the object frame: one layout,
    several known wrenches, one kernel call."""
    scenario = load_scenario(ROOT / "examples" / "scenarios" / "push_up_ramp.toml")
    model = LiveStabilityModel(scenario)
    ramp = next(o for o in scenario.environment.obstacles if "ramp" in o.name)
    low, high = ramp.bounding_box()
    y = 0.5 * (low[1] + high[1])
    x0 = low[0] + 0.45 * (high[0] - low[0])
    for placement in range(len(scenario.placements)):
        heading = -scenario.placements[placement].heading_offset  # pushing along +x
        a, b = (x0, y, heading, placement), (x0 + 0.12, y + 0.04, heading + 0.6, placement)
        before, calls = model.live_evaluations, model.batch_calls
        motion = model.motion(a, b, -math.inf)
        if not math.isfinite(motion.margin):
            continue
        evaluated = model.live_evaluations - before
        assert evaluated >= 3  # several gravities in the object frame
        assert model.batched_poses >= evaluated
        assert model.batch_calls - calls <= 3  # one per segment (at most three), not one per pose
        reference = OnePoseAtATime(scenario).motion(a, b, -math.inf).margin
        assert motion.margin == pytest.approx(reference, rel=1e-9)
        return
    pytest.fail("no placement turns on the ramp's face")


def test_a_content_cache_emptied_mid_batch_loses_no_value():
    """The content cache empties itself when full; a batch that fills it must still answer every
    pose (review: a pose's value was looked up after the cache had dropped it, and min() met None)."""
    from stability.cache import BoundedCache

    scenario = load_scenario(ROOT / "examples" / "scenarios" / "push_up_ramp.toml")
    small, reference = LiveStabilityModel(scenario), OnePoseAtATime(scenario)
    small._by_content = BoundedCache(7)
    for a, b in motions(scenario, 11, 12):
        got, want = small.motion(a, b, -math.inf).margin, reference.motion(a, b, -math.inf).margin
        assert got == pytest.approx(want, rel=1e-9, abs=1e-12)
    assert small.batch_calls > 0
