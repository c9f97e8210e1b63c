"""Multi-mode planning: push, tumble and pivot, with the mode sequence searched by OMPL.

A state is a planar pose ``(x, y, yaw)`` of a face frame (see :mod:`planner.geometry.faces`) and a *hold*:
a (face, push placement) or a (face, pivot edge). OMPL plans over
``compound(SE2, Discrete(holds))``; the motion between two states is

- the same face: a re-placement at rest if the hold changes, then a push (Dubins, as in
  :mod:`planner.models.push`) or a pivot motion (turn, walk, turn, as in :mod:`planner.models.pivot`);
- adjacent faces: a tumble about the shared edge, either at the first state and then the
  continuous motion on the new face, or the continuous motion on the old face to the pose that
  tumbles onto the second state (of those collision-free and in bounds, the larger minimum z);

with a rest (the object alone, z > 0) before and after every tumble and at every change of
hold. The sequence of modes is whatever the tree finds; nothing is fixed per scenario.

With ``stability = "live"`` (terrain: ramps, platforms, walls, friction patches), pushes are
:class:`planner.models.live.LiveStabilityModel` s (z at every sampled pose on whatever supports
the object) and a rest's z is evaluated at its pose in the whole scene. Tumbles and pivots keep
their tables on open flat table, where they are exact (the problem in the face frame is the same
at every planar pose there: the same supports, gravity, twist and finger kinematics): the same
numbers as without live stability. Where an obstacle or a friction patch is within the object's
reach, a tumble is evaluated live (:meth:`ModeModel.live_tumble`,
:func:`planner.models.tumble.live_tumble`): from the object's settled pose there (tilted on a
ramp), turning about its edge and then about each contact it tips onto (a platform's corner), z
at the profile's angles from the scene's own contacts (supports with their μ, the tumble's
fingers), landing where it must rest as the planner's own settled pose on the target face
(else refused); cached exactly per (face, edge, planar pose). A pivot's phases are evaluated
live there too (:meth:`ModeModel.live_pivot`, :mod:`planner.models.pivot_live`): at each phase's
own start, from the supports the whole scene finds (a patch's μ, a wall within the contact
tolerance) with the fingers moved with the phase; a sample whose supports are the table's keeps
the table's z. Pivots must start resting flat on the table: on a ramp or a platform they are
refused (z -inf), and the turn-walk-turn is still the one the tables steer.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field

import coal
import numpy as np
import pinocchio as pin
from ompl import base as ob
from tqdm import tqdm

import robots
import stability
from robots.scene_file import nested
from robots.terrain import up_to
from stability.cache import BoundedCache
from stability.errors import GrasplessError

from planner.geometry import faces as fc
from planner.geometry.planar import compose, inverse, se3
from planner.models.live import WRITTEN_RESERVE, LiveStabilityModel, open_boxes, open_mask
from planner.geometry.edges import edge_frame
from planner.models.pivot import Phase, PivotModel, PivotMotion, pivot_models, signature
from planner.models.pivot_live import LivePhase, on_table
from planner.models.push import Motion, PushModel, distinct_levels, z_text
from planner.models.tumble import (LiveTumble, TumbleChoice, candidate_fingers, choose_fingers, live_tumble,
                                   tumble_pose)
from planner.plugin.cost import MotionCost, path_cost
from planner.plugin.model import Endpoints, MarginModel, RunContext, discrete_space, margin_of
from planner.scenarios.modes import ModeScenario
from planner.scenarios.push import check_prism, pusher_placements


#: Motions and rests kept (exact caches: emptied when full).
MOTION_CACHE = REST_CACHE = 200_000
#: Live tumbles kept (exact cache: the face, the edge and the planar pose's floats).
TUMBLE_CACHE = 50_000
#: Live pivot phases kept (exact cache: the face, the edge, the phase's kind and its start's floats).
PIVOT_CACHE = 50_000
#: A live tumble's landing and the target state are the same pose within this [m, rad].
LANDING_TOL = 1e-9


@dataclass(frozen=True)
class Hold:
    """What holds the object on a face between rests: a push placement or a pivot edge."""

    face: int  # index into ModeModel.faces
    mode: str  # "push" or "pivot"
    index: int  # placement index (push) or edge index (pivot)


@dataclass
class FaceModes:
    """Everything the planner needs on one face."""

    face: fc.Face
    object: robots.RigidObject  # in the face frame
    scene: robots.Scene  # the face frame on the table alone
    z_rest: float
    push: PushModel | None = None
    pivots: list[PivotModel] = field(default_factory=list)
    tumbles: list[tuple[fc.Tumble, TumbleChoice]] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)  # why a mode is not available here


@dataclass(frozen=True)
class Part:
    """One piece of a motion: ``kind`` "rest", "push", "pivot" or "tumble" on ``face``."""

    kind: str
    face: int
    z: float
    start: np.ndarray  # planar pose where it starts
    end: np.ndarray
    hold: Hold | None = None
    push: Motion | None = None
    pivot: PivotMotion | None = None
    tumble: tuple[fc.Tumble, TumbleChoice] | None = None
    live: LiveTumble | None = None  # a tumble evaluated in the whole scene (terrain; see ModeModel.live_tumble)
    # a pivot's phases evaluated in the whole scene (None: the table's; see ModeModel.live_pivot), per phase
    live_phases: tuple[LivePhase | None, ...] | None = None


@dataclass(frozen=True)
class ModeMotion:
    """The motion a plan executes between two states: ``margin`` its minimum z, ``valid`` whether
    it keeps ``margin >= min_margin``, ``margin > 0``, ``margin >=`` the model's threshold and is
    free of collisions and in bounds; ``terms`` its motion-cost terms."""

    parts: tuple[Part, ...]
    margin: float
    valid: bool
    terms: MotionCost = MotionCost(math.inf)


class ModeModel(MarginModel):
    """z of every mode on every face, collision checks, and the motion semantics (margin model).

    ``ms``: the mode scenario (its base scenario, the modes and their settings); ``progress``: show
    a progress bar while the z tables are built.
    """

    def __init__(self, ms: ModeScenario, progress: bool = False):
        self.ms = ms
        sc = ms.base
        self.table_height = sc.environment.table.height
        self.all_faces = fc.faces(sc.object.shape)
        # The tables' scene: the table alone, one μ (with live stability they hold on open ground only).
        table = dataclasses.replace(sc.environment.table, patches=())
        table_only = robots.Environment(table, (), sc.environment.gravity)
        self.faces: list[FaceModes] = []
        # signature -> (choice, its finger points in the edge's frame): shared by congruent edges of any face
        tumble_cache: dict[tuple, tuple[TumbleChoice, list[np.ndarray]]] = {}
        bar = tqdm(self.all_faces, desc="z tables", unit="face", disable=None if progress else True, leave=False)
        for face in bar:
            self.faces.append(self._face_modes(face, table_only, tumble_cache))
        self.holds: list[Hold] = []
        for k, fm in enumerate(self.faces):
            if fm.push is not None:
                self.holds += [Hold(k, "push", p) for p in range(len(fm.push.scenario.placements))
                               if fm.push.usable[p] and fm.push.z_hold[p] > 0]
            self.holds += [Hold(k, "pivot", j) for j in range(len(fm.pivots))]
        if not self.holds:
            notes = "; ".join(f"{fm.face.label}: {', '.join(fm.notes)}" for fm in self.faces if fm.notes)
            raise GrasplessError(f"Expected some way to move the object, got none ({notes})", "modes")
        self.face_of = {f.index: k for k, f in enumerate(self.all_faces)}
        self._planes = [o.planes() for o in sc.environment.obstacles]
        #: Live stability (terrain; see the module): then the tables' levels are not every z.
        self.live = sc.stability == "live"
        self.exact_levels = not self.live
        self.written_reserve = WRITTEN_RESERVE if self.live else 0.0
        self._open_boxes = open_boxes(sc.environment)
        # [m] The object's reach from its COM in any orientation (a tumble turns it), and the tolerance.
        self._open_reach = float(np.linalg.norm(sc.object.shape.vertices, axis=1).max()) + 2 * sc.scene.contact_tolerance
        self._rest_scenes = [dataclasses.replace(sc.scene, object=fm.object) for fm in self.faces]
        self._rests: BoundedCache[float] = BoundedCache(REST_CACHE)  # (face, x, y, yaw) -> live z at rest
        # (a, b, threshold) -> the motion: above 0, the cheapest option that keeps the threshold.
        self._cache: BoundedCache[ModeMotion] = BoundedCache(MOTION_CACHE)
        # (face, edge, x, y, yaw) -> (the live tumble, its landing's planar pose on the target or None)
        self._live_tumbles: BoundedCache[tuple[LiveTumble, np.ndarray | None]] = BoundedCache(TUMBLE_CACHE)
        self.live_tumble_evaluations = 0
        # (face, edge, phase key, x, y, yaw) -> the phase's live z (planner.models.pivot_live.LivePhase)
        self._live_phases: BoundedCache[LivePhase] = BoundedCache(PIVOT_CACHE)
        self.live_pivot_phases = 0
        self.checks = 0
        self.evaluations = 0

    def _face_modes(self, face: fc.Face, table_only: robots.Environment, tumble_cache: dict) -> FaceModes:
        """z at rest on ``face``, its push model, its pivot models and its tumbles (their finger points
        from ``tumble_cache``, shared by congruent edges of any face)."""
        ms, sc = self.ms, self.ms.base
        fobj = fc.face_object(sc.object, face)
        scene = dataclasses.replace(sc.scene, object=fobj, environment=table_only)
        rest = fc.pose3(fobj, (0, 0, 0), self.table_height)
        fm = FaceModes(face, fobj, scene, margin_of(stability.evaluate(scene.contacts(rest))))
        if not fm.z_rest > 0:
            fm.notes.append(f"the object alone is not stable at rest on it ({z_text(fm.z_rest)})")
            return fm
        if "push" in ms.modes:
            try:
                fm.push = self._push_model(fobj)
            except GrasplessError as exc:
                fm.notes.append(f"push: {exc.message}")
        if "pivot" in ms.modes:
            models = pivot_models(scene, self.table_height, ms.pivot_fingers, ms.pivot_tilt, ms.pivot_max_turn,
                                  ms.pivot_samples, self.resolution)
            fm.pivots = [m for m in models if m.usable]
            if not fm.pivots:
                why = "; ".join(sorted({r.split(";")[0][:90] for m in models for r in m.reasons.values() if r}))
                fm.notes.append(f"pivot: no edge the fingers can pivot about ({why})")
        if "tumble" in ms.modes:
            for t in fc.tumbles(sc.object, self.all_faces, face, self.table_height):
                key = signature(scene, t.edge)
                frame = edge_frame(fobj.shape, t.edge)
                if key not in tumble_cache:
                    candidates = candidate_fingers(scene, t.edge, ms.tumble_friction, (0.0,))
                    choice = choose_fingers(scene, rest, t.edge, candidates, ms.tumble_samples, pairs_of=3)
                    tumble_cache[key] = (choice, [frame.actInv(f.p_in_object) for f in choice.fingers])
                choice, points_in_edge = tumble_cache[key]
                if not choice.feasible:
                    fm.notes.append(f"tumble about {t.edge.name}: no finger placement keeps z > 0")
                    continue
                fingers = tuple(dataclasses.replace(f, p_in_object=frame.act(p))
                                for f, p in zip(choice.fingers, points_in_edge))
                fm.tumbles.append((t, TumbleChoice(fingers, dataclasses.replace(choice.profile, edge=t.edge),
                                                   choice.tried)))
        return fm

    def _push_model(self, fobj: robots.RigidObject) -> PushModel:
        sc = self.ms.base
        nested(check_prism, fobj, "object")
        _, _, _, _, placements = nested(lambda p: pusher_placements(p, fobj), self.ms.pusher, "pusher")
        scene = dataclasses.replace(sc.scene, object=fobj)
        model = LiveStabilityModel if sc.stability == "live" else PushModel
        return model(dataclasses.replace(sc, scene=scene, placements=placements))

    # --- live stability: rests, and where the tables hold ---------------------------------------

    def on_open_ground(self, poses: list[pin.SE3]) -> bool:
        """Whether no obstacle and no friction patch is within the object's reach of any pose of
        ``poses`` (their origins, the COM): there the tables are exact (see the module)."""
        xy = np.array([np.asarray(p.translation)[:2] for p in poses]).reshape(-1, 2)
        return bool(open_mask(self._open_boxes, xy, self._open_reach).all())

    def whole_scene(self, face: int) -> robots.Scene:
        """The object in the frame of ``face`` in the whole environment (terrain, obstacles, patches):
        the scene live tumbles and pivots are evaluated in."""
        return self._rest_scenes[face]

    def rest_z(self, face: int, s) -> float:
        """z of the object alone at rest on ``face`` at the planar pose ``s``: the face's table value,
        or with live stability off open ground, evaluated where it settles in the whole scene (cached
        exactly; -inf where it does not rest there)."""
        fm = self.faces[face]
        x, y, yaw = map(float, s)
        if not self.live or self.on_open_ground([se3((x, y, yaw))]):
            return fm.z_rest
        key = (face, x, y, yaw)
        z = self._rests.get(key)
        if z is None:
            if fm.push is not None:  # the push model's cache: its rests are the same problems
                z = fm.push.rest_z(x, y, yaw)
            else:
                z = self._rest_scenes[face].rest(x, y, yaw).z
            self._rests.put(key, z)
        return z

    def rest_problem(self, face: int, s):
        """The stability problem of the object alone at rest on ``face`` at the planar pose ``s`` (the
        face frame's): the face's table problem, or with live stability off open ground where it
        settles in the whole scene (a ramp tilts gravity in the object frame); None where it does
        not rest there."""
        fm = self.faces[face]
        if not self.live or self.on_open_ground([fc.pose3(fm.object, s, self.table_height)]):
            return fm.scene.contacts(fc.pose3(fm.object, (0, 0, 0), self.table_height))
        try:
            return self._rest_scenes[face].contacts(self.frame_pose(face, s))
        except GrasplessError:
            return None

    # --- states ---------------------------------------------------------------------------------


    def hold(self, index: int) -> Hold | None:
        """The hold of index ``index`` (a state's discrete value), or None if there is none."""
        return self.holds[index] if 0 <= index < len(self.holds) else None

    def state_valid(self, state) -> bool:
        """Whether the OMPL state ``state`` (x, y, yaw, hold) may be on a path: its hold exists; a push
        hold's object and pusher are free (:meth:`PushModel.pose_free`), a pivot hold's object is
        inside the bounds, clear of the obstacles and, with live stability, resting flat on the table
        (:meth:`pivot_on_table`: a pivot starts there)."""
        x, y, yaw, h = self.values(state)
        hold = self.hold(h)
        if hold is None:
            return False
        pm = self.faces[hold.face].push
        if hold.mode == "push":  # the object and the pusher's spheres
            return pm.pose_free(x, y, yaw, hold.index)
        pose = fc.pose3(self.faces[hold.face].object, (x, y, yaw), self.table_height)
        return self._free(hold.face, [pose]) and self.pivot_on_table(hold.face, (x, y, yaw))

    def state_margin(self, state) -> float:
        """z of the OMPL state ``state`` (x, y, yaw, hold): the object alone at rest on its hold's face
        there (:meth:`rest_z`); -inf where the hold does not exist."""
        x, y, yaw, h = self.values(state)
        hold = self.hold(h)
        return self.rest_z(hold.face, (x, y, yaw)) if hold is not None else -math.inf

    def world_pose(self, face: int, s, tilted: pin.SE3 | None = None) -> pin.SE3:
        """``world_T_object`` (the object's own frame) for the planar pose ``s`` (x [m], y [m], yaw
        [rad]) of the frame of face ``face`` (an index into :attr:`faces`), or for that face frame's
        pose ``tilted`` (``world_T_faceframe``, along a tumble or a pivot; ``s`` is then unused)."""
        fm = self.faces[face]
        frame = self.frame_pose(face, s) if tilted is None else tilted
        return frame * pin.SE3(fm.face.rotation, np.zeros(3))

    def frame_pose(self, face: int, s) -> pin.SE3:
        """``world_T_faceframe`` of the planar pose ``s`` (x [m], y [m], yaw [rad]) with face ``face``
        (an index into :attr:`faces`) down: on the table, or with live
        stability off open ground where the object settles on the terrain (on the table where it
        does not rest: such a pose is refused, never written)."""
        flat, rest = self._settled(face, s)
        return flat if rest is None or rest.pose is None else rest.pose

    def _settled(self, face: int, s):
        """(the pose with ``face`` down flat on the table at the planar pose ``s``, the terrain's rest
        there: None without live stability or on open ground)."""
        flat = fc.pose3(self.faces[face].object, s, self.table_height)
        if not self.live or self.on_open_ground([flat]):
            return flat, None
        x, y, yaw = map(float, s)
        fm = self.faces[face]
        return flat, fm.push.rest(x, y, yaw) if fm.push is not None else self._rest_scenes[face].rest_pose(x, y, yaw)

    # --- motions --------------------------------------------------------------------------------

    def continuous(self, hold: Hold, s1: np.ndarray, s2: np.ndarray, threshold: float) -> Part:
        """The continuous part of ``hold`` from the planar pose ``s1`` to ``s2`` (x [m], y [m], yaw
        [rad] of the face frame): a push (its heading the yaw plus the placement's offset; its margin
        evaluated down to ``min_margin``) or a pivot motion
        (:meth:`planner.models.pivot.PivotModel.steer`, with the floor as soon as ``threshold`` is
        above 0; with live stability its z is -inf off open ground)."""
        fm = self.faces[hold.face]
        if hold.mode == "push":
            pm = fm.push
            off = pm.scenario.placements[hold.index].heading_offset
            m = pm.motion((s1[0], s1[1], s1[2] + off, hold.index), (s2[0], s2[1], s2[2] + off, hold.index),
                          max(pm.min_margin, 0.0))
            return Part("push", hold.face, m.margin, s1, s2, hold, push=m)
        objective = self.ms.base.objective
        floor = max(self.min_margin, threshold) if threshold > 0 else None
        m = fm.pivots[hold.index].steer(s1, s2, floor, lambda walked, turning, phases: objective.total(
            MotionCost(walked, turning, pivot_phases=phases)))
        part = Part("pivot", hold.face, m.margin, s1, s2, hold, pivot=m)
        return part if not self.live else self.live_pivot(part)

    def live_pivot(self, part: Part) -> Part:
        """The pivot motion ``part`` with live stability: each phase whose poses are on open flat
        ground keeps the table's z (exact there); every other phase is evaluated in the whole scene
        at its own start (:class:`planner.models.pivot_live.LivePhase`: the supports there with
        their μ, other bodies within the contact tolerance, the fingers moved with the phase), its
        z -inf unless the object rests flat on the table at the phase's start. ``z`` is the least
        over the phases; ``live_phases`` the live ones (None for a table phase).

        The motion itself is the one the tables steer (:meth:`PivotModel.steer`): live z does not
        change which turn-walk-turn is chosen, only whether it keeps the threshold.
        """
        model = self.faces[part.face].pivots[part.hold.index]
        live: list[LivePhase | None] = []
        z = math.inf
        for phase in part.pivot.phases:
            poses = [pose for pose, _ in model.phase_poses(phase, self.phase_count(part, phase))]
            if self.on_open_ground(poses):
                live.append(None)
                z = min(z, model.phase_margin(phase.kind, phase.angle))
                continue
            lp = self.live_phase(part.face, model, phase)
            live.append(lp)
            z = min(z, lp.margin(phase.angle))
        if all(p is None for p in live):
            return part
        return dataclasses.replace(part, z=z, live_phases=tuple(live))

    def live_phase(self, face: int, model: PivotModel, phase: Phase) -> LivePhase:
        """The pivot ``phase`` of the edge ``model`` on ``face`` evaluated in the whole scene at its
        start (cached exactly; see :meth:`live_pivot`)."""
        x, y, yaw = map(float, phase.start)
        key = (face, model.edge.name, phase.key, x, y, yaw)
        hit = self._live_phases.get(key)
        if hit is None:
            self.live_pivot_phases += 1
            hit = self._live_phases.put(key, LivePhase(model, self._rest_scenes[face], phase.key, np.array([x, y, yaw]),
                                                       on_table=self.pivot_on_table(face, (x, y, yaw))))
        return hit

    def pivot_on_table(self, face: int, s) -> bool:
        """Whether the object with ``face`` down at the planar pose ``s`` rests flat on the table (where
        the terrain settles it: not on a ramp, a platform or a crease), as a pivot's start must."""
        flat, rest = self._settled(face, s)
        return rest is None or on_table(rest.pose, flat, self.ms.base.object.shape.size)

    @staticmethod
    def part_terms(part: Part) -> MotionCost:
        """The motion-cost terms of ``part`` (a rest costs nothing: the motion counts re-placements)."""
        if part.kind == "push":
            return part.push.terms
        if part.kind == "pivot":
            return MotionCost(part.pivot.length, part.pivot.turning, pivot_phases=len(part.pivot.phases))
        return MotionCost(tumbles=1) if part.kind == "tumble" else MotionCost()

    def motion(self, a: tuple, b: tuple, run: RunContext) -> ModeMotion:
        """The motion from state ``a`` to ``b`` ((x, y, yaw, hold) each) under ``run``, cached.

        Of the options (a tumble first or last), the one chosen is: with the run's threshold at 0,
        the valid one with the largest margin, then the fewest parts; above 0, the cheapest valid one.
        """
        key = (*a, *b, run.threshold)
        hit = self._cache.get(key)
        if hit is not None:
            return hit
        self.evaluations += 1
        options, replaced = self._options(a, b, run.threshold)
        # The best valid option: judging only the best margin would refuse a motion whose other
        # option (tumble first instead of last) stays in the bounds.
        objective = self.ms.base.objective
        scored = []
        for parts in options:
            terms = path_cost(map(self.part_terms, parts)) + replaced
            margin = float(min(p.z for p in parts))
            order = (-objective.total(terms), margin) if run.threshold > 0 else (margin, -len(parts))
            scored.append((order, parts, margin, terms))
        motion = ModeMotion((), -math.inf, False)
        for _, parts, margin, terms in sorted(scored, key=lambda item: item[0], reverse=True):
            if self.margin_ok(margin, run) and all(self.part_free(p) for p in parts):
                motion = ModeMotion(tuple(parts), margin, True, terms)
                break
        return self._cache.put(key, motion)

    def _options(self, a: tuple, b: tuple, threshold: float) -> tuple[list[list[Part]], MotionCost]:
        """The candidate part sequences from state ``a`` to ``b`` (a re-placement and the continuous
        part on one face; a tumble first or last between two faces) and the re-placement's cost."""
        h1, h2 = self.hold(a[3]), self.hold(b[3])
        s1, s2 = np.array(a[:3]), np.array(b[:3])
        options: list[list[Part]] = []
        if h1.face == h2.face:
            parts = [] if h1 == h2 else [Part("rest", h1.face, self.rest_z(h1.face, s1), s1, s1)]
            options.append(parts + [self.continuous(h2, s1, s2, threshold)])
            return options, MotionCost(replacements=int(h1 != h2))
        for t, choice in self.faces[h1.face].tumbles:
            if self.face_of[t.target] != h2.face:
                continue
            first = self._tumble_at(s1, h1.face, h2.face, t, choice)
            options.append(first + [self.continuous(h2, first[-1].end, s2, threshold)])
            pre = compose(s2, inverse(t.transform))
            options.append([self.continuous(h1, s1, pre, threshold),
                            *self._tumble_at(pre, h1.face, h2.face, t, choice, land=s2 if self.live else None)])
        return options, MotionCost()

    def _tumble_at(self, at: np.ndarray, face: int, target: int, t: fc.Tumble, choice: TumbleChoice,
                   land: np.ndarray | None = None) -> list[Part]:
        """Rest, tumble from the planar pose ``at`` on ``face``, rest on ``target``.

        On open flat ground (or without live stability) the tumble is the table's: z its profile's,
        landing at ``at ∘ T``. Elsewhere it is evaluated live (:meth:`live_tumble`): z along the
        tilt from the scene's contacts, landing where the object comes to rest on the terrain (a
        platform it rolls onto); ``land``, if given, is the pose it must land at (within
        :data:`LANDING_TOL`), else its z is -inf.
        """
        flat_land = compose(at, t.transform)
        tumble = Part("tumble", face, choice.profile.min_z, at, flat_land, tumble=(t, choice))
        if self.live and not self.on_open_ground(self._face_poses(tumble)):
            lt, landed = self.live_tumble(face, t, choice, at)
            ok = landed is not None and lt.feasible
            if landed is not None and _same_planar(landed, flat_land):
                landed = flat_land  # where the table's tumble lands (the same floats: yaw not wrapped)
            if ok and land is not None:
                ok = _same_planar(landed, land)
                landed = land if ok else landed
            live_choice = TumbleChoice(choice.fingers, lt.profile, choice.tried)
            tumble = Part("tumble", face, lt.profile.min_z if ok else -math.inf, at,
                          landed if landed is not None else flat_land, tumble=(t, live_choice), live=lt)
        return [Part("rest", face, self.rest_z(face, at), at, at), tumble,
                Part("rest", target, self.rest_z(target, tumble.end), tumble.end, tumble.end)]

    def live_tumble(self, face: int, t: fc.Tumble, choice: TumbleChoice, at) -> tuple[LiveTumble, np.ndarray | None]:
        """The tumble ``t`` with the fingers of ``choice`` from the planar pose ``at`` on ``face``,
        evaluated in the whole scene (:func:`planner.models.tumble.live_tumble`: from the object's
        settled pose there, z at the profile's angles from the scene's own contacts), and the planar
        pose on the target face it lands at (None: it does not land at a rest of the planner: no
        face down on a support plane, or not where the object settles there). Cached exactly
        (the face, the edge, the pose's floats)."""
        x, y, yaw = map(float, at)
        key = (face, t.edge.name, x, y, yaw)
        hit = self._live_tumbles.get(key)
        if hit is not None:
            return hit
        self.live_tumble_evaluations += 1
        start = self.frame_pose(face, (x, y, yaw))
        lt = live_tumble(self._rest_scenes[face], start, t.edge, choice.fingers, choice.profile.angles,
                         self.resolution)
        landed = None if lt.landed is None else self._landing(face, t, lt.landed)
        return self._live_tumbles.put(key, (lt, landed))

    def _landing(self, face: int, t: fc.Tumble, landed: pin.SE3) -> np.ndarray | None:
        """The planar pose (x, y, yaw) on ``t``'s target face of the source face frame's pose
        ``landed``, if the object rests there (its target frame's pose equals :meth:`frame_pose` of
        it: the face flat on a support plane, where the terrain settles it); else None.

        The target frame is ``landed · R_source R_targetᵀ``; on a support plane of normal n its
        rotation is ``A(n) Rz(yaw)`` (:func:`robots.terrain.up_to`), so ``yaw`` is read off
        ``A(n)ᵀ R`` with n its z axis.
        """
        k = self.face_of[t.target]
        source, target = self.faces[face].face, self.faces[k].face
        frame = landed * pin.SE3(source.rotation @ target.rotation.T, np.zeros(3))
        rotation = np.asarray(frame.rotation)
        flat = up_to(rotation[:, 2]).T @ rotation
        if abs(flat[2, 2] - 1.0) > 1e-9:
            return None
        s = np.array([float(frame.translation[0]), float(frame.translation[1]), math.atan2(flat[1, 0], flat[0, 0])])
        rest = self.frame_pose(k, s)
        tol = self.ms.base.scene.contact_tolerance
        if (np.abs(np.asarray(rest.translation) - np.asarray(frame.translation)).max() > tol
                or np.abs(np.asarray(rest.rotation) - rotation).max() > tol / self.ms.base.object.shape.size):
            return None
        return s

    def motion_margin(self, s1, s2, run: RunContext) -> float:
        """The margin of the motion (:meth:`motion`) from OMPL state ``s1`` to ``s2`` under ``run``;
        -inf where either hold does not exist."""
        a, b = self.values(s1), self.values(s2)
        if self.hold(a[3]) is None or self.hold(b[3]) is None:
            return -math.inf
        return self.motion(a, b, run).margin

    # --- the OMPL protocol: space, endpoints, samples, plan parts ----------------------------------

    @property
    def resolution(self) -> float:
        """[m] the most any point of the object, a pusher or a finger link moves between two checked
        poses: the base scenario's ``collision_step``."""
        return self.ms.base.collision_step

    def space(self, bounds=None):
        """``compound(SE2 of the face frame, Discrete(holds))`` within the base scenario's bounds
        (or ``bounds``, [[x_min, x_max], [y_min, y_max]] [m])."""
        sc = self.ms.base
        return discrete_space(ob.SE2StateSpace(), sc.bounds if bounds is None else bounds, len(self.holds),
                              sc.object.shape.size)

    def endpoints(self) -> Endpoints:
        """The start and goal on their faces, one candidate per hold of the face; OMPL's SE2
        distance is ``|dxy| + 0.5 |dyaw|``, so the goal threshold bounds both tolerances."""
        ms, sc = self.ms, self.ms.base

        def entries(pose, face) -> list[tuple]:
            k = self.face_of[face.index]
            return [(float(pose[0]), float(pose[1]), float(pose[2]), h) for h, hold in enumerate(self.holds)
                    if hold.face == k]

        def notes(face) -> str:
            return "; ".join(self.faces[self.face_of[face.index]].notes) or "no hold is collision-free there"

        return Endpoints(
            entries(sc.start, ms.start_face), entries(sc.goal, ms.goal_face),
            min(sc.position_tolerance, 0.5 * sc.yaw_tolerance),
            f"Expected a start pose on face {ms.start_face.label!r} where the object is free and some hold is "
            f"usable, got none ({notes(ms.start_face)})",
            f"Expected a goal pose on face {ms.goal_face.label!r} where the object is free and some hold is "
            f"usable, got none ({notes(ms.goal_face)})")

    def sample(self, a: tuple, b: tuple, run: RunContext | None = None) -> list[pin.SE3]:
        """``world_T_object`` along the motion from state ``a`` to ``b`` (under ``run``, default a fresh
        one) at the model's :attr:`resolution`: each push's poses, each tumble's and pivot's."""
        out = []
        for part in self.motion(a, b, RunContext() if run is None else run).parts:
            if part.kind == "push":
                pm = self.faces[part.face].push
                out += [self.world_pose(part.face, p) for poses in pm.poses(part.push) for p in poses]
            elif part.kind != "rest":
                out += self.part_poses(part)
        return out

    def segments(self, states: list[tuple], run: RunContext) -> list[Part]:
        """The plan's parts along the path ``states`` under ``run`` (its threshold, as the search left
        it): rests, pushes, tumbles and pivot motions in order."""
        return [part for a, b in zip(states, states[1:]) for part in self.motion(a, b, run).parts]

    # --- the bottleneck search and the motion cost ---------------------------------------------

    def levels(self) -> list[float]:
        """The distinct z a motion can have (sorted): z at rest, of pushes, tumbles and pivot phases
        on every face, those at least min_margin and positive. A path's min z is one of them."""
        moving: list[float] = []
        for fm in self.faces:
            if fm.push is not None:
                moving += fm.push.push_values()
            for model in fm.pivots:
                moving += [float(z) for profile in model.profiles.values() for z in profile]
            moving += [float(choice.profile.min_z) for _, choice in fm.tumbles]
        levels = distinct_levels(moving, [fm.z_rest for fm in self.faces], self.min_margin)
        if not self.live:
            return levels
        # Live z can lie below every table value (a push downhill): the search must reach such paths.
        floor = max(self.min_margin, 1e-12)
        return [floor, *(z for z in levels if z > floor * (1 + 1e-9))]

    def written_free(self, states: list[tuple], run: RunContext) -> bool:
        """Whether every push of the path ``states`` ((x, y, yaw, hold) tuples) is collision-free at
        the poses a plan file writes (:attr:`PushModel.written_step` apart, denser than
        the checks: a push grazing an obstacle can overlap it between two checks) and, with live
        stability, keeps z at least the threshold there
        (:meth:`planner.models.live.LiveStabilityModel.written_free`). Tumbles and pivots are
        checked at their written poses already. ``run`` gives the bound."""
        bound = run.bound(self.min_margin)
        for a, b in zip(states, states[1:]):
            for part in self.motion(a, b, run).parts:
                if part.kind != "push":
                    continue
                push = self.faces[part.face].push
                if not push.motion_is_free(part.push, push.written_step):
                    return False
                if self.live and not push.written_poses_hold(part.push, bound):
                    return False
        return True

    def check(self, a: tuple, b: tuple, run: RunContext) -> tuple[bool, float, MotionCost]:
        """(valid, margin, cost terms) of the motion from ``a`` to ``b``, (x, y, yaw, hold) tuples each,
        under ``run``; (False, -inf, infinite cost) where either hold does not exist, or past the
        run's ``end`` for a motion not evaluated before."""
        if self.hold(a[3]) is None or self.hold(b[3]) is None:
            return False, -math.inf, MotionCost(math.inf)
        if run.end is not None and run.ended() and (*a, *b, run.threshold) not in self._cache:
            return False, -math.inf, MotionCost(math.inf)
        motion = self.motion(a, b, run)
        return motion.valid, motion.margin, motion.terms

    @property
    def min_margin(self) -> float:
        """The least z any motion must keep: the base scenario's ``min_margin``."""
        return self.ms.base.min_margin

    def motion_terms(self, s1, s2, run: RunContext) -> MotionCost:
        """The motion-cost terms of the motion from OMPL state ``s1`` to ``s2`` under ``run`` (an
        infinite length where either hold does not exist)."""
        a, b = self.values(s1), self.values(s2)
        if self.hold(a[3]) is None or self.hold(b[3]) is None:
            return MotionCost(math.inf)
        return self.motion(a, b, run).terms

    @staticmethod
    def cost_bound(s1, s2) -> float:
        """A lower bound of the cost of a motion from OMPL state ``s1`` to ``s2``: 0 (a tumble or a
        turn about an edge's end moves the object further than it costs, whatever the weights)."""
        return 0.0

    def part_free(self, part: Part) -> bool:
        """Whether ``part`` is collision-free and in bounds: a rest always; a push as its model checks
        it (:meth:`PushModel.motion_is_free`); a tumble or a pivot the object at every pose, and with
        obstacles the tumble's pusher spheres or the pivot fingers' links too."""
        fm = self.faces[part.face]
        if part.kind == "rest":
            return True
        if part.kind == "push":
            return fm.push.motion_is_free(part.push)
        if not self._free(part.face, self._face_poses(part)):
            return False
        if not self.ms.base.environment.obstacles:
            return True
        return self._pushers_free(part) if part.kind == "tumble" else self._fingers_free(part)

    def _pushers_free(self, part: Part) -> bool:
        """The tumble's pusher spheres (the scenario's pusher radius, just outside the object) clear
        of the obstacles at every tumble pose."""
        fm = self.faces[part.face]
        _, choice = part.tumble
        radius = self.ms.base.pusher_radius
        centres = [f.p_in_object - radius * fm.scene.contact_normal(f) for f in choice.fingers]  # face frame
        sphere = coal.Sphere(max(radius, 1e-9))
        scene = self.ms.base.scene
        for pose in self._face_poses(part):
            for c in centres:
                if scene.collisions("pusher", sphere, pin.SE3(np.eye(3), pose.act(c)), table=False):
                    return False
        return True

    def _fingers_free(self, part: Part) -> bool:
        """The pivot fingers' links clear of the obstacles along every phase, no link point moving more
        than ``collision_step`` between two checks (:meth:`planner.models.pivot.PivotModel.link_grid`; a phase
        whose bounding sphere is beyond some face plane of every obstacle is skipped)."""
        model = self.faces[part.face].pivots[part.hold.index]
        scene = self.ms.base.scene
        for phase in part.pivot.phases:
            start = se3(phase.start)
            centre = start.act(np.asarray(model.hold.translation))
            if all((normals @ centre + offsets).max() > model.reach for normals, offsets in self._planes):
                continue
            for k in model.samples_of(phase):
                for name, geometry, placement in model.links(phase.key, k):
                    if scene.collisions(name, geometry, start * placement, table=False):
                        return False
        return True

    def _free(self, face: int, poses: list[pin.SE3]) -> bool:
        """The COM inside the bounds and the object clear of the obstacles (touching the table) at
        every pose (``world_T_faceframe`` of ``face``: the COM is the frame's origin)."""
        b = self.ms.base.bounds
        xy = np.array([np.asarray(p.translation)[:2] for p in poses]).reshape(-1, 2)
        if np.any(xy < b[:, 0]) or np.any(xy > b[:, 1]):
            return False
        if not self._planes:
            return True
        scene = self.ms.base.scene
        geometry = self.faces[face].object.shape.geometry
        return not any(scene.collisions("object", geometry, p, table=False) for p in poses)

    def part_poses(self, part: Part) -> list[pin.SE3]:
        """``world_T_object`` along ``part``, a tumble or a pivot motion."""
        return [self.world_pose(part.face, None, pose) for pose in self._face_poses(part)]

    def _face_poses(self, part: Part) -> list[pin.SE3]:
        """``world_T_faceframe`` along a tumble or a pivot motion, dense enough that no point of
        the object (or of a tumble's pusher spheres) moves more than ``collision_step`` between two."""
        fm = self.faces[part.face]
        if part.kind == "tumble":
            if part.live is not None:
                return [part.live.pose(float(angle)) for angle in self.tumble_angles(part)]
            t, choice = part.tumble
            frame = fc.pose3(fm.object, part.start, self.table_height)
            return [tumble_pose(frame, t.edge, float(angle)) for angle in self.tumble_angles(part)]
        model = fm.pivots[part.hold.index]
        return [pose for phase in part.pivot.phases for pose, _ in model.phase_poses(phase, self.phase_count(part, phase))]

    def tumble_angles(self, part: Part) -> np.ndarray:
        """The tilt angles [rad] the tumble ``part`` is written and checked at: the z profile's, and between
        them at most ``collision_step / r`` apart, r [m] the farthest point of the object or a pusher
        sphere from the edge's axis (it moves r·Δθ)."""
        fm = self.faces[part.face]
        t, choice = part.tumble
        radius = self.ms.base.pusher_radius
        points = [fm.object.shape.vertices] + [
            (f.p_in_object - radius * fm.scene.contact_normal(f))[None, :] for f in choice.fingers]
        points = np.vstack(points)
        r = (part.live.reach(points) if part.live is not None
             else _axis_distance(points, t.edge.point_in_object, t.edge.axis_in_object)) + radius
        profile = choice.profile.angles
        n = max(1, math.ceil((profile[-1] - profile[0]) * r / self.resolution))
        return np.unique(np.concatenate([profile, np.linspace(profile[0], profile[-1], n + 1)]))

    def phase_count(self, part: Part, phase) -> int:
        """Poses along the phase ``phase`` of the pivot ``part``: the model's samples, or more, so that
        no point of the object
        moves more than ``collision_step`` between two (a turn about an end moves a point at r from
        it by r·Δψ; a tilt about the edge likewise), nor any finger link (as dense as the phase's
        link grid, :meth:`planner.models.pivot.PivotModel.link_grid`)."""
        fm = self.faces[part.face]
        model = fm.pivots[part.hold.index]
        vertices = fm.object.shape.vertices
        if phase.kind.startswith("tilt"):
            e = model.edge
            r, angle = _axis_distance(vertices, e.point_in_object, e.axis_in_object), model.tilt
        else:
            end = model.ends_in_object[phase.kind]
            r, angle = _axis_distance(vertices, end, np.array([0.0, 0.0, 1.0])), abs(phase.angle)
        grid = model.link_grid(phase.key)[0]
        links = len(grid) if phase.kind.startswith("tilt") or len(grid) < 2 else \
            math.ceil(angle / abs(grid[1] - grid[0]) - 1e-9) + 1
        return max(model.samples, links, math.ceil(angle * r / self.resolution) + 1)


def _axis_distance(points: np.ndarray, point: np.ndarray, axis: np.ndarray) -> float:
    """The largest distance [m] of ``points`` (k x 3) from the line through ``point`` along ``axis``."""
    d = points - point
    return float(np.linalg.norm(d - np.outer(d @ axis, axis) / (axis @ axis), axis=1).max())


def _same_planar(a: np.ndarray, b: np.ndarray) -> bool:
    """Whether the planar poses ``a`` and ``b`` (x [m], y [m], yaw [rad]) are the same within
    :data:`LANDING_TOL` (yaw modulo 2π)."""
    dyaw = (float(a[2]) - float(b[2]) + math.pi) % (2 * math.pi) - math.pi
    return bool(abs(float(a[0]) - float(b[0])) <= LANDING_TOL and abs(float(a[1]) - float(b[1])) <= LANDING_TOL
                and abs(dyaw) <= LANDING_TOL)
