"""What tells a scene document from a problem file, without importing the geometry (coal,
Pinocchio): ``graspless z problem.json`` should not pay a second of imports it does not use."""

from __future__ import annotations

#: The top-level keys of a scene document.
TOP_KEYS = {"description", "object", "pose", "motion", "environment", "fingers", "measure"}


def is_scene(data: dict) -> bool:
    """True when ``data`` (a parsed document) is a scene document (a key only scenes have, such as
    ``object``), False for a problem file."""
    return bool(set(data) & (TOP_KEYS - {"description"}))
