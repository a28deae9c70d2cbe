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

__all__ = ["check_vector", "short_repr"]

#: Longest quotation of a value in an error message, characters.
MAX_QUOTE = 120

_repr = reprlib.Repr()
_repr.maxlist = _repr.maxtuple = _repr.maxdict = _repr.maxset = 8
_repr.maxstring = _repr.maxother = MAX_QUOTE
_repr.maxlevel = 3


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
        value: anything array-like.
        size: the length required.
        names: names of the entries, used to say which ones are not finite.
        error: the exception class raised (a :class:`ValueError` subclass).

    The fast path (an existing float64 array of the right shape with a finite sum) costs one
    reduction, so the controller's hot path can call it every step.
    """
    # A finite sum means every entry is finite; an infinite sum of finite entries (huge
    # values) falls through to the element-wise check below.
    if (type(value) is np.ndarray and value.shape == (size,) and value.dtype == np.float64
            and math.isfinite(value.sum())):
        return value
    try:
        arr = np.asarray(value, dtype=float)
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
