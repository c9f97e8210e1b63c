"""Reading documents: the top-level table of a JSON or TOML file, refused (a :class:`GrasplessError`
naming the file and the field) when it cannot be read, is not UTF-8 text, is too large, is not a
file, or is nested too deeply; and the checks every reader makes of a document's keys.

The readers of problems (:mod:`stability.problem_file`), scenes, sweeps, scenarios and plans are
built on it.
"""

from __future__ import annotations

import json
import os
import re
import stat
import sys
import tomllib
from os import PathLike
from pathlib import Path
from typing import Any, NoReturn

from .errors import GrasplessError
from .validation import MAX_MAGNITUDE, shown


def check_source(source: Any) -> None:
    """Refuse a ``source`` that is neither a path (a string or an ``os.PathLike`` of one) nor a
    dict: ``Path(5)`` would raise a TypeError naming nothing."""
    if not (isinstance(source, dict) or isinstance(source, (str, PathLike)) and isinstance(os.fspath(source), str)):
        raise GrasplessError(f"Expected a path or a dict, got {type(source).__name__}", "source")


def read_document(source: str | PathLike) -> dict:
    """The top-level mapping of a ``.toml`` file, or of a JSON file (any other suffix).

    ``source`` is the file's path; a file that cannot be read or parsed, or is nested too deeply
    (:data:`MAX_DEPTH`), raises :class:`GrasplessError` naming it.
    """
    path = Path(source)
    return _parse(read_text(path), path)


#: Largest input file read [bytes] (the shipped ones are below 1 MB; a plan of 10⁵ poses about 20).
MAX_FILE_BYTES = 64 * 2**20


def read_text(path: str | PathLike, what: str = "the file") -> str:
    """The UTF-8 text of the file ``path``, refused (:class:`GrasplessError` naming it) when it
    cannot be read, is not text, is larger than :data:`MAX_FILE_BYTES`, or is not a file or a
    pipe (a device such as /dev/zero never ends: it is refused before any byte is read).
    ``what`` names the file in the errors (``"the plan file"``)."""
    path = Path(path)
    try:
        with open(path, "rb") as f:
            mode = os.fstat(f.fileno()).st_mode
            kind = None if stat.S_ISFIFO(mode) else file_kind(mode)  # a pipe ends when its writer does
            if kind is not None:
                raise GrasplessError(f"cannot read {what}: it is {kind}, not a file", source=str(path))
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as exc:
        raise GrasplessError(f"cannot read {what}: {exc.strerror or exc}", source=str(path)) from None
    if len(data) > MAX_FILE_BYTES:
        raise GrasplessError(f"cannot read {what}: it is larger than {MAX_FILE_BYTES // 2**20} MB", source=str(path))
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError:
        raise GrasplessError(f"cannot read {what}: it is not UTF-8 text", source=str(path)) from None


def file_kind(mode: int) -> str | None:
    """What a file of ``mode`` (``os.stat``'s) is when it is not a regular file (None when it is)."""
    if stat.S_ISREG(mode):
        return None
    return ("a folder" if stat.S_ISDIR(mode) else "a character device" if stat.S_ISCHR(mode) else
            "a pipe" if stat.S_ISFIFO(mode) else
            "a block device" if stat.S_ISBLK(mode) else "a socket" if stat.S_ISSOCK(mode) else "something other than a file")


#: Deepest nesting of lists and tables a document may have, counting its top level (the shipped
#: examples need at most 8: a sweep's cases of fingers).
MAX_DEPTH = 64
DEEP = f"Expected lists and tables nested at most {MAX_DEPTH} levels deep, got more (nested too deeply)"
#: Stands in for an integer too long for ``int()`` when a refused document is read again.
_LONG = "\x00an integer too long to read\x00"


def _load(text: str, toml: bool) -> Any:
    return tomllib.loads(text) if toml else json.loads(text)


def _parse(text: str, path: Path) -> dict:
    """Parse, then check the nesting once (iteratively) so that no validator recurses too deep."""
    source, toml = str(path), path.suffix.lower() == ".toml"
    kind = "TOML" if toml else "JSON"
    try:
        data = _load(text, toml)
    except json.JSONDecodeError as exc:
        where = f"line {exc.lineno} column {exc.colno}"
        raise GrasplessError(f"invalid JSON at {where}: {exc.msg}", source=source) from None
    except tomllib.TOMLDecodeError as exc:
        raise GrasplessError(f"invalid TOML: {exc}", source=source) from None
    except RecursionError:
        _refuse(_cut_deep(text), toml, source, f"invalid {kind}: {DEEP}")
    except ValueError as exc:  # an integer of more digits than int() reads (sys.get_int_max_str_digits())
        if "integer string conversion" not in str(exc):
            raise GrasplessError(f"invalid {kind}: {exc}", source=source) from None
        digits = sys.get_int_max_str_digits()
        long_int = re.compile(rf"(?<![\w.])[+-]?\d(?:_?\d){{{digits},}}(?![\w.])")
        _refuse(long_int.sub(lambda _: json.dumps(_LONG), text), toml, source,
                f"invalid {kind}: {_long_message()}")
    if not isinstance(data, dict):
        raise GrasplessError(f"Expected an object at the top level, got {type(data).__name__}", source=source)
    _check_tree(data, source)
    return data


def _long_message() -> str:
    return (f"Expected a number of magnitude at most {MAX_MAGNITUDE:g}, "
            f"got an integer with more than {sys.get_int_max_str_digits()} digits")


def _refuse(text: str, toml: bool, source: str, message: str) -> NoReturn:
    """The error of a document the parser refused: at its field if ``text`` (the document repaired) parses."""
    try:
        data = _load(text, toml)
    except (RecursionError, ValueError):
        data = None
    if isinstance(data, dict):
        _check_tree(data, source, marked=True)
    raise GrasplessError(message, source=source)


def _check_tree(data: dict, source: str | None = None, marked: bool = False) -> None:
    """Refuse lists and tables nested more than :data:`MAX_DEPTH` levels deep (iteratively), naming the field
    (``marked``: also the integers :func:`_parse` replaced by ``_LONG``)."""
    stack: list[tuple[Any, int, tuple | None]] = [(data, 1, None)]  # node, depth, (key, parent's link)
    while stack:
        node, depth, link = stack.pop()
        for key, value in node.items() if isinstance(node, dict) else enumerate(node):
            if isinstance(value, (dict, list)):
                if depth >= MAX_DEPTH:
                    raise GrasplessError(DEEP, _field((key, link), named=True), source)
                stack.append((value, depth + 1, (key, link)))
            elif marked and value == _LONG:
                raise GrasplessError(_long_message(), _field((key, link)), source)


def _field(link: tuple | None, named: bool = False) -> str:
    """The dotted path of a link of :func:`_check_tree` (``named``: up to its last table key, at most 8 keys)."""
    keys = []
    while link is not None:
        key, link = link
        keys.append(key)
    keys.reverse()
    if named:
        keys = keys[: max(i for i, key in enumerate(keys) if isinstance(key, str)) + 1]
    more = "..." if named and len(keys) > 8 else ""
    shown_keys = keys[: 8 if more else None]
    return "".join(f"[{key}]" if isinstance(key, int) else f".{key_text(key)}" for key in shown_keys)[1:] + more


def _cut_deep(text: str) -> str:
    """``text`` with every list or table nested more than ``MAX_DEPTH + 1`` levels replaced by 0 (strings and
    comments skipped), so that the parser reads it and :func:`_check_tree` names the field."""
    cut = MAX_DEPTH + 2
    out, depth, last, quote, escaped = [], 0, 0, "", False
    for i, ch in enumerate(text):
        if escaped:
            escaped = False
        elif quote:
            escaped = ch == "\\" and quote == '"'
            quote = "" if ch == ("\n" if quote == "#" else quote) else quote
        elif ch in "\"'#":
            quote = ch  # "#": a comment, to the end of its line
        elif ch in "[{":
            depth += 1
            if depth == cut:
                out.append(text[last:i] + "0")
        elif ch in "]}":
            if depth == cut:
                last = i + 1
            depth -= 1
    return "".join(out) + (text[last:] if depth < cut else "")


def check_description(data: dict) -> str:
    """The ``description`` of the document ``data`` (a string, "" if none)."""
    description = data.get("description", "")
    if not isinstance(description, str):
        raise GrasplessError(f"Expected a string, got {type(description).__name__}", "description")
    return description


def check_keys(data: dict, allowed: set[str]) -> None:
    """Refuse (:class:`GrasplessError`, naming the first in sorted order) a key of the mapping
    ``data`` that is not in ``allowed``."""
    unknown = sorted(set(data) - allowed, key=str)
    if unknown:
        raise GrasplessError(f"Unknown field; expected one of {', '.join(sorted(allowed))}", key_text(unknown[0]))


def key_text(key: str) -> str:
    """The ``key`` of a document as a field name: as written if printable and short (at most 60
    characters), else abbreviated and quoted."""
    return key if isinstance(key, str) and key.isprintable() and 0 < len(key) <= 60 else shown(key)
