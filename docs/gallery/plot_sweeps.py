"""
Sweeps: z over a grid of parameters
===================================

A sweep file (``examples/sweeps/*.toml``) names a scene file and axes: values to set in it
(``set``), a vector to rotate (``rotate``) or whole alternatives (``cases``). ``graspless sweep``
evaluates z at every grid point; here :func:`robots.sweep.load_sweep` reads the file and
:func:`robots.sweep.run_sweep` evaluates it, in this process (``workers=1``). The table's ``z`` and
``feasible`` are arrays shaped like the grid, first axis first.
"""

# %%
# One point or two, over the push direction
# -----------------------------------------
#
# Section 6's observation: the cuboid pushed by one point has z = 0 (it turns away) and is
# quasi-statically possible only straight on; pushed by two points it is stable over a range of
# directions, z largest straight on.

from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np

from robots.sweep import load_sweep, run_sweep

# sphinx-gallery runs the script in docs/gallery and defines no __file__.
HERE = Path(__file__).resolve().parent if "__file__" in globals() else Path.cwd()
ROOT = HERE.parents[1]
SWEEPS = ROOT / "examples" / "sweeps"


def run(name: str):
    """Load and run ``examples/sweeps/<name>.toml``; raise if a grid point failed."""
    sweep = load_sweep(SWEEPS / f"{name}.toml")
    table = run_sweep(sweep, workers=1)
    if table.errors:
        raise RuntimeError(f"{name}: {len(table.errors)} grid points failed, e.g. {next(iter(table.errors.values()))}")
    print(f"{name}: {sweep.description}")
    print(f"  grid {' x '.join(f'{a.name} ({len(a.values)})' for a in sweep.axes)}, "
          f"{table.feasible.sum()} of {table.z.size} points feasible, {table.seconds:.2f} s")
    return sweep, table


sweep, table = run("one_vs_two_point_push")
cases, directions = sweep.axes
angles = np.array(directions.labels, dtype=float)
for k, case in enumerate(cases.labels):
    feasible = table.feasible[k]
    span = angles[feasible]
    print(f"  {case}: feasible from {span.min():+.0f} to {span.max():+.0f} deg, max z {np.nanmax(table.z[k]):.4f}")

fig, ax = plt.subplots(figsize=(8, 4.5), layout="constrained")
for k, (case, colour) in enumerate(zip(cases.labels, ("tab:orange", "tab:blue"))):
    feasible = table.feasible[k]
    z = np.where(feasible, table.z[k], np.nan)
    ax.plot(angles, z, "o-", color=colour, ms=4, label=f"{case.replace('_', '-')} push")
    ax.plot(angles[~feasible], np.full((~feasible).sum(), -0.012 * (k + 1)), "x", color=colour, ms=6,
            label=f"{case.replace('_', '-')}: infeasible (drawn below 0)")
ax.set_xlabel("push direction from straight along -x [deg]")
ax.set_ylim(-0.035, None)
ax.set_ylabel("z (M⁻¹-weighted disturbance radius)")
ax.set_title(sweep.description, fontsize=10)
ax.legend(fontsize=8)
ax.grid(alpha=0.3)

# %%
# Table friction x pusher friction
# --------------------------------
#
# The two-point push again, over the friction coefficients of the table and of the pusher's
# points: z grows with both; a frictionless pusher gives z = 0 whatever the table.

sweep, table = run("friction")
rows, cols = sweep.axes
print(f"  z from {np.nanmin(table.z):.4f} to {np.nanmax(table.z):.4f}")

fig, ax = plt.subplots(figsize=(7.5, 5), layout="constrained")
shown = np.where(table.feasible, table.z, np.nan)
image = ax.imshow(np.ma.masked_invalid(shown), origin="lower", aspect="auto", cmap="viridis",
                  vmin=0.0, vmax=np.nanmax(shown))
for r in range(shown.shape[0]):
    for c in range(shown.shape[1]):
        value = shown[r, c]
        ax.text(c, r, "-" if np.isnan(value) else f"{value:.2f}", ha="center", va="center", fontsize=8,
                color="white" if np.isnan(value) or value < 0.55 * np.nanmax(shown) else "black")
ax.set_xticks(range(len(cols.labels)), [f"{v:g}" for v in cols.labels])
ax.set_yticks(range(len(rows.labels)), [f"{v:g}" for v in rows.labels])
ax.set_xlabel(f"{cols.name} (μ of the pusher points)")
ax.set_ylabel(f"{rows.name} (μ of the table)")
ax.set_title(sweep.description, fontsize=10)
colorbar = fig.colorbar(image, ax=ax, label="z (M⁻¹-weighted disturbance radius)")
