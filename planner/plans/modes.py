"""Planning with push, tumble and pivot: the OMPL set-up over (SE2, hold) and the plan file."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from ompl import base as ob

from robots.poses import pose_vector

from planner.models.modes import ModeModel, Part
from planner.scenarios.modes import ModeScenario
from planner.models.pivot import edge_ends
from planner.plugin.cost import MotionCost
from planner.plugin.planners import OPTIMIZING
from planner.plans.push import POSES_PER_STEP, z_field, objective_of, plan_summary, run_fields
from planner.plugin.problem import Endpoints, fill_problem, planning_space, start_run
from planner.geometry.planar import se3
from planner.plugin.search import SearchResult, search


@dataclass
class ModePlan:
    """The result of :func:`plan_modes`; :meth:`to_dict` is the plan file."""

    ms: ModeScenario
    model: ModeModel
    solved: bool
    planner: str
    optimizing: bool
    planning_time_s: float
    seed: int
    first_solution_s: float = math.nan
    parts: list[Part] = field(default_factory=list)
    search: SearchResult | None = None  # how the path was found (bottleneck, thresholds, costs)
    terms: MotionCost = MotionCost()  # the motion-cost terms of the plan

    @property
    def min_z(self) -> float:
        return min((p.z for p in self.parts), default=math.nan)

    def modes(self) -> list[str]:
        return [p.kind for p in self.parts if p.kind != "rest"]

    def to_dict(self) -> dict[str, Any]:
        m = self.model
        segments, rests = [], []
        for part in self.parts:
            face = m.faces[part.face].face
            if part.kind == "rest":
                rests.append({"face": face.label, "pose": _pose7(m.world_pose(part.face, part.start)),
                              "z": z_field(part.z)})
            elif part.kind == "push":
                segments += self._push(part)
            elif part.kind == "tumble":
                segments.append(self._tumble(part))
            else:
                segments.append(self._pivot(part))
        sc = self.ms.base
        return {
            **run_fields(self.ms.source, self.solved, self.planner, self.optimizing, self.seed, self.planning_time_s,
                         self.first_solution_s, self.min_z, sc.min_margin, self._last_planar(segments, rests), sc.goal),
            **plan_summary(self.search, self.terms, sc.objective),
            "modes": list(self.ms.modes),
            "start_face": self.ms.start_face.label,
            "goal_face": self.ms.goal_face.label,
            "faces": {fm.face.label: {"rest_z": z_field(fm.z_rest), "notes": fm.notes} for fm in m.faces},
            "rests": rests,
            "segments": segments,
        }

    def _last_planar(self, segments: list[dict], rests: list[dict]) -> np.ndarray | None:
        """(x, y, yaw) of the goal face's frame at the last written pose (None without a plan)."""
        if not self.parts:
            return None
        last = self.parts[-1]
        written = segments[-1]["poses"][-1] if last.kind != "rest" or not rests else rests[-1]["pose"]
        x, y, z, qx, qy, qz, qw = written
        world_t_object = pin.SE3(pin.Quaternion(qw, qx, qy, qz).toRotationMatrix(), np.array([x, y, z]))
        frame = world_t_object * pin.SE3(self.model.faces[last.face].face.rotation, np.zeros(3)).inverse()
        r = np.asarray(frame.rotation)
        return np.array([x, y, math.atan2(r[1, 0], r[0, 0])])

    def _push(self, part: Part) -> list[dict]:
        m = self.model
        fm = m.faces[part.face]
        pm = fm.push
        placement = pm.scenario.placements[part.hold.index]
        r = fm.face.rotation.T  # face frame -> object frame
        out = []
        written = pm.poses(part.push, pm.scenario.collision_step / POSES_PER_STEP)
        profiles = pm.pose_margins(part.push, written) or [None] * len(written)  # live: z at every pose
        for segment, poses, z, profile in zip(part.push.segments, written, pm.segment_margins(part.push, written),
                                              profiles):
            twist = pm.twist(placement, segment.kind)
            out.append({
                "mode": "push",
                "support": {"face": fm.face.label},
                "kind": {"S": "straight", "L": "left", "R": "right"}[segment.kind],
                "z": z_field(z),
                **({} if profile is None else {"pose_z": [z_field(float(v)) for v in profile]}),
                "length_m": round(segment.length, 9),
                "pusher": {"placement": placement.name, "type": placement.kind,
                           "points_in_object": (placement.points_in_object @ r.T).round(9).tolist(),
                           "normal_in_object": (r @ placement.normal_in_object).round(9).tolist()},
                "twist_in_object": np.concatenate([r @ twist[:3], r @ twist[3:]]).round(12).tolist(),
                "poses": [_pose7(m.world_pose(part.face, p)) for p in poses],
            })
        return out

    def _tumble(self, part: Part) -> dict:
        m = self.model
        fm = m.faces[part.face]
        t, choice = part.tumble
        r = fm.face.rotation.T
        poses = m.part_poses(part)
        target = m.faces[m.face_of[t.target]].face
        return {
            "mode": "tumble",
            "support": {"edge_in_object": (edge_ends(fm.object.shape, t.edge) @ r.T).round(9).tolist(),
                        "from_face": fm.face.label, "to_face": target.label},
            "z": z_field(part.z),
            "fingers": [{"type": "point", "control": "position", "p_in_object": (r @ f.p_in_object).round(9).tolist(),
                         "friction": f.friction} for f in choice.fingers],
            "angles_rad": m.tumble_angles(part).round(9).tolist(),  # of the poses
            "z_profile": {"angles_rad": choice.profile.angles.round(9).tolist(),
                          "z": [z_field(float(z)) for z in choice.profile.z]},
            "poses": [_pose7(p) for p in poses],
        }

    def _pivot(self, part: Part) -> dict:
        m = self.model
        fm = m.faces[part.face]
        model = fm.pivots[part.hold.index]
        r = fm.face.rotation.T
        phases, poses = [], []
        fingers = [{"robot": f.robot, "control": f.control, "face": f.face,
                    "p_in_object": (r @ p).round(9).tolist(), "joint_names": list(mf.model.names[1:]),
                    "q": [], "torque_per_phase": []}
                   for f, (p, _), mf in zip(model.fingers, model.contacts, model.fingers_models)]
        for phase in part.pivot.phases:
            samples = model.phase_poses(phase, m.phase_count(part, phase))
            values = np.array([v for _, v in samples])
            qs = model.phase_configurations(phase, values)
            start = se3(phase.start)
            phases.append({
                "kind": phase.kind if phase.kind.startswith("tilt") else "turn",
                "end": None if phase.kind.startswith("tilt") else phase.kind,
                "end_in_object": None if phase.kind.startswith("tilt") else
                (r @ model.ends_in_object[phase.kind]).round(9).tolist(),
                "angle_rad": round(float(phase.angle), 9),
                "z": z_field(model.phase_margin(phase.kind, phase.angle)),
                "first_pose": len(poses),
                "finger_bases": [_pose7(start * mf.base) for mf in model.fingers_models],
            })
            poses += [_pose7(m.world_pose(part.face, None, pose)) for pose, _ in samples]
            for i, f in enumerate(fingers):
                f["q"] += [q.round(9).tolist() for q in qs[i]]
                torque = model.torques[phase.key][i]
                f["torque_per_phase"].append(None if torque is None else np.asarray(torque).round(9).tolist())
        return {
            "mode": "pivot",
            "support": {"face": fm.face.label,
                        "edge_in_object": (np.array([model.ends_in_object["A"], model.ends_in_object["B"]]) @ r.T)
                        .round(9).tolist()},
            "z": z_field(part.z),
            "length_m": round(part.pivot.length, 9),
            "tilt_rad": model.tilt,
            "phases": phases,
            "fingers": fingers,
            "poses": poses,
        }


def _pose7(pose: pin.SE3) -> list[float]:
    return [round(v, 9) for v in pose_vector(pose)]


def plan_modes(ms: ModeScenario, *, planner: str | None = None, time_limit: float | None = None,
               seed: int | None = None, model: ModeModel | None = None, progress: bool = False,
               strategy: str | None = None) -> ModePlan:
    """Plan with every mode of ``ms``: the best bottleneck z over the whole plan, then the cheapest
    motion keeping it (:mod:`planner.plugin.search`)."""
    sc = ms.base
    name = sc.planner if planner is None else planner
    limit = sc.time if time_limit is None else float(time_limit)
    seed = sc.seed if seed is None else int(seed)
    settings = objective_of(sc.objective, strategy)
    start_run(limit, seed, name)
    model = ModeModel(ms, progress) if model is None else model
    space, si = mode_space(ms, model)
    pdef = ob.ProblemDefinition(si)
    keep: list = []  # OMPL states must outlive the problem definition
    ends = mode_problem(pdef, space, si, ms, model, keep)
    found = search(si, space, pdef, ends, model, settings, name, limit, sc.range, progress)
    solved = found.states is not None
    result = ModePlan(ms, model, solved, name, name in OPTIMIZING, found.elapsed_s, seed, found.first_solution_s,
                      search=found)
    try:
        if solved:
            for a, b in zip(found.states, found.states[1:]):
                result.parts += list(model.motion(a, b).parts)
            result.terms = found.terms
    finally:
        model.threshold = 0.0
    return result


def mode_space(ms: ModeScenario, model: ModeModel) -> tuple:
    """(SE2 of the face frame x hold) space and its space information with the mode checkers."""
    return planning_space(ob.SE2StateSpace(), ms.base, len(model.holds), model)


def mode_problem(pdef, space, si, ms: ModeScenario, model: ModeModel, keep: list) -> Endpoints:
    """Fill ``pdef``: the valid start and goal states on their faces, and the stability objective."""
    sc = ms.base
    # OMPL's SE2 distance is |dxy| + 0.5 |dyaw|: this threshold bounds both tolerances.
    return fill_problem(pdef, space, si, model, keep,
                        start=(sc.start, _entries(model, sc.start, ms.start_face),
                        f"Expected a start pose on face {ms.start_face.label!r} where the object is free and some "
                        f"hold is usable, got none ({_notes(model, ms.start_face.index)})"),
                 goal=(sc.goal, _entries(model, sc.goal, ms.goal_face),
                       f"Expected a goal pose on face {ms.goal_face.label!r} where the object is free and some "
                       f"hold is usable, got none ({_notes(model, ms.goal_face.index)})"),
                 threshold=min(sc.position_tolerance, 0.5 * sc.yaw_tolerance))

def _notes(model: ModeModel, face_index: int) -> str:
    fm = model.faces[model.face_of[face_index]]
    return "; ".join(fm.notes) or "no hold is collision-free there"


def _entries(model: ModeModel, pose: np.ndarray, face) -> list[tuple[int, float]]:
    """(hold index, yaw) of every hold on ``face``."""
    k = model.face_of[face.index]
    return [(h, float(pose[2])) for h, hold in enumerate(model.holds) if hold.face == k]
