"""The quick Newton of the per-state fast path: all z at once on the stacked kernel.

From a warm start (the previous state, with or without a predictor) Newton's method with the
full J_z (block lower-triangular for sequential loops) closes the loops in one or two steps;
the residual is checked at the returned state, and so is the branch (the det-sign monitor of
:class:`hybrid_pin.kernels.LoopKernel`, the geometric check when it changes). Whoever calls it
(:func:`hybrid_pin.assembly.robust.solve_assembly`, :class:`hybrid_pin.assembly.TrajectoryStepper`)
falls back to the robust solver when it returns None.

A caller continuing from a nearby closed state may pass that state's J_z⁻¹ (``chord``): the
first step then uses it instead of solving with the J_z of the start (a chord step, linear
convergence at the rate |Δs| of the distance between the two states); every later step, and
the polish, solve with the J_z of the current iterate. Which steps were taken does not matter
to what is returned: the residual and the branch are checked at the returned state.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.closures import compute_full_check, sigma_min_2x2
from hybrid_pin.kernels import LoopKernel
from hybrid_pin.kernels.compiled_math import CLOSED, FAILED
from hybrid_pin.tolerances import QUICK_MAX_RESIDUAL, QUICK_NEWTON_ITERS, QUICK_POLISH_TOL

__all__ = ["quick_newton", "quick_compiled", "compiled_ready", "undecided", "closed_state_check",
           "CHORD_MAX_RESIDUAL"]

#: the chord step (J_z⁻¹ of the previous state) is taken only from a start this close [m, rad]
CHORD_MAX_RESIDUAL = 1e-6


def quick_newton(kern: LoopKernel, u: np.ndarray, s0: np.ndarray, tol: float,
                 singular_tol: float, chord: np.ndarray | None = None,
                 polish_tol: float = QUICK_POLISH_TOL
                 ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """Newton over all z from s0 (u set) on the stacked kernel; f and J at the result are left
    in the kernel.

    Args:
        kern, u, s0: the kernel, (n,) u and the (nq,) start (not modified).
        tol, singular_tol: the closure tolerance and the σ_min of a dead centre.
        chord: (nq, nc) [0; J_z⁻¹] (configuration rows, zero on u) of a closed state near
            s0, for the first step s - chord f (see the module docstring) and the polish,
            or None.
        polish_tol: a state closed below ``tol`` but not below this gets one more step (and
            is checked again); QUICK_POLISH_TOL, or less for a closure to round-off (the
            simulator's: its energy balance feels the residual).

    Returns (s, flipped): the configuration, or None if it did not converge within
    QUICK_NEWTON_ITERS iterations, left the assembly modes of the description or neared a dead
    centre (the caller then uses the robust solver, which raises the typed error if there is
    one); ``flipped`` is (loop, wanted, got) when it closed in another assembly mode.
    """
    s = s0.copy()
    s[kern.u_idx] = u
    if compiled_ready(kern):  # compiled: the one fast path where it serves (never retried)
        status = quick_compiled(kern, s, tol, singular_tol, polish_tol)
        if status == CLOSED:
            return s, None
        if status == FAILED:
            return None, None
        return undecided(kern, s, singular_tol)
    z_idx = kern.z_idx
    flipped = None
    polished = False
    for it in range(QUICK_NEWTON_ITERS):
        f, jac = kern.evaluate(s)
        # f·f below polish_tol² bounds max |f| below it (closed to round-off: the usual case
        # of a warm start, decided by one dot product); else the exact max decides
        if f.size and not f.dot(f) < polish_tol * polish_tol:
            err = float(np.abs(f).max())
            if tol > err >= polish_tol and not polished:
                polished = True  # closed, not yet to round-off: one more step (as the robust
                if chord is not None:  # solver's polish); from there a chord step will do
                    s -= chord @ f
                    continue
                if not _newton_step(s, jac, f, z_idx):
                    return None, flipped
                continue
        else:
            err = 0.0
        if err < tol and kern.full_check \
                and not compute_full_check(kern.robot, kern.data)[1] < tol:
            return None, flipped  # rows closed, full gap open (another branch): the robust solver
        if err < tol:
            return _branch_checked(kern, s, singular_tol)
        if not np.isfinite(err) or err > QUICK_MAX_RESIDUAL:
            return None, flipped
        if it == 0 and chord is not None and err < CHORD_MAX_RESIDUAL:
            s -= chord @ f
            continue
        if not _newton_step(s, jac, f, z_idx):
            return None, flipped
    return None, flipped


def _branch_checked(kern: LoopKernel, s: np.ndarray, singular_tol: float
                    ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """(s, None) when the closed state s (f and J of s in the kernel) is in the wanted branch
    clear of a dead centre, else (None, flipped): (loop, wanted, got) when it closed in another
    branch, None near a dead centre."""
    ok, smin = kern.branch_ok(None, singular_tol)
    if ok:
        return s, None
    if smin < singular_tol:
        return None, None
    modes = kern.modes()  # closed, in another branch
    return None, next((lp.name, w, m) for lp, w, m in zip(kern.loops, kern.wanted, modes)
                      if w != m)


def undecided(kern: LoopKernel, s: np.ndarray, singular_tol: float
              ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """The verdict on a state the compiled Newton closed but did not accept (a det sign that
    differs from the calibrated one, or a σ_min below ``singular_tol``): the stacked kernel
    evaluates s once and checks its branch geometrically (:func:`_branch_checked`; a Newton
    is not run again). Returns as :func:`quick_newton`."""
    kern.evaluate(s)
    return _branch_checked(kern, s, singular_tol)


def _newton_step(s: np.ndarray, jac: np.ndarray, f: np.ndarray, z_idx: np.ndarray) -> bool:
    """One Newton step on z in place (s_z -= J_z⁻¹ f); False if J_z is singular."""
    try:
        s[z_idx] -= np.linalg.solve(jac.take(z_idx, axis=1), f)
    except np.linalg.LinAlgError:
        return False
    return True


def compiled_ready(kern: LoopKernel) -> bool:
    """The compiled quick Newton serves this kernel now (built, branch monitor calibrated)."""
    return kern.det_sign is not None and kern.compiled is not None and kern.compiled.quick_ok


def closed_state_check(kern: LoopKernel, s: np.ndarray) -> float:
    """σ_min of the J_z blocks at s (NaN without the 2x2 monitor), f and J at s into the
    kernel (no Newton: the robust solver's last look at the state it closed): one compiled call
    where the compiled kernel is built, else one pass of the stacked kernel."""
    ck = kern.compiled_if_built
    if ck is None:
        kern.evaluate(s)
        return float(sigma_min_2x2(kern.J.take(kern.blk_flat).reshape(-1, 2, 2))[0].min()) \
            if kern.monitor else np.nan
    nq, nc = s.shape[0], kern.f.shape[0]
    return ck.at_state(s, None, np.empty((nq, nq - nc)), np.empty((nq, nc)), np.empty((5, nq)))[0]


def quick_compiled(kern: LoopKernel, s: np.ndarray, tol: float, singular_tol: float,
                   polish_tol: float = QUICK_POLISH_TOL, u: np.ndarray | None = None) -> int:
    """The compiled quick Newton in place on s (u set there, or given as ``u``;
    :func:`compiled_ready`): its status, CLOSED when it closed in the calibrated branch clear of
    a dead centre (f and J at s in the kernel, σ_min in ``kern.last_sigma``), UNDECIDED when it
    closed but the branch or σ_min is for the caller to decide (:func:`undecided`), FAILED
    when it did not converge (s then holds an iterate)."""
    ck = kern.compiled
    assert ck is not None
    status, sigma = ck.quick(s, tol, singular_tol, polish_tol, QUICK_MAX_RESIDUAL,
                             QUICK_NEWTON_ITERS, u)
    if status == CLOSED:
        kern.last_sigma, kern.python_state = sigma, False
    return status
