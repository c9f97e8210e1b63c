"""Pictures of sweeps (z over a parameter grid) and of benchmarks (min z versus time per planner)."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from robots.sweep import SweepTable  # noqa: E402
from stability.errors import GrasplessError  # noqa: E402

#: Most facets (values of the first axis) of a three-axis sweep picture.
MAX_FACETS = 6
#: Rows and columns up to which a heatmap prints its z values.
ANNOTATE_ROWS, ANNOTATE_COLS = 12, 24
INFEASIBLE = "#d9d9d9"
UNBOUNDED = "#f4a3c0"  # z = inf: every disturbance resisted


def check_sweep_plot(shape: tuple[int, ...]) -> None:
    """Refuse, before any work, a sweep of grid ``shape`` (values per axis) that no picture can
    show: more than 3 axes, or 3 with more than :data:`MAX_FACETS` values on the first."""
    if len(shape) > 3 or (len(shape) == 3 and shape[0] > MAX_FACETS):
        raise GrasplessError(f"Expected at most 3 axes, the first with at most {MAX_FACETS} values, for a picture; "
                             f"got a grid of {' x '.join(map(str, shape))}", "axes")


def plot_sweep(table: SweepTable, path: str | Path, format: str = "png") -> None:
    """A heatmap of z of the sweep ``table`` over the last two axes (one per value of a third), or
    a curve for one axis, written to the file ``path`` in ``format`` (``"png"``, ``"pdf"``,
    ``"svg"``).

    Grey cells are infeasible (no quasi-static motion of the object: no z), crosses mark points
    that failed (their error is in the table).
    """
    sweep = table.sweep
    check_sweep_plot(sweep.shape)
    axes = sweep.axes
    finite = table.z[np.isfinite(table.z) & table.feasible]
    vmax = max(float(finite.max()) if finite.size else 1.0, 1e-9)
    title = sweep.description or (Path(sweep.source).name if sweep.source else "sweep")
    if len(axes) == 1:
        fig, ax = plt.subplots(figsize=(7.5, 4.5), layout="constrained")
        _curve(ax, table)
    else:
        facets = sweep.shape[0] if len(axes) == 3 else 1
        fig, grid = plt.subplots(1, facets, figsize=(min(6.5 * facets, 20), 5.2), squeeze=False, layout="constrained")
        norm = matplotlib.colors.Normalize(vmin=0.0, vmax=vmax)
        for k, ax in enumerate(grid[0]):
            z = table.z[k] if len(axes) == 3 else table.z
            feasible = table.feasible[k] if len(axes) == 3 else table.feasible
            prefix = (k,) if len(axes) == 3 else ()
            failed = np.zeros(z.shape, dtype=bool)
            for point in table.errors:
                if point[:len(prefix)] == prefix:
                    failed[point[len(prefix):]] = True
            image = _heatmap(ax, z, feasible, failed, axes[-2], axes[-1], norm)
            if len(axes) == 3:
                ax.set_title(f"{axes[0].name} = {_tick(axes[0].labels[k])}")
        fig.colorbar(image, ax=grid[0].tolist(), label="z (stability measure)", shrink=0.9)
    fig.suptitle(title, fontsize=11)
    fig.supxlabel("grey: infeasible (the motion is not quasi-statically possible); pink: z = inf (every "
                  "disturbance resisted); x: failed point",
                  fontsize=8, color="0.35")
    fig.savefig(path, format=format, dpi=110)
    plt.close(fig)


def _tick(v) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)


def _heatmap(ax, z, feasible, failed, row_axis, col_axis, norm):
    cmap = plt.get_cmap("viridis").with_extremes(bad=INFEASIBLE)
    shown = np.where(feasible & np.isfinite(z), z, np.nan)  # nan: grey (infeasible or failed)
    image = ax.imshow(np.ma.masked_invalid(shown), cmap=cmap, norm=norm, aspect="auto", origin="lower",
                      interpolation="nearest")
    rows, cols = z.shape
    unbounded = feasible & np.isposinf(z)
    if unbounded.any():
        ax.imshow(np.ma.masked_where(~unbounded, np.ones(z.shape)), cmap=matplotlib.colors.ListedColormap([UNBOUNDED]),
                  aspect="auto", origin="lower", interpolation="nearest")
    ax.set_yticks(range(rows), [_tick(v) for v in row_axis.labels])
    step = max(1, math.ceil(cols / 11))
    ax.set_xticks(range(0, cols, step), [_tick(v) for v in col_axis.labels[::step]])
    ax.set_ylabel(row_axis.name)
    ax.set_xlabel(col_axis.name)
    for r, c in zip(*np.nonzero(failed)):
        ax.plot(c, r, "x", color="crimson", markersize=9, markeredgewidth=2)
    if rows <= ANNOTATE_ROWS and cols <= ANNOTATE_COLS:
        for r in range(rows):
            for c in range(cols):
                if np.isfinite(shown[r, c]) or unbounded[r, c]:
                    light = np.isfinite(shown[r, c]) and norm(shown[r, c]) < 0.55
                    ax.text(c, r, f"{shown[r, c]:.2f}" if np.isfinite(shown[r, c]) else "inf", ha="center",
                            va="center", fontsize=6 if cols > 12 else 7, color="white" if light else "black")
    return image


def _curve(ax, table: SweepTable) -> None:
    """z along one axis: a curve (numbers) or bars (cases); z = 0 drawn as a point on the axis, z = inf
    as a triangle at the top, infeasible points as grey squares and failed ones as crosses."""
    axis = table.sweep.axes[0]
    labels = axis.labels
    z = np.where(table.feasible, table.z, np.nan)
    finite = np.isfinite(z)
    top = max(float(z[finite].max()) if finite.any() else 1.0, 1e-9) * 1.1
    x = np.arange(len(labels)) if axis.kind == "cases" else np.asarray(labels, dtype=float)
    if axis.kind == "cases":
        ax.bar(x[finite], z[finite], color="tab:blue")
        ax.set_xticks(x, labels)
    else:
        ax.plot(x, np.where(finite, z, np.nan), "-", color="tab:blue")
    if finite.any():
        ax.plot(x[finite], z[finite], "o", color="tab:blue", markersize=4, label="z")
    unbounded = np.isposinf(z)
    failed = np.zeros(len(labels), dtype=bool)
    failed[[p[0] for p in table.errors]] = True
    infeasible = ~table.feasible & ~failed
    for mask, style, name in ((unbounded, dict(marker="^", color="tab:pink"), "z = inf"),
                              (infeasible, dict(marker="s", color="0.6"), "infeasible"),
                              (failed, dict(marker="x", color="crimson"), "failed")):
        if mask.any():
            y = np.full(mask.sum(), top if name == "z = inf" else 0.0)
            ax.plot(x[mask], y, linestyle="none", markersize=7, label=name, **style)
    ax.legend(loc="best", fontsize=8)
    ax.set_xlabel(axis.name)
    ax.set_ylabel("z")
    ax.set_ylim(-0.03 * top, top * 1.05)
    ax.grid(alpha=0.3)


def plot_benchmark(experiment: str, series: dict[str, list[tuple[np.ndarray, np.ndarray]]],
                   finals: dict[str, list[tuple[float, float]]], time_limit: float, path: str | Path,
                   format: str = "png") -> None:
    """Min z versus time per planner (thin: each run; thick: the median over all runs, drawn once
    more than half of them have a path), and below, the fraction of runs solved by each time.

    ``experiment`` is the experiment's name, in the title. ``series`` holds, as
    ``series[planner]``, (times [s], best min z) per run from OMPL's progress samples
    (optimizing planners); ``finals``, as ``finals[planner]``, (time to first solution [s],
    final min z) per run (nan: unsolved). ``time_limit`` [s] is the time per run, the end of the
    time axis; ``path`` the picture file to write, in ``format`` (``"png"``, the default,
    ``"pdf"``, ``"svg"``).
    """
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8.5, 7), sharex=True, gridspec_kw={"height_ratios": [2.2, 1]})
    colours = plt.get_cmap("tab10")
    grid = np.linspace(0.0, time_limit, 200)
    for k, planner in enumerate(sorted(finals)):
        _plot_planner(top, bottom, grid, planner, series.get(planner, []), finals[planner], colours(k % 10))
    _label_benchmark(top, bottom, experiment, time_limit)
    fig.tight_layout()
    fig.savefig(path, format=format, dpi=110)
    plt.close(fig)


def _plot_planner(top, bottom, grid: np.ndarray, planner: str, runs: list[tuple[np.ndarray, np.ndarray]],
                  finals: list[tuple[float, float]], colour) -> None:
    """One planner's curves of :func:`plot_benchmark`: min z on ``top``, the fraction solved on ``bottom``."""
    if runs:
        stacked = np.full((len(runs), grid.size), -np.inf)  # -inf: no path yet
        for i, (t, z) in enumerate(runs):
            top.step(t, np.where(np.isfinite(z), z, np.nan), where="post", color=colour, alpha=0.3, lw=0.8)
            idx = np.searchsorted(t, grid, side="right") - 1
            ok = idx >= 0
            stacked[i, ok] = np.where(np.isfinite(z[idx[ok]]), z[idx[ok]], -np.inf)
        with np.errstate(invalid="ignore"):
            median = np.median(stacked, axis=0)  # finite once more than half the runs have a path
        median[~np.isfinite(median)] = np.nan
        top.plot(grid, median, color=colour, lw=2.2, label=f"{planner} (median)")
    else:  # a feasibility planner: one path per run, at its time
        pts = np.array([p for p in finals if math.isfinite(p[1])]).reshape(-1, 2)
        top.plot(pts[:, 0], pts[:, 1], "D", color=colour, label=f"{planner} (each run's path)")
    first = np.array([t for t, z in finals if not math.isnan(z)])  # solved: z is a number or inf
    solved = (first[None, :] <= grid[:, None]).sum(axis=1) / max(len(finals), 1)
    bottom.step(grid, solved, where="post", color=colour, lw=2, label=planner)


def _label_benchmark(top, bottom, experiment: str, time_limit: float) -> None:
    """The limits, labels, title, grids and legend of :func:`plot_benchmark`'s two axes."""
    top.ticklabel_format(axis="y", useOffset=False)
    low, high = top.get_ylim()
    if high - low < 0.02 * max(abs(high), 1e-9):  # every path as stable as the others: say so, not 1e-7 noise
        middle = 0.5 * (low + high)
        top.set_ylim(middle - 0.05 * max(abs(middle), 1e-3), middle + 0.05 * max(abs(middle), 1e-3))
    top.set_ylabel("min z along the best path")
    top.set_title(f"{experiment}: min z versus time", fontsize=11)
    top.grid(alpha=0.3)
    top.legend(fontsize=8, loc="lower right")
    bottom.set_ylabel("fraction solved")
    bottom.set_xlabel("time [s]")
    bottom.set_ylim(-0.03, 1.03)
    bottom.set_xlim(0, time_limit)
    bottom.grid(alpha=0.3)
