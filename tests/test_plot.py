"""Plan pictures (one ``plot_plan`` of a plan file's dict and its scenario, push or multi-mode):
re-placements and tumbles marked and counted, readable for 50-segment plans."""

from __future__ import annotations

import copy
import math
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner import load_scenario
from planner.geometry import dubins
from planner.plans.plan_file import check_plan
from planner.plans.plot import (FOOTPRINT_BUDGET, FOOTPRINT_SPACING, TICK_LABELS_UP_TO, PlotMarks, classify_rests,
                                plan_figure, plot_plan)
from planner.scenarios.modes import load_mode_scenario
from stability.documents import read_document

ROOT = Path(__file__).resolve().parent.parent
PAPER_PUSH = ROOT / "examples" / "scenarios" / "paper_push.toml"
FLIP_THEN_PUSH = ROOT / "examples" / "scenarios" / "flip_then_push.toml"
#: The flip_then_push box [m].
BOX = np.array([[sx * 0.08, sy * 0.06, sz * 0.04] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
COST = {"length_m": 3.21, "turning_rad": 4.5, "replacements": 5, "tumbles": 2, "pivot_phases": 0, "total": 17.9}


# --- synthetic push plan ----------------------------------------------------------------------------


#: The synthetic push plans' turning radius [m], pose spacing [m], z of each kind of segment and z at rest
#: (paper_push's, with a placement on each side face).
RADIUS, STEP, Z_PUSH, Z_REST = 1.5, 0.1, {"S": 0.26416384, "L": 0.45726934, "R": 0.45726934}, 1.3208


@pytest.fixture(scope="module")
def paper_push():
    """paper_push with a pusher placement centred on each side face, so that re-placements change it."""
    document = tomllib.loads(PAPER_PUSH.read_text())
    document["pusher"]["placements"] = "auto"
    return load_scenario(document, name=str(PAPER_PUSH))


def _flat_pose7(x: float, y: float, yaw: float, height: float) -> list[float]:
    """The plan file's pose of the object at (``x``, ``y``, ``yaw``) on the table, its COM at ``height``."""
    return [round(v, 9) for v in (x, y, height, 0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))]


def push_plan(sc, n_segments: int = 50, replace_every: int = 4) -> dict:
    """A push plan file, as the push planner writes it, on the push scenario ``sc``: ``n_segments``
    Dubins segments of a random walk through the bounds (gentle turns, steering back to the middle
    near the edges); the placement changes (pusher re-placed at rest) at every
    ``replace_every``-th leg. No search: no ``cost`` or ``bottleneck``."""
    rng = np.random.default_rng(7)
    middle = sc.bounds.mean(axis=1)
    height = float(-sc.object.shape.vertices[:, 2].min())
    placement, pose = 0, np.array([0.0, 0.0, sc.placements[0].heading_offset])  # (x, y, push heading)
    segments, rests = [], []
    leg = 0
    while len(segments) < n_segments:
        leg += 1
        new = (placement + 1) % len(sc.placements) if leg % replace_every == 0 else placement
        replaced = new != placement
        if replaced:
            yaw = pose[2] - sc.placements[placement].heading_offset
            rests.append({"pose": _flat_pose7(pose[0], pose[1], yaw, height), "z": Z_REST})
            # The object does not move while the pusher moves: the same yaw, the new heading.
            pose = np.array([pose[0], pose[1], yaw + sc.placements[new].heading_offset])
            placement = new
        # A chord turned by at most 1 rad from the heading, to an end turned as much again: one
        # gentle arc (Dubins fills it in with the turning radius and a line).
        turn = rng.uniform(-0.5, 0.5)
        ahead = pose[:2] + 4.0 * np.array([math.cos(pose[2] + turn), math.sin(pose[2] + turn)])
        if np.any(np.abs(ahead - middle) > np.ptp(sc.bounds, axis=1) / 2 - 3.0):  # steer back to the middle
            turn = float(np.clip(math.remainder(math.atan2(*(middle - pose[:2])[::-1]) - pose[2], 2 * math.pi), -1, 1))
        chord = pose[2] + turn
        goal = np.array([*(pose[:2] + 4.0 * np.array([math.cos(chord), math.sin(chord)])), chord + turn])
        path = dubins.shortest_path(pose, goal, RADIUS)
        samples = dubins.sample(pose, path, RADIUS, STEP)
        for k, (seg, poses) in enumerate(zip(path, samples)):
            if len(segments) == n_segments:
                break
            p = sc.placements[placement]
            segments.append({
                "mode": "push", "kind": {"S": "straight", "L": "left", "R": "right"}[seg.kind], "z": Z_PUSH[seg.kind],
                "length_m": round(seg.length, 9),
                "pusher": {"placement": p.name, "type": p.kind,
                           "points_in_object": p.points_in_object.round(9).tolist(),
                           "normal_in_object": p.normal_in_object.round(9).tolist(),
                           "replaced_at_rest_before": replaced and k == 0},
                "poses": [_flat_pose7(x, y, h - p.heading_offset, height) for x, y, h in poses]})
        pose = samples[-1][-1] if samples else pose
    # Rests after the last kept segment never happened.
    rests = rests[:sum(s["pusher"]["replaced_at_rest_before"] for s in segments)]
    return {"scenario": sc.source, "solved": True, "planner": "synthetic", "optimizing": True, "seed": 0,
            "min_z": min([s["z"] for s in segments] + [r["z"] for r in rests], default=None),
            "min_margin": sc.min_margin, "bottleneck": None, "cost": None, "measure": sc.measure, "rests": rests,
            "segments": segments}


def _replaced(data: dict) -> list[dict]:
    """The segments of a push plan file that start with a re-placement."""
    return [s for s in data["segments"] if s["pusher"]["replaced_at_rest_before"]]


# --- synthetic multi-mode plan file ---------------------------------------------------------------------


def _pose7(centre: np.ndarray, rotation: np.ndarray) -> list[float]:
    return [*map(float, centre), *map(float, Rotation.from_matrix(rotation).as_quat())]


def _rz(yaw: float) -> np.ndarray:
    return Rotation.from_euler("z", yaw).as_matrix()


class ModePlanWriter:
    """Builds a plan-file dict as the multi-mode planner writes it (planner/plans/modes.py): push
    segments (straight or arcs, with a pusher placement), tumbles about the edge ahead, and the
    rests before and after each tumble and at each change of placement."""

    PLACEMENTS = {"back": [(-1, -0.4), (-1, 0.4)], "left": [(-0.4, 1), (0.4, 1)]}

    def __init__(self, vertices: np.ndarray):
        self.vertices = vertices
        self.orientation = np.eye(3)  # object -> world, without the yaw
        self.yaw = 0.0
        self.face = "-z"
        self.centre = np.array([0.0, 0.0, -vertices[:, 2].min()])
        self.placement = "back"
        self.segments: list[dict] = []
        self.rests: list[dict] = []

    def rotation(self) -> np.ndarray:
        return _rz(self.yaw) @ self.orientation

    def rest(self) -> None:
        self.rests.append({"face": self.face, "pose": _pose7(self.centre, self.rotation()), "z": 1.3})

    def _extent(self, direction: np.ndarray) -> float:
        return float(((self.vertices @ self.rotation().T) @ direction).max())

    def push(self, kind: str, length: float, placement: str | None = None, radius: float = 0.3) -> None:
        if placement is not None and placement != self.placement:
            self.rest()
            self.placement = placement
        offset = 0.0 if self.placement == "back" else -math.pi / 2  # push heading - yaw
        turn = dubins.TURN[kind]
        xy = dubins.advance(np.array([*self.centre[:2], self.yaw + offset]), kind, np.linspace(0.0, length, 12), radius)
        poses = []
        for x, y, h in xy:
            self.yaw = h - offset
            poses.append(_pose7(np.array([x, y, self.centre[2]]), self.rotation()))
        self.centre = np.array([*xy[-1, :2], self.centre[2]])
        ex, ey = self._extent(_rz(self.yaw)[:, 0]), self._extent(_rz(self.yaw)[:, 1])
        points = [[ax * ex, ay * ey, 0.0] for ax, ay in self.PLACEMENTS[self.placement]]
        in_object = (np.array(points) @ _rz(self.yaw)) @ self.orientation  # world offsets -> object frame
        self.segments.append({
            "mode": "push", "support": {"face": self.face},
            "kind": {"S": "straight", "L": "left", "R": "right"}[kind],
            "z": round(0.26 + 0.04 * abs(turn) + 0.01 * (self.placement == "left"), 6), "length_m": length,
            "pusher": {"placement": self.placement, "type": "two_point", "points_in_object": in_object.tolist(),
                       "normal_in_object": [1.0, 0.0, 0.0]},
            "twist_in_object": [0.0] * 6, "poses": poses})

    def tumble(self, to_face: str, z: float = 0.12) -> None:
        """Tumble about the bottom edge ahead (along the yaw), as far as 1e-3 rad short of landing."""
        self.rest()
        ahead, axis = _rz(self.yaw)[:, 0], _rz(self.yaw)[:, 1]
        world = self.vertices @ self.rotation().T
        reach, height = float((world @ ahead).max()), self.centre[2]
        edge_world = [v for v in world if abs(v @ ahead - reach) < 1e-9 and abs(v[2] + height) < 1e-9]
        assert len(edge_world) == 2, "tumbles are about a bottom edge square to the yaw"
        edge_in_object = np.array(edge_world) @ self.rotation()  # world offsets -> object frame
        pivot = self.centre + reach * ahead - height * np.array([0, 0, 1.0])
        angles = np.linspace(0.0, math.pi / 2 - 1e-3, 13)
        start, orientation = self.centre.copy(), self.rotation()
        poses = []
        for a in angles:
            tilt = Rotation.from_rotvec(a * axis).as_matrix()
            poses.append(_pose7(pivot + tilt @ (start - pivot), tilt @ orientation))
        self.segments.append({
            "mode": "tumble", "support": {"edge_in_object": edge_in_object.tolist(), "from_face": self.face,
                                          "to_face": to_face},
            "z": z, "fingers": [], "angles_rad": angles.tolist(), "z_along": [z] * len(angles), "poses": poses})
        land = Rotation.from_rotvec(math.pi / 2 * axis).as_matrix()
        self.centre = pivot + land @ (start - pivot)
        self.orientation = _rz(self.yaw).T @ land @ orientation
        self.face = to_face
        self.rest()

    def data(self, **extra) -> dict:
        return {"scenario": "examples/scenarios/flip_then_push.toml", "solved": True, "planner": "synthetic",
                "optimizing": True, "seed": 1, "min_z": min(s["z"] for s in self.segments), "min_margin": 0.05,
                "modes": ["push", "tumble"], "start_face": "-z", "goal_face": self.face, "rests": self.rests,
                "segments": self.segments, **extra}


def mode_plan_data(**extra) -> dict:
    """49 segments: 47 pushes, 2 tumbles, 5 changes of push placement (9 rests)."""
    w = ModePlanWriter(BOX)
    turns = "SSLSRSSLLSRRSSLSRS"
    for k, kind in enumerate(turns):  # 18 on -z, re-placed before 6 and 12
        w.push(kind, 0.06, placement={6: "left", 12: "back"}.get(k))
    w.tumble("+x")
    for k, kind in enumerate("SLSRSSLSRSSLSR"):  # 14 on +x, re-placed before 7
        w.push(kind, 0.05, placement={7: "left"}.get(k))
    w.tumble("+z")
    for k, kind in enumerate("SSLSRRSLSSRSSLS"):  # 15 on +z, re-placed before 0 (right after landing) and 10
        w.push(kind, 0.06, placement={0: "back", 10: "left"}.get(k))
    return w.data(**extra)


@pytest.fixture(scope="module")
def flip():
    """The flip_then_push mode scenario: its box is :data:`BOX`."""
    ms = load_mode_scenario(read_document(str(FLIP_THEN_PUSH)), name=str(FLIP_THEN_PUSH))
    assert sorted(map(tuple, ms.base.object.shape.vertices.round(9))) == sorted(map(tuple, BOX))
    return ms


# --- figure inspection ---------------------------------------------------------------------------------


def _markers(fig, gid: str) -> int:
    """Marker points of the artists tagged ``gid`` (one Line2D per kind, one point per mark)."""
    return sum(len(line.get_xdata()) for ax in fig.axes for line in ax.lines if line.get_gid() == gid)


def _numbers(fig, gid: str) -> list[str]:
    return [t.get_text() for ax in fig.axes for t in ax.texts if t.get_gid() == f"{gid}-number"]


def _legend(ax) -> list[str]:
    return [t.get_text() for t in ax.get_legend().get_texts()]


def _footprints(ax) -> int:
    from matplotlib.collections import PolyCollection
    return sum(len(c.get_paths()) for c in ax.collections if isinstance(c, PolyCollection))


def _polygons(ax) -> np.ndarray:
    """The corners of every footprint drawn in ``ax``, stacked."""
    from matplotlib.collections import PolyCollection
    return np.vstack([p.vertices for c in ax.collections if isinstance(c, PolyCollection) for p in c.get_paths()])


def _assert_png(path: Path) -> None:
    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 30_000  # a drawn figure, not an empty canvas


# --- tests ------------------------------------------------------------------------------------------


def test_synthetic_plans_are_what_the_tests_claim(paper_push):
    plan = push_plan(paper_push)
    assert len(plan["segments"]) == 50 and len(_replaced(plan)) == len(plan["rests"]) >= 3
    check_plan(plan)  # a plan file as the planner writes it
    data = mode_plan_data()
    assert len(data["segments"]) == 49 and [s["mode"] for s in data["segments"]].count("tumble") == 2
    assert len(data["rests"]) == 9


def test_push_plan_marks_each_replacement(paper_push, tmp_path):
    data = {**push_plan(paper_push), "cost": COST, "bottleneck": {"z": 0.264, "certified": True}}
    expected = len(_replaced(data))
    fig, marks = plan_figure(data, paper_push)
    try:
        top, curve = fig.axes[:2]
        assert marks == PlotMarks(expected, 0, marks.footprints)
        assert _markers(fig, "replacement") == expected
        assert _numbers(fig, "replacement") == [str(k) for k in range(1, expected + 1)]
        assert _markers(fig, "replacement-curve") == expected  # also along the z curve
        assert f"re-placements: {expected}" in _legend(top)
        # each re-placement marker sits where its segment starts
        line = next(line for line in top.lines if line.get_gid() == "replacement")
        starts = np.array([s["poses"][0][:2] for s in _replaced(data)])
        np.testing.assert_allclose(np.column_stack([line.get_xdata(), line.get_ydata()]), starts)
        # readable: a bounded number of footprints, not 6 per segment
        assert marks.footprints == _footprints(top) <= FOOTPRINT_BUDGET + expected + 2
        assert marks.footprints < 6 * len(data["segments"])
        title = fig._suptitle.get_text()
        assert "min z 0.264 (certified)" in title and "re-placements 5" in title and "tumbles 2" in title
        assert "length 3.21 m" in title and "turning 4.5 rad" in title
    finally:
        plt.close(fig)
    out = tmp_path / "push.png"
    assert plot_plan(data, paper_push, out) == marks
    _assert_png(out)


def test_footprints_keep_their_spacing_and_budget(paper_push):
    """Short plans: footprints about FOOTPRINT_SPACING object sizes apart; long ones: at most the budget."""
    size = float(np.ptp(paper_push.object.shape.vertices[:, :2], axis=0).min())
    for n_segments in (10, 200):
        plan = push_plan(paper_push, n_segments=n_segments)
        length = sum(float(np.linalg.norm(np.diff(np.array(s["poses"])[:, :2], axis=0), axis=1).sum())
                     for s in plan["segments"])
        fig, marks = plan_figure(plan, paper_push)
        plt.close(fig)
        spread = min(FOOTPRINT_BUDGET, 1 + math.ceil(length / (FOOTPRINT_SPACING * size)))
        assert spread - 1 <= marks.footprints <= spread + marks.replacements + 2, (n_segments, marks)
    assert spread == FOOTPRINT_BUDGET  # the 200-segment plan is long enough for the budget to bind


def test_push_plan_without_summary_or_replacements(paper_push, tmp_path):
    plan = push_plan(paper_push, n_segments=8, replace_every=10**6)
    assert not plan["rests"]
    fig, marks = plan_figure(plan, paper_push)
    try:
        assert marks.replacements == 0 and _markers(fig, "replacement") == 0
        assert "re-placements: 0" in _legend(fig.axes[0])
        assert "\n" not in fig._suptitle.get_text()  # no summary line without cost / bottleneck
    finally:
        plt.close(fig)
    out = tmp_path / "short.svg"
    plot_plan(plan, paper_push, out, "svg")
    assert out.stat().st_size > 10_000


def test_the_push_picture_reads_the_yaw_of_tilted_poses(paper_push):
    """Live models write the settled pose: on a ramp, tilted from Rz(yaw) by the least rotation
    from the table's normal. The push picture draws its footprints at that yaw, as on flat ground."""
    flat = push_plan(paper_push, n_segments=10, replace_every=2)
    tilted = copy.deepcopy(flat)
    tilt = Rotation.from_rotvec([0.2, -0.1, 0.0])  # about a horizontal axis: the least rotation taking z to its image
    for s in tilted["segments"]:
        s["poses"] = [[*p[:3], *(tilt * Rotation.from_quat(p[3:])).as_quat()] for p in s["poses"]]
    figures = [plan_figure(data, paper_push) for data in (flat, tilted)]
    try:
        (a, marks_a), (b, marks_b) = figures
        assert marks_a == marks_b and marks_a.replacements >= 1
        np.testing.assert_allclose(_polygons(b.axes[0]), _polygons(a.axes[0]), atol=1e-8)
    finally:
        for fig, _ in figures:
            plt.close(fig)


def test_rests_of_a_mode_plan_split_into_tumbles_and_replacements():
    data = mode_plan_data()
    kinds = classify_rests(data, size=0.16)
    tumbles = [i for i, s in enumerate(data["segments"]) if s["mode"] == "tumble"]
    assert [k for k, _ in kinds].count("tumble") == 4
    assert [i for k, i in kinds if k == "tumble"] == [tumbles[0]] * 2 + [tumbles[1]] * 2
    # re-placed before push 6 and 12 on -z, 7 on +x, and 0 (just after landing) and 10 on +z
    replaced = [i for k, i in kinds if k == "replacement"]
    assert replaced == [6, 12, tumbles[0] + 1 + 7, tumbles[1] + 1, tumbles[1] + 1 + 10]
    pushes = [(i, s["pusher"]["placement"]) for i, s in enumerate(data["segments"]) if s["mode"] == "push"]
    changes = [i for (_, a), (i, b) in zip(pushes, pushes[1:]) if a != b]
    assert replaced == changes  # the data agree: each re-placement changes the placement


def test_mode_plan_marks_each_replacement_and_tumble(flip, tmp_path):
    data = mode_plan_data(cost=COST, bottleneck={"z": 0.12, "certified": False})
    fig, marks = plan_figure(data, flip)
    try:
        top, curve, side = fig.axes[:3]
        assert (marks.replacements, marks.tumbles) == (5, 2)
        assert _markers(fig, "replacement") == 5 and _markers(fig, "tumble") == 2
        assert _numbers(fig, "replacement") == ["1", "2", "3", "4", "5"] and _numbers(fig, "tumble") == ["1", "2"]
        assert _markers(fig, "replacement-curve") == 5 and _markers(fig, "tumble-curve") == 2
        assert {"re-placements: 5", "tumbles: 2"} <= set(_legend(top))
        # the tumble stars sit at the tumbles' first poses
        line = next(line for line in top.lines if line.get_gid() == "tumble")
        firsts = [s["poses"][0][:2] for s in data["segments"] if s["mode"] == "tumble"]
        np.testing.assert_allclose(np.column_stack([line.get_xdata(), line.get_ydata()]), firsts)
        # readable for 49 segments: bounded footprints, index ticks every k instead of one label each
        assert len(data["segments"]) > TICK_LABELS_UP_TO
        assert marks.footprints == _footprints(top) <= FOOTPRINT_BUDGET + 5 + 2 * 2 + 2
        labels = [t.get_text() for t in curve.get_xticklabels()]
        assert 3 <= len(labels) <= 13 and all(label.isdigit() for label in labels)
        title = fig._suptitle.get_text()
        assert "min z 0.12 (not certified)" in title and "re-placements 5" in title and "tumbles 2" in title
        assert "pivot phases" not in title  # zero pivot phases: not worth a word
    finally:
        plt.close(fig)
    out = tmp_path / "modes.png"
    assert plot_plan(data, flip, out) == marks
    assert plot_plan(data, flip.base, tmp_path / "base.png") == marks  # the mode scenario's push scenario: the same
    _assert_png(out)


def test_short_mode_plan_labels_each_segment_and_skips_a_missing_summary(flip, tmp_path):
    w = ModePlanWriter(BOX)
    w.push("S", 0.1)
    w.push("L", 0.1, placement="left")
    w.tumble("+x")
    w.push("S", 0.1)
    data = w.data(bottleneck=None, cost=None)  # a plan file without a search: both null
    fig, marks = plan_figure(data, flip)
    try:
        assert (marks.replacements, marks.tumbles) == (1, 1)
        labels = [t.get_text() for t in fig.axes[1].get_xticklabels()]
        assert labels == ["0:push", "1:push", "2:tumble", "3:push"]
        assert "\n" not in fig._suptitle.get_text()
    finally:
        plt.close(fig)
    plot_plan(data, flip, tmp_path / "short.png")
    _assert_png(tmp_path / "short.png")


def test_mode_plan_without_rests_still_draws(flip, tmp_path):
    """Older plan files (and pivot-only plans) have no re-placements: nothing marked, no error. A
    mode plan of pushes only is still drawn as a mode plan (top, curve and side view)."""
    w = ModePlanWriter(BOX)
    for kind in "SLS":
        w.push(kind, 0.1)
    data = w.data()
    del data["rests"]
    fig, marks = plan_figure(data, flip)
    assert len(fig.axes) == 4  # top view, z per segment, side view and the colour bar
    plt.close(fig)
    assert plot_plan(data, flip, tmp_path / "plain.png") == marks
    assert (marks.replacements, marks.tumbles) == (0, 0) and 0 < marks.footprints <= FOOTPRINT_BUDGET + 2
    _assert_png(tmp_path / "plain.png")


def test_plans_without_a_path_still_draw(paper_push, flip, tmp_path):
    unsolved = {"scenario": str(PAPER_PUSH), "solved": False, "planner": "RRTstar", "min_z": None,  # as written
                "min_margin": 0.1, "measure": "z", "bottleneck": None, "cost": None, "rests": [], "segments": []}
    check_plan(unsolved)
    assert plot_plan(unsolved, paper_push, tmp_path / "none.png") == PlotMarks(0, 0, 0)
    _assert_png(tmp_path / "none.png")
    data = {"scenario": None, "solved": False, "planner": "RRTstar", "min_z": None, "min_margin": 0.05,
            "modes": ["push", "tumble"], "start_face": "-z", "goal_face": "-x", "rests": [], "segments": []}
    assert plot_plan(data, flip, tmp_path / "none_modes.png") == PlotMarks(0, 0, 0)
    assert (tmp_path / "none_modes.png").stat().st_size > 10_000


def test_the_benchmark_figure_counts_a_run_at_z_inf_as_solved(tmp_path, monkeypatch):
    """A run whose path is resisted in every direction (z = inf) is solved: the solved fraction
    counted only finite z (a review found it)."""
    import matplotlib.axes

    from planner.outputs.figures import plot_benchmark

    curves = {}
    step = matplotlib.axes.Axes.step

    def record(self, x, y, *args, **kwargs):
        if kwargs.get("label"):
            curves[kwargs["label"]] = np.asarray(y)
        return step(self, x, y, *args, **kwargs)

    monkeypatch.setattr(matplotlib.axes.Axes, "step", record)
    finals = {"RRTConnect": [(0.1, math.inf), (0.2, 0.5), (0.3, math.nan), (0.4, 1.0)]}
    plot_benchmark("wall", {}, finals, 1.0, tmp_path / "b.png")
    assert curves["RRTConnect"][-1] == pytest.approx(0.75)
