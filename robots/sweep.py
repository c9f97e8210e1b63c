"""Sweeps: z of a scene over a grid of parameters (``graspless sweep``).

A sweep file names a base scene and its axes; every grid point is the base scene with each
axis applied in turn, evaluated like ``graspless z``. Example
(``examples/sweeps/one_vs_two_point_push.toml``)::

    scene = "../scenes/paper_two_point_push.toml"   # relative to this file, or an inline [scene] table

    [[axes]]                      # whole sub-tables swapped in: one case per value
    name = "pusher"
    cases.one_point = { fingers = [{ contact = [1, 0, 0], friction = 0.2 }] }
    cases.two_point = { fingers = [{ contact = [1, 0.5, 0], friction = 0.2 },
                                   { contact = [1, -0.5, 0], friction = 0.2 }] }

    [[axes]]
    name = "direction_deg"
    rotate = "motion.twist"       # rotate a 3-vector, or both halves of a twist, about an axis
    about = [0, 0, 1]
    units = "deg"
    values = { start = -30, stop = 30, num = 13 }

Axis kinds (exactly one per axis):

- ``set = "environment.table.friction"``: the field takes each value;
- ``shift = "fingers.*.contact"``, ``along = [0, 1, 0]``: the vector plus value x along [m];
- ``rotate = "motion.twist"``, ``about = [0, 0, 1]``: the vector turned by value about the axis;
- ``tilt = [[x, y, z], [x, y, z]]``: the object turned by value about that line of the object
  frame (an edge on the table keeps touching it), from the first point towards the second;
- ``cases = {name = {sub-table}, ...}``: each case merged into the scene (tables merge, lists
  and values replace).

Paths are dotted; ``*`` stands for every element of a list. Angles are in radians unless
``units = "deg"``. ``values`` is a list or ``{start, stop, num}`` (both ends included).
"""

from __future__ import annotations

import copy
import csv
import math
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from tqdm import tqdm

from stability import evaluate
from stability.backends import fast
from stability.batch import TaskFailure, describe_error, run_tasks
from stability.documents import check_keys, read_document
from stability.errors import GrasplessError
from stability.measure import METHODS
from stability.validation import check_array, check_integer, check_number, check_unit_direction, check_vector, shown

from .poses import check_pose
from .scene_file import document_header, expect_table, load_scene

KINDS = ("set", "shift", "rotate", "tilt", "cases")
AXIS_KEYS = {"name", "values", "units", "along", "about", *KINDS}
TOP_KEYS = {"description", "scene", "axes", "method"}
RANGE_KEYS = {"start", "stop", "num"}
#: Grid points per task. Fixed, so that local and Dask runs evaluate the same points in the same
#: order on a cold engine, and give identical numbers.
CHUNK = 16
#: [s] Local processes take about a second each to start (imports): a sweep whose rest, timed
#: on its first chunk, would take less than this stays in this process.
PROCESSES_PAY_S = 6.0
#: Largest grid (points) a sweep file may ask for.
MAX_POINTS = 1_000_000
#: Table formats by suffix.
TABLE_FORMATS = (".csv", ".parquet")


@dataclass(frozen=True)
class Axis:
    """One axis of the grid: its name, kind, target and values (radians for angles)."""

    name: str
    kind: str
    target: Any  # the dotted path; the two points of the line for "tilt"; None for "cases"
    values: tuple  # numbers, or case names
    vector: np.ndarray | None = None  # "along" or "about", unit for "about"
    cases: dict[str, dict] | None = None
    degrees: bool = False

    @property
    def labels(self) -> list:
        """The values as written in the file (degrees stay degrees)."""
        return [math.degrees(v) if self.degrees else v for v in self.values] if self.kind != "cases" else \
            list(self.values)


@dataclass
class Sweep:
    """A sweep file read and checked: the base scene document and the axes."""

    base: dict
    axes: list[Axis]
    method: str = "fast"
    description: str = ""
    source: str | None = None

    @property
    def shape(self) -> tuple[int, ...]:
        """The grid's shape: the number of values of each axis, in axis order."""
        return tuple(len(a.values) for a in self.axes)

    def points(self) -> list[tuple]:
        """Every grid point as a tuple of axis values (indices of ``values``), first axis slowest."""
        return [tuple(int(i) for i in idx) for idx in np.ndindex(*self.shape)]

    def label(self, point: tuple) -> dict[str, Any]:
        """The grid point ``point`` (a tuple of indices, as in :meth:`points`) as ``{axis name: value
        as written}``."""
        return {a.name: _plain(a.labels[i]) for a, i in zip(self.axes, point)}

    def document(self, point: tuple) -> dict:
        """The base scene with every axis applied at ``point``."""
        doc = copy.deepcopy(self.base)
        for k, (axis, i) in enumerate(zip(self.axes, point)):
            try:
                doc = _apply(doc, axis, axis.values[i])
            except GrasplessError as exc:
                at = ", ".join(f"{n}={v}" for n, v in self.label(point).items())
                raise GrasplessError(f"{exc.message} (at {at})", _join(f"axes[{k}]", exc.field),
                                     self.source) from None
        return doc


@dataclass
class SweepTable:
    """The result of :func:`run_sweep`: one row per grid point, first axis slowest."""

    sweep: Sweep
    z: np.ndarray  # grid-shaped; nan where the point failed
    feasible: np.ndarray  # grid-shaped bool
    errors: dict[tuple, str] = field(default_factory=dict)  # point -> error
    seconds: float = 0.0
    ran_on: str = ""  # "this process", "N processes" or "Dask"

    def rows(self) -> list[dict[str, Any]]:
        """One dict per grid point, first axis slowest: its axis values as written (:meth:`Sweep.label`),
        then ``feasible``, ``z`` (both ``None`` where the point failed) and ``error`` ("" if none)."""
        out = []
        for point in self.sweep.points():
            error = self.errors.get(point, "")
            out.append({**self.sweep.label(point),
                        "feasible": None if error else bool(self.feasible[point]),
                        "z": None if error else float(self.z[point]),
                        "error": error})
        return out

    def write(self, path: str | os.PathLike, format: str | None = None) -> None:
        """Write the table as ``format`` ("csv" or "parquet"; default: by the suffix of ``path``)."""
        path = Path(path)
        format = format or ("parquet" if path.suffix.lower() == ".parquet" else "csv")
        if format not in ("csv", "parquet"):
            raise GrasplessError(f"Expected 'csv' or 'parquet', got {format!r}", "format")
        (self._parquet if format == "parquet" else self._csv)(path)

    def _csv(self, path: Path) -> None:
        rows = self.rows()
        with path.open("w", newline="") as f:
            writer = csv.DictWriter(f, fieldnames=list(rows[0]))
            writer.writeheader()
            for row in rows:
                writer.writerow({k: "" if v is None else (repr(v) if isinstance(v, float) else v)
                                 for k, v in row.items()})

    def _parquet(self, path: Path) -> None:
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise GrasplessError("writing Parquet needs pyarrow: pip install pyarrow", source=str(path)) from None
        rows = self.rows()
        table = pa.table({k: [r[k] for r in rows] for k in rows[0]})
        pq.write_table(table, path)


def load_sweep(source: str | os.PathLike | dict, *, name: str | None = None) -> Sweep:
    """Read the sweep ``source``: a sweep file's path (TOML or JSON) or a dict with the same keys
    (``name``: the dict's file, for errors and for a relative ``scene`` path; a path names itself).
    Errors name the file and the field."""
    name = name if isinstance(source, dict) else str(source)
    data = source if isinstance(source, dict) else read_document(source)
    try:
        return _sweep(data, name)
    except GrasplessError as exc:
        raise exc.within(source=exc.source or name) from None


def _sweep(data: dict, name: str | None) -> Sweep:
    description = document_header(data, TOP_KEYS, ("scene", "axes"))
    method = data.get("method", "fast")
    if not isinstance(method, str) or method not in METHODS:
        raise GrasplessError(f"Expected one of {', '.join(sorted(METHODS))}, got {shown(method)}", "method")
    base = data["scene"]
    if isinstance(base, str):
        here = Path(name).parent if name else Path(".")
        path = here / base
        base = read_document(path)  # errors name that file
        scene_name = str(path)
    else:
        base = expect_table(base, "scene")
        scene_name = None
    try:
        load_scene(base, name=scene_name)  # the base scene must be valid on its own
    except GrasplessError as exc:
        raise (exc if scene_name else exc.within("scene", source=name)) from None
    axes = data["axes"]
    if not isinstance(axes, list) or not axes:
        raise GrasplessError("Expected a non-empty list of tables ([[axes]])", "axes")
    # Axis k is checked on the base scene with the axes before it at their first values, so that
    # a case may bring the fields a later axis moves; run_sweep then checks every combination.
    checked, reference = [], copy.deepcopy(base)
    for i, a in enumerate(axes):
        if not isinstance(a, dict):
            raise GrasplessError(f"Expected a table, got {type(a).__name__}", f"axes[{i}]")
        try:
            checked.append(_axis(a, reference))
            reference = _apply(reference, checked[-1], checked[-1].values[0])
        except GrasplessError as exc:
            raise exc.within(f"axes[{i}]") from None
    points = math.prod(len(a.values) for a in checked)
    if points > MAX_POINTS:
        raise GrasplessError(f"Expected at most {MAX_POINTS:,} grid points, got {points:,}", "axes")
    reference = copy.deepcopy(base)
    for i, axis in enumerate(checked):
        earlier = ", ".join(f"{a.name}={_plain(a.labels[0])}" for a in checked[:i])
        _check_values(reference, i, axis, earlier)
        reference = _apply(reference, axis, axis.values[0])
    names = [a.name for a in checked]
    for i, n in enumerate(names):
        if n in names[:i] or n in ("feasible", "z", "error"):
            raise GrasplessError(f"Expected a distinct name, not one of the table's own columns, got {shown(n)}",
                                 f"axes[{i}].name")
    return Sweep(base, checked, method, description, name)


def _check_values(reference: dict, k: int, axis: Axis, earlier: str) -> None:
    """Every value of axis ``k``, applied to ``reference`` (the base scene with the ``earlier`` axes
    at their first values), must make a valid scene file: a negative friction or a malformed case
    is a mistake of the sweep file, not of a grid point."""
    for i, value in enumerate(axis.values):
        try:
            load_scene(_apply(copy.deepcopy(reference), axis, value))
        except GrasplessError as exc:
            at = ", ".join(filter(None, [earlier, f"{axis.name}={_plain(axis.labels[i])}"]))
            raise GrasplessError(f"{exc.message} (at {at})", _join(f"axes[{k}]", exc.field)) from None


def _join(prefix: str, field: str | None) -> str:
    return f"{prefix}: {field}" if field else prefix


def _axis(data: dict, base: dict) -> Axis:
    check_keys(data, AXIS_KEYS)
    name = data.get("name")
    if not isinstance(name, str) or not name.strip():
        raise GrasplessError(f"Expected a non-empty string, got {shown(name)}", "name")
    kinds = [k for k in KINDS if k in data]
    if len(kinds) != 1:
        raise GrasplessError(f"Expected exactly one of {', '.join(KINDS)}, got {len(kinds)}", kinds[1] if kinds else
                             "set")
    kind = kinds[0]
    units = data.get("units", "rad")
    if units not in ("rad", "deg"):
        raise GrasplessError(f"Expected 'rad' or 'deg', got {shown(units)}", "units")
    degrees = units == "deg"
    if degrees and kind not in ("rotate", "tilt"):
        raise GrasplessError("Expected units only on an angle axis (rotate or tilt)", "units")
    if kind == "cases":
        cases = expect_table(data["cases"], "cases")
        if not cases:
            raise GrasplessError("Expected at least one case", "cases")
        if "values" in data:
            raise GrasplessError("Expected no values for a cases axis (the cases are its values)", "values")
        for key, case in cases.items():
            expect_table(case, f"cases.{key}")
        return Axis(name, kind, None, tuple(cases), cases={k: dict(v) for k, v in cases.items()})
    if "values" not in data:
        raise GrasplessError("Missing required field (a list, or {start, stop, num})", "values")
    values = _values(data["values"])
    if degrees:
        values = tuple(math.radians(v) for v in values)
    vector = None
    if kind in ("shift", "rotate"):
        key = "along" if kind == "shift" else "about"
        if key not in data:
            raise GrasplessError("Missing required field (a 3-vector in the scene's frame)", key)
        vector = check_vector(data[key], key, 3) if kind == "shift" else check_unit_direction(data[key], key)
    for key in ("along", "about"):
        if key in data and (vector is None or key != ("along" if kind == "shift" else "about")):
            raise GrasplessError(f"Expected no {key} for a {kind} axis", key)
    if kind == "tilt":
        line = check_array(data["tilt"], "tilt", (2, 3), "two points [[x, y, z], [x, y, z]] of the object frame [m]")
        if np.linalg.norm(line[1] - line[0]) < 1e-9:
            raise GrasplessError("Expected two distinct points of the line [m], got the same point twice", "tilt")
        return Axis(name, kind, line, values, degrees=degrees)
    target = data[kind]
    if not isinstance(target, str) or not target:
        raise GrasplessError(f"Expected a dotted path such as 'fingers.*.contact', got {shown(target)}", kind)
    axis = Axis(name, kind, target, values, vector, degrees=degrees)
    try:
        _apply(copy.deepcopy(base), axis, values[0])  # the path exists and holds what the kind needs
    except GrasplessError as exc:
        raise exc.within(kind) from None
    return axis


def _values(value: Any) -> tuple:
    if isinstance(value, dict):
        check_keys(value, RANGE_KEYS)
        for key in ("start", "stop", "num"):
            if key not in value:
                raise GrasplessError("Missing required field", f"values.{key}")
        start = check_number(value["start"], "values.start")
        stop = check_number(value["stop"], "values.stop")
        num = check_integer(value["num"], "values.num", minimum=1, maximum=100_000)
        return tuple(float(v) for v in np.linspace(start, stop, num))
    if not isinstance(value, list) or not value:
        raise GrasplessError(f"Expected a non-empty list of numbers or {{start, stop, num}}, got {shown(value)}",
                             "values")
    return tuple(check_number(v, f"values[{i}]") for i, v in enumerate(value))


def _apply(doc: dict, axis: Axis, value: Any) -> dict:
    """``doc`` with ``axis`` at ``value`` (edits ``doc`` in place and returns it)."""
    if axis.kind == "cases":
        return _merge(doc, copy.deepcopy(axis.cases[value]))
    if axis.kind == "tilt":
        pose = check_pose(doc.get("pose"), "pose")
        a, b = axis.target
        turn = pin.SE3(pin.exp3((b - a) / np.linalg.norm(b - a) * value), np.zeros(3))
        about_line = pin.SE3(np.eye(3), a) * turn * pin.SE3(np.eye(3), -a)
        tilted = pose * about_line
        q = pin.Quaternion(tilted.rotation).coeffs()
        doc["pose"] = {"position": [float(x) for x in tilted.translation], "quaternion": [float(x) for x in q]}
        return doc
    for parent, key, path in _targets(doc, axis.target.split("."), []):
        old = parent[key]
        if axis.kind == "set":
            parent[key] = value
            continue
        vec = check_vector(old, path, None)
        if axis.kind == "shift":
            if vec.size != 3:
                raise GrasplessError(f"Expected a 3-vector to shift, got {vec.size} numbers", path)
            parent[key] = (vec + value * axis.vector).tolist()
        else:
            if vec.size not in (3, 6):
                raise GrasplessError(f"Expected a 3-vector or a twist (6) to rotate, got {vec.size} numbers", path)
            r = pin.exp3(axis.vector * value)
            parent[key] = np.concatenate([r @ part for part in vec.reshape(-1, 3)]).tolist()
    return doc


def _targets(node: Any, parts: list[str], done: list[str]):
    """(container, key, dotted path) of every field that ``parts`` names under ``node``."""
    here = ".".join(done) or "the scene"
    key, rest = parts[0], parts[1:]
    if isinstance(node, dict):
        if key not in node:
            fields = ", ".join(node) or "-"
            raise GrasplessError(f"Expected a field {shown(key)} in {here}, got none (fields: {fields})",
                                 ".".join([*done, key]))
        keys = [key]
    elif isinstance(node, list):
        if key == "*":
            keys = list(range(len(node)))
        elif key.isascii() and key.isdigit() and len(key) < 19 and int(key) < len(node):
            keys = [int(key)]
        else:
            raise GrasplessError(f"Expected '*' or an index below {len(node)} into {here}, got {shown(key)}",
                                 ".".join([*done, key]))
    else:
        raise GrasplessError(f"Expected a table or a list at {here}, got {type(node).__name__}", here)
    for k in keys:
        path = [*done, str(k)]
        if rest:
            yield from _targets(node[k], rest, path)
        else:
            yield node, k, ".".join(path)


def _merge(doc: dict, case: dict) -> dict:
    for key, value in case.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            _merge(doc[key], value)
        else:
            doc[key] = value
    return doc


def _plain(v: Any) -> Any:
    return round(float(v), 12) if isinstance(v, (float, np.floating)) else v


def evaluate_chunk(task: tuple[Sweep, list[tuple]]) -> list[tuple[bool, float] | str]:
    """z at each grid point of a chunk: (feasible, z), or the error as one line.

    ``task`` is ``(sweep, points)``: the :class:`Sweep` and the grid points (index tuples) of the
    chunk.

    The worker builds the points' scenes (a task is the sweep and its points, not their
    documents: a big grid does not sit in memory twice). Starts on a cold engine, so that the
    numbers do not depend on what the worker did before.
    """
    sweep, points = task
    fast.clear_caches()
    out: list[tuple[bool, float] | str] = []
    for point in points:
        try:
            problem = load_scene(sweep.document(point), name=sweep.source).problem()
            r = evaluate(problem, method=sweep.method)
            out.append((bool(r.feasible), float(r.z)))
        except Exception as exc:  # reported with its point; the sweep goes on
            out.append(describe_error(exc))
    return out


def run_sweep(sweep: Sweep, *, workers: int = 0, dask: Any = None, progress: bool = False) -> SweepTable:
    """Evaluate every grid point of ``sweep``; identical numbers however it runs.

    ``dask``: on that Dask cluster (an address or a ``distributed.Client``). Else ``workers``
    local processes; 0 (the default) times the first chunk here and uses one process per CPU
    only if the rest would take longer than :data:`PROCESSES_PAY_S`. ``progress`` shows progress
    bars (the check of the grid's documents only for more than 10,000 points).
    """
    points = sweep.points()
    for p in tqdm(points, desc="check", unit="point", disable=None if progress and len(points) > 10_000 else True,
                  leave=False):
        sweep.document(p)  # an axis that breaks a later one is refused before any work
    chunks = [points[i:i + CHUNK] for i in range(0, len(points), CHUNK)]
    tasks = [(sweep, chunk) for chunk in chunks]
    sizes = [len(c) for c in chunks]
    started = time.perf_counter()
    outcomes: list = []
    if dask is None and workers == 0 and len(tasks) > 1:
        outcomes = run_tasks(evaluate_chunk, tasks[:1], workers=1, progress=progress, desc="sweep", unit="point",
                             sizes=sizes[:1])
        if (time.perf_counter() - started) * (len(tasks) - 1) < PROCESSES_PAY_S:
            workers = 1
    here = len(outcomes)  # chunks evaluated in this process to time them
    rest = tasks[here:]
    outcomes += run_tasks(evaluate_chunk, rest, workers=workers, dask=dask, progress=progress, desc="sweep",
                          unit="point", sizes=sizes[here:])
    processes = min(workers or os.cpu_count() or 1, len(rest))  # as run_tasks chooses
    ran_on = "Dask" if dask is not None else f"{processes} processes" if processes > 1 else "this process"
    if here and processes > 1:
        ran_on = f"this process, then {ran_on}"
    table = SweepTable(sweep, np.full(sweep.shape, math.nan), np.zeros(sweep.shape, dtype=bool), ran_on=ran_on)
    for chunk, outcome in zip(chunks, outcomes):
        values = [outcome.error] * len(chunk) if isinstance(outcome, TaskFailure) else outcome
        for point, value in zip(chunk, values):
            if isinstance(value, str):
                table.errors[point] = value
            else:
                table.feasible[point], table.z[point] = value
    table.seconds = time.perf_counter() - started
    return table


def _text(label: dict[str, Any]) -> str:
    return ", ".join(f"{k}={v}" for k, v in label.items())


def failure_lines(table: SweepTable) -> list[str]:
    """One line per failed point of ``table``: its input (axis values as written) and its error."""
    return [f"{_text(table.sweep.label(p))}: {e}" for p, e in table.errors.items()]
