"""``check_*`` validators used at the API boundary.

Each returns a clean value (a float64 array, a float, an int) or raises
:class:`GrasplessError` naming the field, with messages of the form
"Expected X with shape (6,), got (5,)".
"""

from __future__ import annotations

import math
import reprlib
import sys
from collections.abc import Iterable
from enum import Enum
from typing import Any, TypeVar

import numpy as np

from .errors import GrasplessError


#: Largest magnitude accepted for any input number: beyond it no physical unit system is meant,
#: and products in the LPs would overflow.
MAX_MAGNITUDE = 1e12
#: Largest Coulomb coefficient accepted. Physical ones are below about 2; past 1e3 a cone's normal
#: component falls towards the LPs' tolerances next to its tangential ones, and the answers stop
#: being reliable (measured: HiGHS fails on some random problems from 1e5, the stationary cuboid
#: loses a piece at 1e8 and its equilibrium at 1e9). 1e3 is no slip for any practical purpose.
MAX_FRICTION = 1e3

E = TypeVar("E", bound=Enum)


_REPR = reprlib.Repr()
_REPR.maxlevel, _REPR.maxlist, _REPR.maxstring, _REPR.maxother = 3, 8, 60, 60


def shown(value: Any) -> str:
    """``repr(value)`` of any ``value``, for messages: long or deeply nested values abbreviated with "..."."""
    try:
        return _REPR.repr(value)
    except ValueError:  # an integer too long for str()
        return f"an integer with more than {sys.get_int_max_str_digits()} digits"


def check_array(value: Any, field: str, shape: tuple[int | None, ...], what: str = "an array") -> np.ndarray:
    """Convert ``value`` (a number, nested lists or an array) to a finite float64 array of the
    expected ``shape`` (``None`` for an axis of any length).

    Only numbers are accepted: strings and booleans are refused, not converted. ``field`` is the
    dotted path of the field, named by the :class:`GrasplessError`; ``what`` is how the messages
    call the expected value (``"an array"``, the default, ``"a matrix"``, ...).
    """
    if (type(value) is np.ndarray and value.dtype == np.float64 and value.ndim == len(shape)
            and all(want is None or got == want for got, want in zip(value.shape, shape))):
        # The common case, a float64 array of the right shape: the same checks, no conversion.
        if value.size and not (np.isfinite(value).all() and np.abs(value).max() <= MAX_MAGNITUDE):
            return check_array(value.tolist(), field, shape, what)  # the general path's message
        return value.copy()
    if isinstance(value, (str, bytes, dict)) or value is None:
        raise GrasplessError(f"Expected {what} with shape {_shape_str(shape)}, got {type(value).__name__}", field)
    if isinstance(value, (list, tuple)) and _has_bool(value):
        raise GrasplessError(f"Expected {what} of numbers with shape {_shape_str(shape)}, got a boolean in it", field)
    try:
        arr = np.array(value)
    except (TypeError, ValueError, OverflowError):
        raise GrasplessError(f"Expected {what} of numbers with shape {_shape_str(shape)}, got {shown(value)}",
                             field) from None
    if arr.dtype == object:  # ragged lists, or integers too large for int64
        try:
            arr = np.array(value, dtype=float)
        except OverflowError:
            raise GrasplessError(f"Expected numbers of magnitude at most {MAX_MAGNITUDE:g}, got a larger one", field) from None
        except (TypeError, ValueError):
            raise GrasplessError(
                f"Expected {what} of numbers with shape {_shape_str(shape)}, got nested lists of unequal lengths", field
            ) from None
    if arr.dtype.kind not in "iuf" and arr.size:
        kind = {"b": "booleans", "U": "strings", "S": "strings"}.get(arr.dtype.kind, f"{arr.dtype} values")
        raise GrasplessError(f"Expected {what} of numbers with shape {_shape_str(shape)}, got {kind}", field)
    try:
        arr = arr.astype(float)
    except OverflowError:
        raise GrasplessError(f"Expected numbers of magnitude at most {MAX_MAGNITUDE:g}, got a larger one", field) from None
    if arr.ndim != len(shape) or any(want is not None and got != want for got, want in zip(arr.shape, shape)):
        raise GrasplessError(f"Expected {what} with shape {_shape_str(shape)}, got {arr.shape}", field)
    if not np.all(np.isfinite(arr)):
        values = np.array2string(arr, threshold=12, max_line_width=10**6).replace("\n", "")
        raise GrasplessError(f"Expected finite numbers, got {values}", field)
    if arr.size and np.abs(arr).max() > MAX_MAGNITUDE:
        raise GrasplessError(f"Expected numbers of magnitude at most {MAX_MAGNITUDE:g}, got {np.abs(arr).max():g}", field)
    return arr


def _has_bool(value: list | tuple) -> bool:
    """True if a (nested) list holds a boolean, which numpy would silently turn into 0 or 1 (iterative: any depth)."""
    stack = [value]
    while stack:
        for v in stack.pop():
            if isinstance(v, bool):
                return True
            if isinstance(v, (list, tuple)):
                stack.append(v)
    return False


def check_vector(value: Any, field: str, size: int | None = None) -> np.ndarray:
    """``value`` as a finite vector of ``size`` numbers (any length when ``size`` is ``None``);
    errors name the field ``field``."""
    return check_array(value, field, (size,), "a vector")


def check_wrenches(value: Any, field: str = "known_wrenches") -> np.ndarray:
    """``value`` as a finite (B, 6) float64 array of wrenches [N, N·m] (one row per query), a
    C-contiguous copy (:func:`check_array`); errors name the field ``field``."""
    return np.ascontiguousarray(check_array(value, field, (None, 6), "an array of wrenches"))


def check_unit_direction(value: Any, field: str) -> np.ndarray:
    """``value`` as a nonzero 3-vector, returned normalized; errors name the field ``field``."""
    v = check_vector(value, field, 3)
    if np.abs(v).max() < 1e-12:
        raise GrasplessError(f"Expected a nonzero direction, got {v.tolist()}", field)
    v = v / np.abs(v).max()
    return v / np.linalg.norm(v)


def check_number(value: Any, field: str, minimum: float | None = None, strict: bool = False) -> float:
    """``value`` as a finite real number, optionally bounded below by ``minimum`` (``>= minimum``,
    or ``> minimum`` when ``strict``); errors name the field ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, float, np.integer, np.floating)):
        raise GrasplessError(f"Expected a number, got {shown(value)}", field)
    try:
        x = float(value)
    except OverflowError:
        raise GrasplessError(f"Expected a number of magnitude at most {MAX_MAGNITUDE:g}, got a larger one", field) from None
    if not math.isfinite(x):
        raise GrasplessError(f"Expected a finite number, got {shown(value)}", field)
    if abs(x) > MAX_MAGNITUDE:
        raise GrasplessError(f"Expected a number of magnitude at most {MAX_MAGNITUDE:g}, got {exact(x)}", field)
    if minimum is not None and (x <= minimum if strict else x < minimum):
        bound = ">" if strict else ">="
        raise GrasplessError(f"Expected a number {bound} {minimum:g}, got {exact(x)}", field)
    return x


def exact(x: float) -> str:
    """``x`` for a message: ``{x:g}`` when that is ``x``, else its repr, so that a refused value
    is never shown rounded onto the bound it broke (1000.0000000001, not 1000)."""
    short = f"{x:g}"
    return short if float(short) == x else repr(x)


def check_friction(value: Any, field: str = "friction") -> float:
    """``value`` as a Coulomb coefficient in ``[0, MAX_FRICTION]``; errors name the field ``field``."""
    mu = check_number(value, field, minimum=0.0)
    if mu > MAX_FRICTION:
        raise GrasplessError(
            f"Expected a friction coefficient of at most {MAX_FRICTION:g}, got {exact(mu)}: past it the LPs lose the normal "
            f"force next to the tangential ones and z is not reliable (physical coefficients are below about 2; "
            f"{MAX_FRICTION:g} already means no slip)",
            field,
        )
    return mu


def check_list(value: Any, field: str, what: str) -> list:
    """``value`` as a list: any iterable but a string, bytes or a dict (whose iteration is rarely
    meant); ``what`` names the items in the error (``"PointContact"``), which names ``field``."""
    if isinstance(value, (str, bytes, dict)) or not isinstance(value, Iterable):
        raise GrasplessError(f"Expected a list of {what}, got {type(value).__name__}", field)
    return list(value)


def check_flag(value: Any, field: str) -> bool:
    """``value`` as a flag: a bool or a numpy bool only (a string or a list is a mistake, not a
    truth value); errors name the field ``field``."""
    if not isinstance(value, (bool, np.bool_)):
        raise GrasplessError(f"Expected True or False, got {shown(value)}", field)
    return bool(value)


def check_integer(value: Any, field: str, minimum: int, maximum: int | None = None) -> int:
    """``value`` as an integer in ``[minimum, maximum]``: at least ``minimum`` and at most
    ``maximum`` (no upper bound when it is ``None``; an integral float is accepted); errors name
    the field ``field``."""
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) and not (
        isinstance(value, float) and value.is_integer()
    ):
        raise GrasplessError(f"Expected an integer, got {shown(value)}", field)
    n = int(value)
    if n < minimum:
        raise GrasplessError(f"Expected an integer >= {minimum}, got {shown(n)}", field)
    if maximum is not None and n > maximum:
        raise GrasplessError(f"Expected an integer <= {maximum}, got {shown(n)}", field)
    return n


def check_enum(cls: type[E], value: Any, field: str) -> E:
    """The member of the enum ``cls`` named by ``value`` (a member or its value, e.g. ``"union"``);
    any other value raises :class:`GrasplessError` naming the ``field`` and the choices."""
    try:
        return cls(value)
    except ValueError:
        names = ", ".join(repr(k.value) for k in cls)
        raise GrasplessError(f"Expected one of {names}, got {shown(value)}", field) from None


def check_choice(value: Any, field: str, choices: Any) -> str:
    """``value`` as one of the names ``choices`` (e.g. the keys of a dict of backends); any other
    value (also a list or another unhashable one) raises :class:`GrasplessError` naming ``field``."""
    if not isinstance(value, str) or value not in choices:
        raise GrasplessError(f"Expected one of {', '.join(map(repr, sorted(choices)))}, got {shown(value)}", field)
    return value


def check_threshold(value: Any, field: str = "threshold") -> float | None:
    """``value`` as a threshold of z (a number >= 0: z is never negative), or None for none; errors
    name the field ``field``."""
    return None if value is None else check_number(value, field, minimum=0.0)


def check_positive_definite(value: Any, field: str, size: int) -> np.ndarray:
    """``value`` as a symmetric positive-definite ``size`` x ``size`` matrix (symmetrized);
    errors name the field ``field``."""
    m = check_array(value, field, (size, size), "a matrix")
    scale = max(1.0, float(np.max(np.abs(m))))
    if not np.allclose(m, m.T, rtol=0.0, atol=1e-9 * scale):
        raise GrasplessError("Expected a symmetric matrix, got an asymmetric one", field)
    m = 0.5 * (m + m.T)
    try:
        np.linalg.cholesky(m)
    except np.linalg.LinAlgError:
        eig = np.linalg.eigvalsh(m)
        raise GrasplessError(
            f"Expected a positive-definite matrix, got eigenvalues {np.array2string(eig, precision=4)}", field
        ) from None
    return m


def _shape_str(shape: tuple[int | None, ...]) -> str:
    inner = ", ".join("n" if s is None else str(s) for s in shape)
    return f"({inner},)" if len(shape) == 1 else f"({inner})"
