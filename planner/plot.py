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


def plot_mode_plan(data: dict, vertices: np.ndarray, path: str | Path, format: str = "png",
                   obstacles: list[np.ndarray] = ()) -> None:
    """Write a multi-mode plan (its plan-file dict) as a top view and a side view (x-z) of the
    object's poses coloured by the z of their segment, and z per segment.

    ``vertices``: the object's corners [m], object frame; ``obstacles``: their corners, world.
    """
    import pinocchio as pin

    fig, (top, side, curve) = plt.subplots(1, 3, figsize=(17, 5.2), gridspec_kw={"width_ratios": [1.2, 1.2, 1]})
    segs = data["segments"]
    finite = [float(s["z"]) for s in segs if isinstance(s["z"], (int, float))]
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=max(finite, default=1.0))
    cmap = plt.get_cmap("viridis")
    colours = {"push": "tab:blue", "tumble": "tab:red", "pivot": "tab:green"}
    for world in obstacles:
        top.add_patch(plt.Polygon(_footprint(world), color="0.35", alpha=0.8))
        side.add_patch(plt.Polygon(world[ConvexHull(world[:, [0, 2]]).vertices][:, [0, 2]], color="0.35", alpha=0.8))
    for seg in segs:
        z = float(seg["z"]) if isinstance(seg["z"], (int, float)) else (math.inf if seg["z"] == "inf" else 0.0)
        colour = cmap(norm(min(z, norm.vmax)))
        poses = seg["poses"]
        picks = np.unique(np.linspace(0, len(poses) - 1, min(3 * FOOTPRINTS_PER_SEGMENT, len(poses))).astype(int))
        centres = np.array([p[:3] for p in poses])
        for k in picks:
            x, y, zc, qx, qy, qz, qw = poses[k]
            world = vertices @ pin.Quaternion(qw, qx, qy, qz).toRotationMatrix().T + np.array([x, y, zc])
            top.add_patch(plt.Polygon(_footprint(world), facecolor=colour, edgecolor="k", lw=0.3, alpha=0.35))
            hull = world[:, [0, 2]]
            side.add_patch(plt.Polygon(hull[ConvexHull(hull).vertices], facecolor=colour, edgecolor="k", lw=0.3,
                                       alpha=0.35))
        top.plot(centres[:, 0], centres[:, 1], color=colours[seg["mode"]], lw=1.2)
        side.plot(centres[:, 0], centres[:, 2], color=colours[seg["mode"]], lw=1.2)
    for name, colour in colours.items():
        top.plot([], [], color=colour, label=f"COM path, {name}")
    for ax, ylabel in ((top, "y [m]"), (side, "z [m]")):
        ax.autoscale_view()
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
    side.axhline(0.0, color="0.3", lw=1)
    top.legend(loc="best", fontsize=7)
    status = "solved" if data["solved"] else "NOT solved"
    top.set_title(f"{Path(data['scenario'] or 'scenario').stem}: {data['planner']}, {status}, min z = "
                  f"{data['min_z'] if isinstance(data['min_z'], str) else round(data['min_z'] or 0, 3)}")
    side.set_title(f"side view, face {data['start_face']} -> {data['goal_face']}")
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=side, label="z of the segment")
    labels = [f"{k}:{s['mode']}" for k, s in enumerate(segs)]
    values = [min(float(s["z"]) if isinstance(s["z"], (int, float)) else (norm.vmax if s["z"] == "inf" else 0), norm.vmax)
              for s in segs]
    curve.bar(range(len(segs)), values, color=[colours[s["mode"]] for s in segs])
    curve.set_xticks(range(len(segs)), labels, rotation=70, fontsize=7)
    curve.axhline(data["min_margin"], color="tab:red", ls="--", label=f"min margin {data['min_margin']:g}")
    curve.set_ylabel("z of the segment (inf drawn at the top)")
    curve.set_title("stability per segment")
    curve.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110, format=format)
    plt.close(fig)
