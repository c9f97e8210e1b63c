"""The one exception root of graspless."""

from __future__ import annotations

import copy


class GrasplessError(ValueError):
    """Invalid input or an impossible request, with the field and file it concerns.

    ``message`` says what is wrong and, where possible, what was expected and what was given;
    ``field`` is the dotted path of the offending field, e.g. ``"contacts[2].normal"``, and
    ``source`` the file (or other origin) the field was read from (both None when unknown).
    """

    def __init__(self, message: str, field: str | None = None, source: str | None = None):
        self.message = message
        self.field = field
        self.source = source
        super().__init__(str(self))

    def __reduce__(self):
        # Copies and pickles (errors cross process boundaries in batches) rebuild the instance
        # from its attributes, not by calling __init__ again with a subclass's own signature.
        return _rebuild, (type(self), self.__dict__.copy())

    def __str__(self) -> str:
        parts = [p for p in (self.source, self.field) if p]
        return ": ".join([*parts, self.message])

    def within(self, prefix: str | None = None, source: str | None = None) -> GrasplessError:
        """Return a copy whose field is nested under ``prefix`` and whose source is set.

        ``prefix`` is the dotted path of the enclosing field (e.g. ``"contacts[2]"``), prepended to
        the copy's field; ``source`` is the file (or other origin) to record, the current source
        being kept when it is ``None``.
        """
        if prefix and self.field:
            sep = "" if self.field.startswith("[") else "."
            field = f"{prefix}{sep}{self.field}"
        else:
            field = prefix or self.field
        out = copy.copy(self)  # a subclass's own attributes (a solver's status, a piece count) are kept
        out.field, out.source = field, source or self.source
        out.args = (str(out),)
        return out


def _rebuild(cls: type, state: dict) -> GrasplessError:
    error = cls.__new__(cls)
    error.__dict__.update(state)
    error.args = (str(error),)
    return error


class SolverError(GrasplessError):
    """HiGHS could not settle an LP: the problem is numerically degenerate (e.g. contact points a
    rounding error apart, or a configuration within rounding of an edge or a threshold).

    ``what`` is the LP that failed, e.g. ``"a ray LP"``, and ``status`` the HiGHS model status
    the solver ended with, or ``None``: then ``what`` is the whole message. ``field`` (the dotted
    path of the offending field) and ``source`` (the file or other origin it was read from) are
    as in :class:`GrasplessError`.
    """

    def __init__(self, what: str, status: object, field: str | None = None, source: str | None = None):
        self.what, self.status = what, status
        message = what if status is None else (
            f"the LP solver (HiGHS) failed on {what} with status {status}: the problem is numerically degenerate "
            f"(contacts or the centre of mass within rounding of an edge, a threshold or each other)"
        )
        super().__init__(message, field, source)
