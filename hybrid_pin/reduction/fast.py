"""The per-state fast path: the input checks, and the inverse dynamics and a simulator stage
in one compiled call each.

:func:`inverse_compiled` serves :meth:`ReducedDynamics.inverse_dynamics` (and a tracker's)
without loads or payload: it checks the inputs' types and shapes in Python, then one compiled
call (:meth:`hybrid_pin.assembly.TrajectoryStepper.inverse_compiled`) checks that they are
finite and u within the limits, takes the warm step (predictor, quick Newton, branch monitor,
R and H), lifts ṡ, s̈ and evaluates τ_u = Rᵀ rnea(s, ṡ, s̈). Where it does not decide (another
type, a refused input, a step that does not close, a τ_u that is not finite, the model of a
payload swapped in) it returns None,
and the caller's full path checks, steps (the robust solver as fallback) and raises the typed
errors; it never returns a result the full path would not. :func:`stage_compiled` is the
same for one RK4 stage of :meth:`ReducedDynamics.simulate` (ü under τ_u at the state assembled
for u, with u̇).

:func:`checked_vector` and :func:`finite_result` are the checks of every per-state call, with
their own fast paths for a well-formed input.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import vector
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.compiled import compiled_algebra
from hybrid_pin.kernels.compiled_terms import project
from hybrid_pin.reduction.limits import slack_limits
from hybrid_pin.reduction.terms import InverseDynamicsResult, solve_spd
from hybrid_pin.reduction.velocity import compute_velocity_map

__all__ = ["acceleration_at", "checked_vector", "finite_result", "inverse_compiled",
           "stage_compiled", "project_stage", "limit_array"]

_F64 = np.dtype(np.float64)


def stage_compiled(dyn: Any, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray,
                   tau_u: np.ndarray) -> tuple[np.ndarray, ...] | None:
    """(s, ü, M, ṡ) of one simulator stage in one compiled call (the warm step to u, the lift
    of u̇, M, M̄, C̄u̇ + Ḡ and the solve of Eq. 17 under τ_u; checked (n,) float arrays, from
    the simulator), or None where it does not decide (the caller then takes
    :meth:`ReducedDynamics.step_terms`). ü, M and ṡ are views of the dynamics' workspace,
    valid until its next call (``ws.R`` is filled too)."""
    if dyn.model is not dyn.robot.model or not compiled_algebra():  # (a payload's model)
        return None
    ws = dyn.ws
    s = stepper.forward_compiled(u, du, ws.lw, tau_u, ws.M, ws.red)
    if s is None:
        return None
    np.copyto(ws.R, stepper.R)
    return s, ws.red[dyn.n + 1], ws.M, ws.ds


def project_stage(dyn: Any, s: np.ndarray, ds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M̄, C̄u̇ + Ḡ) at (s, ṡ) with R and Ṙu̇ of s in the dynamics' workspace (M into
    ``ws.M``): pin.crba, one pin.rnea (M Ṙu̇ + C ṡ + g: no gravity pass), the compiled
    projection."""
    ws, n = dyn.ws, dyn.n
    mu = pin.crba(dyn.model, dyn.data, s)
    h = pin.rnea(dyn.model, dyn.data, s, ds, ws.rdot_du)
    m_bar, cg = np.empty((n, n)), np.empty((2, n))
    project(mu, ws.R, h, ws.zero_q, ws.M, m_bar, cg)
    return m_bar, cg[0]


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
    if dyn.model is not dyn.robot.model:  # a payload's model: its inertias are not compiled
        return None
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


def acceleration_at(dyn: Any, s, ds, tau_u: np.ndarray) -> np.ndarray:
    """ü at (s, ṡ) under τ_u without loads: the velocity map, :func:`project_stage`, Cholesky
    (``dyn.compute_terms`` where the compiled algebra does not serve)."""
    if not compiled_algebra():
        return dyn.solve_acceleration(dyn.compute_terms(s, ds), tau_u)
    s, ds = checked_vector(dyn.robot, "s", s, dyn.nq), checked_vector(dyn.robot, "ds", ds, dyn.nq)
    compute_velocity_map(dyn.robot, dyn.ws, s, ds=ds)
    m_bar, bias = project_stage(dyn, s, ds)
    return solve_spd(m_bar, tau_u - bias)
