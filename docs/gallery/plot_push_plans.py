"""
Push plans
==========

Planning a push with OMPL so that the least stability z along the path is as large as it can
be (the bottleneck), then the cheapest motion that keeps it: :func:`planner.load_scenario` reads
a scenario file of ``examples/scenarios/`` and :func:`planner.plan` plans it. The picture is the
one ``graspless plan ... --plot`` writes (:func:`planner.plans.plot.plan_figure` of the plan file
and the scenario): the top view with the object's footprints coloured by z, and z along the path.

Each plan here gets a short time limit (the scenario files ask for 5 to 10 s), enough for the
bottleneck: the motion cost of a longer run is lower. The limits are wall-clock, so the path can
differ a little from one build to the next; the seed is the scenario's.
"""

# %%
# Planning a scenario file
# ------------------------
#
# ``plan`` returns a :class:`planner.Plan`: ``solved``, ``min_z``, the segments, and ``terms``
# (length, turning, re-placements of the pusher). ``to_dict()`` is the plan file.

from pathlib import Path

from planner import load_scenario, plan
from planner.plans.plot import plan_figure

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]
SCENARIOS = ROOT / "examples" / "scenarios"


def plan_and_draw(name: str, time_limit: float):
    """Plan ``examples/scenarios/<name>.toml`` for ``time_limit`` [s] with its seed, print the
    result and draw it; raise if it is not solved."""
    scenario = load_scenario(SCENARIOS / f"{name}.toml")
    result = plan(scenario, time_limit=time_limit, seed=scenario.seed)
    if not result.solved:
        raise RuntimeError(f"{name}: expected a plan within {time_limit} s, got none")
    data = result.to_dict()
    terms = result.terms
    print(f"{name}: {scenario.description}")
    print(f"  solved in {result.planning_time_s:.2f} s (first path after {result.first_solution_s:.3f} s), "
          f"seed {result.seed}, planner {result.planner}")
    print(f"  min z = {result.min_z:.4f} (bottleneck {'certified' if data['bottleneck']['certified'] else 'best found'}"
          f", min margin {scenario.min_margin:g}), turning radius {data['turning_radius_m']:.3f} m")
    print(f"  length {terms.length:.3f} m, turning {terms.turning:.3f} rad, {terms.replacements} re-placements, "
          f"{len(result.segments)} segments")
    used = dict.fromkeys(scenario.placements[s.placement].name for s in result.segments)
    print(f"  pusher placements used: {', '.join(used)}")
    fig, _ = plan_figure(data, scenario)
    return result


# %%
# The paper's push
# ----------------
#
# Maeda & Arai's cuboid pushed 10 m along -x by two points on its +x face. The straight push has
# z = 0.264; its gentle arcs have a larger z (0.457, the certified bottleneck), so the
# max-min plan weaves.

paper_push = plan_and_draw("paper_push", time_limit=1.0)

# %%
# Around a wall
# -------------
#
# A 20 cm box pushed past a wall between start and goal: the plan must turn. The pusher may sit
# centred on any side face with its points 1/2 or 3/4 of the face apart; the wider one is the
# more stable.

push_around_wall = plan_and_draw("push_around_wall", time_limit=2.0)

# %%
# Through a slit or around the wall
# ---------------------------------
#
# A long box: pushed end-on it fits the 18 cm slit (z 0.88), pushed side-on it is more stable
# (z 1.28 on its arcs) but must go around an end of the wall. The plan keeps the best bottleneck
# its bisection finds in the time: within a couple of seconds that is usually the side-on detour
# (placements -y / +y); on a slow or busy machine the search can stop at the slit (placement -x,
# one straight push of 1.2 m). The printed placements say which.

narrow_gap = plan_and_draw("narrow_gap", time_limit=2.0)

# %%
# Along a wall it touches
# -----------------------
#
# A live-stability scenario: z is evaluated at every sampled pose, and the wall is a contact of
# the measure where the box slides along it (it resists disturbances that push the box into it).

push_along_wall = plan_and_draw("push_along_wall", time_limit=1.0)
