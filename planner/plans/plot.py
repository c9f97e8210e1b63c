"""Pictures of plan files: :func:`plot_plan` draws a plan-file dict on its scenario, a push plan
as a top view with the object's footprints coloured by z and z along the path, a multi-mode plan
as a top view, a side view and z per segment; both mark where the pusher is re-placed and where
the object tumbles.

The pictures stay readable for long plans: at most :data:`FOOTPRINT_BUDGET` footprints spread
over the path by arc length (plus one at each re-placement and tumble), thin lines, and segment
indices as ticks every few segments instead of one label per segment.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.collections import LineCollection, PolyCollection  # noqa: E402
from matplotlib.figure import Figure  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402
from scipy.spatial import ConvexHull  # noqa: E402

from stability.result import z_from_json  # noqa: E402

from planner.plugin.model import MEASURE_LABELS  # noqa: E402

#: Footprints spread over the whole path by arc length, besides those at re-placements and tumbles.
FOOTPRINT_BUDGET = 60
#: ... and at least this far apart along the path [times the width of the object's footprint].
FOOTPRINT_SPACING = 0.75
#: Up to this many segments the stability chart labels each one; beyond, index ticks every k.
TICK_LABELS_UP_TO = 20
#: Rests this close to a tumble's first or last pose [times the object's size] belong to it.
REST_TOLERANCE = 0.02
#: Marker styles (also the ``gid`` of the top view's marker and number artists, for tests).
REPLACEMENT = {"marker": "D", "color": "tab:orange", "ms": 7}
TUMBLE = {"marker": "*", "color": "red", "ms": 14}
MODE_COLOURS = {"push": "tab:blue", "tumble": "tab:red", "pivot": "tab:green"}
DPI = 110


@dataclass(frozen=True)
class PlotMarks:
    """What a picture marks: re-placements of the pusher (or hold), tumbles, footprints drawn."""

    replacements: int
    tumbles: int
    footprints: int


def _footprint(vertices: np.ndarray) -> np.ndarray:
    """The convex outline (k x 2) of 3D points seen from above."""
    xy = vertices[:, :2]
    return xy[ConvexHull(xy).vertices]


def _outline(points: np.ndarray) -> np.ndarray:
    """The convex outline of 2D points."""
    return points[ConvexHull(points).vertices]


def _spread(points: np.ndarray, budget: int, spacing: float, extra=()) -> np.ndarray:
    """Indices of ``points`` (n x d, a path) evenly spaced by arc length, at most ``budget`` and
    at least ``spacing`` apart, the first and the last, and every index of ``extra``; sorted,
    without repeats."""
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=int)
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    if arc[-1] > 0:
        count = min(budget, 1 + math.ceil(arc[-1] / spacing)) if spacing > 0 else budget
        picks = np.searchsorted(arc, np.linspace(0.0, arc[-1], max(count, 2)))
    else:
        picks = np.linspace(0, n - 1, min(max(budget, 2), n)).round()
    picks = np.concatenate([np.clip(picks, 0, n - 1), [0, n - 1], np.asarray(list(extra), dtype=float)])
    return np.unique(picks.astype(int))


def _number_text(value, digits: int = 3) -> str:
    if isinstance(value, bool):
        return str(value)
    if isinstance(value, (int, np.integer)):
        return str(int(value))
    if isinstance(value, (float, np.floating)):
        return f"{value:.{digits}g}" if math.isfinite(value) else str(value)
    return "-" if value is None else str(value)


def _summary(data: dict | None) -> str | None:
    """One line from the plan file's ``bottleneck`` and ``cost`` (None when it has neither)."""
    if not data:
        return None
    parts = []
    bottleneck = data.get("bottleneck")
    if isinstance(bottleneck, dict) and "z" in bottleneck:
        certified = bottleneck.get("certified")
        note = "" if certified is None else (" (certified)" if certified else " (not certified)")
        label = MEASURE_LABELS.get(data.get("measure"), "z")
        parts.append(f"min {label} {_number_text(bottleneck['z'])}{note}")
    cost = data.get("cost")
    if isinstance(cost, dict):
        for key, label, unit in (("length_m", "length", " m"), ("turning_rad", "turning", " rad"),
                                 ("replacements", "re-placements", ""), ("tumbles", "tumbles", ""),
                                 ("pivot_phases", "pivot phases", ""), ("total", "cost", "")):
            if key in cost and not (key == "pivot_phases" and not cost[key]):
                parts.append(f"{label} {_number_text(cost[key])}{unit}")
    return ", ".join(parts) or None


def _count(n: int, noun: str) -> str:
    return f"{n} {noun}" + ("" if n == 1 else "s")


def _float_z(value) -> float:
    """A plan file's z (a number, "inf", "-inf" or None) as a float, nan for None."""
    z = z_from_json(value)
    return math.nan if z is None else z


def _z_value(value, top: float) -> float:
    """A plan file's z (a number, "inf", "-inf" or None) as a number to draw: inf at ``top``,
    -inf and None at 0."""
    z = _float_z(value)
    return 0.0 if math.isnan(z) or z == -math.inf else min(z, top)


def _mark(ax, xy: np.ndarray, style: dict, label: str, gid: str, zorder: float = 6) -> None:
    """Markers of one kind at ``xy`` (k x 2), a legend entry with their count, and their running
    numbers 1..k beside them."""
    xy = np.asarray(xy, dtype=float).reshape(-1, 2)
    line, = ax.plot(xy[:, 0], xy[:, 1], ls="none", marker=style["marker"], ms=style["ms"], mfc=style["color"],
                    mec="k", mew=0.6, zorder=zorder, label=f"{label}: {len(xy)}")
    line.set_gid(gid)
    for k, (x, y) in enumerate(xy, start=1):
        text = ax.annotate(str(k), (x, y), xytext=(5, 5), textcoords="offset points", fontsize=7,
                           color=style["color"], fontweight="bold", zorder=zorder + 1,
                           bbox={"boxstyle": "round,pad=0.1", "fc": "w", "ec": "none", "alpha": 0.7})
        text.set_gid(f"{gid}-number")


def _index_ticks(ax, n: int, positions=None) -> None:
    """Segment index ticks every k (1, 2, 5, 10, ...) so that at most about 12 show."""
    if n <= 0:
        return
    k = next(step for step in (1, 2, 5, 10, 20, 50, 100, 200, 500, 10**9) if n / step <= 12)
    idx = list(range(0, n, k))
    pos = idx if positions is None else [positions[i] for i in idx]
    ax.set_xticks(pos, [str(i) for i in idx], fontsize=7)


def _titles(fig: Figure, title: str, data: dict | None) -> None:
    summary = _summary(data)
    fig.suptitle(title if summary is None else f"{title}\n{summary}", fontsize=11)
    fig.tight_layout()


def _save(fig: Figure, path: str | Path, format: str) -> None:
    try:
        fig.savefig(path, dpi=DPI, format=format)
    finally:
        plt.close(fig)


# --- one entry ----------------------------------------------------------------------------------------


def plot_plan(data: dict, scenario, path: str | Path, format: str = "png") -> PlotMarks:
    """Write the plan file's dict ``data`` (``to_dict()`` of a plan) on its ``scenario`` (a
    :class:`planner.scenarios.push.Scenario` or a :class:`planner.scenarios.modes.ModeScenario`)
    as a picture at ``path`` (``format``: png, pdf, svg), as :func:`plan_figure` draws it; returns
    what it marks."""
    fig, marks = plan_figure(data, scenario)
    _save(fig, path, format)
    return marks


def plan_figure(data: dict, scenario) -> tuple[Figure, PlotMarks]:
    """The picture of the plan file's dict ``data`` on its ``scenario`` (push or mode scenario),
    not yet written (the caller closes it), and what it marks.

    A push plan (its segments as the push planner writes them, every one a push that says whether
    the pusher was ``replaced_at_rest_before``; or no segments and no ``modes``): the top view with
    the footprints coloured by z, and z along the path. A multi-mode plan: the top view, a side view
    (x-z) of the poses, and z per segment. The summary line is from ``cost`` and ``bottleneck``.
    """
    from planner.scenarios.modes import base_scenario

    base = base_scenario(scenario)
    if _is_push_plan(data):
        return _push_figure(data, base)
    return _mode_figure(data, base.object.shape.vertices, obstacle_corners(base.environment))


def _is_push_plan(data: dict) -> bool:
    segments = data.get("segments") or []
    if not segments:
        return "modes" not in data
    return all(s.get("mode") == "push" and "replaced_at_rest_before" in (s.get("pusher") or {}) for s in segments)


# --- push plans -----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _PushSegment:
    """What the push picture reads of one segment of a push plan file."""

    poses: np.ndarray  # (x [m], y [m], yaw [rad]) per pose
    z: float  # nan: not evaluated
    length: float  # [m]
    pose_z: np.ndarray | None  # z at every pose (live models)
    points: np.ndarray  # the pusher's points [m], object frame
    replaced: bool  # the pusher was re-placed at rest first

    @classmethod
    def of(cls, s: dict) -> _PushSegment:
        """The segment of the plan file's segment dict ``s``; the yaw of each 7-vector pose is its
        turn about z (exact for a pose tilted from Rz(yaw) by the least rotation, as on a ramp)."""
        poses = np.array([(p[0], p[1], 2.0 * math.atan2(p[5], p[6])) for p in s["poses"]], dtype=float).reshape(-1, 3)
        pose_z = None if s.get("pose_z") is None else np.array([_float_z(v) for v in s["pose_z"]], dtype=float)
        return cls(poses, _float_z(s.get("z")), float(s["length_m"]), pose_z,
                   np.asarray(s["pusher"]["points_in_object"], dtype=float).reshape(-1, 3),
                   bool(s["pusher"]["replaced_at_rest_before"]))


def _push_figure(data: dict, sc) -> tuple[Figure, PlotMarks]:
    """The push plan file ``data`` on its push scenario ``sc``: top view and z along the path."""
    fig, (top, curve) = plt.subplots(1, 2, figsize=(14, 6.2), dpi=DPI, gridspec_kw={"width_ratios": [1.3, 1]})
    segs = [_PushSegment.of(s) for s in data.get("segments") or []]
    z_values = [s.z for s in segs if math.isfinite(s.z)]
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=max(z_values, default=1.0))
    cmap = plt.get_cmap("viridis")
    local = _footprint(sc.object.shape.vertices)

    def rotation(yaw):
        c, s = math.cos(yaw), math.sin(yaw)
        return np.array([[c, s], [-s, c]])  # row vectors: p @ R

    def placed(pose):
        return local @ rotation(pose[2]) + pose[:2]

    def colour(z):
        return cmap(norm(min(z, norm.vmax)) if not math.isnan(z) else 0.0)

    replaced = [i for i, s in enumerate(segs) if s.replaced]
    min_z = _float_z(data.get("min_z"))
    picks = _plan_top_view(top, sc, segs, norm, cmap, colour, placed, rotation, replaced)
    rest_z = [_float_z(r.get("z")) for r in data.get("rests") or []]
    _plan_z_curve(curve, sc, segs, min_z, rest_z, norm, colour, replaced)

    status = "solved" if data.get("solved") else "NOT solved"
    label = MEASURE_LABELS[sc.measure]
    _titles(fig, f"{Path(sc.source or 'scenario').stem}: {data.get('planner')}, {status}, min {label} = {min_z:.3f}",
            data)
    return fig, PlotMarks(len(replaced), 0, len(picks))


def _plan_top_view(top, sc, segs: list[_PushSegment], norm, cmap, colour, placed, rotation,
                   replaced: list[int]) -> list[int]:
    """The top view of a push plan: bounds, friction patches, obstacles, footprints coloured by z,
    the path, start and goal, the pusher where it is placed; the footprints' pose indices."""
    _push_scene(top, sc)
    # Every pose along the plan, the segment it belongs to, and where the pusher is re-placed.
    poses = np.vstack([s.poses for s in segs]) if segs else np.zeros((0, 3))
    owner = np.concatenate([np.full(len(s.poses), i) for i, s in enumerate(segs)]) if segs else np.zeros(0, int)
    firsts = np.cumsum([0] + [len(s.poses) for s in segs])[:-1]
    width = float(np.ptp(sc.object.shape.vertices[:, :2], axis=0).min())
    picks = _spread(poses[:, :2], FOOTPRINT_BUDGET, FOOTPRINT_SPACING * width, [firsts[i] for i in replaced])
    top.add_collection(PolyCollection([placed(poses[k]) for k in picks],
                                      facecolors=[colour(segs[owner[k]].z) for k in picks],
                                      edgecolors="k", linewidths=0.25, alpha=0.3, zorder=2))
    lines = [s.poses[:, :2] for s in segs]
    top.add_collection(LineCollection(lines, colors=[colour(s.z) for s in segs], linewidths=1.3, zorder=3))
    for pose, style, label in ((sc.start, "-", "start"), (sc.goal, "--", "goal")):
        outline = placed(pose)
        top.plot(*np.vstack([outline, outline[:1]]).T, style, color="k", lw=1.0, label=label, zorder=4)
    _push_contacts(top, segs, rotation, replaced)
    _mark(top, [segs[i].poses[0][:2] for i in replaced], REPLACEMENT, "re-placements", "replacement")
    top.set_aspect("equal")
    # The COM's bounds widened by the object's reach: footprints at the bounds, and the obstacles
    # it can touch there, stay in view.
    b = sc.bounds
    reach = float(np.linalg.norm(sc.object.shape.vertices[:, :2], axis=1).max())
    top.set_xlim(b[0, 0] - reach - 0.05 * np.ptp(b[0]), b[0, 1] + reach + 0.05 * np.ptp(b[0]))
    top.set_ylim(b[1, 0] - reach - 0.05 * np.ptp(b[1]), b[1, 1] + reach + 0.05 * np.ptp(b[1]))
    top.set_xlabel("x [m]")
    top.set_ylabel("y [m]")
    top.set_title(f"top view: {_count(len(segs), 'segment')}, {_count(len(picks), 'footprint')}", fontsize=9)
    top.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=7, frameon=False)
    top.figure.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=top,
                        label=f"{MEASURE_LABELS[sc.measure]} of the segment", shrink=0.8)
    return picks


def _push_scene(top, sc) -> None:
    """The push top view's scene of push scenario ``sc``: its bounds, friction patches and obstacles."""
    b = sc.bounds
    top.add_patch(plt.Rectangle((b[0, 0], b[1, 0]), b[0, 1] - b[0, 0], b[1, 1] - b[1, 0], fill=False, ls=":",
                                color="0.5", label="bounds"))
    for k, patch in enumerate(sc.environment.table.patches):
        polygon = patch.polygon_in_world
        top.add_patch(plt.Polygon(polygon, facecolor="lightblue", edgecolor="tab:blue", hatch="..", alpha=0.5,
                                  zorder=1, label="friction patches" if k == 0 else None))
        top.annotate(f"{patch.name}, μ {patch.friction:g}", (polygon[:, 0].mean(), polygon[:, 1].max()),
                     color="tab:blue", ha="center", va="bottom", fontsize=8, zorder=6)
    for o, world in zip(sc.environment.obstacles, obstacle_corners(sc.environment)):
        height = float(world[:, 2].max() - sc.environment.table.height)
        top.add_patch(plt.Polygon(_footprint(world), color="0.35", alpha=0.8))
        top.annotate(f"{o.name}\n{height:.3g} m", world[:, :2].mean(axis=0), color="w", ha="center",
                     va="center", fontsize=6.5)


def _push_contacts(top, segs: list[_PushSegment], rotation, replaced: list[int]) -> None:
    """The pusher's points where it is placed: at the start and at every re-placement ``replaced``."""
    contacts = [segs[i].points[:, :2] @ rotation(segs[i].poses[0][2]) + segs[i].poses[0][:2]
                for i in sorted({0, *replaced}) if segs]
    if contacts:
        contacts = np.vstack(contacts)
        top.plot(contacts[:, 0], contacts[:, 1], "o", color="tab:red", ms=2.5, zorder=5,
                 label="pusher contacts (start, re-placements)")


def _plan_z_curve(curve, sc, segs: list[_PushSegment], min_z: float, rest_z: list[float], norm, colour,
                  replaced: list[int]) -> None:
    """z along a push plan: each segment's z, z at each written pose (live models), the
    re-placements with the z at rest ``rest_z``, the min margin and the plan's minimum ``min_z``."""
    starts = np.concatenate([[0.0], np.cumsum([s.length for s in segs])])
    curve.add_collection(LineCollection([[(starts[i], s.z), (starts[i + 1], s.z)] for i, s in enumerate(segs)
                                         if math.isfinite(s.z)],
                                        colors=[colour(s.z) for s in segs if math.isfinite(s.z)], linewidths=2.5))
    profiles = [(starts[i] + np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(s.poses[:, :2], axis=0).T))])
                 * (s.length / max(float(np.hypot(*np.diff(s.poses[:, :2], axis=0).T).sum()), 1e-12)), s.pose_z)
                for i, s in enumerate(segs) if s.pose_z is not None and len(s.poses) > 1]
    for k, (along, z) in enumerate(profiles):  # live models: z at every written pose
        curve.plot(along, np.where(np.isfinite(z), z, 0.0), color="0.3", lw=0.7, zorder=3,
                   label="z at each pose" if k == 0 else None)
    for i in replaced:
        curve.axvline(starts[i], color=REPLACEMENT["color"], lw=0.6, ls=":", zorder=1)
    # At their z at rest, or at the top when that is above every push (it is, usually).
    ceiling = 1.12 * max([norm.vmax, sc.min_margin, *(float(z[np.isfinite(z)].max(initial=0.0)) for _, z in profiles)])
    z_at = [min(rest_z[k], 1.05 * norm.vmax) if k < len(rest_z) and not math.isnan(rest_z[k]) else 1.05 * norm.vmax
            for k in range(len(replaced))]
    distinct = sorted({round(z, 3) for z in rest_z if math.isfinite(z)})
    shown = ", ".join(map(str, distinct[:3])) + (", ..." if len(distinct) > 3 else "")
    note = f" (z at rest {shown})" if distinct else ""
    _mark(curve, np.column_stack([[starts[i] for i in replaced], z_at]) if replaced else np.zeros((0, 2)),
          REPLACEMENT, "re-placements" + note, "replacement-curve")
    curve.axhline(sc.min_margin, color="tab:red", ls="--", lw=1, label=f"min margin {sc.min_margin:g}")
    if segs:
        curve.axhline(min_z, color="k", lw=0.8, ls=":", label=f"min {MEASURE_LABELS[sc.measure]} {min_z:.3f}")
    curve.set_xlim(0.0, max(starts[-1], 1e-9) * 1.02)
    curve.set_ylim(0.0, ceiling)
    curve.set_xlabel("distance pushed [m]")
    curve.set_ylabel("z (M⁻¹-weighted disturbance radius)" if sc.measure == "z"
                     else "r* (M⁻¹-weighted radius over every direction)")
    if segs:  # segment indices along the top, every k
        index_axis = curve.secondary_xaxis("top")
        _index_ticks(index_axis, len(segs), positions=list(starts[:-1]))
        index_axis.set_xlabel("segment", fontsize=8)
    curve.set_title("stability along the plan", fontsize=9)
    curve.legend(loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=2, fontsize=7, frameon=False)


# --- multi-mode plans ---------------------------------------------------------------------------------


def _rotation(q) -> np.ndarray:
    """The rotation matrix of a unit quaternion (qx, qy, qz, qw)."""
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def _world(points: np.ndarray, pose) -> np.ndarray:
    """Object-frame points (n x 3) in the world for a 7-vector pose (x, y, z, qx, qy, qz, qw)."""
    return np.asarray(points, dtype=float) @ _rotation(pose[3:7]).T + np.asarray(pose[:3], dtype=float)


def classify_rests(data: dict, size: float) -> list[tuple[str, int]]:
    """For each rest of ``data``, a multi-mode plan file (its dict): ``("tumble", i)`` when it is directly before or
    after tumble segment ``i``, else ``("replacement", i)``: the pusher (or hold) changes at rest
    before segment ``i`` (``len(segments)`` at the end).

    Rests are in the plan's order: walking the segments, the rests at a segment's first pose
    belong before it (of those before a tumble, the last is the tumble's), and the next rest
    near a tumble's last pose follows it. ``size`` [m]: the object's, for the tolerance.
    """
    segs, rests = data.get("segments", []), data.get("rests", [])
    tol = REST_TOLERANCE * max(size, 1e-9)

    def near(rest, pose) -> bool:
        return float(np.linalg.norm(np.subtract(rest["pose"][:3], pose[:3]))) <= tol

    out: list[tuple[str, int] | None] = [None] * len(rests)
    r = 0
    for i, seg in enumerate(segs):
        if not seg.get("poses"):
            continue
        run = []
        while r < len(rests) and near(rests[r], seg["poses"][0]):
            run.append(r)
            r += 1
        for j in run:
            out[j] = ("replacement", i)
        if seg["mode"] == "tumble":
            if run:
                out[run[-1]] = ("tumble", i)
            if r < len(rests) and near(rests[r], seg["poses"][-1]):
                out[r] = ("tumble", i)
                r += 1
    # Rests the walk did not place (an unusual file): by the nearest tumble end or segment start.
    for j in range(len(rests)):
        if out[j] is not None:
            continue
        ends = [(i, p) for i, s in enumerate(segs) if s["mode"] == "tumble" and s.get("poses")
                for p in (s["poses"][0], s["poses"][-1])]
        owners = [i for i, p in ends if near(rests[j], p) and sum(o == ("tumble", i) for o in out) < 2]
        if owners:
            out[j] = ("tumble", owners[0])
            continue
        starts = [(i, s["poses"][0]) for i, s in enumerate(segs) if s.get("poses")]
        nearest = min(starts, key=lambda ip: np.linalg.norm(np.subtract(rests[j]["pose"][:3], ip[1][:3])),
                      default=(len(segs), None))
        out[j] = ("replacement", nearest[0])
    return out


def obstacle_corners(environment) -> list[np.ndarray]:
    """The corners [m] of each obstacle of ``environment``, a :class:`robots.Environment`, world
    frame."""
    return [o.shape.vertices @ np.asarray(o.pose.rotation).T + np.asarray(o.pose.translation)
            for o in environment.obstacles]


def _mode_figure(data: dict, vertices: np.ndarray, obstacles: list[np.ndarray]) -> tuple[Figure, PlotMarks]:
    """The multi-mode plan file ``data``: a top view with the re-placements and tumbles marked, a
    side view (x-z) of the object's poses coloured by the z of their segment, and z per segment.
    ``vertices``: the object's corners [m], object frame; ``obstacles``: the obstacles' corners
    [m], world frame."""
    vertices = np.asarray(vertices, dtype=float)
    segs = data["segments"]
    size = float(np.ptp(vertices, axis=0).max())
    centres = np.array([p[:3] for s in segs for p in s["poses"]], dtype=float).reshape(-1, 3)
    fig, top, curve, side = _mode_axes(centres, size)
    finite = [z for z in (_float_z(s.get("z")) for s in segs) if math.isfinite(z)]
    norm = matplotlib.colors.Normalize(vmin=0.0, vmax=max(finite, default=1.0))
    cmap = plt.get_cmap("viridis")
    replacements = [(j, i) for j, (kind, i) in enumerate(classify_rests(data, size)) if kind == "replacement"]
    tumbles = [i for i, s in enumerate(segs) if s["mode"] == "tumble" and s.get("poses")]

    for world in obstacles:
        world = np.asarray(world, dtype=float)
        top.add_patch(plt.Polygon(_footprint(world), color="0.35", alpha=0.8))
        side.add_patch(plt.Polygon(_outline(world[:, [0, 2]]), color="0.35", alpha=0.8))
    z_of = [_z_value(s.get("z"), norm.vmax) for s in segs]
    picks = _mode_footprints(top, side, segs, vertices, centres, _mode_events(segs, replacements, tumbles),
                             [cmap(norm(z)) for z in z_of])
    _mode_paths(top, side, segs, vertices)
    _mode_contacts(top, segs, {i for _, i in replacements})
    _mode_marks(top, side, data, replacements, tumbles)
    _mode_views_finish(fig, top, side, data, len(picks), norm, cmap)
    _mode_z_bars(curve, data, z_of, norm, replacements, tumbles)

    status = "solved" if data.get("solved") else "NOT solved"
    min_z = data.get("min_z")
    min_text = min_z if isinstance(min_z, str) else round(min_z or 0, 3)
    name = Path(data.get("scenario") or "scenario").stem
    _titles(fig, f"{name}: {data.get('planner')}, {status}, min z = {min_text}", data)
    return fig, PlotMarks(len(replacements), len(tumbles), len(picks))


def _mode_axes(centres: np.ndarray, size: float) -> tuple[Figure, object, object, object]:
    """The mode picture's figure and its top view, z chart and side view, for COM ``centres`` (n x 3)
    [m] of an object of ``size`` [m]."""
    # The side view spans the width at equal scales: as tall as the plan's x-z extent needs.
    width, height = (np.ptp(centres[:, 0]) + 1.5 * size, centres[:, 2].max() + size) if len(centres) else (1, 1)
    side_in = float(np.clip(13.5 * height / width, 1.0, 3.5)) + 1.0  # + title and labels [in]
    fig = plt.figure(figsize=(15, 6.6 + side_in), dpi=DPI)
    grid = fig.add_gridspec(2, 2, width_ratios=[1.35, 1], height_ratios=[6.6, side_in])
    return fig, fig.add_subplot(grid[0, 0]), fig.add_subplot(grid[0, 1]), fig.add_subplot(grid[1, :])


def _mode_events(segs: list[dict], replacements: list[tuple[int, int]], tumbles: list[int]) -> list[int]:
    """The pose indices (over all of ``segs``) of each re-placement and of each tumble's first and last pose."""
    firsts = np.cumsum([0] + [len(s["poses"]) for s in segs])
    events = [firsts[i] for _, i in replacements if i < len(segs) and segs[i]["poses"]]
    return events + [k for i in tumbles for k in (firsts[i], firsts[i + 1] - 1)]


def _mode_footprints(top, side, segs: list[dict], vertices: np.ndarray, centres: np.ndarray, events: list[int],
                     colours: list) -> np.ndarray:
    """The object's footprints in the top and side views, by arc length of the COM path ``centres``
    and at each pose index of ``events``, in the ``colours`` of their segments; their pose indices."""
    poses = [p for s in segs for p in s["poses"]]
    owner = [i for i, s in enumerate(segs) for _ in s["poses"]]
    # (the object's middle extent: its footprint's smaller width on its two larger faces)
    picks = _spread(centres, FOOTPRINT_BUDGET, FOOTPRINT_SPACING * float(np.median(np.ptp(vertices, axis=0))), events)
    tops, sides, faces = [], [], []
    for k in picks:
        world = _world(vertices, poses[k])
        tops.append(_footprint(world))
        sides.append(_outline(world[:, [0, 2]]))
        faces.append(colours[owner[k]])
    for ax, polygons in ((top, tops), (side, sides)):
        ax.add_collection(PolyCollection(polygons, facecolors=faces, edgecolors="k", linewidths=0.25, alpha=0.3,
                                         zorder=2))
    return picks


def _mode_paths(top, side, segs: list[dict], vertices: np.ndarray) -> None:
    """The COM path of each segment in the top and side views, and the object's outline at the start and end."""
    for seg in segs:
        c = np.array([p[:3] for p in seg["poses"]], dtype=float).reshape(-1, 3)
        top.plot(c[:, 0], c[:, 1], color=MODE_COLOURS.get(seg["mode"], "k"), lw=1.0, zorder=3)
        side.plot(c[:, 0], c[:, 2], color=MODE_COLOURS.get(seg["mode"], "k"), lw=1.0, zorder=3)
    poses = [p for s in segs for p in s["poses"]]
    for pose, style, label in ((poses[0], "-", "start"), (poses[-1], "--", "end")) if poses else ():
        outline = _footprint(_world(vertices, pose))
        top.plot(*np.vstack([outline, outline[:1]]).T, style, color="k", lw=1.0, label=label, zorder=4)


def _mode_contacts(top, segs: list[dict], changes: set[int]) -> None:
    """The pusher where a push starts with a new placement: the first push, after a tumble or a
    re-placement (before a segment of ``changes``), or at another placement than the push before."""
    contacts = []
    for i, seg in enumerate(segs):
        if seg["mode"] != "push" or not seg["poses"] or "pusher" not in seg:
            continue
        before = segs[i - 1] if i else None
        new = (before is None or before["mode"] != "push" or i in changes
               or before.get("pusher", {}).get("placement") != seg["pusher"].get("placement"))
        if new:
            contacts.append(_world(np.asarray(seg["pusher"]["points_in_object"], dtype=float).reshape(-1, 3),
                                   seg["poses"][0])[:, :2])
    if contacts:
        contacts = np.vstack(contacts)
        top.plot(contacts[:, 0], contacts[:, 1], "o", color="tab:red", ms=2.5, zorder=5,
                 label="pusher contacts (new placement)")


def _mode_marks(top, side, data: dict, replacements: list[tuple[int, int]], tumbles: list[int]) -> None:
    """The re-placements (at their rests) and tumbles of mode plan ``data`` in the top and side views."""
    segs, rests = data["segments"], data.get("rests", [])
    # Tumbles: the edge tumbled about (red) and a star at the COM where the tumble starts.
    for i in tumbles:
        edge = segs[i].get("support", {}).get("edge_in_object")
        if edge is not None:
            e = _world(np.asarray(edge, dtype=float).reshape(-1, 3), segs[i]["poses"][0])
            top.plot(e[:, 0], e[:, 1], color=TUMBLE["color"], lw=2.2, solid_capstyle="round", zorder=5)
    _mark(top, [np.asarray(rests[j]["pose"][:2], dtype=float) for j, _ in replacements], REPLACEMENT,
          "re-placements", "replacement")
    _mark(top, [np.asarray(segs[i]["poses"][0][:2], dtype=float) for i in tumbles], TUMBLE, "tumbles", "tumble",
          zorder=7)
    _mark(side, [np.asarray(segs[i]["poses"][0], dtype=float)[[0, 2]] for i in tumbles], TUMBLE, "tumbles",
          "tumble-side", zorder=7)


def _mode_views_finish(fig: Figure, top, side, data: dict, footprints: int, norm, cmap) -> None:
    """The top and side views' legend, scales, labels and titles (``footprints`` drawn), and the colour bar."""
    segs = data["segments"]
    for mode, colour in MODE_COLOURS.items():
        count = sum(s["mode"] == mode for s in segs)
        if count:
            top.plot([], [], color=colour, lw=1.0, label=f"COM path, {mode} ({_count(count, 'segment')})")
    for ax, ylabel in ((top, "y [m]"), (side, "z [m]")):
        ax.autoscale_view()
        ax.set_aspect("equal", adjustable="datalim" if ax is top else "box")
        ax.set_xlabel("x [m]")
        ax.set_ylabel(ylabel)
    side.axhline(0.0, color="0.3", lw=1)
    top.legend(loc="best", fontsize=7, framealpha=0.85)
    top.set_title(f"top view: {_count(len(segs), 'segment')}, {_count(footprints, 'footprint')}", fontsize=9)
    side.set_title(f"side view, face {data.get('start_face')} -> {data.get('goal_face')}", fontsize=9)
    fig.colorbar(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), ax=top, label="z of the segment", shrink=0.8)


def _mode_z_bars(curve, data: dict, z_of: list[float], norm, replacements: list[tuple[int, int]],
                 tumbles: list[int]) -> None:
    """z per segment of a mode plan: bars coloured by mode, re-placements between bars, tumbles starred."""
    segs = data["segments"]
    n = len(segs)
    curve.bar(range(n), z_of, color=[MODE_COLOURS.get(s["mode"], "k") for s in segs], width=0.85)
    if n <= TICK_LABELS_UP_TO:
        curve.set_xticks(range(n), [f"{k}:{s['mode']}" for k, s in enumerate(segs)], rotation=70, fontsize=7)
    else:
        _index_ticks(curve, n)
        curve.set_xlabel("segment")
    ceiling = 1.17 * max(norm.vmax, data.get("min_margin") or 0.0)
    for _, i in replacements:
        curve.axvline(i - 0.5, color=REPLACEMENT["color"], lw=0.8, ls=":", zorder=1)
    _mark(curve, [(i - 0.5, 1.04 * norm.vmax) for _, i in replacements], REPLACEMENT, "re-placements",
          "replacement-curve")
    _mark(curve, [(i, 1.11 * norm.vmax) for i in tumbles], TUMBLE, "tumbles", "tumble-curve", zorder=7)
    if data.get("min_margin") is not None:
        curve.axhline(data["min_margin"], color="tab:red", ls="--", lw=1, label=f"min margin {data['min_margin']:g}")
    handles, labels = curve.get_legend_handles_labels()
    for mode, colour in MODE_COLOURS.items():
        count = sum(s["mode"] == mode for s in segs)
        if count:
            handles.append(Patch(color=colour))
            labels.append(f"{mode}: {count}")
    curve.legend(handles, labels, loc="upper center", bbox_to_anchor=(0.5, -0.1), ncol=3, fontsize=7, frameon=False)
    curve.set_xlim(-1, max(n, 1))
    curve.set_ylim(0.0, ceiling)
    curve.set_ylabel("z of the segment (inf drawn at the top)")
    curve.set_title("stability per segment", fontsize=9)


__all__ = ["PlotMarks", "classify_rests", "obstacle_corners", "plan_figure", "plot_plan"]
