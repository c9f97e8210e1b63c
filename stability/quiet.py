"""C-level output silenced: libraries that print banners to the process's stdout or stderr (HiGHS
at its first solver, PyBullet at its import and each connection) would otherwise break JSON
written to stdout and the CLI's one-line messages."""

from __future__ import annotations

import ctypes
import os
import sys
from collections.abc import Iterator
from contextlib import ExitStack, contextmanager


@contextmanager
def c_output_closed(descriptor: int = 1) -> Iterator[None]:
    """Run the body with the file ``descriptor`` (1: stdout, 2: stderr) on ``/dev/null``, then
    restore it (Python's own stream is flushed first, so nothing of it is lost, and C's buffers
    before the descriptor comes back)."""
    stream = sys.stdout if descriptor == 1 else sys.stderr
    if stream is not None:  # None: Python started without it
        stream.flush()
    try:
        saved = os.dup(descriptor)
    except OSError:  # closed: the banner has nowhere to go but /dev/null, which stays there
        saved = None
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        if devnull != descriptor:
            os.dup2(devnull, descriptor)
        yield
    finally:
        _flush_c_stdio()  # what the body printed may still be in C's buffer: to /dev/null with it
        if saved is not None:
            os.dup2(saved, descriptor)
            os.close(saved)
        if devnull != descriptor:
            os.close(devnull)


@contextmanager
def c_stdout_closed() -> Iterator[None]:
    """:func:`c_output_closed` for stdout."""
    with c_output_closed(1):
        yield


@contextmanager
def c_streams_closed() -> Iterator[None]:
    """:func:`c_output_closed` for stdout and stderr."""
    with ExitStack() as stack:
        stack.enter_context(c_output_closed(1))
        stack.enter_context(c_output_closed(2))
        yield


def _flush_c_stdio() -> None:
    try:
        ctypes.CDLL(None).fflush(None)
    except (OSError, AttributeError):  # no C library to ask: nothing buffered there
        pass
