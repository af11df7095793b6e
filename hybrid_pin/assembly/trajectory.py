"""Assembly of a whole trajectory of u: one entry point, one engine, one fallback.

Where the compiled warm step serves the robot (``CompiledKernel.quick_ok``: 2x2 loop blocks with
block-triangular J_z and the det-sign branch monitor), :func:`walk_trajectory` walks the samples
in compiled loops (:func:`hybrid_pin.kernels.compiled_batch.walk`: predictor, quick Newton,
branch monitor, R, ṡ, s̈); a sample it does not decide gets the stepper's verdict
(:func:`hybrid_pin.assembly.quick.undecided`, then
:func:`hybrid_pin.assembly.robust.robust_step`: the robust solver once), and the walk goes on
from it. Everywhere else the per-state stepper of :mod:`hybrid_pin.assembly.stepper` serves.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from hybrid_pin._validate import finite_rows, plain_arrays, vector
from hybrid_pin.assembly.branches import resolve_branches
from hybrid_pin.assembly.quick import compiled_ready, quick_compiled, undecided
from hybrid_pin.assembly.robust import check_guess, robust_step, solve_assembly
from hybrid_pin.assembly.stepper import TrajectoryStepper, note_sample
from hybrid_pin.exceptions import HybridPinError, short_repr
from hybrid_pin.kernels import compiled_batch as cb
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled_math import CLOSED, UNDECIDED
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import (
    ASSEMBLY_TOL,
    CHUNK,
    QUICK_MAX_RESIDUAL,
    QUICK_NEWTON_ITERS,
    QUICK_POLISH_TOL,
    SINGULAR_TOL,
)

__all__ = ["solve_assembly_trajectory", "assemble_warm", "walk_trajectory", "walks"]

#: what the walk hands its caller after each chunk: the slice of its samples, and their S, dS,
#: ddS (len, nq) and R (len, nq, n) (views; R valid until the next chunk)
ChunkFn = Callable[[slice, np.ndarray, np.ndarray, np.ndarray, np.ndarray], None]


def walks(robot: ModelData) -> bool:
    """Whether :func:`walk_trajectory` serves ``robot`` (its compiled warm step serves; the
    robot's branches known)."""
    if not robot.loops:
        return False
    ck = stacked_kernel(robot).compiled
    return ck is not None and ck.quick_ok


def walk_trajectory(robot: ModelData, U: np.ndarray, dU: np.ndarray, ddU: np.ndarray,
                    guess: np.ndarray | None = None, chunk: ChunkFn | None = None
                    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(S, dS, ddS) (N, nq) of a sampled motion (U, dU, ddU (N, n), checked by the caller) on
    the compiled engine (:func:`walks` must hold): sample 0 by
    :func:`~hybrid_pin.assembly.robust.solve_assembly` (from ``guess``), every other one by the
    compiled walk from the previous one; ``chunk`` is called after every :data:`CHUNK` samples
    (:data:`ChunkFn`).

    Raises the stepper's typed errors (AssemblyModeError when the motion crosses a dead centre,
    LoopClosureError, SingularConfigurationError), carrying the sample (``.sample``)."""
    robot = resolve_branches(robot, guess)
    kern = stacked_kernel(robot)
    ck = kern.compiled
    assert ck is not None
    n_samples, nq, n = U.shape[0], robot.nq, robot.n_u
    S, dS, ddS = np.empty((n_samples, nq)), np.empty((n_samples, nq)), np.empty((n_samples, nq))
    R, r_prev = np.empty((min(CHUNK, n_samples), nq, n)), np.empty((nq, n))
    par = np.array([ASSEMBLY_TOL, QUICK_POLISH_TOL, SINGULAR_TOL, QUICK_MAX_RESIDUAL,
                    QUICK_NEWTON_ITERS, 0.0])
    U, dU, ddU = (np.ascontiguousarray(a, dtype=float) for a in (U, dU, ddU))
    kern.det_sign = None  # (calibrated again by the first sample, as a new stepper does)
    try:  # sample 0: the robust solver (from the guess), which calibrates the det signs
        S[0] = robust_step(robot, U[0], guess, None, None)
    except (HybridPinError, ValueError) as exc:
        note_sample(exc, 0)
        raise
    for c0 in range(0, n_samples, CHUNK):
        c1 = min(n_samples, c0 + CHUNK)
        k, given = c0, c0 == 0
        while k < c1:
            ck.sync_signs()
            stop, status = cb.walk(ck.ji, ck.jf, ck.li, ck.lf, ck.bl, ck.ix, ck.sg, ck.kw,
                                   par, U, dU, ddU, S, dS, ddS, R, c0, r_prev, k, c1, given)
            if stop == c1:
                break
            try:
                S[stop] = _verdict(robot, kern, U, S, stop, status)
            except (HybridPinError, ValueError) as exc:
                note_sample(exc, stop)
                raise
            k, given = stop, True
        if chunk is not None:
            chunk(slice(c0, c1), S[c0:c1], dS[c0:c1], ddS[c0:c1], R[:c1 - c0])
    return S, dS, ddS


def _verdict(robot: ModelData, kern, U: np.ndarray, S: np.ndarray, k: int, status: int
             ) -> np.ndarray:
    """Sample k, which the compiled walk did not decide (S[k] its last iterate), as the
    stepper decides it: a state closed but not accepted gets one geometric branch check; a
    flip raises AssemblyModeError; otherwise the robust solver once, from sample k - 1."""
    flipped = None
    if status == UNDECIDED:
        s, flipped = undecided(kern, S[k].copy(), SINGULAR_TOL)
        if s is not None:
            return s
    return robust_step(robot, U[k], S[k - 1].copy(), flipped, U[k - 1])


def assemble_warm(robot: ModelData, u, guess) -> np.ndarray:
    """The configuration for u from ``guess``: :func:`solve_assembly` (the same checks and
    errors) without its diagnostics, with the compiled quick Newton tried first (a loop whose
    branch is unknown closes in the branch of ``guess``, :mod:`hybrid_pin.assembly.branches`).

    Plain finite arrays (float64, C-contiguous, the right shapes, u·u and guess·guess finite)
    of a robot whose branches are known go straight to the compiled Newton; anything else
    takes the checks first (the same errors)."""
    if guess is not None and robot.loops and not robot.unknown_branches \
            and plain_arrays(robot.n_u, u) and plain_arrays(robot.nq, guess) \
            and math.isfinite(u.dot(u) + guess.dot(guess)):
        return _warm(robot, stacked_kernel(robot), u, guess.copy(), guess)
    robot = resolve_branches(robot, guess)
    if guess is not None and robot.loops:
        kern = stacked_kernel(robot)
        if compiled_ready(kern):  # the one fast path; the robust solver once if it does not decide
            u = vector("u", u, robot.n_u, lambda: f" for {robot.u_names}")
            return _warm(robot, kern, u, check_guess(robot, guess), guess)
    return solve_assembly(robot, u, guess).s


def _warm(robot: ModelData, kern, u: np.ndarray, s: np.ndarray, guess) -> np.ndarray:
    """s closed for u by the compiled quick Newton from s (a copy of the guess), its verdict
    where it leaves the branch UNDECIDED, else the robust solver once from ``guess``."""
    status = quick_compiled(kern, s, ASSEMBLY_TOL, SINGULAR_TOL, u=u)
    if status == CLOSED or (status == UNDECIDED
                            and undecided(kern, s, SINGULAR_TOL)[0] is not None):
        return s
    return solve_assembly(robot, u, guess, quick=False).s


def solve_assembly_trajectory(robot: ModelData, U: np.ndarray,
                              guess: np.ndarray | None = None, progress=None) -> np.ndarray:
    """Assemble every sample of a (N, n) trajectory of u, warm-starting from the previous one.

    Between samples z is predicted to first order, z ≈ z_prev + (dz/du)(u - u_prev) with
    dz/du = -J_z⁻¹ J_u, then a Newton iteration over all loops at once closes them (the
    compiled walk, :func:`walk_trajectory`, where it serves; else the stepper on the stacked
    kernel); a sample where that does not converge, changes branch or nears a dead centre goes
    to :func:`solve_assembly`. The branch
    of every loop is checked at every sample (a flip raises :class:`AssemblyModeError`).
    ``progress``, if given, is called with the sample index.
    """
    try:
        U = np.atleast_2d(np.asarray(U, dtype=float))
    except (TypeError, ValueError) as exc:
        raise ValueError(f"U is not a numeric (N, {robot.n_u}) array: {short_repr(U)}") from exc
    if U.ndim != 2 or U.shape[1] != robot.n_u:
        raise ValueError(f"U has shape {U.shape}; expected (N, {robot.n_u}) for "
                         f"{list(robot.u_names)}")
    finite_rows(U=U)
    if guess is not None:
        guess = check_guess(robot, guess)
    robot = resolve_branches(robot, guess)  # (the branches of the guess, where unknown)
    out = np.empty((U.shape[0], robot.nq))
    if not robot.loops:
        for k, u in enumerate(U):
            out[k] = solve_assembly(robot, u, guess).s
            if progress is not None:
                progress(k)
        return out
    if walks(robot):
        def samples_done(sl: slice, *_arrays: np.ndarray) -> None:
            for k in range(sl.start, sl.stop):
                progress(k)

        zero = np.zeros_like(U)
        S, _, _ = walk_trajectory(robot, U, zero, zero, guess,
                                  None if progress is None else samples_done)
        return S
    stepper = TrajectoryStepper(robot, guess)
    for k, u in enumerate(U):
        out[k] = stepper.step(u, k)
        if progress is not None:
            progress(k)
    return out
