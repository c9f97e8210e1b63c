"""Reading problems from JSON or TOML files (or dicts with the same keys): the keys of a problem
file and the :class:`Problem` they build; the files themselves are read by :mod:`stability.documents`."""

from __future__ import annotations

from os import PathLike
from typing import Any

from .contacts import PointContact, SurfaceContact
from .documents import check_description, check_keys, check_source, read_document
from .errors import GrasplessError
from .problem import Problem, mass_matrix
from .validation import check_positive_definite

TOP_KEYS = {"description", "mass", "inertia", "mass_matrix", "known_wrench", "twist", "directions", "pieces", "contacts",
            "surfaces"}
_COMMON = {"type": "kind", "normal": "normal", "friction": "friction", "edges": "edges"}
#: File keys of a contact and of a surface, and the dataclass fields they fill.
CONTACT_NAMES = {**_COMMON, "position": "p_in_object", "sliding_velocity": "sliding_velocity",
                 "jacobian": "jacobian", "torque": "torque"}
SURFACE_NAMES = {**_COMMON, "polygon": "polygon", "representation": "representation", "half_lines": "half_lines",
                 "relative_twist": "relative_twist"}


def load_problem(source: str | PathLike | dict) -> Problem:
    """Read a problem from a ``.json`` or ``.toml`` file, or from a dict with the same keys.

    ``source`` is the file's path (TOML by its ``.toml`` suffix, JSON otherwise) or the dict.

    Every error is a :class:`GrasplessError` naming the file and the field, e.g.
    ``"stationary.json: contacts[2].friction: Expected a number >= 0, got -0.2"``.
    """
    if isinstance(source, dict):
        return problem_from_dict(source)
    check_source(source)
    data = read_document(source)
    try:
        return problem_from_dict(data)
    except GrasplessError as exc:
        raise exc.within(source=str(source)) from None


def problem_from_dict(data: dict) -> Problem:
    """Build a :class:`Problem` from ``data``, a dict with the keys of a problem file (:data:`TOP_KEYS`)."""
    if not isinstance(data, dict):
        raise GrasplessError(f"Expected a table of problem keys (a dict), got {type(data).__name__}", None)
    check_keys(data, TOP_KEYS)
    check_description(data)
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
    for key in ("twist", "directions", "pieces"):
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
