"""The quick Newton of the per-state fast path: the compiled Newton on all z at once.

From a warm start (the previous state, with or without a predictor) Newton's method with the
full J_z (block lower-triangular for sequential loops) closes the loops in one or two steps;
the residual is checked at the returned state, and so is the branch: the det-sign monitor of
:class:`hybrid_pin.kernels.LoopKernel` where it decides, the geometric check otherwise. The
Newton is the compiled engine's (:func:`hybrid_pin.kernels.compiled_math.quick_newton`, the one
implementation); whoever calls it (:func:`hybrid_pin.assembly.robust.solve_assembly`,
:class:`hybrid_pin.assembly.TrajectoryStepper`, ``check``'s dead-centre walk) falls back to
the robust solver when it returns None: the robust solver is the one fallback.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.kernels import LoopKernel
from hybrid_pin.kernels.compiled_math import CLOSED, FAILED
from hybrid_pin.tolerances import QUICK_MAX_RESIDUAL, QUICK_NEWTON_ITERS, QUICK_POLISH_TOL

__all__ = ["quick_newton", "quick_compiled", "compiled_ready", "undecided", "closed_state_check"]


def quick_newton(kern: LoopKernel, u: np.ndarray, s0: np.ndarray, tol: float,
                 singular_tol: float, polish_tol: float = QUICK_POLISH_TOL
                 ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """The compiled Newton over all z from s0 (u set); f and J at the result are left in the
    kernel.

    Args:
        kern, u, s0: the kernel, (n,) u and the (nq,) start (not modified).
        tol, singular_tol: the closure tolerance and the σ_min of a dead centre.
        polish_tol: a state closed below ``tol`` but not below this gets one more step (and
            is checked again); QUICK_POLISH_TOL, or less for a closure to round-off.

    Returns (s, flipped): the configuration, or None if it did not converge within
    QUICK_NEWTON_ITERS iterations, left the assembly modes of the description, neared a dead
    centre or no compiled kernel is built (the caller then uses the robust solver, which
    raises the typed error if there is one); ``flipped`` is (loop, wanted, got) when it closed
    in another assembly mode.
    """
    if not compiled_ready(kern):
        return None, None
    s = s0.copy()
    s[kern.u_idx] = u
    status = quick_compiled(kern, s, tol, singular_tol, polish_tol)
    if status == CLOSED:
        return s, None
    if status == FAILED:
        return None, None
    return undecided(kern, s, singular_tol)


def _branch_checked(kern: LoopKernel, s: np.ndarray, singular_tol: float
                    ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """(s, None) when the closed state s (f and J of s in the kernel) is in the wanted branch
    clear of a dead centre, else (None, flipped): (loop, wanted, got) when it closed in another
    branch, None near a dead centre."""
    ok, smin = kern.branch_ok(singular_tol)
    if ok:
        return s, None
    if not smin >= singular_tol and kern.monitor:
        return None, None
    modes = kern.modes()  # closed, in another branch
    return None, next((lp.name, w, m) for lp, w, m in zip(kern.loops, kern.wanted, modes)
                      if w != m)


def undecided(kern: LoopKernel, s: np.ndarray, singular_tol: float
              ) -> tuple[np.ndarray | None, tuple[str, int, int] | None]:
    """The verdict on a state the compiled Newton closed but did not accept (a det sign that
    differs from the calibrated one, or a σ_min below ``singular_tol``, or a robot whose
    det signs do not decide its branch): the robot's kernel evaluates s once on the engine and
    checks its branch geometrically (:func:`_branch_checked`; a Newton
    is not run again). Returns as :func:`quick_newton`."""
    kern.evaluate(s)
    return _branch_checked(kern, s, singular_tol)


def compiled_ready(kern: LoopKernel) -> bool:
    """The compiled quick Newton serves this kernel: every robot with loops (where its det
    signs do not decide the branch, :meth:`CompiledKernel.sync_signs`, it returns a closed
    state as UNDECIDED)."""
    return kern.compiled is not None


def closed_state_check(kern: LoopKernel, s: np.ndarray) -> float:
    """σ_min of the J_z blocks at s (NaN without the 2x2 monitor), f and J at s into the
    kernel (no Newton: the robust solver's last look at the state it closed): one call of the
    engine."""
    ck = kern.compiled
    assert ck is not None  # (a robot with loops)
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
        kern.last_sigma = sigma
    return status
