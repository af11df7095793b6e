"""The per-state fast path: the input checks and the inverse dynamics in one compiled call.

:func:`inverse_compiled` serves :meth:`ReducedDynamics.inverse_dynamics` (and a tracker's)
without loads or payload: it checks the inputs' types and shapes in Python, then one compiled
call (:meth:`hybrid_pin.assembly.TrajectoryStepper.inverse_compiled`) checks that they are
finite and u within the limits, takes the warm step (predictor, quick Newton, branch monitor,
R and H), lifts ṡ, s̈ and evaluates τ_u = Rᵀ rnea(s, ṡ, s̈). Where it does not decide (another
type, a refused input, a step that does not close, a τ_u that is not finite) it returns None,
and the caller's full path checks, steps (the robust solver as fallback) and raises the typed
errors; it never returns a result the full path would not.

:func:`checked_vector` and :func:`finite_result` are the checks of every per-state call, with
their own fast paths for a well-formed input.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from hybrid_pin._validate import vector
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.reduction.limits import slack_limits
from hybrid_pin.reduction.terms import InverseDynamicsResult

__all__ = ["checked_vector", "finite_result", "inverse_compiled", "limit_array"]

_F64 = np.dtype(np.float64)


def checked_vector(robot: Any, name: str, value, length: int) -> np.ndarray:
    """``value`` as a (length,) float64 array with finite entries, or ValueError naming it and
    the coordinates (those of u for length n_u, else nq)."""
    # the fast path: a (length,) float64 array whose v·v is finite has only finite entries
    # (NaN, inf or an overflowing v·v go the full check, which decides)
    if type(value) is np.ndarray and value.dtype is _F64 and value.shape == (length,) \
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


def limit_array(robot: Any) -> np.ndarray:
    """(2, n) the slack lower and upper limits of the actuated joints (the fast path's check,
    the same as :func:`hybrid_pin.reduction.limits.check_actuated_limits`' own)."""
    return np.ascontiguousarray(np.array(slack_limits(robot), dtype=float))


def inverse_compiled(dyn: Any, stepper: TrajectoryStepper, u, du, ddu, lim: np.ndarray
                     ) -> InverseDynamicsResult | None:
    """τ_u and the lifted state for (u, u̇, ü) in one compiled call from the stepper's warm
    start, or None where the call does not decide (see the module docstring).

    Args:
        dyn: the :class:`~hybrid_pin.reduction.ReducedDynamics` (its workspace is written).
        stepper: the warm start (the dynamics' own, or a tracker's).
        u, du, ddu: as the caller was given them (anything: checked here).
        lim: (2, n) limits to check u against, or (2, 0) for none.
    """
    shape = dyn.shape_u
    if not (type(u) is np.ndarray and type(du) is np.ndarray and type(ddu) is np.ndarray
            and u.dtype is _F64 and du.dtype is _F64 and ddu.dtype is _F64
            and u.shape == shape and du.shape == shape and ddu.shape == shape):
        return None
    ws = dyn.ws
    s = stepper.inverse_compiled(u, du, ddu, ws.lw, ws.tau_u, lim)
    if s is None:
        return None
    np.copyto(ws.R, stepper.R)
    return InverseDynamicsResult(tau_u=ws.tau_u.copy(), s=s.copy(), ds=ws.ds.copy(),
                                 dds=ws.dds.copy())
