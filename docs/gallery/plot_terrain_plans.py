"""
A push over terrain: up a ramp or around it
===========================================

``examples/scenarios/push_up_ramp.toml``: a 20 cm cube (1 kg) pushed from the floor to a goal
beyond a platform, up a 10° ramp onto it and down a 20° ramp on the far side, or around it on
the flat floor. With ``stability = "live"`` the planner evaluates z at every sampled pose on the
terrain under the object (:class:`planner.LiveStabilityModel`): on a ramp the cube is tilted
with it, across a ramp's foot it rests on both the floor and the ramp. Pushing uphill raises z
(the pusher presses harder), downhill lowers it; the planner chooses the route by its
bottleneck.

A live plan first plans on the flat table's z (a quarter of the time) as a warm start, then
checks and improves it live; its time limit here is a few seconds (wall-clock), the seed the
scenario's.
"""

# %%
# Plan it
# -------

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from planner import load_scenario, plan
from planner.plans.plot import plan_figure

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]

scenario = load_scenario(ROOT / "examples" / "scenarios" / "push_up_ramp.toml")
result = plan(scenario, time_limit=4.0, seed=scenario.seed)
if not result.solved:
    raise RuntimeError("push_up_ramp: expected a plan within 4 s, got none")
data = result.to_dict()
terms = result.terms
print(f"{scenario.description}")
print(f"solved in {result.planning_time_s:.2f} s (first path after {result.first_solution_s:.3f} s), "
      f"seed {result.seed}, stability {scenario.stability!r}")
print(f"min z = {result.min_z:.4f} (min margin {scenario.min_margin:g}), length {terms.length:.3f} m, "
      f"turning {terms.turning:.3f} rad, {len(result.segments)} segments")

# %%
# The plan
# --------
#
# The ramps and the platform are the grey obstacles of the top view (with their heights); the
# plan goes around them on the floor. On the right, z at every written pose (a live model's),
# the arcs below the straight pushes.

fig, _ = plan_figure(data, scenario)

# %%
# Why not straight over the platform?
# -----------------------------------
#
# The plan's model (``result.model``, the live model) gives z at any pose: ``pose_z`` of the
# cube settled where it stands, pushed straight by the placement, and ``pose3`` its settled
# pose. Along the direct route (y = 0) pushing up the 10° ramp raises z well above the floor's,
# but where the cube tips over the platform's edge onto the 20° ramp down, z drops to 0 (about
# 0.09 on the ramp itself): far below the plan's bottleneck, which goes around on the flat floor.

model = result.model
xs = np.linspace(scenario.start[0], scenario.goal[0], 126)
height = np.array([model.pose3(x, 0.0, 0.0).translation[2] for x in xs])
direct = np.array([model.pose_z(x, 0.0, 0.0, 0, "S") for x in xs])
weakest = int(np.argmin(direct))
print(f"direct route y = 0: z from {direct.min():.4f} (x = {xs[weakest]:.2f} m) to {direct.max():.4f}; "
      f"the plan keeps {result.min_z:.4f}")

fig, (up, stable) = plt.subplots(2, 1, figsize=(10, 5.5), sharex=True, layout="constrained")
up.plot(xs, height, color="tab:brown")
up.set_ylabel("COM height [m]")
up.set_title("push_up_ramp: the direct route over the ramps (y = 0, straight push)")
up.grid(alpha=0.3)
stable.plot(xs, direct, color="tab:blue", label="z on the direct route")
stable.axhline(result.min_z, color="k", ls=":", lw=1, label=f"the plan's min z {result.min_z:.3f} (around)")
stable.axhline(scenario.min_margin, color="tab:red", ls="--", lw=1, label=f"min margin {scenario.min_margin:g}")
stable.set_xlabel("x [m]")
stable.set_ylabel("z (stability measure)")
stable.set_ylim(0, 1.1 * direct.max())
stable.legend(fontsize=8, loc="upper right")
stable.grid(alpha=0.3)
