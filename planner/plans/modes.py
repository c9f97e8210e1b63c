"""The plan file of a multi-mode plan: its run, objective and cost, the faces, the rests and the
segments (pushes, tumbles, pivots) with their poses, forces and weakest pose."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from robots.poses import pose7, pose_from_vector
from stability import ContactKind
from stability.errors import GrasplessError
from stability.result import z_to_json

from planner.geometry import faces as fc
from planner.geometry.planar import se3
from planner.geometry.edges import edge_ends, tumble_pose, tumble_twist
from planner.models.modes import Part
from planner.models.tumble import live_problem
from planner.plans.fields import plan_summary, run_fields
from planner.plans.forces import forces_field, limiting_field, memoized, weakest_index
from planner.plans.push import KIND_NAMES


def plan_file(plan) -> dict[str, Any]:
    """The plan file of the multi-mode ``plan`` (a :class:`planner.plans.plan.Plan`): the run, the
    objective and its cost, the faces, the rests and the segments (pushes, tumbles, pivots) with
    their poses, forces and weakest pose."""
    return _Writer(plan).plan_file()


class _Writer:
    """The plan file of one multi-mode plan; the forces are computed once per problem object."""

    def __init__(self, plan):
        self.plan, self.model, self.ms, self.parts = plan, plan.model, plan.scenario, plan.parts

    def plan_file(self) -> dict[str, Any]:
        """The plan file (see :func:`plan_file`)."""
        m = self.model
        # Per problem object, for this call only (they are let go with the memos at the end).
        self._forces, self._limiting = memoized(forces_field), memoized(limiting_field)
        segments, rests = [], []
        for part in self.parts:
            face = m.faces[part.face].face
            if part.kind == "rest":
                rests.append({"face": face.label, "pose": pose7(m.world_pose(part.face, part.start)),
                              "z": z_to_json(part.z),
                              "forces": self._forces(self._rest_problem(part), face.rotation.T)})
            elif part.kind == "push":
                segments += self._push(part)
            elif part.kind == "tumble":
                segments.append(self._tumble(part))
            else:
                segments.append(self._pivot(part))
        del self._forces, self._limiting
        sc = self.ms.base
        return {
            **run_fields(self.plan, self._last_planar(segments, rests), sc.goal),
            **plan_summary(self.plan.search, self.plan.terms, sc.objective),
            "pieces": sc.scene.pieces.value,
            "modes": list(self.ms.modes),
            "start_face": self.ms.start_face.label,
            "goal_face": self.ms.goal_face.label,
            "faces": {fm.face.label: {"rest_z": z_to_json(fm.z_rest), "notes": fm.notes} for fm in m.faces},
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
                "kind": KIND_NAMES[segment.kind],
                "z": z_to_json(z),
                **({} if profile is None else {"pose_z": [z_to_json(float(v)) for v in profile]}),
                "length_m": round(segment.length, 9),
                "pusher": {"placement": placement.name, "type": placement.kind,
                           "points_in_object": (placement.points_in_object @ r.T).round(9).tolist(),
                           "normal_in_object": (r @ placement.normal_in_object).round(9).tolist()},
                "twist_in_object": np.concatenate([r @ twist[:3], r @ twist[3:]]).round(12).tolist(),
                "poses": [pose7(m.world_pose(part.face, p)) for p in poses],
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
        return {"pose": pose, "z": z_to_json(z), "limiting_disturbance_in_object":
                None if d is None else np.round(np.concatenate([r @ d[:3], r @ d[3:]]), 9).tolist()}

    def _tumble(self, part: Part) -> dict:
        m = self.model
        fm = m.faces[part.face]
        t, choice = part.tumble
        r = fm.face.rotation.T
        poses = m.part_poses(part)
        target = m.faces[m.face_of[t.target]].face
        angles = m.tumble_angles(part)
        if part.live is not None:  # its own poses and twists in the whole scene, as its z was evaluated
            scene = m.whole_scene(part.face)
            problems = [live_problem(scene, part.live, choice.fingers, float(a)) for a in angles]
        else:
            rest = fc.pose3(fm.object, (0, 0, 0), m.table_height)
            problems = [self._tumble_problem(fm, rest, t, choice, float(a)) for a in angles]
        profile = choice.profile
        low = float(profile.angles[int(np.nanargmin(profile.z))]) if np.isfinite(profile.z).any() else float(angles[0])
        weakest = int(np.argmin(np.abs(angles - low)))
        return {
            "mode": "tumble",
            "support": {"edge_in_object": (edge_ends(fm.object.shape, t.edge) @ r.T).round(9).tolist(),
                        "from_face": fm.face.label, "to_face": target.label},
            "z": z_to_json(part.z),
            "fingers": [{"type": "point", "control": "position", "p_in_object": (r @ f.p_in_object).round(9).tolist(),
                         "friction": f.friction} for f in choice.fingers],
            "angles_rad": angles.round(9).tolist(),  # of the poses
            "z_profile": {"angles_rad": choice.profile.angles.round(9).tolist(),
                          "z": [z_to_json(float(z)) for z in choice.profile.z]},
            "poses": [pose7(p) for p in poses],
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
        """A pivot motion of the plan file: its phases, fingers (joint angles at every pose, torques
        per phase), poses, forces and finger torques at each, and its weakest pose."""
        fm = self.model.faces[part.face]
        model = fm.pivots[part.hold.index]
        r = fm.face.rotation.T
        walk = _PivotWalk(fingers=[{"robot": f.robot, "control": f.control, "face": f.face,
                                    "p_in_object": (r @ p).round(9).tolist(), "joint_names": list(mf.model.names[1:]),
                                    "q": [], "torque_per_phase": []}
                                   for f, (p, _), mf in zip(model.fingers, model.contacts, model.fingers_models)])
        live = part.live_phases or (None,) * len(part.pivot.phases)
        for phase, lp in zip(part.pivot.phases, live):
            self._pivot_phase(part, model, phase, r, walk, lp)
        return {
            "mode": "pivot",
            "support": {"face": fm.face.label,
                        "edge_in_object": (np.array([model.ends_in_object["A"], model.ends_in_object["B"]]) @ r.T)
                        .round(9).tolist()},
            "z": z_to_json(part.z),
            "length_m": round(part.pivot.length, 9),
            "tilt_rad": model.tilt,
            "phases": walk.phases,
            "fingers": walk.fingers,
            "poses": walk.poses,
            "forces": walk.forces,
            "finger_torques": walk.torques,  # per pose, per finger: τ = Jᵀ f of its nominal force [N·m]
            "weakest": self._weakest(walk.least[1], walk.least[0], walk.least[2], r),
        }

    def _pivot_phase(self, part: Part, model, phase, r: np.ndarray, walk: _PivotWalk, live=None) -> None:
        """Add the pivot ``phase`` of ``part`` (its pivot ``model``; ``r`` turns the face frame into the
        object's) to ``walk``: its poses, forces, torques, the fingers' joint angles, the phase entry
        and, if it is the weakest so far, where it reaches its z. ``live``: the phase evaluated in
        the whole scene (:class:`planner.models.pivot_live.LivePhase`), whose problems and z are
        written; None: the table's."""
        samples = model.phase_poses(phase, self.model.phase_count(part, phase))
        values = np.array([v for _, v in samples])
        qs = model.phase_configurations(phase, values)
        problem_at = model.problem_at if live is None else lambda key, value: live.problem(value)
        z_phase = model.phase_margin(phase.kind, phase.angle) if live is None else live.margin(phase.angle)
        for k, value in enumerate(values.tolist()):
            found = problem_at(phase.key, value)
            field = self._forces(found[0], r) if found is not None else None
            walk.forces.append(field)
            walk.torques.append(None if field is None else model.finger_torques(
                found[1], found[2], [q[k] for q in qs], _finger_forces(found[0], field, len(found[1]), r)))
        if z_phase < walk.least[0] and samples:
            # a sample of the z profile: its problem has that z
            value = model.weakest_value(phase) if live is None else live.weakest_value(phase.angle)
            found = problem_at(phase.key, value)
            walk.least = (z_phase, len(walk.poses) + int(np.argmin(np.abs(values - value))),
                          None if found is None else found[0])
        tilt = phase.kind.startswith("tilt")
        walk.phases.append({
            "kind": phase.kind if tilt else "turn",
            "end": None if tilt else phase.kind,
            "end_in_object": None if tilt else (r @ model.ends_in_object[phase.kind]).round(9).tolist(),
            "angle_rad": round(float(phase.angle), 9),
            "z": z_to_json(z_phase),
            "first_pose": len(walk.poses),
            "finger_bases": [pose7(se3(phase.start) * mf.base) for mf in model.fingers_models],
        })
        walk.poses += [pose7(self.model.world_pose(part.face, None, pose)) for pose, _ in samples]
        for i, f in enumerate(walk.fingers):
            f["q"] += [q.round(9).tolist() for q in qs[i]]
            torque = model.torques[phase.key][i]
            f["torque_per_phase"].append(None if torque is None else np.asarray(torque).round(9).tolist())


@dataclass
class _PivotWalk:
    """A pivot motion's plan-file lists as its phases are written: ``least`` is (z, pose index,
    problem) where the weakest phase reaches its z."""

    fingers: list[dict]
    phases: list[dict] = field(default_factory=list)
    poses: list = field(default_factory=list)
    forces: list = field(default_factory=list)
    torques: list = field(default_factory=list)
    least: tuple = (math.inf, 0, None)


def _finger_forces(problem, field: dict, count: int, r: np.ndarray) -> list[np.ndarray]:
    """The nominal force [N] each of the ``count`` fingers applies (the problem's finger contacts, in
    order: vertex supports of the environment may come first), from a plan file's ``forces`` (object
    frame), turned back by ``r`` into the face frame."""
    fingers = [i for i, c in enumerate(problem.contacts) if c.kind is not ContactKind.ENVIRONMENT][:count]
    by_contact = {c["contact"]: np.sum(c["forces_in_object"], axis=0) for c in field["contacts"]}
    return [r.T @ by_contact.get(f"contacts[{i}]", np.zeros(3)) for i in fingers]
