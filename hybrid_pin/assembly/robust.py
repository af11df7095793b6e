"""The robust assembly: z from u by a damped Newton over seeds, group after group of loops.

Assembly solves f(u, z) = 0 for z with a damped (Levenberg-Marquardt) Newton iteration and a
bounded step, group after group of loops (``robot.assembly_blocks``): with J_z block
lower-triangular (:func:`hybrid_pin.topology.assign_own_z`) every group is one loop over its own
coordinates (cheaper, more robust); loops that share dependent coordinates are solved together.

Budget. Every call has a stated bound (no search is exhaustive):

* seeds per group: a planar four-bar's closed-form state (:mod:`.closed_form`; one start,
  which closes it to round-off), the given state, then the product grid of :data:`GRID_REVOLUTE`
  values per revolute and :data:`GRID_PRISMATIC` per prismatic coordinate when it has at most
  :data:`MAX_GRID_STARTS` points (every one- or two-coordinate-pair loop), otherwise
  :data:`MAX_COUPLED_STARTS` points of a Halton sequence over the same box (a coupled group:
  a full grid would have 12^k points);
* iterations per seed: :data:`MAX_ITER`, fewer where it stalls open (cost not falling by
  :data:`STALL_REL` of itself for :data:`STALL_ITER` iterations);
* before any seed, a single loop with a closed-form closable range
  (:mod:`hybrid_pin.assembly.ranges`: a four-bar or cylinder whose own z are its two pivots)
  that provably cannot close is refused with
  :class:`~hybrid_pin.exceptions.LoopClosureError` naming the loop and the range.

These counts decide every outcome; none depends on the clock or on machine load. All seeds
tried without a closed state give :class:`~hybrid_pin.exceptions.LoopClosureError` with the
number of starts. Only a safety cap on the CPU time of one group's search in the calling
thread, :data:`~hybrid_pin.tolerances.ASSEMBLY_TIME_BUDGET` (checked between seeds; over ten
times what its counts allow, measured; no wall clock, which a busy machine advances), raises
:class:`~hybrid_pin.exceptions.SolverBudgetError`, naming the loop(s) of the group.

Assembly mode. A four-bar closes in two mirror branches for the same input. We label them
*geometrically*: with M the cut point, A and B the nearest revolute pivots on the predecessor
and successor sides of the cut (for a cylinder: the barrel pivot and the pivot of the driven
link) and n the cut axis, the mode is sign(n · ((A - M) × (B - M))). Mirroring the loop across
the line AB flips the sign; joint values, which wrap by 2π, play no part. Zero means the
triangle AMB is flat: a dead centre, where J_z is singular.

A state is returned only if every residual is below :data:`ASSEMBLY_TOL` (with ``full_check``,
every component of the closure gap) and every loop is in the mode it asks for; otherwise a
typed error names the loop.
"""

from __future__ import annotations

import itertools
import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin import tolerances
from hybrid_pin._validate import vector, vector_text
from hybrid_pin.assembly.branches import resolve_branches
from hybrid_pin.assembly.closed_form import closed_form_start
from hybrid_pin.assembly.quick import closed_state_check, quick_newton
from hybrid_pin.assembly.ranges import (
    check_closable,
    closable_stroke_range,
    driven_stroke_range,
    has_pivot_distance_range,
    joint_of_q,
    pivot_geometry,
)
from hybrid_pin.assembly.seeds import seeds
from hybrid_pin.closures import check_jz_conditioning, compute_assembly_modes
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    SolverBudgetError,
)
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import (
    ASSEMBLY_TOL,
    MAX_ITER,
    MAX_STEP,
    MODE_FLAT_TOL,
    RUNAWAY,
    STALL_ITER,
    STALL_REL,
)

__all__ = ["ASSEMBLY_TOL", "robust_step", "compute_group_rows", "AssemblyResult",
           "solve_assembly", "compute_assembly_modes", "closable_stroke_range", "joint_of_q",
           "check_guess"]

#: a start whose largest residual is at most this is closed to round-off [m, rad] (a few ulps
#: at the 1 m scale of these arms: a Gauss-Newton step cannot improve it, so none is taken)
ROUNDOFF_RESIDUAL = 1e-15

@dataclass
class AssemblyResult:
    """An assembled configuration and its diagnostics."""

    s: np.ndarray
    residual: float
    iterations: int
    modes: dict[str, int] = field(default_factory=dict)
    sigma_min: float = np.nan


def compute_group_rows(robot: ModelData, lps, s: np.ndarray, cols: np.ndarray):
    """Residual and Jacobian columns ``cols`` of the loops ``lps`` at s: the rows of the
    closure engine (one call for all loops, then the rows of ``lps``); the engine's
    kinematics are left at s (for :func:`_group_gap`)."""
    kern = stacked_kernel(robot)
    ck = kern.compiled
    assert ck is not None  # (a robot with loops)
    f, jac = np.empty(kern.nc), np.empty((kern.nc, kern.nv))
    ck.rows(s, f, jac)
    ck.last_s = None  # (its kinematics are of a trial state: nobody else's)
    rows, ix = _group_index(robot, lps, cols)
    return f[rows], jac[ix]


def _group_rows_at(robot: ModelData, s: np.ndarray) -> tuple[np.ndarray, Any]:
    """f of all loops at s, and the engine (its kinematics left at s)."""
    kern = stacked_kernel(robot)
    ck = kern.compiled
    assert ck is not None
    f = np.empty(kern.nc)
    ck.rows(s, f, np.empty((kern.nc, kern.nv)))
    ck.last_s = None
    return f, ck


def _group_index(robot: ModelData, lps, cols: np.ndarray) -> tuple[np.ndarray, tuple]:
    """(the stacked rows of ``lps``, the (rows, cols) index of their Jacobian block), formed
    once per group (the damped Newton reads them at every iteration)."""
    known = robot.hybrid_data.kernels.setdefault("robust_rows", {})
    key = (tuple(lp.name for lp in lps), tuple(cols.tolist()))
    entry = known.get(key)
    if entry is None:
        rows = np.concatenate([np.arange(lp.row_slice.start, lp.row_slice.stop) for lp in lps])
        entry = known[key] = (rows, np.ix_(rows, cols))
    return entry


def _levenberg_marquardt(robot: ModelData, lps, s: np.ndarray, cols: np.ndarray,
                         revolute: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Damped Newton on the residual of ``lps`` over the coordinates ``cols``.

    Returns (s, max abs residual, iterations). Never raises; the caller judges convergence.
    """
    s = s.copy()
    r, jac = compute_group_rows(robot, lps, s, cols)
    if float(np.abs(r).max()) <= ROUNDOFF_RESIDUAL:  # (a closed-form start, usually)
        return s, float(np.abs(r).max()), 0
    cost = float(r @ r)
    lam = 1e-8
    it = 0
    polish = 0
    best, since = cost, 0  # the stall test: iterations since the cost last fell by STALL_REL
    n_cols = len(cols)
    rev_cols = cols[revolute]
    for it in range(1, MAX_ITER + 1):
        if abs(r).max() < ASSEMBLY_TOL:
            # converged: up to two more Gauss-Newton steps take the residual to round-off
            # (quadratic convergence), so that assembled states are exact to double precision
            polish += 1
            if polish > 2:
                return s, float(abs(r).max()), it - 1
            lam = 0.0
        jtj = jac.T @ jac
        g = jac.T @ r
        try:
            damped = jtj.copy()  # jtj + lam (I + diag(jtj)), formed on the diagonal only
            damped.flat[::n_cols + 1] += lam * (1.0 + jtj.diagonal())
            step = -np.linalg.solve(damped, g)
        except np.linalg.LinAlgError:  # exactly singular (a dead centre, or a NaN start)
            if polish or lam > 1e10 or not np.all(np.isfinite(jtj)):
                break
            lam = max(lam * 10.0, 1e-8)
            continue
        norm = math.sqrt(step @ step)
        if norm > MAX_STEP:
            step *= MAX_STEP / norm
        trial = s.copy()
        trial[cols] += step
        r_t, j_t = compute_group_rows(robot, lps, trial, cols)
        c_t = float(r_t @ r_t)
        if c_t < cost:
            s, r, jac, cost = trial, r_t, j_t, c_t
            lam = max(lam / 10.0, 1e-14)
        elif polish:
            return s, float(abs(r).max()), it
        else:
            lam *= 10.0
            if lam > 1e10:
                break
        if (abs(s[rev_cols]) > RUNAWAY).any():
            break
        best, since = (cost, 0) if cost < best * (1.0 - STALL_REL) else (best, since + 1)
        if since >= STALL_ITER and not polish:  # stalled open: this seed will not close
            break
    res = float(np.max(np.abs(r)))
    return s, res, it


def _wrap(robot: ModelData, s: np.ndarray, cols: np.ndarray, revolute: np.ndarray) -> None:
    rev = cols[revolute]
    s[rev] = (s[rev] + np.pi) % (2.0 * np.pi) - np.pi


def _solve_block(robot: ModelData, lps, cols: np.ndarray, s: np.ndarray, u: np.ndarray
                 ) -> tuple[np.ndarray, int]:
    """Close the loops ``lps`` over the coordinates ``cols`` (one group of
    ``robot.assembly_blocks``), within the budget of the module docstring."""
    # a four-bar's geometry, evaluated once: refused before any seed if it cannot close
    geometry = (pivot_geometry(robot, lps[0], s)
                if len(lps) == 1 and has_pivot_distance_range(robot, lps[0]) else None)
    if geometry is not None:
        check_closable(robot, lps[0], s, u, geometry)
    # the safety cap only, on this thread's CPU time: other processes and threads (a busy
    # machine) do not advance it; read from the second start on (the clock costs up to a
    # millisecond a reading on a VM, and the first start, the closed form where there is one,
    # usually closes the group)
    deadline: float | None = None
    known = robot.hybrid_data.kernels.setdefault("robust_revolute", {})  # (per block, once)
    revolute = known.get(key := tuple(cols.tolist()))
    if revolute is None:
        revolute = known[key] = np.array([robot.joint_types[robot.model.names[
            joint_of_q(robot, int(c))]] == "revolute" for c in cols], dtype=bool)
    total_it = 0
    best_res = np.inf  # smallest residual reached by a start that did not close
    best_s = s
    mirror: dict[str, int] | None = None  # modes of the first closed state in the wrong branch
    starts = 0

    def seeded(seed) -> np.ndarray:
        trial = s.copy()
        trial[cols] = seed
        return trial

    # a four-bar's closed form first (its two pivots on the circles' meeting point; the same
    # geometry), then the given state, then the seeds over the group's coordinates
    closed = None if geometry is None else closed_form_start(robot, lps[0], s, geometry)
    first = [s] if closed is None else [closed, s]
    for start in itertools.chain(first, (seeded(seed) for seed in seeds(robot, s, cols,
                                                                          revolute))):
        if starts and deadline is None:
            deadline = time.thread_time() + tolerances.ASSEMBLY_TIME_BUDGET
        elif starts and time.thread_time() > deadline:  # type: ignore[operator]
            raise SolverBudgetError(
                ", ".join(lp.name for lp in lps),
                f"{tolerances.ASSEMBLY_TIME_BUDGET:g} s of CPU time",
                f"the safety cap, after {starts} damped-Newton starts of at most {MAX_ITER} "
                f"iterations over {len(cols)} coordinates, smallest residual {best_res:.3e}, "
                f"at u={vector_text(u)}")
        starts += 1
        cand, res, it = _levenberg_marquardt(robot, lps, start, cols, revolute)
        total_it += it
        if res < ASSEMBLY_TOL and any(lp.full_check for lp in lps):
            # rows that do not imply closure (a spatial weld's angular rows): the position gap
            # may be open on another branch of the orientation equations; not closed then
            res = max(res, _group_rows_at(robot, cand)[1].full_gap(lps)[1])
        if not res < ASSEMBLY_TOL:  # (a NaN residual is not closed either)
            if res < best_res:
                best_res, best_s = res, cand
            continue
        # (the closed form closed to round-off is in the loop's mode by construction)
        modes = ({lps[0].name: lps[0].assembly_mode} if start is closed and not it
                 else compute_assembly_modes(robot, cand, lps))
        if all(modes[lp.name] == lp.assembly_mode for lp in lps):
            _wrap(robot, cand, cols, revolute)
            return cand, total_it
        mirror = mirror or modes
    if mirror is not None:  # it closes, but only in another branch (or flat)
        bad = next(lp for lp in lps if mirror[lp.name] != lp.assembly_mode)
        if mirror[bad.name] == 0:
            raise SingularConfigurationError(bad.name, 0.0, MODE_FLAT_TOL)
        raise AssemblyModeError(bad.name, bad.assembly_mode, mirror[bad.name])
    worst = lps[0]
    detail = f"damped Newton from {starts} starts"
    if len(lps) > 1:  # name the loop of the group that stays most open at the best start
        if np.all(np.isfinite(best_s)):
            f_best = _group_rows_at(robot, best_s)[0]
            worst = max(lps, key=lambda lp: float(np.max(np.abs(f_best[lp.row_slice]))))
        others = [lp.name for lp in lps if lp is not worst]
        detail += f" over the coupled loops {[lp.name for lp in lps]} (with {others})"
    rng = driven_stroke_range(robot, worst, s) if len(lps) == 1 else None
    raise LoopClosureError(worst.name, float(best_res), u, rng, detail=detail)


def check_guess(robot: ModelData, guess) -> np.ndarray:
    """The guess as a fresh (nq,) float array, or ValueError naming it."""
    return vector("guess", guess, robot.nq, ", a configuration in Pinocchio's q order",
                  copy=True)


def solve_assembly(robot: ModelData, u: np.ndarray, guess: np.ndarray | None = None,
                   check_conditioning: bool = True, quick: bool = True) -> AssemblyResult:
    """Solve the loops for z given u (see the module docstring).

    Args:
        robot: the hybrid robot.
        u: (n,) actuated coordinates in ``robot.u_names`` order [rad or m].
        guess: (nq,) configuration to start from (warm start), e.g. the previous sample.
        check_conditioning: raise :class:`SingularConfigurationError` at (or within
            round-off of) a dead centre, where z is not locally unique; on by default.
        quick: with a guess, try the quick Newton of :mod:`hybrid_pin.assembly.quick` from it
            first (the per-state fast path: a state it returns is closed to ASSEMBLY_TOL, in
            the wanted modes and clear of dead centres); the seeded search only if it fails.

    Raises:
        LoopClosureError: a loop cannot close for this u (naming it, the residual reached and,
            for a cylinder, its closable stroke range).
        AssemblyModeError: a loop only closes in the other branch near this state.
        SingularConfigurationError: J_z is singular at the closed state (naming the loop).
        SolverBudgetError: only past the safety cap :data:`ASSEMBLY_TIME_BUDGET` (CPU time of
            one group's search), far above what the seed and iteration counts allow (naming
            the loops it was closing).
        BranchUnknownError: a loop's branch is not known (a dead centre at its URDF's zero
            configuration) and no guess in one of its branches is given
            (:mod:`hybrid_pin.assembly.branches`; with a guess, the loop closes in its branch).
    """
    robot = resolve_branches(robot, guess)
    u = vector("u", u, robot.n_u, f" for {robot.u_names}")
    s = pin.neutral(robot.model) if guess is None else check_guess(robot, guess)
    kern = stacked_kernel(robot) if quick and guess is not None and robot.loops else None
    s[robot.u_idx] = u
    if kern is not None:
        s_quick, _ = quick_newton(kern, u, s, ASSEMBLY_TOL, tolerances.SINGULAR_TOL)
        if s_quick is not None:
            sigma = kern.last_sigma
            if check_conditioning and not sigma >= tolerances.SINGULAR_TOL:
                sigma = check_jz_conditioning(robot, kern.J[:, robot.z_idx])
            res_q = float(np.abs(kern.f).max())
            return AssemblyResult(s_quick, res_q, 0,
                                  {lp.name: lp.assembly_mode for lp in robot.loops}, sigma)
    iters = 0
    for lps, cols in robot.assembly_blocks:
        s, it = _solve_block(robot, lps, cols, s, u)
        iters += it
    if not robot.loops:
        return AssemblyResult(s, 0.0, iters, {}, np.nan)
    # f, J and σ_min at s in one call of the engine (each block closed in its mode, and a
    # later block moves none of an earlier loop's joints: the modes are known)
    kern = stacked_kernel(robot)
    sigma = closed_state_check(kern, s)
    res = kern.f
    resmax = float(np.max(np.abs(res))) if res.size else 0.0
    if resmax >= ASSEMBLY_TOL:  # cannot happen if the blocks converged; guard anyway
        raise LoopClosureError(robot.loop_at_row(int(np.argmax(np.abs(res)))).name, resmax, u)
    if robot.full_check_loops:  # all components of the loops whose rows do not imply closure
        ck = kern.compiled
        assert ck is not None
        name, gap = ck.full_gap()  # (the engine's kinematics of s: closed_state_check)
        if not gap < ASSEMBLY_TOL:
            raise LoopClosureError(name, gap, u, detail=(
                "its closure rows are met but its full closure gap (position and orientation) "
                "is open: another branch of its orientation equations"))
    modes = {lp.name: lp.assembly_mode for lp in robot.loops}
    if check_conditioning and not sigma >= tolerances.SINGULAR_TOL:
        sigma = check_jz_conditioning(robot, kern.J[:, robot.z_idx])
    return AssemblyResult(s, resmax, iters, modes, sigma)


def robust_step(robot: ModelData, u: np.ndarray, start: np.ndarray | None,
                flipped: tuple[str, int, int] | None, prev_u: np.ndarray | None) -> np.ndarray:
    """The step to u where the fast step did not decide: :class:`AssemblyModeError` when a
    continued motion closed in another branch (``flipped``: (loop, wanted, got)), else the
    robust solver once from ``start``; f and J of the result are left in the stacked kernel,
    its J_z conditioning checked and the det signs calibrated there."""
    if flipped is not None:
        # the continuation of the previous sample closes in the other branch: the
        # motion crossed a dead centre (or the samples are too far apart); the robust
        # solver would find the wanted branch elsewhere, a jump, not this motion
        loop, wanted, got = flipped
        raise AssemblyModeError(
            loop, wanted, got,
            f"continuing the motion from u = {vector_text(prev_u)} to u = "
            f"{vector_text(u)}: it "
            "passes a dead centre of this loop, or the samples are too far apart")
    s = solve_assembly(robot, u, start, quick=False).s
    kern, z_idx = stacked_kernel(robot), robot.z_idx
    kern.evaluate(s)
    check_jz_conditioning(robot, kern.J[:, z_idx])
    kern.branch_ok(tolerances.SINGULAR_TOL)  # calibrates the det signs
    return s
