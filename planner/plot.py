"""Pictures of push plans: a top view with the object's footprints coloured by z, and z along the path."""

from __future__ import annotations

import math
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import PolyCollection  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from .planning import Plan  # noqa: E402

#: Footprints drawn per segment, at most (the path itself is drawn in full).
FOOTPRINTS_PER_SEGMENT = 6


def _footprint(vertices: np.ndarray) -> np.ndarray:
    """The convex outline (k x 2) of 3D points seen from above."""
    xy = vertices[:, :2]
    return xy[ConvexHull(xy).vertices]


def plot_plan(plan: Plan, path: str | Path, format: str = "png") -> None:
    """Write the plan as a picture (``format``: png, pdf, svg): top view and z along the path."""
    sc = plan.scenario
    fig, (top, curve) = plt.subplots(1, 2, figsize=(13, 5.5), gridspec_kw={"width_ratios": [1.25, 1]})
    z_values = [s.z for s in plan.segments if math.isfinite(s.z)]
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=max(z_values, default=1.0))
    cmap = plt.get_cmap("viridis")
    local = _footprint(sc.object.shape.vertices)

    def placed(pose):
        c, s = math.cos(pose[2]), math.sin(pose[2])
        return local @ np.array([[c, s], [-s, c]]) + pose[:2]

    b = sc.bounds
    top.add_patch(plt.Rectangle((b[0, 0], b[1, 0]), b[0, 1] - b[0, 0], b[1, 1] - b[1, 0], fill=False, ls=":",
                                color="0.5", label="bounds"))
    for o in sc.environment.obstacles:
        world = o.shape.vertices @ np.asarray(o.pose.rotation).T + np.asarray(o.pose.translation)
        top.add_patch(plt.Polygon(_footprint(world), color="0.35", alpha=0.8))
        top.annotate(o.name, world[:, :2].mean(axis=0), color="w", ha="center", va="center", fontsize=8)
    polygons, colours = [], []
    for seg in plan.segments:
        picks = np.unique(np.linspace(0, len(seg.poses) - 1, min(FOOTPRINTS_PER_SEGMENT, len(seg.poses))).astype(int))
        for k in picks:
            polygons.append(placed(seg.poses[k]))
            colours.append(cmap(norm(seg.z)))
        top.plot(seg.poses[:, 0], seg.poses[:, 1], color=cmap(norm(seg.z)), lw=2)
        start = seg.poses[0]
        c, s = math.cos(start[2]), math.sin(start[2])
        pusher = sc.placements[seg.placement].points_in_object[:, :2] @ np.array([[c, s], [-s, c]]) + start[:2]
        top.plot(pusher[:, 0], pusher[:, 1], "o", color="tab:red", ms=3)
    top.add_collection(PolyCollection(polygons, facecolors=colours, edgecolors="k", linewidths=0.3, alpha=0.45))
    for pose, style, label in ((sc.start, "-", "start"), (sc.goal, "--", "goal")):
        outline = placed(pose)
        top.plot(*np.vstack([outline, outline[:1]]).T, style, color="k", lw=1.2, label=label)
    top.plot([], [], "o", color="tab:red", ms=3, label="pusher at segment start")
    top.set_aspect("equal")
    top.set_xlim(b[0, 0] - 0.05 * np.ptp(b[0]), b[0, 1] + 0.05 * np.ptp(b[0]))
    top.set_ylim(b[1, 0] - 0.05 * np.ptp(b[1]), b[1, 1] + 0.05 * np.ptp(b[1]))
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    status = "solved" if plan.solved else "NOT solved"
    top.set_title(f"{Path(sc.source or 'scenario').stem}: {plan.planner}, {status}, min z = {plan.min_z:.3f}")
    top.legend(loc="upper left", fontsize=7)
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=top, label="z of the segment")

    s0 = 0.0
    for seg in plan.segments:
        curve.plot([s0, s0 + seg.length], [seg.z, seg.z], color=cmap(norm(seg.z)), lw=3)
        s0 += seg.length
    for k, (_, z) in enumerate(plan.rests):
        curve.axhline(z, color="tab:orange", lw=0.8, ls="-.", label="z at rest (pusher re-placed)" if k == 0 else None)
    curve.axhline(sc.min_margin, color="tab:red", ls="--", label=f"min margin {sc.min_margin:g}")
    if plan.segments:
        curve.axhline(plan.min_z, color="k", lw=0.8, ls=":", label=f"min z {plan.min_z:.3f}")
    curve.set_xlabel("distance pushed [m]")
    curve.set_ylabel("z (M⁻¹-weighted disturbance radius)")
    curve.set_ylim(bottom=0.0)
    curve.set_title("stability along the plan")
    curve.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format=format)
    plt.close(fig)
