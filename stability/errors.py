"""The one exception root of graspless."""

from __future__ import annotations


class GrasplessError(ValueError):
    """Invalid input or an impossible request, with the field and file it concerns.

    Parameters
    ----------
    message:
        What is wrong and, where possible, what was expected and what was given.
    field:
        Dotted path of the offending field, e.g. ``"contacts[2].normal"``.
    source:
        The file (or other origin) the field was read from.
    """

    def __init__(self, message: str, field: str | None = None, source: str | None = None):
        self.message = message
        self.field = field
        self.source = source
        super().__init__(str(self))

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
        return type(self)(self.message, field=field, source=source or self.source)


class SolverError(GrasplessError):
    """HiGHS could not settle an LP: the problem is numerically degenerate (e.g. contact points a
    rounding error apart, or a support polygon with sliver corners).

    Parameters
    ----------
    what:
        The LP that failed, e.g. ``"a ray LP"``; with ``status`` ``None`` it is the whole message.
    status:
        The HiGHS model status the solver ended with, or ``None``.
    field:
        Dotted path of the offending field, as in :class:`GrasplessError`.
    source:
        The file (or other origin) the field was read from.
    """

    def __init__(self, what: str, status: object, field: str | None = None, source: str | None = None):
        self.what, self.status = what, status
        message = what if status is None else (
            f"the LP solver (HiGHS) failed on {what} with status {status}: the problem is numerically degenerate "
            f"(nearly coincident contacts or sliver polygons?); merging near-duplicate contact points usually helps"
        )
        super().__init__(message, field, source)

    def within(self, prefix: str | None = None, source: str | None = None) -> GrasplessError:
        """A :class:`SolverError` copy whose field is nested under ``prefix`` and whose source is
        ``source`` (see :meth:`GrasplessError.within`); its message is kept as it is."""
        copy = super().within(prefix, source)
        return SolverError(copy.message, None, copy.field, copy.source)
