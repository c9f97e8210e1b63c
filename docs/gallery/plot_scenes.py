"""
Scene files: z from geometry
============================

A scene file (``examples/scenes/*.toml``) describes the object, the environment, the object's
pose and motion and the fingers; the stability problem is built from the geometry (coal's contact
patches, Pinocchio for the robots' kinematics) instead of being written out contact by contact.
This is what ``graspless z examples/scenes/FILE.toml`` evaluates.

This example loads each shipped scene with :func:`robots.load_scene`, builds its problem
(:meth:`robots.SceneSetup.problem`) and evaluates z with :func:`stability.evaluate`, then draws
the contact points the measure used, seen from above in the object frame.
"""

# %%
# Load and evaluate every scene
# -----------------------------

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
from scipy.spatial import ConvexHull

import robots
import stability

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]
SCENES = sorted((ROOT / "examples" / "scenes").glob("*.toml"))

rows = []
for path in SCENES:
    setup = robots.load_scene(path)
    problem = setup.problem()
    result = stability.evaluate(problem)
    if not result.feasible:
        raise RuntimeError(f"{path.name}: expected a feasible scene, got none of its pieces in equilibrium")
    rows.append((path.stem, setup, problem, result))

print(f"{'scene':<26} {'z':>7} {'points':>6} {'fingers':>7}  description")
for name, setup, _, result in rows:
    print(f"{name:<26} {result.z:>7.4f} {len(result.points):>6} {len(setup.fingers):>7}  {setup.description}")

# %%
# The contact points of each scene
# --------------------------------
#
# Dots are the points of the support polygons that coal's contact patches gave (one colour per
# polygon, with its friction coefficient), red triangles the fingers and pusher points; the grey
# outline is the object's footprint. The box across the icy patch has two support polygons, cut
# along the patch's edge (μ 0.05 on the ice, 0.4 off it); the cube at the ramp's foot rests on
# the floor with its back edge and on the ramp with its front one, two segments.

fig = plt.figure(figsize=(14, 7.5), layout="constrained")
grid = fig.add_gridspec(2, len(rows), height_ratios=[1.3, 1])
for k, (name, setup, problem, result) in enumerate(rows):
    ax = fig.add_subplot(grid[0, k])
    vertices = setup.scene.object.shape.vertices
    hull = vertices[ConvexHull(vertices[:, :2]).vertices, :2]
    ax.fill(*np.vstack([hull, hull[:1]]).T, color="0.92", ec="0.5", lw=1)
    for i, surface in enumerate(problem.surfaces):
        polygon = np.asarray(surface.polygon)[:, :2]
        colour = f"C{i}"
        ax.plot(*np.vstack([polygon, polygon[:1]]).T, "-", color=colour, lw=1.5, alpha=0.6)
        ax.plot(polygon[:, 0], polygon[:, 1], "o", color=colour, ms=5, label=f"support {i}, μ {surface.friction:g}")
    fingers = np.array([f.p_in_object for f in setup.fingers]).reshape(-1, 3)
    if len(fingers):
        ax.plot(fingers[:, 0], fingers[:, 1], "^", color="tab:red", ms=9, label="finger / pusher")
    span = 0.75 * np.ptp(hull, axis=0).max()
    ax.set_xlim(-span, span)
    ax.set_ylim(-span, span)
    ax.set_aspect("equal")
    ax.set_title(f"{name}\nz = {result.z:.3f}", fontsize=8)
    ax.set_xlabel("x [m] (object frame)", fontsize=8)
    if k == 0:
        ax.set_ylabel("y [m] (object frame)", fontsize=8)
    ax.legend(fontsize=7, loc="upper center", bbox_to_anchor=(0.5, -0.22), frameon=False)
    ax.tick_params(labelsize=7)

bars = fig.add_subplot(grid[1, :])
z = [result.z for *_, result in rows]
drawn = bars.barh(np.arange(len(rows)), z, color="tab:blue")
bars.bar_label(drawn, fmt="%.3f", fontsize=8, padding=3)
bars.set_yticks(np.arange(len(rows)), [name for name, *_ in rows], fontsize=8)
bars.invert_yaxis()
bars.set_xlabel("z (M⁻¹-weighted disturbance radius, SI units of each scene)")
bars.set_xlim(0, 1.15 * max(z))
bars.set_title("z of each scene file")
bars.grid(axis="x", alpha=0.3)
