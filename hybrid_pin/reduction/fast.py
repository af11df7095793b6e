"""The input and result checks of every per-state call, with their own fast paths for a
well-formed input: :func:`checked_vector` (a (n,) float64 array with finite entries, or the
ValueError naming it), :func:`finite_result` (a result that is not finite is an error, never a
number returned); for the compiled step, which checks the values itself,
:func:`~hybrid_pin._validate.plain_arrays` (the types and shapes only), :func:`limit_array` and
:func:`project_result` (τ_u = Rᵀ τ, its finiteness and the result's state rows in one compiled
call)."""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hybrid_pin._validate import vector
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.compiled import CompiledKernel
from hybrid_pin.kernels.compiled_terms import project_loaded_state, project_state
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction.limits import slack_limits
from hybrid_pin.tolerances import SINGULAR_TOL, STATE_TOL, VELOCITY_TOL

__all__ = ["checked_vector", "finite_result", "limit_array", "project_result",
           "lift_given_state"]

_F64, _ND = np.dtype(np.float64), np.ndarray


def checked_vector(robot: ModelData, name: str, value, length: int) -> np.ndarray:
    """``value`` as a (length,) float64 array with finite entries, or ValueError naming it and
    the coordinates (those of u for length n_u, else nq)."""
    # the fast path: a (length,) float64 array whose v·v is finite has only finite entries
    # (NaN, inf or an overflowing v·v go the full check, which decides)
    if type(value) is _ND and value.dtype is _F64 and value.shape == (length,) \
            and value.flags.carray and math.isfinite(value.dot(value)):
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




def limit_array(robot: ModelData) -> np.ndarray:
    """(2, n) the slack lower and upper limits of the actuated joints (the compiled step's
    check; the same as :func:`hybrid_pin.reduction.limits.check_actuated_limits`' own)."""
    return np.ascontiguousarray(np.array(slack_limits(robot), dtype=float))


def project_result(rmap: np.ndarray, n: int, tau: np.ndarray, lw: np.ndarray, s: np.ndarray,
                   loads: tuple[np.ndarray, np.ndarray] | None = None
                   ) -> tuple[np.ndarray, np.ndarray] | None:
    """(τ_u, [s; ṡ; s̈]) in one compiled call: τ_u = Rᵀ τ (Eq. 17), or Rᵀ (τ - Jᵀ w) with
    ``loads`` = (J, w), the loads' τ_ext = Jᵀ w
    (:meth:`~hybrid_pin.reduction.loads.ResolvedLoads.jacobians`); R the first n columns of
    ``rmap`` (C-contiguous (nq, >= n)), the (3, nq) state rows copied from s and from the lift
    rows ``lw`` (0: ṡ, 2: s̈); None when an entry of τ_u is not finite (the caller then
    projects and checks with numpy)."""
    out, state = np.empty(n), np.empty((3, s.shape[0]))
    ok = (project_state(rmap, tau, lw, s, out, state) if loads is None
          else project_loaded_state(rmap, tau, loads[0], loads[1], lw, s, out, state))
    return (out, state) if ok else None


def lift_given_state(ck: CompiledKernel, rmap: np.ndarray, hmap: np.ndarray, lw: np.ndarray,
                     s: np.ndarray, ds: np.ndarray, figures: np.ndarray) -> float | None:
    """R, H and Ṙu̇ (lw row 1) at a state (s, ṡ) given by the caller, by one compiled call
    (:meth:`~hybrid_pin.kernels.compiled.CompiledKernel.at_state_checked`), when its figures
    pass every check of :func:`~hybrid_pin.reduction.velocity.compute_velocity_map` (entries
    finite, closed to STATE_TOL, J_z regular, σ_min >= SINGULAR_TOL, |J ṡ| within
    :func:`~hybrid_pin.tolerances.velocity_tol`): σ_min; else None (the caller then runs
    compute_velocity_map, which names what failed). s, ds: plain arrays
    (:func:`~hybrid_pin._validate.plain_arrays`)."""
    if not ck.at_state_checked(s, ds, rmap, hmap, lw, figures):
        return None
    sigma, regular, fmax, jmax, dmax = figures.tolist()
    if regular and fmax <= STATE_TOL and sigma >= SINGULAR_TOL \
            and jmax <= VELOCITY_TOL * max(1.0, dmax):
        return sigma
    return None
