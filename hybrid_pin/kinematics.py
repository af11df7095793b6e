"""Kinematics on the closed loops: frame positions, ṡ and s̈ at checked states, inverse
kinematics.

* :func:`compute_frame_position`: the world position of a frame at a configuration;
* :func:`compute_checked_velocity`, :func:`compute_checked_acceleration`: ṡ = R u̇ and
  s̈ = R ü + Ṙ u̇ (Eq. 15) after checking that the state is assembled (and ṡ compatible);
* :func:`solve_inverse_kinematics`: u that puts a frame at a target, by a damped Newton over u
  with dp/du = J_frame R (Lemma, Eq. 25), each trial assembled by
  :func:`hybrid_pin.assembly.solve_assembly`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import vector
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.exceptions import (
    AssemblyModeError,
    HybridPinError,
    LoopClosureError,
    MissingReferenceError,
    SingularConfigurationError,
    UnreachableTargetError,
    short_repr,
)
from hybrid_pin.frames import frame_jacobian_at
from hybrid_pin.kernels.at_state import state_acceleration, state_velocity, state_velocity_maps
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import MAX_STEP

__all__ = [
    "IKResult",
    "compute_frame_position",
    "compute_checked_velocity",
    "compute_checked_acceleration",
    "solve_inverse_kinematics",
]


@dataclass
class IKResult:
    """Result of inverse kinematics."""

    u: np.ndarray
    s: np.ndarray
    error: float  # distance of the frame from the target [m]
    iterations: int



def compute_frame_position(robot: ModelData, s: np.ndarray, frame: str | None = None):
    """World position [m] of ``frame`` (default: the end effector) at configuration s.

    Raises:
        ValueError: s is not (nq,) finite numbers (naming it).
        HybridPinError: no frame of that name (listing the frames).
    """
    s = vector("s", s, robot.nq, ", a configuration in Pinocchio's q order")
    fid = robot.ee_frame if frame is None else _frame_id(robot, frame)
    pin.framesForwardKinematics(robot.model, robot.data, s)
    return robot.data.oMf[fid].translation.copy()


def _actuated_index(robot: ModelData, name: str) -> int:
    if name not in robot.u_names:
        raise MissingReferenceError("held", name, robot.u_names)
    return list(robot.u_names).index(name)


def _frame_id(robot: ModelData, frame: str) -> int:
    if not isinstance(frame, str) or not robot.model.existFrame(frame):
        raise HybridPinError(f"no frame {short_repr(frame)}; frames: "
                             f"{[f.name for f in robot.model.frames]}")
    return robot.model.getFrameId(frame)


def compute_checked_velocity(robot: ModelData, s, du) -> np.ndarray:
    """ṡ = R u̇ (paper Eq. 15 with the Lemma), in configuration order, at a checked state.

    Raises:
        ValueError: s or du of the wrong shape or with NaN/inf entries.
        NotAssembledError: s violates a closure by more than STATE_TOL (naming the loop).
        SingularConfigurationError: a loop is at a dead centre.
    """
    s_arr = vector("s", s, robot.nq, ", a configuration in Pinocchio's q order")
    du_arr = vector("du", du, robot.n_u, f" for {list(robot.u_names)}")
    return state_velocity(robot, s_arr, du_arr, assembled=bool(robot.loops))


def compute_checked_acceleration(robot: ModelData, s, ds, ddu) -> np.ndarray:
    """s̈ = R ü + Ṙ u̇ (paper Eq. 15) at an assembled state with ṡ = R u̇, checked.

    Raises:
        ValueError: s, ds or ddu of the wrong shape or with NaN/inf entries.
        NotAssembledError: s violates a closure by more than STATE_TOL (naming the loop).
        IncompatibleVelocityError: ds is not R u̇ for any u̇ (J ṡ ≠ 0, naming the loop).
        SingularConfigurationError: a loop is at a dead centre.
    """
    s_arr = vector("s", s, robot.nq, ", a configuration in Pinocchio's q order")
    ds_arr = vector("ds", ds, robot.nq, ", a velocity in Pinocchio's v order")
    ddu_arr = vector("ddu", ddu, robot.n_u, f" for {list(robot.u_names)}")
    loops = bool(robot.loops)
    return state_acceleration(robot, s_arr, ds_arr, ddu_arr, assembled=loops, velocity=loops)


def _damped_step(jf: np.ndarray, e: np.ndarray, lam: float, u: np.ndarray, lo: np.ndarray,
                 hi: np.ndarray, n: int, free: np.ndarray) -> np.ndarray:
    """(n,) the damped Gauss-Newton step min |jf d + e|² + lam |d|² over the free coordinates
    (u, lo, hi: theirs), leaving out those a limit stops (at a bound, the step pushing out).

    Solved as least squares on [jf; √lam I], not from the normal equations jfᵀjf + lam I: with
    more free coordinates than the 3 rows (a redundant arm) jfᵀjf is singular, and at a small
    lam its solve is refused (LinAlgError) or rounding rules the null space. A coordinate
    held at its limit is dropped and the rest solved again, so the others take the whole step
    (a clipped step converges only linearly).
    """
    step = np.zeros(n)
    cols = np.arange(free.size)
    while cols.size:
        a = np.vstack([jf[:, cols], np.sqrt(lam) * np.eye(cols.size)])
        d = np.linalg.lstsq(a, np.concatenate([-e, np.zeros(cols.size)]), rcond=None)[0]
        stopped = ((u[cols] <= lo[cols]) & (d < 0)) | ((u[cols] >= hi[cols]) & (d > 0))
        if not stopped.any():
            step[free[cols]] = d
            break
        cols = cols[~stopped]
    return step


def solve_inverse_kinematics(robot: ModelData, target: np.ndarray, u0: np.ndarray,
                             frame: str | None = None, tol: float = 1e-12,
                             max_iter: int = 200, guess: np.ndarray | None = None,
                             held: Sequence[str] = ()) -> IKResult:
    """u such that the frame (end effector by default) reaches ``target`` [m, world].

    Damped Newton over u on e = p(s(u)) - target with dp/du = J_frame R (Lemma, Eq. 25); each
    trial u is assembled; a trial where a loop cannot close is rejected like a bad step. u stays
    within the actuated joints' limits. Coordinates that do not move the frame (a wrist roll)
    keep their value from u0, as do the actuated joints named in ``held`` (a redundant arm
    with some joints held).

    Budget: at most ``max_iter`` iterations, each one trial assembly (bounded by its own seed
    and iteration counts, :mod:`hybrid_pin.assembly.robust`); no clock decides the outcome.

    Raises:
        ValueError: target not 3 finite numbers, u0 not (n,) finite numbers, tol not a
            positive number or max_iter not a positive integer (naming the argument).
        MissingReferenceError: ``held`` names a joint that is not actuated.
        UnreachableTargetError: the distance could not be brought below ``tol`` (with the
            nearest point found, its ``nearest``).
        SolverBudgetError: only from a trial assembly's safety cap
            (:data:`hybrid_pin.tolerances.ASSEMBLY_TIME_BUDGET`).
    """
    target = vector("target_position", target, 3, " [m], a point in the world frame")
    u0 = vector("u0", u0, robot.n_u, f" for {list(robot.u_names)}")
    if not (isinstance(tol, (int, float)) and np.isfinite(tol) and tol > 0):
        raise ValueError(f"tol must be a positive number [m]; got {tol!r}")
    if isinstance(max_iter, bool) or not isinstance(max_iter, (int, np.integer)) \
            or max_iter < 1:
        raise ValueError(f"max_iter must be a positive integer; got {max_iter!r}")
    held_idx = {_actuated_index(robot, name) for name in held}
    fid = robot.ee_frame if frame is None else _frame_id(robot, frame)
    fname = robot.model.frames[fid].name
    free = np.array([k for k in range(robot.n_u) if k not in held_idx], dtype=int)
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    u = np.clip(u0, lo, hi)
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
            r_mat = state_velocity_maps(robot, s)[0]
        except SingularConfigurationError as exc:
            raise UnreachableTargetError(target, float(np.linalg.norm(e)), fname,
                                         e + target) from exc
        jf = frame_jacobian_at(robot, fid, s, r_mat[:, free])[:3]
        step = _damped_step(jf, e, lam, u[free], lo[free], hi[free], robot.n_u, free)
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
    raise UnreachableTargetError(target, float(np.linalg.norm(e)), fname, e + target)
