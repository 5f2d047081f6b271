"""Checks that turn untrusted nested lists into validated numpy arrays, or an InputError.

Everything loaded from a file passes through here once, at the edge; code inside the package
then works on plain arrays and trusts their shapes.
"""

from collections.abc import Mapping, Sequence
from numbers import Real

import numpy as np

from mjtrack import limits
from mjtrack.errors import InputError


def require_mapping(value, field: str) -> Mapping:
    if not isinstance(value, Mapping):
        raise InputError(field, f"must be a mapping of keys to values, got {_kind(value)}")
    return value


def check_keys(mapping: Mapping, field: str, *, required=(), optional=()) -> None:
    """Refuse unknown keys (a misspelt key must not be silently ignored) and missing ones."""
    allowed = set(required) | set(optional)
    for key in mapping:
        if key not in allowed:
            where = f"{field}.{key}" if field else str(key)
            raise InputError(where, f"unknown key (allowed: {', '.join(sorted(allowed))})")
    for key in required:
        if key not in mapping:
            where = f"{field}.{key}" if field else key
            raise InputError(where, "is required but missing")


def number(value, field: str, *, positive=False, nonnegative=False) -> float:
    if isinstance(value, bool) or not isinstance(value, Real):
        raise InputError(field, f"must be a number, got {_kind(value)}")
    try:
        value = float(value)
    except OverflowError:
        raise InputError(field, "must be a finite number, got an integer too large for one"
                         ) from None
    if not np.isfinite(value):
        raise InputError(field, f"must be finite, got {value}")
    if positive and value <= 0:
        raise InputError(field, f"must be positive, got {value:g}")
    if nonnegative and value < 0:
        raise InputError(field, f"must be non-negative, got {value:g}")
    return value


def integer(value, field: str, *, minimum: int | None = None,
            maximum: int | None = None) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise InputError(field, f"must be an integer, got {_kind(value)}")
    if isinstance(value, float) and not (np.isfinite(value) and value.is_integer()):
        raise InputError(field, f"must be an integer, got {value}")
    value = int(value)
    if minimum is not None and value < minimum:
        raise InputError(field, f"must be an integer >= {minimum}, got {value}")
    if maximum is not None and value > maximum:
        raise InputError(field, f"{value} exceeds the limit of {maximum} (see docs/limits.md)")
    return value


def boolean(value, field: str) -> bool:
    if not isinstance(value, bool):
        raise InputError(field, f"must be true or false, got {_kind(value)}")
    return value


def array(value, field: str, shape: tuple) -> np.ndarray:
    """A finite float array of the given shape; ``None`` in ``shape`` leaves that axis free.

    Booleans are refused where numbers belong: ``true`` in a position list is a typo, not 1.
    """
    try:
        _check_leaves(value, field)
    except RecursionError:
        raise InputError(field, "nests too deeply") from None
    try:
        out = np.array(value, dtype=float)
    except OverflowError:
        raise InputError(field, "holds an integer too large for a number") from None
    except ValueError:
        raise InputError(field, f"must be a regular array of shape {_shape_text(shape)}") from None
    if out.ndim != len(shape) or any(
        want is not None and have != want for have, want in zip(out.shape, shape, strict=True)
    ):
        raise InputError(
            field, f"must have shape {_shape_text(shape)}, got {_shape_text(out.shape)}"
        )
    if not np.all(np.isfinite(out)):
        raise InputError(field, "must hold finite numbers only (found NaN or infinity)")
    return out


REAL_KINDS = "fiu"
"""numpy dtype kinds of real numbers: floating, signed and unsigned integers."""
NOT_REAL = {"b": "holds booleans, not numbers", "U": "holds text, not numbers",
            "S": "holds bytes, not numbers", "M": "holds dates, not numbers",
            "m": "holds time spans, not numbers", "O": "holds Python objects, not numbers",
            "V": "is a structured array, not numbers", "c": "holds complex numbers"}
"""Why an array of another dtype kind is no array of real numbers."""


def real_array(value) -> tuple[np.ndarray | None, str]:
    """``value`` as a float array when it holds real numbers, and '' — or None and why not.

    Judged by what the array IS (its dtype), never by what numpy can make of it: text such
    as '1.5', bytes, booleans, dates, Python objects and structured arrays all convert to
    floats, and none is an answer; complex numbers would lose their imaginary parts; masked
    entries say there is no value; None, a ragged list or an integer beyond float range is
    'not an array of numbers'. For a plug-in's answers and actions, checked every step:
    unlike :func:`array` it neither walks the leaves nor names them."""
    if value is None or isinstance(value, str | bytes):
        return None, "is not an array of numbers"
    try:
        if np.ma.is_masked(value):
            return None, "has masked entries"
        raw = np.asarray(value)
        if raw.dtype.kind not in REAL_KINDS:
            return None, NOT_REAL.get(raw.dtype.kind, "is not an array of numbers")
        return raw.astype(float, copy=False), ""
    except (TypeError, ValueError, OverflowError):
        return None, "is not an array of numbers"


def binary_matrix(value, field: str, shape: tuple) -> np.ndarray:
    out = array(value, field, shape)
    if not np.all((out == 0) | (out == 1)):
        raise InputError(field, "must hold only 0 and 1")
    return out.astype(np.int8)


def symmetric_positive_definite(matrix: np.ndarray, field: str) -> None:
    """A covariance: symmetric, positive definite, and no eigenvalue below
    ``limits.VARIANCE``."""
    scale = max(1.0, float(np.max(np.abs(matrix))))
    if not np.allclose(matrix, matrix.T, rtol=0.0, atol=1e-9 * scale):
        raise InputError(field, "must be symmetric")
    try:
        np.linalg.cholesky(matrix)
    except np.linalg.LinAlgError:
        raise InputError(field, "must be positive definite") from None
    smallest = float(np.linalg.eigvalsh(0.5 * (matrix + matrix.T))[0])
    if smallest < limits.VARIANCE:
        raise InputError(field, f"has an eigenvalue of {smallest:.3g}, below the limit of "
                                f"{limits.VARIANCE:g} (see docs/limits.md)")


def positive_entries(values: np.ndarray, field: str) -> None:
    bad = np.flatnonzero(np.asarray(values) <= 0)
    if bad.size:
        raise InputError(f"{field}[{bad[0]}]", f"must be positive, got {values.flat[bad[0]]:g}")


def _check_leaves(value, field: str) -> None:
    if isinstance(value, bool):
        raise InputError(field, "must hold numbers, found a boolean")
    if isinstance(value, str | bytes) or value is None:
        raise InputError(field, f"must hold numbers, found {_kind(value)}")
    if isinstance(value, Sequence):
        for index, item in enumerate(value):
            _check_leaves(item, f"{field}[{index}]")
    elif not isinstance(value, Real | np.ndarray | np.number):
        raise InputError(field, f"must hold numbers, found {_kind(value)}")


def _kind(value) -> str:
    if value is None:
        return "null"
    if isinstance(value, bool):
        return "a boolean"
    if isinstance(value, str):
        return f"the string {value!r}"
    return f"a {type(value).__name__}"


def _shape_text(shape) -> str:
    return "(" + ", ".join("any" if s is None else str(s) for s in shape) + ")"
