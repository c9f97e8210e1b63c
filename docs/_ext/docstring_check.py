"""The docstring rule of the API reference, as a Sphinx extension and a command.

Every public function, method, property and class of ``stability``, ``robots`` and ``planner``
(names without a leading underscore, in modules without one) has a docstring, and a function's
docstring names each of its parameters: as ````name```` in the prose (the project's style:
"``time_limit`` [s] overrides ...") or as an entry of an ``Args:`` / ``Parameters`` section.
A class with its own ``__init__`` names the constructor's parameters in the class or
``__init__`` docstring. A dataclass's generated docstring (``Name(a, b)``) counts as none.

In the Sphinx build (``docs/conf.py`` loads this module) every breach is a warning, so the build
with ``-W`` fails on it. As a command, ``python docs/_ext/docstring_check.py [PACKAGE ...]``
prints every breach and exits 1 if there is one.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import pkgutil
import re
import sys
from collections.abc import Iterator

PACKAGES = ("stability", "robots", "planner")


def _named(doc: str, name: str) -> bool:
    """Whether ``doc`` names parameter ``name`` (````name````, ```name```, or ``name:`` / ``name (type):``
    / ``name : type`` starting a line of an Args or Parameters section)."""
    bare = name.lstrip("*")
    for variant in {name, bare}:
        if f"``{variant}``" in doc or f"`{variant}`" in doc:
            return True
    return re.search(rf"^\s*\**{re.escape(bare)}\s*(\([^)]*\))?\s*:", doc, re.MULTILINE) is not None


def _doc(obj) -> str:
    doc = inspect.getdoc(obj) or ""
    if inspect.isclass(obj) and dataclasses.is_dataclass(obj) and doc.startswith(f"{obj.__name__}("):
        return ""  # the generated one
    return doc.strip()


def _parameters(func) -> list[str]:
    try:
        signature = inspect.signature(func)
    except (TypeError, ValueError):  # a builtin without a signature
        return []
    out = []
    for p in signature.parameters.values():
        if p.name in ("self", "cls"):
            continue
        out.append(("*" if p.kind is p.VAR_POSITIONAL else "**" if p.kind is p.VAR_KEYWORD else "") + p.name)
    return out


def problems(obj, what: str) -> list[str]:
    """The breaches of the rule by ``obj``, documented as ``what`` ("function", "method", "class",
    "property", ...): an empty list if it keeps it."""
    if isinstance(obj, property):
        obj = obj.fget
    if isinstance(obj, (staticmethod, classmethod)):
        obj = obj.__func__
    doc = _doc(obj)
    if what in ("function", "method", "property", "class") and not doc:
        return ["no docstring"]
    func = None
    if what in ("function", "method") and callable(obj):
        func = obj
    elif what == "class" and "__init__" in vars(obj) and not dataclasses.is_dataclass(obj):
        func = vars(obj)["__init__"]
        doc = doc + "\n" + (inspect.getdoc(func) or "")
    if func is None:
        return []
    missing = [name for name in _parameters(func) if not _named(doc, name)]
    return [f"parameter{'s' if len(missing) > 1 else ''} {', '.join(missing)} not named in the docstring"] if missing else []


def public_modules(package: str) -> list[str]:
    """The names of ``package`` and of its public modules (no part of the name starting with an
    underscore), the package first, the others sorted."""
    root = importlib.import_module(package)
    return [package] + sorted(m.name for m in pkgutil.walk_packages(root.__path__, f"{package}.")
                              if not any(part.startswith("_") for part in m.name.split(".")))


def public_objects(packages=PACKAGES) -> Iterator[tuple[str, object, str]]:
    """(qualified name, object, what) of every public function, class, method and property."""
    for package in packages:
        for module in map(importlib.import_module, public_modules(package)):
            for name, obj in vars(module).items():
                if name.startswith("_") or getattr(obj, "__module__", None) != module.__name__:
                    continue
                if inspect.isfunction(obj):
                    yield f"{module.__name__}.{name}", obj, "function"
                elif inspect.isclass(obj):
                    yield f"{module.__name__}.{name}", obj, "class"
                    for member, value in vars(obj).items():
                        if member.startswith("_"):
                            continue
                        if isinstance(value, property):
                            yield f"{module.__name__}.{name}.{member}", value, "property"
                        elif inspect.isfunction(value) or isinstance(value, (staticmethod, classmethod)):
                            yield f"{module.__name__}.{name}.{member}", value, "method"


def _on_docstring(app, what, name, obj, options, lines) -> None:
    from sphinx.util import logging

    if what not in ("function", "method", "class", "property"):
        return
    root = name.split(".")[0]
    if root not in PACKAGES or any(part.startswith("_") for part in name.split(".")):
        return
    defined = getattr(obj.fget if isinstance(obj, property) else obj, "__module__", None) or ""
    if defined.split(".")[0] not in PACKAGES:
        return  # a name imported from elsewhere (dataclass, lru_cache, Enum): autodoc skips it
    for problem in problems(obj, what):
        logging.getLogger(__name__).warning(f"{name}: {problem}", type="graspless", subtype="docstring")


def setup(app) -> dict:
    """The Sphinx extension: a warning for each breach of the rule (``autodoc-process-docstring``)."""
    app.connect("autodoc-process-docstring", _on_docstring)
    return {"parallel_read_safe": True, "parallel_write_safe": True}


def main(argv: list[str]) -> int:
    """Print every breach in the packages ``argv`` (default: all three); 1 if any."""
    found = [(name, p) for name, obj, what in public_objects(argv or PACKAGES) for p in problems(obj, what)]
    for name, problem in found:
        print(f"{name}: {problem}")
    print(f"{len(found)} breaches")
    return 1 if found else 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
