"""Plan pictures: re-placements and tumbles marked and counted, readable for 50-segment plans."""

from __future__ import annotations

import math
import tomllib
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from planner import load_scenario
from planner.geometry import dubins
from planner.plans.push import Plan, PlanSegment
from planner.plans.plot import (FOOTPRINT_BUDGET, FOOTPRINT_SPACING, TICK_LABELS_UP_TO, PlotMarks, classify_rests, mode_plan_figure, plan_figure, plot_mode_plan, plot_plan)
from planner.models.push import KINDS, PushModel

ROOT = Path(__file__).resolve().parent.parent
PAPER_PUSH = ROOT / "examples" / "scenarios" / "paper_push.toml"
#: The flip_then_push box [m].
BOX = np.array([[sx * 0.08, sy * 0.06, sz * 0.04] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)])
COST = {"length_m": 3.21, "turning_rad": 4.5, "replacements": 5, "tumbles": 2, "pivot_phases": 0, "total": 17.9}


# --- synthetic push plan ----------------------------------------------------------------------------


@pytest.fixture(scope="module")
def push_model() -> PushModel:
    """paper_push with a pusher placement centred on each side face, so that re-placements change it."""
    document = tomllib.loads(PAPER_PUSH.read_text())
    document["pusher"]["placements"] = "auto"
    return PushModel(load_scenario(document, name=str(PAPER_PUSH)))


def push_plan(model: PushModel, n_segments: int = 50, replace_every: int = 4) -> Plan:
    """A plan of ``n_segments`` Dubins segments of a random walk through the bounds (gentle turns,
    steering back to the middle near the edges); the placement changes (pusher re-placed at rest)
    at every ``replace_every``-th leg."""
    sc = model.scenario
    result = Plan(sc, model, True, True, "synthetic", True, 1.0, 0)
    rng = np.random.default_rng(7)
    middle = sc.bounds.mean(axis=1)
    placement, pose = 0, np.array([0.0, 0.0, model.heading(0.0, 0)])
    leg = 0
    while len(result.segments) < n_segments:
        leg += 1
        new = (placement + 1) % len(sc.placements) if leg % replace_every == 0 else placement
        replaced = new != placement
        if replaced:
            result.rests.append((np.array([pose[0], pose[1], model.yaw(pose[2], placement)]), model.z_rest))
            # The object does not move while the pusher moves: the same yaw, the new heading.
            pose = np.array([pose[0], pose[1], model.yaw(pose[2], placement) + sc.placements[new].heading_offset])
            placement = new
        # A chord turned by at most 1 rad from the heading, to an end turned as much again: one
        # gentle arc (Dubins fills it in with the turning radius and a line).
        turn = rng.uniform(-0.5, 0.5)
        ahead = pose[:2] + 4.0 * np.array([math.cos(pose[2] + turn), math.sin(pose[2] + turn)])
        if np.any(np.abs(ahead - middle) > np.ptp(sc.bounds, axis=1) / 2 - 3.0):  # steer back to the middle
            turn = float(np.clip(math.remainder(math.atan2(*(middle - pose[:2])[::-1]) - pose[2], 2 * math.pi), -1, 1))
        chord = pose[2] + turn
        goal = np.array([*(pose[:2] + 4.0 * np.array([math.cos(chord), math.sin(chord)])), chord + turn])
        segments = dubins.shortest_path(pose, goal, model.radius)
        samples = dubins.sample(pose, segments, model.radius, sc.collision_step)
        for k, (seg, poses) in enumerate(zip(segments, samples)):
            if len(result.segments) == n_segments:
                break
            offset = sc.placements[placement].heading_offset
            result.segments.append(PlanSegment(
                seg.kind, placement, float(model.z_push[placement, KINDS.index(seg.kind)]), seg.length,
                model.twist(sc.placements[placement], seg.kind), poses - [0, 0, offset], replaced and k == 0))
        pose = samples[-1][-1] if samples else pose
    # Rests after the last kept segment never happened.
    result.rests = result.rests[:sum(s.replaced for s in result.segments)]
    return result


# --- synthetic multi-mode plan file ---------------------------------------------------------------------


def _pose7(centre: np.ndarray, rotation: np.ndarray) -> list[float]:
    return [*map(float, centre), *map(float, Rotation.from_matrix(rotation).as_quat())]


def _rz(yaw: float) -> np.ndarray:
    return Rotation.from_euler("z", yaw).as_matrix()


class ModePlanWriter:
    """Builds a plan-file dict as :meth:`planner.plans.modes.ModePlan.to_dict` writes it: push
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


def _assert_png(path: Path) -> None:
    assert path.is_file()
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert path.stat().st_size > 30_000  # a drawn figure, not an empty canvas


# --- tests ------------------------------------------------------------------------------------------


def test_synthetic_plans_are_what_the_tests_claim(push_model):
    plan = push_plan(push_model)
    assert len(plan.segments) == 50 and sum(s.replaced for s in plan.segments) == len(plan.rests) >= 3
    data = mode_plan_data()
    assert len(data["segments"]) == 49 and [s["mode"] for s in data["segments"]].count("tumble") == 2
    assert len(data["rests"]) == 9


def test_push_plan_marks_each_replacement(push_model, tmp_path):
    plan = push_plan(push_model)
    expected = sum(s.replaced for s in plan.segments)
    fig, marks = plan_figure(plan, {**plan.to_dict(), "cost": COST, "bottleneck": {"z": 0.264, "certified": True}})
    try:
        top, curve = fig.axes[:2]
        assert marks == PlotMarks(expected, 0, marks.footprints)
        assert _markers(fig, "replacement") == expected
        assert _numbers(fig, "replacement") == [str(k) for k in range(1, expected + 1)]
        assert _markers(fig, "replacement-curve") == expected  # also along the z curve
        assert f"re-placements: {expected}" in _legend(top)
        # each re-placement marker sits where its segment starts
        line = next(line for line in top.lines if line.get_gid() == "replacement")
        starts = np.array([s.poses[0][:2] for s in plan.segments if s.replaced])
        np.testing.assert_allclose(np.column_stack([line.get_xdata(), line.get_ydata()]), starts)
        # readable: a bounded number of footprints, not 6 per segment
        assert marks.footprints == _footprints(top) <= FOOTPRINT_BUDGET + expected + 2
        assert marks.footprints < 6 * len(plan.segments)
        title = fig._suptitle.get_text()
        assert "min z 0.264 (certified)" in title and "re-placements 5" in title and "tumbles 2" in title
        assert "length 3.21 m" in title and "turning 4.5 rad" in title
    finally:
        plt.close(fig)
    out = tmp_path / "push.png"
    assert plot_plan(plan, out) == marks
    _assert_png(out)


def test_footprints_keep_their_spacing_and_budget(push_model):
    """Short plans: footprints about FOOTPRINT_SPACING object sizes apart; long ones: at most the budget."""
    size = float(np.ptp(push_model.scenario.object.shape.vertices[:, :2], axis=0).min())
    for n_segments in (10, 200):
        plan = push_plan(push_model, n_segments=n_segments)
        length = sum(float(np.linalg.norm(np.diff(s.poses[:, :2], axis=0), axis=1).sum()) for s in plan.segments)
        fig, marks = plan_figure(plan, {})
        plt.close(fig)
        spread = min(FOOTPRINT_BUDGET, 1 + math.ceil(length / (FOOTPRINT_SPACING * size)))
        assert spread - 1 <= marks.footprints <= spread + marks.replacements + 2, (n_segments, marks)
    assert spread == FOOTPRINT_BUDGET  # the 200-segment plan is long enough for the budget to bind


def test_push_plan_without_summary_or_replacements(push_model, tmp_path):
    plan = push_plan(push_model, n_segments=8, replace_every=10**6)
    assert not plan.rests
    fig, marks = plan_figure(plan, {})
    try:
        assert marks.replacements == 0 and _markers(fig, "replacement") == 0
        assert "re-placements: 0" in _legend(fig.axes[0])
        assert "\n" not in fig._suptitle.get_text()  # no summary line without cost / bottleneck
    finally:
        plt.close(fig)
    out = tmp_path / "short.svg"
    plot_plan(plan, out, "svg")
    assert out.stat().st_size > 10_000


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


def test_mode_plan_marks_each_replacement_and_tumble(tmp_path):
    data = mode_plan_data(cost=COST, bottleneck={"z": 0.12, "certified": False})
    fig, marks = mode_plan_figure(data, BOX)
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
    assert plot_mode_plan(data, BOX, out) == marks
    _assert_png(out)


def test_short_mode_plan_labels_each_segment_and_skips_a_missing_summary(tmp_path):
    w = ModePlanWriter(BOX)
    w.push("S", 0.1)
    w.push("L", 0.1, placement="left")
    w.tumble("+x")
    w.push("S", 0.1)
    data = w.data(bottleneck=None, cost=None)  # a plan file without a search: both null
    fig, marks = mode_plan_figure(data, BOX)
    try:
        assert (marks.replacements, marks.tumbles) == (1, 1)
        labels = [t.get_text() for t in fig.axes[1].get_xticklabels()]
        assert labels == ["0:push", "1:push", "2:tumble", "3:push"]
        assert "\n" not in fig._suptitle.get_text()
    finally:
        plt.close(fig)
    plot_mode_plan(data, BOX, tmp_path / "short.png")
    _assert_png(tmp_path / "short.png")


def test_mode_plan_without_rests_still_draws(tmp_path):
    """Older plan files (and pivot-only plans) have no re-placements: nothing marked, no error."""
    w = ModePlanWriter(BOX)
    for kind in "SLS":
        w.push(kind, 0.1)
    data = w.data()
    del data["rests"]
    marks = plot_mode_plan(data, BOX, tmp_path / "plain.png")
    assert (marks.replacements, marks.tumbles) == (0, 0) and 0 < marks.footprints <= FOOTPRINT_BUDGET + 2
    _assert_png(tmp_path / "plain.png")


def test_plans_without_a_path_still_draw(push_model, tmp_path):
    unsolved = Plan(push_model.scenario, push_model, False, False, "RRTstar", True, 1.0, 0)
    assert plot_plan(unsolved, tmp_path / "none.png") == PlotMarks(0, 0, 0)
    _assert_png(tmp_path / "none.png")
    data = {"scenario": None, "solved": False, "planner": "RRTstar", "min_z": None, "min_margin": 0.05,
            "start_face": "-z", "goal_face": "-x", "rests": [], "segments": []}
    assert plot_mode_plan(data, BOX, tmp_path / "none_modes.png") == PlotMarks(0, 0, 0)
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
