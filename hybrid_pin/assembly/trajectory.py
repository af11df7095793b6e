"""Assembly of a whole trajectory of u: one entry point, the kernel chosen by
:func:`hybrid_pin.kernels.select` (the batched close of :mod:`hybrid_pin.assembly.batch` on the
numpy kernel, else the stepper of :mod:`hybrid_pin.assembly.stepper`)."""

from __future__ import annotations

import numpy as np

from hybrid_pin._validate import finite_rows, vector
from hybrid_pin.assembly.batch import assemble_batch
from hybrid_pin.assembly.branches import resolve_branches
from hybrid_pin.assembly.quick import compiled_ready, quick_compiled, undecided
from hybrid_pin.assembly.robust import check_guess, solve_assembly
from hybrid_pin.assembly.stepper import TrajectoryStepper
from hybrid_pin.exceptions import short_repr
from hybrid_pin.kernels import BatchKernel, select, stacked_kernel
from hybrid_pin.kernels.compiled_math import CLOSED, UNDECIDED
from hybrid_pin.model import HybridModel
from hybrid_pin.tolerances import ASSEMBLY_TOL, SINGULAR_TOL

__all__ = ["solve_assembly_trajectory", "assemble_warm"]


def assemble_warm(robot: HybridModel, u, guess) -> np.ndarray:
    """The configuration for u from ``guess``: :func:`solve_assembly` (the same checks and
    errors) without its diagnostics, with the compiled quick Newton tried first (a loop whose
    branch is unknown closes in the branch of ``guess``, :mod:`hybrid_pin.assembly.branches`)."""
    robot = resolve_branches(robot, guess)
    if guess is not None and robot.loops:
        kern = stacked_kernel(robot)
        if compiled_ready(kern):  # the one fast path; the robust solver once if it does not decide
            u = vector("u", u, robot.n_u, f" for {robot.u_names}")
            s = check_guess(robot, guess)
            status = quick_compiled(kern, s, ASSEMBLY_TOL, SINGULAR_TOL, u=u)
            if status == CLOSED or (status == UNDECIDED
                                    and undecided(kern, s, SINGULAR_TOL)[0] is not None):
                return s
            return solve_assembly(robot, u, guess, quick=False).s
    return solve_assembly(robot, u, guess).s


def solve_assembly_trajectory(robot: HybridModel, U: np.ndarray,
                              guess: np.ndarray | None = None, progress=None) -> np.ndarray:
    """Assemble every sample of a (N, n) trajectory of u, warm-starting from the previous one.

    Between samples z is predicted to first order, z ≈ z_prev + (dz/du)(u - u_prev) with
    dz/du = -J_z⁻¹ J_u, then a Newton iteration over all loops at once closes them (one
    kinematics pass per iteration, :mod:`hybrid_pin.kernels.stacked`; from BATCH_MIN_SAMPLES
    samples without a guess, the numpy kernel's batched close of :mod:`hybrid_pin.assembly.batch`);
    a sample where that does not converge, changes branch or nears a dead centre goes to
    :func:`solve_assembly`. The branch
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
    kern = select(robot, U.shape[0]) if guess is None else None
    if isinstance(kern, BatchKernel):
        S, _ = assemble_batch(kern, U, ASSEMBLY_TOL, progress)
        return S
    stepper = TrajectoryStepper(robot, guess)
    for k, u in enumerate(U):
        out[k] = stepper.step(u, k)
        if progress is not None:
            progress(k)
    return out
