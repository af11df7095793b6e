"""Closing the loops: z from u (assembly), forward and inverse kinematics.

Assembly solves f(u, z) = 0 for z with a damped (Levenberg-Marquardt) Newton iteration and a
bounded step. When J_z is block lower-triangular (each loop couples only to the loops before
it, see :meth:`HybridRobot._assign_own_z`), the loops are solved one after the other over
their own two coordinates, which is both cheaper and more robust; otherwise all z at once.

Assembly mode. A four-bar closes in two mirror branches for the same input. We label them
*geometrically*: with M the cut point, A and B the nearest revolute pivots on the predecessor
and successor sides of the cut (for a cylinder: the barrel pivot and the pivot of the driven
link) and n the cut axis, the mode is sign(n · ((A - M) × (B - M))). Mirroring the loop across
the line AB flips the sign; joint values, which wrap by 2π, play no part. Zero means the
triangle AMB is flat: a dead centre, where J_z is singular.

A state is returned only if every residual is below :data:`ASSEMBLY_TOL` and every loop is in
the mode its description asks for; otherwise a typed error names the loop.
"""

from __future__ import annotations

import itertools
import logging
from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import finite_rows, vector
from hybrid_pin.closures import (
    LWA,
    check_jz_conditioning,
    compute_jacobian,
    compute_loop_rows,
    compute_R,
)
from hybrid_pin.exceptions import (
    AssemblyModeError,
    LoopClosureError,
    SingularConfigurationError,
    UnreachableTargetError,
)

if TYPE_CHECKING:
    from hybrid_pin.model import HybridRobot, LoopClosure

__all__ = [
    "ASSEMBLY_TOL",
    "AssemblyResult",
    "IKResult",
    "solve_assembly",
    "solve_assembly_trajectory",
    "compute_assembly_modes",
    "compute_frame_position",
    "solve_inverse_kinematics",
    "closable_stroke_range",
]

log = logging.getLogger(__name__)

#: closure residual (max abs) below which a loop is closed [m, rad]; ~1e4 x machine precision
#: at the 1 m scale of these arms, so that reached states are exact to double precision.
ASSEMBLY_TOL = 1e-12
#: largest Newton step on the dependent coordinates [rad or m]
MAX_STEP = 0.3
MAX_ITER = 60
#: a |mode| value below this is a flat triangle AMB (dead centre) [m²]
MODE_FLAT_TOL = 1e-12
#: revolute joint values beyond this mean the iteration ran off (wrapping many turns) [rad]
RUNAWAY = 4.0 * np.pi


@dataclass
class AssemblyResult:
    """An assembled configuration and its diagnostics."""

    s: np.ndarray
    residual: float
    iterations: int
    modes: dict[str, int] = field(default_factory=dict)
    sigma_min: float = np.nan


@dataclass
class IKResult:
    """Result of inverse kinematics."""

    u: np.ndarray
    s: np.ndarray
    error: float  # distance of the frame from the target [m]
    iterations: int


def _mode_value(robot: HybridRobot, lp: LoopClosure) -> float:
    data = robot.data
    m = data.oMf[lp.succ_frame].translation
    a = data.oMi[lp.pivot_pred].translation
    b = data.oMi[lp.pivot_succ].translation
    axis = np.asarray(lp.record.axis, dtype=float)
    n = data.oMf[lp.pred_frame].rotation @ (axis / np.linalg.norm(axis))
    return float(n @ np.cross(a - m, b - m))


def compute_assembly_modes(robot: HybridRobot, s: np.ndarray) -> dict[str, int]:
    """Assembly mode (+1, -1, or 0 at a dead centre) of every loop at configuration s."""
    pin.framesForwardKinematics(robot.model, robot.data, s)
    out = {}
    for lp in robot.loops:
        val = _mode_value(robot, lp)
        out[lp.name] = 0 if abs(val) < MODE_FLAT_TOL else (1 if val > 0 else -1)
    return out


def closable_stroke_range(robot: HybridRobot, lp: LoopClosure, s: np.ndarray):
    """(joint, lower, upper) stroke range [m] over which a cylinder loop can close, else None.

    For a loop whose predecessor side slides (a rod in a barrel pivoted at A) and whose successor
    turns about B, with A and B fixed relative to each other: the pin M stays at r = |M - B|
    from B, so the pivot distance |A - M| lies in [|d - r|, d + r] with d = |A - B|. With the
    rod tip beyond the barrel pivot (|A - M| = offset + stroke > 0) that is the stroke range.
    """
    if lp.prismatic_pred is None:
        return None
    s = np.array(s, dtype=float)
    s[lp.prismatic_pred] = 0.0  # the offset |A - M| at zero stroke, whatever the stroke asked
    pin.framesForwardKinematics(robot.model, robot.data, s)
    data = robot.data
    a = data.oMi[lp.pivot_pred].translation
    b = data.oMi[lp.pivot_succ].translation
    m_s = data.oMf[lp.succ_frame].translation
    m_p = data.oMf[lp.pred_frame].translation
    d, r = np.linalg.norm(a - b), np.linalg.norm(m_s - b)
    offset = np.linalg.norm(m_p - a)
    jname = robot.model.names[_joint_of_q(robot, lp.prismatic_pred)]
    return (jname, float(abs(d - r) - offset), float(d + r - offset))


def _joint_of_q(robot: HybridRobot, iq: int) -> int:
    for j in range(1, robot.model.njoints):
        if robot.model.joints[j].idx_q == iq:
            return j
    raise KeyError(iq)


def _loop_rj(robot: HybridRobot, lps, s: np.ndarray, cols: np.ndarray):
    """Residual and Jacobian columns ``cols`` of the loops ``lps`` at s."""
    pin.computeJointJacobians(robot.model, robot.data, s)
    pin.updateFramePlacements(robot.model, robot.data)
    parts = [compute_loop_rows(robot.model, robot.data, lp, cols) for lp in lps]
    return np.concatenate([p[0] for p in parts]), np.vstack([p[1] for p in parts])


def _levenberg_marquardt(robot: HybridRobot, lps, s: np.ndarray, cols: np.ndarray,
                         revolute: np.ndarray) -> tuple[np.ndarray, float, int]:
    """Damped Newton on the residual of ``lps`` over the coordinates ``cols``.

    Returns (s, max abs residual, iterations). Never raises; the caller judges convergence.
    """
    s = s.copy()
    r, jac = _loop_rj(robot, lps, s, cols)
    cost = float(r @ r)
    lam = 1e-8
    it = 0
    polish = 0
    for it in range(1, MAX_ITER + 1):
        if np.max(np.abs(r)) < ASSEMBLY_TOL:
            # converged: up to two more Gauss-Newton steps take the residual to round-off
            # (quadratic convergence), so that assembled states are exact to double precision
            polish += 1
            if polish > 2:
                return s, float(np.max(np.abs(r))), it - 1
            lam = 0.0
        jtj = jac.T @ jac
        g = jac.T @ r
        try:
            step = -np.linalg.solve(jtj + lam * (np.eye(len(cols)) + np.diag(np.diag(jtj))), g)
        except np.linalg.LinAlgError:  # exactly singular (a dead centre, or a NaN start)
            if polish or lam > 1e10 or not np.all(np.isfinite(jtj)):
                break
            lam = max(lam * 10.0, 1e-8)
            continue
        norm = np.linalg.norm(step)
        if norm > MAX_STEP:
            step *= MAX_STEP / norm
        trial = s.copy()
        trial[cols] += step
        r_t, j_t = _loop_rj(robot, lps, trial, cols)
        c_t = float(r_t @ r_t)
        if c_t < cost:
            s, r, jac, cost = trial, r_t, j_t, c_t
            lam = max(lam / 10.0, 1e-14)
        elif polish:
            return s, float(np.max(np.abs(r))), it
        else:
            lam *= 10.0
            if lam > 1e10:
                break
        if np.any(np.abs(s[cols][revolute]) > RUNAWAY):
            break
    res = float(np.max(np.abs(r)))
    return s, res, it


def _wrap(robot: HybridRobot, s: np.ndarray, cols: np.ndarray, revolute: np.ndarray) -> None:
    for c, rev in zip(cols, revolute):
        if rev:
            s[c] = (s[c] + np.pi) % (2.0 * np.pi) - np.pi


def _seeds(robot: HybridRobot, cols: np.ndarray, revolute: np.ndarray):
    grids = []
    for c, rev in zip(cols, revolute):
        if rev:
            grids.append(np.linspace(-np.pi, np.pi, 12, endpoint=False) + np.pi / 12)
        else:
            lo, hi = robot.model.lowerPositionLimit[c], robot.model.upperPositionLimit[c]
            grids.append(np.linspace(lo, hi, 7))
    return itertools.product(*grids)


def _solve_block(robot: HybridRobot, lps, s: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, int]:
    cols = np.array(sorted({q for lp in lps for q in lp.own_z}) if all(lp.own_z for lp in lps)
                    else robot.z_idx, dtype=int)
    revolute = np.array([robot.joint_types[robot.model.names[_joint_of_q(robot, int(c))]]
                         == "revolute" for c in cols])
    total_it = 0
    best_res = np.inf  # smallest residual reached by a start that did not close
    mirror: dict[str, int] | None = None  # modes of the first closed state in the wrong branch
    starts = 0

    def seeded(seed) -> np.ndarray:
        trial = s.copy()
        trial[cols] = seed
        return trial

    # the given state first, then a grid of starts over the loop's own coordinates
    for start in itertools.chain([s], (seeded(seed) for seed in _seeds(robot, cols, revolute))):
        starts += 1
        cand, res, it = _levenberg_marquardt(robot, lps, start, cols, revolute)
        total_it += it
        if not res < ASSEMBLY_TOL:  # (a NaN residual is not closed either)
            best_res = min(best_res, res)
            continue
        modes = compute_assembly_modes(robot, cand)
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
    rng = closable_stroke_range(robot, worst, s) if len(lps) == 1 else None
    raise LoopClosureError(worst.name, float(best_res), u, rng,
                           detail=f"damped Newton from {starts} starts")


def _check_guess(robot: HybridRobot, guess) -> np.ndarray:
    """The guess as a fresh (nq,) float array, or ValueError naming it."""
    return vector("guess", guess, robot.nq, ", a configuration in Pinocchio's q order",
                  copy=True)


def solve_assembly(robot: HybridRobot, u: np.ndarray, guess: np.ndarray | None = None,
                   check_conditioning: bool = True) -> AssemblyResult:
    """Solve the loops for z given u (see the module docstring).

    Args:
        robot: the hybrid robot.
        u: (n,) actuated coordinates in ``robot.u_names`` order [rad or m].
        guess: (nq,) configuration to start from (warm start), e.g. the previous sample.
        check_conditioning: raise :class:`SingularConfigurationError` at (or within
            round-off of) a dead centre, where z is not locally unique; on by default.

    Raises:
        LoopClosureError: a loop cannot close for this u (naming it, the residual reached and,
            for a cylinder, its closable stroke range).
        AssemblyModeError: a loop only closes in the other branch near this state.
        SingularConfigurationError: J_z is singular at the closed state (naming the loop).
    """
    u = vector("u", u, robot.n_u, f" for {robot.u_names}")
    s = pin.neutral(robot.model) if guess is None else _check_guess(robot, guess)
    s[robot.u_idx] = u
    iters = 0
    if robot.loops:
        if robot.sequential:
            for lp in robot.loop_order:
                s, it = _solve_block(robot, [lp], s, u)
                iters += it
        else:
            s, iters = _solve_block(robot, list(robot.loops), s, u)
    from hybrid_pin.closures import compute_residual

    res = compute_residual(robot, s)
    resmax = float(np.max(np.abs(res))) if res.size else 0.0
    if resmax >= ASSEMBLY_TOL:  # cannot happen if the blocks converged; guard anyway
        raise LoopClosureError(robot.loop_at_row(int(np.argmax(np.abs(res)))).name, resmax, u)
    modes = compute_assembly_modes(robot, s)
    sigma = np.nan
    if check_conditioning and robot.loops:
        jac = compute_jacobian(robot, s)
        sigma = check_jz_conditioning(robot, jac[:, robot.z_idx])
    return AssemblyResult(s, resmax, iters, modes, sigma)


def solve_assembly_trajectory(robot: HybridRobot, U: np.ndarray,
                              guess: np.ndarray | None = None, progress=None) -> np.ndarray:
    """Assemble every sample of a (N, n) trajectory of u, warm-starting from the previous one.

    Between samples z is predicted to first order, z ≈ z_prev + (dz/du)(u - u_prev) with
    dz/du = -J_z⁻¹ J_u, then a Newton iteration over all loops at once closes them (one
    kinematics pass per iteration, :mod:`hybrid_pin._fastpath`); a sample where that does not
    converge, changes branch or nears a dead centre goes to :func:`solve_assembly`. The branch
    of every loop is checked at every sample (a flip raises :class:`AssemblyModeError`).
    ``progress``, if given, is called with the sample index.
    """
    U = np.atleast_2d(np.asarray(U, dtype=float))
    if U.ndim != 2 or U.shape[1] != robot.n_u:
        raise ValueError(f"U has shape {U.shape}; expected (N, {robot.n_u}) for "
                         f"{list(robot.u_names)}")
    finite_rows(U=U)
    if guess is not None:
        guess = _check_guess(robot, guess)
    out = np.empty((U.shape[0], robot.nq))
    if not robot.loops:
        for k, u in enumerate(U):
            out[k] = solve_assembly(robot, u, guess).s
            if progress is not None:
                progress(k)
        return out
    from hybrid_pin._fastpath import TrajectoryStepper
    from hybrid_pin.batch import BATCH_MIN_SAMPLES, BatchKernel

    if guess is None and U.shape[0] >= BATCH_MIN_SAMPLES and BatchKernel.supports(robot):
        S, _ = robot.batch_kernel().assemble(U, ASSEMBLY_TOL, progress)
        return S
    stepper = TrajectoryStepper(robot, guess)
    for k, u in enumerate(U):
        out[k] = stepper.step(u, k)
        if progress is not None:
            progress(k)
    return out


def compute_frame_position(robot: HybridRobot, s: np.ndarray, frame: str | None = None):
    """World position [m] of ``frame`` (default: the end effector) at configuration s."""
    fid = robot.ee_frame if frame is None else _frame_id(robot, frame)
    pin.framesForwardKinematics(robot.model, robot.data, s)
    return robot.data.oMf[fid].translation.copy()


def _frame_id(robot: HybridRobot, frame: str) -> int:
    if not robot.model.existFrame(frame):
        from hybrid_pin.exceptions import HybridPinError

        raise HybridPinError(f"no frame {frame!r}; frames: {[f.name for f in robot.model.frames]}")
    return robot.model.getFrameId(frame)


def solve_inverse_kinematics(robot: HybridRobot, target: np.ndarray, u0: np.ndarray,
                             frame: str | None = None, tol: float = 1e-12,
                             max_iter: int = 200, guess: np.ndarray | None = None) -> IKResult:
    """u such that the frame (end effector by default) reaches ``target`` [m, world].

    Damped Newton over u on e = p(s(u)) - target with dp/du = J_frame R (Lemma, Eq. 25); each
    trial u is assembled; a trial where a loop cannot close is rejected like a bad step. u stays
    within the actuated joints' limits. Coordinates that do not move the frame (a wrist roll)
    keep their value from u0.

    Raises:
        UnreachableTargetError: the distance could not be brought below ``tol``.
    """
    target = np.asarray(target, dtype=float)
    if target.shape != (3,) or not np.all(np.isfinite(target)):
        raise ValueError(f"target_position must be 3 finite numbers [m]; got {target.tolist()}")
    fid = robot.ee_frame if frame is None else _frame_id(robot, frame)
    fname = robot.model.frames[fid].name
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    u = np.clip(np.asarray(u0, dtype=float), lo, hi)
    try:
        s = solve_assembly(robot, u, guess).s
    except (LoopClosureError, AssemblyModeError, SingularConfigurationError) as exc:
        raise UnreachableTargetError(target, np.inf, fname) from exc

    def err_at(sv: np.ndarray) -> np.ndarray:
        pin.framesForwardKinematics(robot.model, robot.data, sv)
        return robot.data.oMf[fid].translation - target

    e = err_at(s)
    lam = 1e-6
    it = 0
    for it in range(1, max_iter + 1):
        if np.linalg.norm(e) < tol:
            return IKResult(u, s, float(np.linalg.norm(e)), it - 1)
        try:
            r_mat = compute_R(robot, s)
        except SingularConfigurationError as exc:
            raise UnreachableTargetError(target, float(np.linalg.norm(e)), fname) from exc
        pin.computeJointJacobians(robot.model, robot.data, s)
        pin.updateFramePlacements(robot.model, robot.data)
        jf = pin.getFrameJacobian(robot.model, robot.data, fid, LWA)[:3] @ r_mat
        jtj = jf.T @ jf
        step = -np.linalg.solve(jtj + lam * np.eye(robot.n_u), jf.T @ e)
        norm = np.linalg.norm(step)
        if norm > MAX_STEP:
            step *= MAX_STEP / norm
        u_t = np.clip(u + step, lo, hi)
        try:
            s_t = solve_assembly(robot, u_t, s).s
            e_t = err_at(s_t)
        except (LoopClosureError, AssemblyModeError, SingularConfigurationError):
            lam *= 10.0
            if lam > 1e12:
                break
            continue
        if np.linalg.norm(e_t) < np.linalg.norm(e):
            u, s, e = u_t, s_t, e_t
            lam = max(lam / 10.0, 1e-15)
        else:
            lam *= 10.0
            if lam > 1e12:
                break
    if np.linalg.norm(e) < tol:
        return IKResult(u, s, float(np.linalg.norm(e)), it)
    raise UnreachableTargetError(target, float(np.linalg.norm(e)), fname)
