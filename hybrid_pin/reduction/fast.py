"""The input and result checks of every per-state call, with their own fast paths for a
well-formed input: :func:`checked_vector` (a (n,) float64 array with finite entries, or the
ValueError naming it) and :func:`finite_result` (a result that is not finite is an error, never
a number returned)."""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from hybrid_pin._validate import vector
from hybrid_pin.exceptions import HybridPinError

__all__ = ["checked_vector", "finite_result"]

_F64 = np.dtype(np.float64)


def checked_vector(robot: Any, name: str, value, length: int) -> np.ndarray:
    """``value`` as a (length,) float64 array with finite entries, or ValueError naming it and
    the coordinates (those of u for length n_u, else nq)."""
    # the fast path: a (length,) float64 array whose v·v is finite has only finite entries
    # (NaN, inf or an overflowing v·v go the full check, which decides)
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (length,) \
            and value.flags.c_contiguous and value.flags.writeable \
            and math.isfinite(value.dot(value)):
        return value
    return vector(name, value, length,
                  f" for {list(robot.u_names) if length == robot.n_u else 'nq'}")


def finite_result(name: str, value: np.ndarray, inputs: Callable[[], str]) -> np.ndarray:
    """``value``, or HybridPinError when it is not finite (``inputs()`` describes them)."""
    if value.ndim == 1 and math.isfinite(value.dot(value)):  # the fast path
        return value
    if not np.isfinite(value).all():
        raise HybridPinError(f"{name} is not finite ({value.tolist()}) for {inputs()}: the "
                             "inputs are too large for double precision")
    return value


