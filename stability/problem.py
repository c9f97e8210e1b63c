"""The stability problem: the object's inertia, the known wrench, its motion and its contacts."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from .cache import BoundedCache
from .contacts import ContactKind, ContactPoint, PointContact, Representation, SurfaceContact
from .directions import unit_directions
from .errors import GrasplessError
from .friction import contact_edges
from .pieces import Pieces
from .scaling import check_conditioning, lever_scale
from .surfaces import representative_points
from .validation import check_list, check_number, check_positive_definite, check_vector
from .vec import cross, norm

#: Relative tolerance (of the motion's speed scale) on the normal velocity of a maintained contact.
NORMAL_SPEED_RTOL = 1e-6

#: Mass matrices checked before, by their bytes: a planner builds one problem per state, all with
#: the same M, and the check (symmetry, Cholesky) and the conditioning test are pure functions of
#: the values. The checked copies are read-only, as they are shared.
_CHECKED: BoundedCache[np.ndarray] = BoundedCache(64)
_CONDITIONED: BoundedCache[None] = BoundedCache(64)


def _checked_mass_matrix(value: Any) -> np.ndarray:
    if not (isinstance(value, np.ndarray) and value.dtype == np.float64 and value.shape == (6, 6)):
        return check_positive_definite(value, "mass_matrix", 6)
    key = value.tobytes()
    checked = _CHECKED.get(key)
    if checked is None:
        checked = check_positive_definite(value, "mass_matrix", 6)
        checked.setflags(write=False)
        _CHECKED.put(key, checked)
    return checked


def _check_conditioning(lever: float, mass_matrix: np.ndarray) -> None:
    key = mass_matrix.tobytes() + np.float64(lever).tobytes()
    if key not in _CONDITIONED:
        check_conditioning(lever, mass_matrix)  # raises: nothing remembered
        _CONDITIONED.put(key, None)


@dataclass(frozen=True, eq=False)
class _Layout:
    """What a problem resolves from everything but its known wrench, kept for the next problem
    built from the same contact objects (which it holds, so that their ids stay theirs)."""

    contacts: tuple
    surfaces: tuple
    points: tuple[ContactPoint, ...]
    lever: float  # [m]
    merged: int
    memo: dict


#: Layouts resolved before (:func:`_layout_key`): a planner or a user's loop builds one problem per
#: state from the same contacts (gravity, or a pusher's force, turning), and resolving them (cone
#: edges, representative points, the checks) costs far more than the problem's other fields.
_LAYOUTS: BoundedCache[_Layout] = BoundedCache(1024)


def clear_layouts() -> None:
    """Forget the layouts resolved before: the next problem resolves its contacts anew (a cold
    start, as in a fresh process)."""
    _LAYOUTS.clear()


def _layout_key(problem: Problem) -> tuple:
    """What a problem's contact points depend on: its contact objects (immutable, their arrays
    read-only: the same objects are the same contacts), the bits of its twist and inertia, and
    its directions."""
    spec = problem.directions
    if isinstance(spec, dict):
        spec = tuple(sorted((k, v if isinstance(v, int) else repr(v)) for k, v in spec.items()))
    elif not isinstance(spec, str):  # explicit directions (checked): their values, bit for bit
        values = np.asarray(spec, dtype=float)
        spec = (values.shape, values.tobytes())
    return (tuple(map(id, problem.contacts)), tuple(map(id, problem.surfaces)), problem.twist.tobytes(),
            problem.mass_matrix.tobytes(), spec)


def check_problem(value: Any, field: str = "problem") -> Problem:
    """``value`` as a :class:`Problem` (it checked itself when built); anything else raises
    :class:`GrasplessError` naming the field ``field``."""
    if not isinstance(value, Problem):
        raise GrasplessError(f"Expected a stability.Problem, got {type(value).__name__}", field)
    return value


def mass_matrix(mass: float, inertia: Any) -> np.ndarray:
    """The 6 x 6 generalized inertia ``M = diag(m I₃, I_com)`` for wrenches [force; moment about the COM].

    ``mass`` [kg] > 0; ``inertia`` [kg·m²] the 3 x 3 positive-definite inertia about the COM.
    """
    m = check_number(mass, "mass", minimum=0.0, strict=True)
    inertia = check_positive_definite(inertia, "inertia", 3)
    out = np.zeros((6, 6))
    out[:3, :3] = m * np.eye(3)
    out[3:, 3:] = inertia
    return out


@dataclass(frozen=True, eq=False)
class Problem:
    """A quasi-static stability problem (Eq. 9-12), everything in the object frame at the COM.

    ``mass_matrix`` is M (6 x 6), symmetric positive definite; see :func:`mass_matrix`.
    ``known_wrench`` is Q_known [N, N·m] (6,), e.g. gravity ``(0, 0, -m g, 0, 0, 0)``.
    ``contacts`` and ``surfaces`` are the point and surface contacts; ``twist`` is the object
    velocity [v (m/s), ω (rad/s)] w.r.t. the fixed environment (6,).

    ``directions`` are ``"paper76"``, ``{"sphere": N}`` or an explicit (N, 6) list of ``u_i``.
    ``pieces`` is how each ray is measured against the pieces of A: ``"union"`` (the default),
    ``"admissible"`` or ``"rigid"`` (:class:`stability.Pieces`; ``evaluate(pieces=)`` overrides
    it).
    """

    mass_matrix: np.ndarray
    known_wrench: np.ndarray
    contacts: tuple[PointContact, ...] = ()
    surfaces: tuple[SurfaceContact, ...] = ()
    twist: np.ndarray = field(default_factory=lambda: np.zeros(6))
    directions: Any = "paper76"
    pieces: Any = Pieces.UNION

    def __post_init__(self) -> None:
        object.__setattr__(self, "mass_matrix", _checked_mass_matrix(self.mass_matrix))
        object.__setattr__(self, "known_wrench", check_vector(self.known_wrench, "known_wrench", 6))
        object.__setattr__(self, "twist", check_vector(self.twist, "twist", 6))
        object.__setattr__(self, "contacts", tuple(check_list(self.contacts, "contacts", "PointContact")))
        object.__setattr__(self, "surfaces", tuple(check_list(self.surfaces, "surfaces", "SurfaceContact")))
        for name, items, cls in (("contacts", self.contacts, PointContact), ("surfaces", self.surfaces, SurfaceContact)):
            for i, item in enumerate(items):
                if not isinstance(item, cls):
                    raise GrasplessError(f"Expected a {cls.__name__}, got {type(item).__name__}", f"{name}[{i}]")
        spec = self.directions
        if not (type(spec) is str and spec == "paper76"):
            checked = unit_directions(spec)  # validate now, not at the first evaluation
            if not isinstance(spec, (str, dict)):  # explicit: a copy of the checked values (a list
                checked.setflags(write=False)  # mutated later must not change this problem's rays)
                object.__setattr__(self, "directions", checked)  # check_array copied it
        object.__setattr__(self, "pieces", Pieces.parse(self.pieces))
        key = _layout_key(self)
        layout = _LAYOUTS.get(key)
        if layout is None:
            layout = _LAYOUTS.put(key, self._layout())
        object.__setattr__(self, "_points", layout.points)
        #: [m] The farthest contact point from the COM: the length the LPs are made unit-free with.
        object.__setattr__(self, "lever_scale", layout.lever)
        #: How many C_env contact points were identical to an earlier one and merged into it.
        object.__setattr__(self, "merged_points", layout.merged)
        object.__setattr__(self, "memo", {})  # derived data that backends compute once per problem
        # Derived data of the layout (M, contacts, twist, directions: everything but the known
        # wrench), shared by every problem of the same layout (the same contact objects: see
        # _layout_key): the backends' content keys and LP matrices are computed once per layout.
        object.__setattr__(self, "layout_memo", layout.memo)

    def _layout(self) -> _Layout:
        """The contact points of this problem's contacts, surfaces and twist, resolved and checked."""
        # The farthest contact from the COM: representative points lie in their polygons, so the
        # contacts and the polygons' vertices bound every contact point.
        reach = max(
            [norm(c.p_in_object) for c in self.contacts]
            + [float(np.linalg.norm(s.polygon, axis=1).max()) for s in self.surfaces],
            default=0.0,
        )
        points, skipped = self._resolve_points(reach)
        points, merged = _merge_duplicates(points)
        lever = lever_scale(reach, self.mass_matrix)
        _check_conditioning(lever, self.mass_matrix)
        return _Layout(self.contacts, self.surfaces, tuple(points), lever, skipped + merged, {})

    def with_known_wrench(self, known_wrench: Any) -> Problem:
        """This problem under another known wrench Q_known [N, N·m] (6,) (gravity at another
        orientation, a pusher's force): the inertia, contacts, twist and directions are this
        problem's, already checked and resolved, so only ``known_wrench`` is checked; the two
        share what the backends derive from the layout (content keys, LP matrices)."""
        return self._with_known(check_vector(known_wrench, "known_wrench", 6))

    def _with_known(self, known_wrench: np.ndarray) -> Problem:
        """:meth:`with_known_wrench` of a checked float64 (6,) array, taken as is (not copied)."""
        out = object.__new__(Problem)
        state = dict(self.__dict__)
        state["known_wrench"] = known_wrench
        state["memo"] = {}
        out.__dict__.update(state)
        return out

    @classmethod
    def from_inertia(cls, mass: float, inertia: Any, known_wrench: Any, **kwargs: Any) -> Problem:
        """Build a problem from ``mass`` [kg] and ``inertia`` [kg·m²], the 3 x 3 inertia about the COM.

        ``known_wrench`` [N, N·m] is Q_known (6,); ``**kwargs`` are the other fields of
        :class:`Problem` (``contacts``, ``surfaces``, ``twist``, ``directions``, ``pieces``).
        """
        return cls(mass_matrix(mass, inertia), known_wrench, **kwargs)

    def contact_points(self) -> list[ContactPoint]:
        """All contacts resolved into point contacts with their cone edges (surfaces expanded,
        identical C_env points merged)."""
        return list(self._points)

    def _resolve_points(self, reach: float) -> tuple[list[ContactPoint], int]:
        """The contact points, and how many C_env contacts were skipped as repeats of earlier ones
        (``reach`` [m]: the farthest contact from the COM)."""

        def speed_scale(twist: np.ndarray) -> float:
            """[m/s] the fastest a contact point could move under ``twist``: sticking is relative to it."""
            return float(norm(twist[:3]) + norm(twist[3:]) * reach)

        points: list[ContactPoint] = []
        problem_scale = speed_scale(self.twist)
        seen: set[tuple] = set()
        skipped = 0
        for i, c in enumerate(self.contacts):
            source = f"contacts[{i}]"
            if c.kind is not ContactKind.FORCE_FINGER:  # a repeat adds nothing (see _merge_duplicates)
                velocity = None if c.sliding_velocity is None else c.sliding_velocity.tobytes()
                key = (c.kind, (c.p_in_object + 0.0).tobytes(), (c.normal + 0.0).tobytes(), c.friction, c.edges, velocity)
                if key in seen:
                    skipped += 1
                    continue
                seen.add(key)
            scale = problem_scale
            if c.sliding_velocity is not None:
                velocity, scale = c.sliding_velocity, norm(c.sliding_velocity)
            elif c.kind is ContactKind.ENVIRONMENT:
                velocity = self._point_velocity(self.twist, c.p_in_object, c.normal, source, scale)
            else:
                velocity = None
            points.append(
                ContactPoint(
                    in_env=c.kind is not ContactKind.FORCE_FINGER,
                    p_in_object=c.p_in_object,
                    normal=c.normal,
                    edges=contact_edges(c.normal, c.friction, c.edges, velocity, scale),
                    source=source,
                    jacobian=c.jacobian,
                    torque=c.torque,
                )
            )
        for i, s in enumerate(self.surfaces):
            source = f"surfaces[{i}]"
            if s.relative_twist is not None:
                twist = s.relative_twist
            elif s.kind is ContactKind.ENVIRONMENT:
                twist = self.twist
            else:
                twist = np.zeros(6)
            frame = s.frame
            scale = speed_scale(twist)
            for vertex in frame.vertices:
                self._point_velocity(twist, vertex, s.normal, source, scale)
            rotation = s.representation is Representation.ROTATION
            for r in representative_points(frame, twist, rotation, s.half_lines, scale):
                points.append(
                    ContactPoint(
                        in_env=True,
                        p_in_object=r.p_in_object,
                        normal=s.normal,
                        edges=contact_edges(s.normal, s.friction, s.edges, r.velocity, scale),
                        source=f"{source} {r.label}",
                    )
                )
        return points, skipped

    @staticmethod
    def _point_velocity(twist: np.ndarray, p: np.ndarray, normal: np.ndarray, source: str, scale: float) -> np.ndarray:
        """Velocity of the object point ``p`` under ``twist``; refuses a motion that breaks the contact
        (a normal speed above :data:`NORMAL_SPEED_RTOL` of the motion's speed ``scale`` [m/s])."""
        velocity = twist[:3] + cross(twist[3:], p)
        normal_speed = float(velocity @ normal)
        if abs(normal_speed) > NORMAL_SPEED_RTOL * scale:
            what = "away from" if normal_speed > 0 else "into"
            raise GrasplessError(
                f"Expected a motion that keeps the contact at {np.round(p, 6).tolist()}, but the twist moves the "
                f"object {what} the touching body at {abs(normal_speed):.3g} m/s along the normal",
                source,
            )
        return velocity


def _merge_duplicates(points: list[ContactPoint]) -> tuple[list[ContactPoint], int]:
    """Drop every C_env point identical to an earlier one (position, normal and cone edges, bit for bit):
    the cone of a duplicate adds nothing, but it multiplies the pieces of Eq. (6). Force fingers
    are never merged: two identical ones apply twice the force."""
    seen: set[bytes] = set()
    out = []
    for p in points:
        if p.in_env:
            key = (p.p_in_object + 0.0).tobytes() + (p.normal + 0.0).tobytes() + p.edges.tobytes()  # + 0.0: no -0.0
            if key in seen:
                continue
            seen.add(key)
        out.append(p)
    return out, len(points) - len(out)
