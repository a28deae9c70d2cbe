"""Input checks shared by every layer: one path for vectors, one way to quote a bad value.

Every public function that takes a vector from a user (a configuration, a velocity, a
target, a command) converts it with :func:`check_vector`, so bad input always gets the same
kind of message: a :class:`ValueError` (or a subclass chosen by the caller) that names the
quantity and quotes the offending value, cut to a readable length by :func:`short_repr`.
"""

from __future__ import annotations

import math
import reprlib

import numpy as np

__all__ = ["check_scalar", "check_vector", "short_repr"]

#: Longest quotation of a value in an error message, characters.
MAX_QUOTE = 120

_repr = reprlib.Repr()
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 8
_repr.maxstring = _repr.maxother = MAX_QUOTE
_repr.maxlevel = 3

_FLOAT64 = np.dtype(np.float64)


def short_repr(value: object, limit: int = MAX_QUOTE) -> str:
    """``repr(value)`` cut to at most ``limit`` characters, cheap even for huge values.

    Arrays are summarised by shape and dtype plus their first entries, never formatted
    whole, so an error about a 50 MB array prints one short line.

    Example:
        >>> short_repr(list(range(1000)))
        '[0, 1, 2, 3, 4, 5, 6, 7, ...]'
        >>> short_repr(np.zeros((1000, 1000)))
        'array of shape (1000, 1000), float64: [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, ...]'
    """
    if isinstance(value, np.ndarray):
        if value.size <= 8 and value.ndim <= 1:
            text = repr(value.tolist())
        else:
            head = value.reshape(-1)[:8].tolist()
            text = f"array of shape {value.shape}, {value.dtype}: {_repr.repr(head)[:-1]}, ...]"
    else:
        try:
            text = _repr.repr(value)
        except Exception:  # a user object whose __repr__ fails
            text = f"<{type(value).__name__}>"
    if len(text) > limit:
        text = text[: max(limit - 3, 0)] + "..."
    return text


def check_vector(
    what: str,
    value: object,
    size: int,
    names: tuple[str, ...] = (),
    error: type[ValueError] = ValueError,
) -> np.ndarray:
    """``value`` as a finite float vector of shape ``(size,)``, or ``error`` naming the problem.

    Args:
        what: how the message names the quantity (``"configuration q"``).
        value: anything array-like of real numbers (text, complex numbers, ragged or nested
            sequences and ``None`` are refused).
        size: the length required.
        names: names of the entries, used to say which ones are not finite.
        error: the exception class raised (a :class:`ValueError` subclass).

    Returns:
        ``value`` itself when it already is a finite float64 vector of that shape (no copy),
        otherwise a new float array.

    The fast path (an existing float64 array of the right shape whose entries sum to a
    finite number) costs well under a microsecond, so the controller's hot path can call it
    every step.

    Example:
        >>> check_vector("configuration q", [0, 1, 2], 3).tolist()
        [0.0, 1.0, 2.0]
        >>> check_vector("configuration q", [0, float("nan"), 2], 3, ("x", "y", "z"))
        Traceback (most recent call last):
        ...
        ValueError: configuration q has non-finite entries ['y']: [0.0, nan, 2.0]
    """
    # A finite sum means every entry is finite; an infinite sum of finite entries (huge
    # values) falls through to the element-wise check below.
    if (type(value) is np.ndarray and value.dtype is _FLOAT64 and value.shape == (size,)
            and math.isfinite(sum(value.tolist()))):
        return value
    return _check_vector_slow(what, value, size, names, error)


def _check_vector_slow(what: str, value: object, size: int, names: tuple[str, ...],
                       error: type[ValueError]) -> np.ndarray:
    try:
        if value is None or isinstance(value, str | bytes):
            raise TypeError(type(value).__name__)
        raw = np.asarray(value)
        if raw.dtype.kind in "USc":  # text or complex numbers
            raise TypeError(f"dtype {raw.dtype}")
        arr = raw.astype(float, copy=raw.dtype is not _FLOAT64)
    except (TypeError, ValueError, OverflowError) as exc:
        raise error(f"{what} must be {size} numbers, got {short_repr(value)}") from exc
    if arr.shape != (size,):
        raise error(f"{what} must have shape ({size},), got shape {arr.shape}: "
                    f"{short_repr(value)}")
    finite = np.isfinite(arr)
    if not finite.all():
        bad = [names[i] if i < len(names) else str(i) for i in np.flatnonzero(~finite)]
        raise error(f"{what} has non-finite entries {bad}: {short_repr(arr)}")
    return arr


def check_scalar(what: str, value: object, error: type[ValueError] = ValueError) -> float:
    """``value`` as a finite Python float, or ``error`` naming the quantity.

    Accepts Python and numpy real numbers (and 0-d arrays); refuses text, ``None``, booleans,
    arrays of other shapes and non-finite values.

    Example:
        >>> check_scalar("time step dt", 0.01)
        0.01
        >>> check_scalar("time step dt", float("inf"))
        Traceback (most recent call last):
        ...
        ValueError: time step dt must be finite, got inf
    """
    if type(value) is float:
        if math.isfinite(value):
            return value
        raise error(f"{what} must be finite, got {value!r}")
    if isinstance(value, bool | np.bool_ | str | bytes) or value is None or (
        isinstance(value, np.ndarray) and value.shape != ()
    ):
        raise error(f"{what} must be a number, got {short_repr(value)}")
    try:
        f = float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError) as exc:
        raise error(f"{what} must be a number, got {short_repr(value)}") from exc
    if not math.isfinite(f):
        raise error(f"{what} must be finite, got {short_repr(value)}")
    return f
