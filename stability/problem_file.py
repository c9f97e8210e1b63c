"""Reading problems from JSON or TOML files (or dicts with the same keys)."""

from __future__ import annotations

import json
import tomllib
from os import PathLike
from pathlib import Path
from typing import Any

from .contacts import PointContact, SurfaceContact
from .errors import GrasplessError
from .problem import Problem, mass_matrix
from .validation import check_positive_definite

TOP_KEYS = {"description", "mass", "inertia", "mass_matrix", "known_wrench", "twist", "directions", "contacts", "surfaces"}
_COMMON = {"type": "kind", "normal": "normal", "friction": "friction", "edges": "edges"}
#: File keys of a contact and of a surface, and the dataclass fields they fill.
CONTACT_NAMES = {**_COMMON, "position": "p_in_object", "sliding_velocity": "sliding_velocity",
                 "jacobian": "jacobian", "torque": "torque"}
SURFACE_NAMES = {**_COMMON, "polygon": "polygon", "representation": "representation", "half_lines": "half_lines",
                 "relative_twist": "relative_twist"}


def load_problem(source: str | PathLike | dict) -> Problem:
    """Read a problem from a ``.json`` or ``.toml`` file, or from a dict with the same keys.

    Every error is a :class:`GrasplessError` naming the file and the field, e.g.
    ``"stationary.json: contacts[2].friction: Expected a number >= 0, got -0.2"``.
    """
    if isinstance(source, dict):
        return problem_from_dict(source)
    data = read_document(source)
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=str(source)) from None


def read_document(source: str | PathLike) -> dict:
    """The top-level mapping of a ``.toml`` file, or of a JSON file (any other suffix)."""
    path = Path(source)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise GrasplessError(f"cannot read the file: {exc.strerror or exc}", source=str(path)) from None
    except UnicodeDecodeError:
        raise GrasplessError("cannot read the file: it is not UTF-8 text", source=str(path)) from None
    return _parse(text, path)


def _parse(text: str, path: Path) -> dict:
    if path.suffix.lower() == ".toml":
        try:
            data = tomllib.loads(text)
        except tomllib.TOMLDecodeError as exc:
            raise GrasplessError(f"invalid TOML: {exc}", source=str(path)) from None
    else:
        try:
            data = json.loads(text)
        except json.JSONDecodeError as exc:
            raise GrasplessError(f"invalid JSON at line {exc.lineno} column {exc.colno}: {exc.msg}", source=str(path)) from None
        except RecursionError:
            raise GrasplessError("invalid JSON: nested too deeply", source=str(path)) from None
    if not isinstance(data, dict):
        raise GrasplessError(f"Expected an object at the top level, got {type(data).__name__}", source=str(path))
    return data


def problem_from_dict(data: dict) -> Problem:
    """Build a :class:`Problem` from the keys of a problem file."""
    check_keys(data, TOP_KEYS)
    if "mass_matrix" in data:
        if "mass" in data or "inertia" in data:
            raise GrasplessError("Expected either 'mass_matrix' or 'mass' with 'inertia', got both", "mass_matrix")
        m = check_positive_definite(data["mass_matrix"], "mass_matrix", 6)
    else:
        missing = [key for key in ("mass", "inertia") if key not in data]
        if missing:
            got = "neither" if len(missing) == 2 else f"only '{'mass' if missing == ['inertia'] else 'inertia'}'"
            raise GrasplessError(f"Expected 'mass' and 'inertia' (or 'mass_matrix'), got {got}", missing[0])
        m = mass_matrix(data["mass"], data["inertia"])
    if "known_wrench" not in data:
        raise GrasplessError("Expected the known wrench [fx, fy, fz, mx, my, mz] (e.g. gravity), got none", "known_wrench")
    contacts = [_item(c, i, "contacts", CONTACT_NAMES, PointContact) for i, c in enumerate(_list(data, "contacts"))]
    surfaces = [_item(s, i, "surfaces", SURFACE_NAMES, SurfaceContact) for i, s in enumerate(_list(data, "surfaces"))]
    kwargs: dict[str, Any] = {"contacts": contacts, "surfaces": surfaces}
    for key in ("twist", "directions"):
        if key in data:
            kwargs[key] = data[key]
    return Problem(m, data["known_wrench"], **kwargs)


def _list(data: dict, key: str) -> list:
    value = data.get(key, [])
    if not isinstance(value, list):
        raise GrasplessError(f"Expected a list, got {type(value).__name__}", key)
    return value


def _item(item: Any, index: int, key: str, names: dict[str, str], cls: type) -> Any:
    field = f"{key}[{index}]"
    if not isinstance(item, dict):
        raise GrasplessError(f"Expected an object, got {type(item).__name__}", field)
    try:
        check_keys(item, set(names))
        for required in ("type", "normal", "friction", "position" if cls is PointContact else "polygon"):
            if required not in item:
                raise GrasplessError("Missing required field", required)
        return cls(**_args(item, names))
    except GrasplessError as exc:
        raise exc.within(field) from None


def _args(item: dict, names: dict[str, str]) -> dict:
    """The constructor arguments of a contact from its file keys (``names``: file key -> field)."""
    return {field: item[key] for key, field in names.items() if key in item}


def check_keys(data: dict, allowed: set[str]) -> None:
    unknown = sorted(set(data) - allowed)
    if unknown:
        raise GrasplessError(f"Unknown field; expected one of {', '.join(sorted(allowed))}", unknown[0])
