"""Input checks of the public API: shapes and finiteness, with the offending name in the error.

The library never returns NaN for NaN input: every entry point checks its arrays here first.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from hybrid_pin.exceptions import short_repr, vector_text

__all__ = ["vector", "plain_arrays", "finite_rows", "vector_text", "read_flag"]

_F64 = np.dtype(np.float64)  # (the fast path compares dtypes by identity: an equal dtype
# that is another object takes the full check, which copies)


def plain_arrays(length: int, *arrays) -> bool:
    """Every one of ``arrays`` is a (length,) float64 C-contiguous aligned writeable ndarray
    (the type the compiled step takes as it is; its values are not looked at here)."""
    shape = (length,)
    for a in arrays:
        # (flags.carray: C-contiguous, aligned and writeable in one read)
        if type(a) is not np.ndarray or a.dtype is not _F64 or a.shape != shape or not a.flags.carray:
            return False
    return True


def vector(name: str, value: Any, size: int, what: str | Callable[[], str] = "",
           copy: bool = False) -> np.ndarray:
    """``value`` as a (size,) float array (a fresh one with ``copy``), or ValueError naming it;
    ``what`` follows the expected shape in the message (e.g. " for ['q1', 'q2']"), or is a
    callable that returns it (built only for a message: an f-string of the joint names costs
    more than the fast path's checks)."""
    # the per-state fast path: a (size,) float64 array whose v·v is finite has only finite
    # entries (NaN, inf or an overflowing v·v go the full check below, which decides)
    # (a strided, read-only or broadcast array is copied below: numba would compile its kernels
    # again for that layout, seconds once inside a control loop)
    # (flags.carray: C-contiguous, aligned and writeable in one read)
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (size,) \
            and value.flags.carray and math.isfinite(value.dot(value)):
        return value.copy() if copy else value
    if callable(what):
        what = what()
    if value is None:
        raise ValueError(f"{name} is None; expected a ({size},) array{what}")
    try:
        arr = np.array(value, dtype=float)  # a fresh, contiguous, writeable copy
    except (TypeError, ValueError, OverflowError) as exc:
        raise ValueError(f"{name} is not a numeric array: {short_repr(value)}; expected "
                         f"({size},){what}") from exc
    if arr.shape != (size,):
        raise ValueError(f"{name} has shape {arr.shape}; expected ({size},){what}")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name} has non-finite entries: {short_repr(arr.tolist())}")
    return arr


def finite_rows(**arrays: np.ndarray) -> None:
    """ValueError naming the (N, k) array and its first sample with a NaN or inf."""
    for name, arr in arrays.items():
        bad = ~np.all(np.isfinite(arr), axis=1)
        if bad.any():
            k = int(np.argmax(bad))
            raise ValueError(f"{name} has non-finite entries at sample {k}: {arr[k].tolist()}")


def read_flag(text: str | None, on: tuple[str, ...], off: tuple[str, ...]) -> bool | None:
    """A yes/no word: True for None (unset) or a word of ``on``, False for one of ``off``
    (case and surrounding blanks ignored), None for any other (the caller names it)."""
    if text is None:
        return True
    word = text.strip().lower()
    if word in on:
        return True
    if word in off:
        return False
    return None
