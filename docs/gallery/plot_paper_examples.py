"""
The six problems of Section 6
=============================

Maeda & Arai's Section 6 evaluates the stability measure z of a 2 x 2 x 1 cuboid (mass 1) on a
table (friction 0.2): at rest, pushed by one or two points, and rotated about a centre of
rotation with its bottom face as its vertices, or as the vertices and the centre of rotation.
The problem files are ``examples/paper/*.json``.

For each one this example computes z with the paper's 76 disturbance directions
(:func:`stability.evaluate`) and the stability radius r* over *every* direction
(:func:`stability.radius`, tolerance 1e-6), and sets them beside the values the paper reports.
"""

# %%
# Evaluate every problem
# ----------------------
#
# ``stability.load_problem`` reads a problem file; ``evaluate`` gives z (the smallest, over the
# directions, M⁻¹-weighted disturbance the contacts resist without a change of motion) and
# ``radius`` brackets r* between certified bounds ``lo <= r* <= hi``.

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

import stability

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]
PAPER = ROOT / "examples" / "paper"

#: The values of Section 6 (the paper prints them to one or two digits).
PAPER_Z = {
    "stationary": 1.3,
    "one_point_push": 0.0,
    "two_point_push": 0.23,
    "rotation_vertices": 0.7,
    "rotation_cor_vertices": 1.1,
    "rotation_cor_vertices_boundary": 1.2,
}

rows = []
for name, paper in PAPER_Z.items():
    problem = stability.load_problem(PAPER / f"{name}.json")
    result = stability.evaluate(problem, per_direction=True)
    r = stability.radius(problem, tol=1e-6)
    if not (result.feasible and r.certified):
        raise RuntimeError(f"{name}: expected a feasible problem and a certified r*, got {result.z}, {r}")
    rows.append((name, paper, result, r))

print(f"{'problem':<32} {'paper':>6} {'z':>8} {'r* lo':>10} {'r* hi':>10} {'pieces':>7} {'points':>7}")
for name, paper, result, r in rows:
    print(f"{name:<32} {paper:>6.2f} {result.z:>8.4f} {r.lo:>10.6f} {r.hi:>10.6f} "
          f"{len(result.pieces):>7} {len(result.points):>7}")

# %%
# z against the paper, and r*
# ---------------------------
#
# z agrees with the paper's values to their rounding, except the two-point push (0.264 against
# 0.23). r* is the measure over every direction: when the admissible pieces form one convex set,
# the 76 directions (scaled to circumscribe the unit sphere) make z a lower bound of it; in
# general z is neither bound. The rotations about the centre of rotation have r* below z: a
# direction between the paper's 76 is weaker than all of them.
#
# The right panel shows why z is a minimum: each problem's 76 per-direction values z_i, sorted;
# z is the first of them.

names = [name for name, *_ in rows]
labels = [name.replace("_", "\n") for name in names]
x = np.arange(len(rows))
width = 0.27

fig, (bars, spread) = plt.subplots(1, 2, figsize=(13, 5), gridspec_kw={"width_ratios": [1.4, 1]},
                                   layout="constrained")
series = [
    ("paper (Section 6)", [paper for _, paper, _, _ in rows], "0.6"),
    ("z, 76 directions (evaluate)", [result.z for _, _, result, _ in rows], "tab:blue"),
    ("r*, every direction (radius)", [r.lo for *_, r in rows], "tab:orange"),
]
for k, (label, values, colour) in enumerate(series):
    drawn = bars.bar(x + (k - 1) * width, values, width, label=label, color=colour)
    bars.bar_label(drawn, fmt="%.2f", fontsize=7, padding=2)
bars.set_xticks(x, labels, fontsize=8)
bars.set_ylabel("stability (M⁻¹-weighted disturbance radius)")
bars.set_title("z and r* of the Section 6 problems")
bars.legend(loc="upper center", fontsize=8)
bars.set_ylim(0, 1.15 * max(max(v) for _, v, _ in series))
bars.grid(axis="y", alpha=0.3)

for name, _, result, _ in rows:
    values = np.sort(result.direction_values)
    values = np.where(np.isfinite(values), values, np.nan)
    spread.plot(np.arange(1, len(values) + 1), values, ".-", ms=3, lw=0.8, label=f"{name} (z = {result.z:.3f})")
spread.set_xlabel("direction, sorted by z_i (unbounded ones left out)")
spread.set_ylabel("z_i (M⁻¹-weighted disturbance radius)")
spread.set_title("z_i of each of the 76 directions (z = the smallest)")
spread.legend(fontsize=7, loc="upper left")
spread.grid(alpha=0.3)
