"""Output files of the commands: checked before any work, written to temporaries and renamed
into place together, so that a failure leaves no half output."""

from __future__ import annotations

import contextlib
import hashlib
import os
import shutil
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from stability import GrasplessError
from stability.documents import file_kind


#: Picture formats ``--plot`` writes (by the file's suffix).
PLOT_FORMATS = (".png", ".pdf", ".svg")


#: Bytes of one file name, at most, where the filesystem does not say (``os.pathconf``).
NAME_MAX = 255


@dataclass(frozen=True)
class Output:
    """An output file, checked before any work: the user's path, the option that named it, the
    file written (``target``: the path, or the file a symbolic link there points to, so that the
    link stays a link; None: the path) and the temporary in the target's folder that it is written
    to first (then renamed onto the target)."""

    path: Path
    option: str
    target: Path | None = None

    def __post_init__(self) -> None:
        if self.target is None:
            object.__setattr__(self, "target", self.path)

    @property
    def temporary(self) -> Path:
        """The temporary, hidden, in the target's folder: ``.NAME.PID.tmp``, or a short name from a
        hash of NAME when that would be too long for the filesystem."""
        name = f".{self.target.name}.{os.getpid()}.tmp"
        if len(os.fsencode(name)) > _name_max(self.target.parent):  # a long name: a short, distinct temporary
            digest = hashlib.sha1(os.fsencode(self.target.name)).hexdigest()[:16]
            name = f".graspless-{digest}.{os.getpid()}.tmp"
        return self.target.parent / name

    def error(self, message: str) -> GrasplessError:
        """A :class:`~stability.GrasplessError` of ``message`` naming the option and the user's path."""
        return GrasplessError(message, self.option, str(self.path))

    def write_error(self, exc: OSError) -> GrasplessError:
        """A write that failed with ``exc``, named by the user's path (never the temporary's)."""
        return self.error(f"cannot write the file: {exc.strerror or exc}")


def _name_max(folder: Path) -> int:
    try:
        return os.pathconf(folder if os.path.isdir(folder) else ".", "PC_NAME_MAX")
    except (OSError, ValueError):
        return NAME_MAX


def check_output(value: str | None, option: str, suffixes: tuple[str, ...] | None = None,
                  what: str = "a picture") -> Output | None:
    """Refuse an output path before any work, not after: an empty path, a name too long, a folder,
    a missing folder, a bad suffix, a folder that cannot be written to (a temporary is created and
    removed there: this also catches read-only filesystems, /proc and paths too long).

    ``value`` is the path the user gave to ``option`` (None: not given, returns None);
    ``suffixes`` the accepted suffixes, lower case (None: any); ``what`` names the file in the
    error about a suffix (``"a picture"``, ``"a table"``)."""
    if value is None:
        return None
    output = output_path(value, option)
    if suffixes is not None and output.path.suffix.lower() not in suffixes:
        raise output.error(f"Expected {what} file ending in {', '.join(suffixes)}, got {output.path.name!r}")
    _probe(output.temporary, output)
    return output


def output_path(value: str, option: str, folder: bool = False, parent: bool = True) -> Output:
    """``value`` as an :class:`Output` of ``option``, refused when empty, with a name too long, or
    when it cannot become a file (``folder``: a folder) in an existing folder (``parent``:
    checked). Nothing is created."""
    if not value:
        raise GrasplessError(f"Expected a {'folder' if folder else 'file'} path, got an empty one", option)
    if not folder and value.endswith((os.sep, os.altsep or os.sep)):  # Path() would drop the slash
        raise GrasplessError(f"Expected a file path, got a folder path ending in {value[-1]!r}", option, value)
    output = Output(Path(value), option)
    limit = _name_max(output.path.parent)
    for part in output.path.parts:
        size = len(os.fsencode(part))
        if size > limit:
            shown = part if len(part) <= 40 else f"{part[:20]}...{part[-12:]}"
            raise output.error(f"Expected file and folder names of at most {limit} bytes, got {size} ({shown!r})")
    if not folder and os.path.isdir(value):
        raise output.error("cannot write there: it is a folder")
    if not folder and os.path.exists(value) and not os.path.isfile(value):
        # The rename into place would replace a device or a pipe with a regular file.
        kind = file_kind(os.stat(value).st_mode)
        raise output.error(f"cannot write there: it is {kind}, not a file (outputs are files, renamed into place)")
    if folder and os.path.lexists(value) and not os.path.isdir(value):
        raise output.error("Expected a folder, got a file" if os.path.exists(value) else
                           f"cannot write there: it is a link to {os.readlink(value)!r}, which does not exist")
    if parent and not os.path.isdir(output.path.parent):
        where = "parent folder" if folder else "folder"
        raise output.error(f"cannot write there: the {where} does not exist"
                           if not os.path.lexists(output.path.parent) else
                           f"cannot write there: {str(output.path.parent)!r} is not a folder")
    if not folder and os.path.islink(value):
        output = Output(output.path, option, _link_target(output))
    return output


def _link_target(output: Output) -> Path:
    """The file the symbolic link ``output.path`` points to (through every link of a chain): the
    rename onto the link itself would replace it with a regular file. A dangling link names a
    file to create, refused when its folder does not exist or the links loop."""
    try:
        os.stat(output.path)
    except FileNotFoundError:
        pass
    except OSError as exc:  # ELOOP
        raise output.error(f"cannot write there: it is a link that cannot be followed: {exc.strerror or exc}") from None
    target = Path(os.path.realpath(output.path))
    if not os.path.isdir(target.parent):
        raise output.error(f"cannot write there: it is a link to {os.readlink(output.path)!r}, "
                           f"whose folder does not exist")
    return target


def _probe(temporary: Path, output: Output) -> None:
    """Create and remove ``temporary`` (a file in the output's folder): the folder can be written."""
    try:
        os.close(os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600))
        os.unlink(temporary)
    except FileExistsError:  # a temporary of an earlier process of this pid: the write replaces it
        pass
    except OSError as exc:
        raise output.error(f"cannot create a file in {str(temporary.parent)!r}: {exc.strerror or exc}") from None


def check_distinct(outputs: Sequence[Output | None], inputs: Sequence[tuple[str, str]]) -> None:
    """Refuse, before any work, one of the ``outputs`` (None: not given) that is one of the
    ``inputs`` ((what, path), e.g. ("scenario file", path)) or the same file as another output:
    same path, also through relative paths, symbolic links and hard links."""
    outputs = [o for o in outputs if o is not None]
    for k, output in enumerate(outputs):
        for what, path in inputs:
            if _same_file(output.path, Path(path)):
                raise output.error(f"cannot write there: it is an input, the {what} {path}")
        for other in outputs[:k]:
            if _same_file(output.path, other.path):
                raise output.error(f"cannot write there: {other.option} names the same file ({other.path})")


def _same_file(a: Path, b: Path) -> bool:
    try:
        if a.resolve() == b.resolve():
            return True
    except (OSError, RuntimeError):  # a loop of links: compare what exists
        pass
    try:
        return os.path.samefile(a, b)  # hard links (both must exist)
    except (OSError, ValueError):
        return False


@contextlib.contextmanager
def staging(out: Path, names: list[str]):
    """A folder inside ``out`` (made if need be) to write ``names`` into; they are moved into
    ``out`` when the block succeeds (same filesystem: renames), and nothing reaches ``out`` when
    it fails (a folder made here is removed again). Errors name ``out``, never the staging folder."""
    made = not os.path.lexists(out)
    stage = out / f".staging-{os.getpid()}"

    def shown(path) -> str:  # the user's name of a path in the staging folder
        path = Path(os.fsdecode(path)) if path is not None else out
        return str(out / path.relative_to(stage)) if path == stage or stage in path.parents else str(path)

    try:
        out.mkdir(exist_ok=True)
        shutil.rmtree(stage, ignore_errors=True)
        stage.mkdir()
        yield stage
        for name in names:
            os.replace(stage / name, out / name)
    except OSError as exc:
        raise GrasplessError(f"cannot write the results: {exc.strerror or exc}", "--out",
                             shown(exc.filename)) from None
    except GrasplessError as exc:  # e.g. the database, named by its file in the staging folder
        raise GrasplessError(exc.message, exc.field or "--out", shown(exc.source)) from None
    finally:
        shutil.rmtree(stage, ignore_errors=True)
        if made:
            with contextlib.suppress(OSError):  # removed only when empty; gone or never made: nothing to do
                out.rmdir()


def check_folder(value: str, option: str) -> Path:
    """Refuse, before any work, the output folder ``value`` of ``option`` that cannot be made or
    written to: it is a file or a link to nothing, its parent is missing, or a folder or file made
    there (and removed at once) fails: /proc, read-only filesystems, names too long. Returns its
    path; nothing is left behind."""
    output = output_path(value, option, folder=True)
    if os.path.isdir(value):
        _probe(output.path / f".graspless-probe.{os.getpid()}.tmp", output)
    else:
        try:
            os.mkdir(value)
            os.rmdir(value)
        except OSError as exc:
            raise output.error(f"cannot create the folder: {exc.strerror or exc}") from None
    return output.path


def write_files(files: list[tuple[Output | None, Any]]) -> None:
    """``write(temporary path)`` for every (output, write) of ``files`` whose output is given
    (not None); all are renamed into place only when all exist, so that a failure leaves no half
    output. Errors name the user's path (and option), never the temporary."""
    files = [(o, w) for o, w in files if o is not None]
    current = None
    try:
        for current, write in files:
            write(current.temporary)
        for current, _ in files:
            os.replace(current.temporary, current.target)
    except OSError as exc:
        raise current.write_error(exc) from None
    finally:
        for output, _ in files:
            with contextlib.suppress(OSError):
                output.temporary.unlink(missing_ok=True)
