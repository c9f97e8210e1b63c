"""The weave lift of push paths: straight pushes weaker than arcs replaced by weaves of arcs.

Where straight pushes are less stable than arcs (the paper's push: 0.2642 against 0.4573), the
Dubins motions at the arcs' z contain no straight segment and a planner needs many random states
to chain arcs. A straight of length d [m] from heading h is replaced by arcs of the radius ρ
through states on it: φ to one side, then n (odd) times 2φ alternating, then φ to the first
side, with 2ρ·sin φ·(n + 1) = d, so the weave ends on the straight's end at heading h. Its length
is d·φ/sin φ (n is the fewest with φ at most :data:`WEAVE_ANGLE`), its turning d·φ/(ρ·sin φ), its
lateral swing ρ(1 − cos φ). Each piece, a single arc of at most 2φ < π between two states, is
their shortest Dubins path, so the weave's states are a path of the model's own motions.
"""

from __future__ import annotations

import math

from planner.geometry import dubins
from planner.plugin.model import RunContext

#: [rad] the largest half-turn φ of a weave: φ / sin φ = 1.0201, a weave is at most 2 % longer than
#: the straight it replaces.
WEAVE_ANGLE = 0.345


def weave(length: float, radius: float, side: int) -> list[tuple[str, float]]:
    """The arcs (kind, length [m]) of a weave along a straight of ``length`` [m] with arcs of
    ``radius`` [m], first to the left (``side`` 1) or to the right (-1).

    φ to one side, an odd number of 2φ arcs alternating, φ to the first side again: the two half
    arcs' lateral swings cancel only when the heading before the last is mirrored from the first,
    so the count n + 1 of chords 2ρ·sin φ is even.
    """
    halves = max(1, math.ceil(length / (4 * radius * math.sin(WEAVE_ANGLE)))) * 2  # n + 1, even
    phi = math.asin(min(1.0, length / (2 * radius * halves)))
    first, other = ("L", "R") if side > 0 else ("R", "L")
    arcs = [(first, radius * phi)]
    arcs += [(other if k % 2 == 0 else first, 2 * radius * phi) for k in range(halves - 1)]
    arcs.append((first, radius * phi))
    return arcs


def lift(model, states: list[tuple], run: RunContext) -> list[tuple] | None:
    """``states`` ((x, y, heading, placement) tuples of the push model ``model``) with every
    straight push below ``run``'s threshold replaced by a weave (see the module).

    The side of each weave is the first (left, right) whose arcs are collision-free. None where a
    motion is below the threshold for another reason (an arc or a re-placement too weak) or no
    weave of a straight is free.
    """
    out = [states[0]]
    for a, b in zip(states, states[1:]):
        motion = model.motion(a, b, run.bound(model.min_margin))
        if model.margin_ok(motion.margin, run):
            out.append(b)
            continue
        z = model.z_by_kind[motion.placement]
        if (motion.replaced and not model.margin_ok(model.z_rest, run)) or \
                not (model.margin_ok(z["L"], run) and model.margin_ok(z["R"], run)):
            return None
        if not _weave_motion(model, motion, out, run):
            return None
        out[-1] = b  # the last segment's end, exactly
    return out


def _weave_motion(model, motion, out: list[tuple], run: RunContext) -> bool:
    """Append to ``out`` the states of ``motion``'s segments, each straight replaced by a free weave;
    False where no weave of a straight is free."""
    q, pose = motion.placement, motion.start
    bound = run.bound(model.min_margin)
    for seg in motion.segments:
        if seg.kind != "S":
            pose = dubins.advance(pose, seg.kind, seg.length, model.radius)
            out.append((float(pose[0]), float(pose[1]), float(pose[2]), q))
            continue
        for side in (1, -1):
            states, end = [], pose
            for kind, length in weave(seg.length, model.radius, side):
                end = dubins.advance(end, kind, length, model.radius)
                states.append((float(end[0]), float(end[1]), float(end[2]), q))
            if all(model.motion_is_free(model.motion(u, v, bound)) for u, v in zip([out[-1], *states], states)):
                break
        else:
            return False
        out += states
        pose = end
    return True


def lift_level(model, floor: float) -> float | None:
    """The least threshold whose paths :func:`lift` may raise to ``floor``: the straight push z of
    the push model ``model``'s placements whose arcs keep ``floor`` (None if no straight is below it)."""
    if not model.z_rest >= floor:
        return None
    straights = [float(z[0]) for z in model.z_push[model.usable] if min(z[1:]) >= floor and z[0] < floor]
    level = max(min(straights, default=math.inf), model.scenario.min_margin, 1e-12)
    return level if level < floor else None
