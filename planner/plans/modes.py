"""Planning with push, tumble and pivot: the OMPL set-up over (SE2, hold) and the plan file."""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin
from ompl import base as ob

from robots.poses import pose_from_vector, pose_vector

from planner.models.modes import ModeModel, Part
from planner.scenarios.modes import ModeScenario
from planner.models.pivot import edge_ends
from planner.plugin.cost import MotionCost
from planner.plugin.planners import OPTIMIZING
from planner.plans.push import z_field, objective_of, plan_summary, run_fields
from planner.plugin.problem import Endpoints, fill_problem, planning_space, start_run
from planner.geometry import faces as fc
from planner.geometry.planar import se3
from planner.models.tumble import tumble_pose, tumble_twist
from planner.plans.forces import forces_field, limiting_field, memoized, weakest_index
from stability import ContactKind
from stability.errors import GrasplessError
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
        """The minimum z over every part of the plan, rests included (nan without a path)."""
        return min((p.z for p in self.parts), default=math.nan)

    def modes(self) -> list[str]:
        """The mode of each motion part in order (``"push"``, ``"tumble"`` or ``"pivot"``), rests left out."""
        return [p.kind for p in self.parts if p.kind != "rest"]

    def to_dict(self) -> dict[str, Any]:
        """The plan file (built once per plan: the forces at every pose take a while; a copy each call)."""
        if "_dict" not in self.__dict__:
            self.__dict__["_dict"] = self._to_dict()
        return copy.deepcopy(self.__dict__["_dict"])

    def _to_dict(self) -> dict[str, Any]:
        m = self.model
        # Per problem object, for this call only (they are let go with the memos at the end).
        self._forces, self._limiting = memoized(forces_field), memoized(limiting_field)
        segments, rests = [], []
        for part in self.parts:
            face = m.faces[part.face].face
            if part.kind == "rest":
                rests.append({"face": face.label, "pose": _pose7(m.world_pose(part.face, part.start)),
                              "z": z_field(part.z), "forces": self._forces(self._rest_problem(part), face.rotation.T)})
            elif part.kind == "push":
                segments += self._push(part)
            elif part.kind == "tumble":
                segments.append(self._tumble(part))
            else:
                segments.append(self._pivot(part))
        del self._forces, self._limiting
        sc = self.ms.base
        return {
            **run_fields(self.ms.source, self.solved, self.planner, self.optimizing, self.seed, self.planning_time_s,
                         self.first_solution_s, self.min_z, sc.min_margin, self._last_planar(segments, rests), sc.goal),
            **plan_summary(self.search, self.terms, sc.objective),
            "pieces": sc.scene.pieces.value,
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
        frame = pose_from_vector(written) * pin.SE3(self.model.faces[last.face].face.rotation, np.zeros(3)).inverse()
        r = np.asarray(frame.rotation)
        return np.array([written[0], written[1], math.atan2(r[1, 0], r[0, 0])])

    def _push(self, part: Part) -> list[dict]:
        m = self.model
        fm = m.faces[part.face]
        pm = fm.push
        placement = pm.scenario.placements[part.hold.index]
        r = fm.face.rotation.T  # face frame -> object frame
        out = []
        written = pm.poses(part.push, pm.written_step)
        profiles = pm.pose_margins(part.push, written) or [None] * len(written)  # live: z at every pose
        for segment, poses, z, profile in zip(part.push.segments, written, pm.segment_margins(part.push, written),
                                              profiles):
            twist = pm.twist(placement, segment.kind)
            problems = [pm.pose_problem(x, y, yaw, part.hold.index, segment.kind) for x, y, yaw in poses.tolist()]
            weakest = weakest_index(profile)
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
                "forces": [self._forces(problem, r) for problem in problems],
                "weakest": self._weakest(weakest, float(profile[weakest]) if profile is not None else z,
                                         problems[weakest] if problems else None, r),
            })
        return out

    def _rest_problem(self, part: Part):
        """The problem of the object alone at rest (a rest part), in the face frame."""
        return self.model.rest_problem(part.face, part.start)

    def _weakest(self, pose: int, z: float, problem, r: np.ndarray) -> dict:
        """The plan file's ``weakest``: the pose index, its z and the limiting disturbance there
        (object frame at the COM: the face frame's turned by ``r``)."""
        d = self._limiting(problem)
        return {"pose": pose, "z": z_field(z), "limiting_disturbance_in_object":
                None if d is None else np.round(np.concatenate([r @ d[:3], r @ d[3:]]), 9).tolist()}

    def _tumble(self, part: Part) -> dict:
        m = self.model
        fm = m.faces[part.face]
        t, choice = part.tumble
        r = fm.face.rotation.T
        poses = m.part_poses(part)
        target = m.faces[m.face_of[t.target]].face
        angles = m.tumble_angles(part)
        rest = fc.pose3(fm.object, (0, 0, 0), m.table_height)
        problems = [self._tumble_problem(fm, rest, t, choice, float(a)) for a in angles]
        profile = choice.profile
        low = float(profile.angles[int(np.nanargmin(profile.z))]) if np.isfinite(profile.z).any() else float(angles[0])
        weakest = int(np.argmin(np.abs(angles - low)))
        return {
            "mode": "tumble",
            "support": {"edge_in_object": (edge_ends(fm.object.shape, t.edge) @ r.T).round(9).tolist(),
                        "from_face": fm.face.label, "to_face": target.label},
            "z": z_field(part.z),
            "fingers": [{"type": "point", "control": "position", "p_in_object": (r @ f.p_in_object).round(9).tolist(),
                         "friction": f.friction} for f in choice.fingers],
            "angles_rad": angles.round(9).tolist(),  # of the poses
            "z_profile": {"angles_rad": choice.profile.angles.round(9).tolist(),
                          "z": [z_field(float(z)) for z in choice.profile.z]},
            "poses": [_pose7(p) for p in poses],
            "forces": [self._forces(problem, r) for problem in problems],
            "weakest": self._weakest(weakest, part.z, problems[weakest], r),
        }

    @staticmethod
    def _tumble_problem(fm, rest: pin.SE3, t, choice, angle: float):
        """The tumble's problem at ``angle`` [rad] in the face frame (as its z profile evaluates it)."""
        try:
            return fm.scene.contacts(tumble_pose(rest, t.edge, angle), list(choice.fingers), tumble_twist(t.edge))
        except GrasplessError:
            return None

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
        forces, torques = [], []
        least = (math.inf, 0, None)  # (z, pose index, problem) where the weakest phase reaches its z
        for phase in part.pivot.phases:
            samples = model.phase_poses(phase, m.phase_count(part, phase))
            values = np.array([v for _, v in samples])
            qs = model.phase_configurations(phase, values)
            z_phase = model.phase_margin(phase.kind, phase.angle)
            for k, value in enumerate(values.tolist()):
                found = model.problem_at(phase.key, value)
                field = self._forces(found[0], r) if found is not None else None
                forces.append(field)
                torques.append(None if field is None else model.finger_torques(
                    found[1], found[2], [q[k] for q in qs], _finger_forces(found[0], field, len(found[1]), r)))
            if z_phase < least[0] and samples:
                value = model.weakest_value(phase)  # a sample of the z profile: its problem has that z
                found = model.problem_at(phase.key, value)
                least = (z_phase, len(poses) + int(np.argmin(np.abs(values - value))),
                         None if found is None else found[0])
            start = se3(phase.start)
            phases.append({
                "kind": phase.kind if phase.kind.startswith("tilt") else "turn",
                "end": None if phase.kind.startswith("tilt") else phase.kind,
                "end_in_object": None if phase.kind.startswith("tilt") else
                (r @ model.ends_in_object[phase.kind]).round(9).tolist(),
                "angle_rad": round(float(phase.angle), 9),
                "z": z_field(z_phase),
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
            "forces": forces,
            "finger_torques": torques,  # per pose, per finger: τ = Jᵀ f of its nominal force [N·m]
            "weakest": self._weakest(least[1], least[0], least[2], r),
        }


def _finger_forces(problem, field: dict, count: int, r: np.ndarray) -> list[np.ndarray]:
    """The nominal force [N] each of the ``count`` fingers applies (the problem's finger contacts, in
    order: vertex supports of the environment may come first), from a plan file's ``forces`` (object
    frame), turned back by ``r`` into the face frame."""
    fingers = [i for i, c in enumerate(problem.contacts) if c.kind is not ContactKind.ENVIRONMENT][:count]
    by_contact = {c["contact"]: np.sum(c["forces_in_object"], axis=0) for c in field["contacts"]}
    return [r.T @ by_contact.get(f"contacts[{i}]", np.zeros(3)) for i in fingers]


def _pose7(pose: pin.SE3) -> list[float]:
    return [round(v, 9) for v in pose_vector(pose)]


def plan_modes(ms: ModeScenario, *, planner: str | None = None, time_limit: float | None = None,
               seed: int | None = None, model: ModeModel | None = None, progress: bool = False,
               strategy: str | None = None) -> ModePlan:
    """Plan with every mode of ``ms``: the best bottleneck z over the whole plan, then the cheapest
    motion keeping it (:mod:`planner.plugin.search`).

    ``planner``, ``time_limit`` [s], ``seed`` and ``strategy`` (``[objective] strategy``) override
    those of the scenario (``ms.base``). OMPL's random generator is seeded before any planner
    exists. ``model`` reuses a :class:`ModeModel` of the same scenario (its z tables take a while
    to build); ``progress`` shows progress bars (the tables' and the search's).
    """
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
    """(SE2 of the face frame x hold) space and its space information with the mode checkers of
    ``model``, within the bounds of ``ms``'s base scenario."""
    return planning_space(ob.SE2StateSpace(), ms.base, len(model.holds), model)


def mode_problem(pdef, space, si, ms: ModeScenario, model: ModeModel, keep: list) -> Endpoints:
    """Fill ``pdef``: the valid start and goal states of ``ms`` on their faces, and the stability
    objective of ``model``. ``space`` and ``si`` are from :func:`mode_space`; ``keep`` holds the
    OMPL states."""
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
