"""
Plans with tumbles and pivots
=============================

No push changes the face the object stands on, and a tall box on a high-friction floor tips
instead of sliding: a multi-mode scenario (``modes = [...]`` in the file) lets the planner also
tumble the object onto another face, or walk it by pivoting about the ends of a bottom edge
with two robot fingers. :func:`planner.load_mode_scenario` reads it and
:func:`planner.plan` plans it, maximizing the least z over the whole plan, rests, tumbles
and pivots included. The picture is the one ``graspless plan ... --plot`` writes
(:func:`planner.plans.plot.plan_figure` of the plan file and the scenario): top view, side view
and z per segment.

The time limits are short (wall-clock) and the seed is the scenario's.
"""

# %%
# Planning a multi-mode scenario
# ------------------------------
#
# The mode model builds a z table of every mode on every face first (a second or two, outside
# the time limit); ``plan`` returns a :class:`planner.Plan` whose ``modes()`` lists the
# motions in order and whose ``to_dict()`` is the plan file.

from pathlib import Path

from planner import load_mode_scenario, plan
from planner.plans.plot import plan_figure

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]
SCENARIOS = ROOT / "examples" / "scenarios"


def plan_and_draw(name: str, time_limit: float):
    """Plan ``examples/scenarios/<name>.toml`` for ``time_limit`` [s] with its seed, print the
    result and draw it; raise if it is not solved."""
    ms = load_mode_scenario(SCENARIOS / f"{name}.toml")
    result = plan(ms, time_limit=time_limit, seed=ms.base.seed)
    if not result.solved:
        raise RuntimeError(f"{name}: expected a plan within {time_limit} s, got none")
    data = result.to_dict()
    terms = result.terms
    modes = result.modes()
    print(f"{name}: {ms.base.description}")
    print(f"  solved in {result.planning_time_s:.2f} s (first path after {result.first_solution_s:.3f} s), "
          f"seed {result.seed}, face {data['start_face']} -> {data['goal_face']}")
    print(f"  min z = {result.min_z:.4f} (min margin {ms.base.min_margin:g})")
    print(f"  motions in order: {' -> '.join(modes)}")
    print(f"  length {terms.length:.3f} m, turning {float(terms.turning):.3f} rad, {terms.tumbles} tumbles, "
          f"{terms.pivot_phases} pivot phases, {terms.replacements} re-placements")
    plan_figure(data, ms)
    return result


# %%
# Tumble, then push
# -----------------
#
# A 16 x 12 x 8 cm box must end up standing on its -x face 0.6 m away: the plan tumbles it
# (two pusher points drive the rotation about a bottom edge, z > 0 all the way over) and pushes it.

flip_then_push = plan_and_draw("flip_then_push", time_limit=1.5)

# %%
# Pivot walk
# ----------
#
# A tall 10 x 10 x 30 cm box on a floor of μ 0.9 tips under any push the pusher can reach. Two
# ``graspless_finger`` robots hold it tilted on a bottom edge, one position-controlled (the stop
# it leans on), one force-controlled (1 N), and pivot it about the edge's ends: 0.4 m forward and
# a quarter turn.

pivot_walk = plan_and_draw("pivot_walk", time_limit=1.5)
