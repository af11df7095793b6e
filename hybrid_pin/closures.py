"""Closure residuals f(s), their Jacobian J(s) = [J_u J_z] and the acceleration drift.

Symbol table (paper Section 3):

=========  ==================================================================  ========
symbol     meaning                                                             equation
=========  ==================================================================  ========
f(s)       the 2m independent constraint equations (per loop: its rows)         (9), (10)
J          ∂f/∂s, columns in configuration order                               (16)
J_u, J_z   columns of J for u and for z                                        (25)
R          [E; -J_z⁻¹ J_u], so that ṡ = R u̇                                    (25)
γ          J̇ ṡ, the drift: J s̈ + γ = 0                                         (15), (18)
=========  ==================================================================  ========

Per loop, with C the closure frame on the predecessor side (rotation R_C in the world) and
p_pred, p_succ the two copies of the cut point:

* ``point``: f = P · R_Cᵀ (p_succ - p_pred)        (P: the rows in the loop plane, 2 x 3)
* ``6d``:    f = P · [R_Cᵀ (p_succ - p_pred); log(R_Cᵀ R_succ)]   (P: 3 x 6 for a planar loop,
  and [0 | I3] for a spatial weld of revolute joints with three dependent ones, e.g. a Bennett
  linkage: its six rows have rank 3; as f = 0 then closes the orientation only, such loops
  carry ``full_check`` and accepted states are checked on all six components,
  :func:`compute_loop_gap`)

J = P · R_Cᵀ (J_succ - J_pred) from Pinocchio's frame Jacobians (LOCAL_WORLD_ALIGNED), which is
the exact derivative of f at assembled configurations, where the two copies coincide (a planar
loop's cut points given apart along the pin are brought onto one plane at build:
:func:`hybrid_pin.topology.onto_pin_plane`). γ = P · R_Cᵀ (a_succ - a_pred)
from Pinocchio's *classical* accelerations of the two closure frames computed with s̈ = 0; the
terms with Ṙ_C vanish because the relative velocity of the two copies is zero (J ṡ = 0).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_pin.exceptions import (
    IncompatibleVelocityError,
    NotAssembledError,
    SingularConfigurationError,
)
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import (
    MODE_FLAT_TOL,
    SINGULAR_TOL,
    STATE_TOL,
    VELOCITY_TOL,
    velocity_tol,
)

__all__ = [
    "compute_residual",
    "compute_loop_residuals",
    "compute_loop_rows",
    "compute_loop_drift",
    "compute_loop_gap",
    "compute_full_check",
    "compute_jacobian",
    "compute_drift",
    "split_inverse",
    "check_jz_conditioning",
    "check_assembled",
    "check_velocity",
    "compute_assembly_modes",
    "compute_loop_mode_value",
    "compute_loop_mode_points",
    "mode_value",
    "mode_sign",
    "unit_axis",
    "sigma_min_2x2",
    "MODE_FLAT_TOL",
    "SINGULAR_TOL",
    "STATE_TOL",
    "VELOCITY_TOL",
    "velocity_tol",
]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def compute_loop_gap(data: pin.Data, lp) -> np.ndarray:
    """The full closure gap of one loop, no row selection, from the frame placements in
    ``data``: R_Cᵀ (p_succ - p_pred) [m] (``point``), followed by log(R_Cᵀ R_succ) [rad]
    (``6d``), in C. Zero exactly when the loop is closed, whatever its rows."""
    o_p, o_s = data.oMf[lp.pred_frame], data.oMf[lp.succ_frame]
    rot_t = o_p.rotation.T
    lin = rot_t @ (o_s.translation - o_p.translation)
    if lp.kind == "point":
        return lin
    return np.concatenate([lin, pin.log3(rot_t @ o_s.rotation)])


def compute_full_check(robot: ModelData, data: pin.Data, loops=None) -> tuple[str, float]:
    """(loop, max |gap|) of the worst loop with ``full_check`` (rows that do not imply closure,
    see :class:`hybrid_pin.model.LoopClosure`) among ``loops`` (default: all), from the frame
    placements in ``data``; ("", 0.0) when there is none. A NaN gap counts as infinite."""
    name, worst = "", 0.0
    for lp in robot.full_check_loops if loops is None else loops:
        if not lp.full_check:
            continue
        gap = float(np.max(np.abs(compute_loop_gap(data, lp))))
        gap = gap if np.isfinite(gap) else np.inf
        if gap > worst or not name:
            name, worst = lp.name, gap
    return name, worst


def compute_loop_residuals(robot: ModelData, s: np.ndarray) -> dict[str, np.ndarray]:
    """Residual of every loop at s, keyed by loop name [m, rad]."""
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, s)
    return {lp.name: lp.rows @ compute_loop_gap(data, lp) for lp in robot.loops}


def compute_residual(robot: ModelData, s: np.ndarray) -> np.ndarray:
    """Stacked residual f(s) of all loops (independent rows) [m, rad]."""
    model, data = robot.model, robot.data
    pin.framesForwardKinematics(model, data, s)
    out = np.empty(robot.n_constraints)
    for lp in robot.loops:
        out[lp.row_slice] = lp.rows @ compute_loop_gap(data, lp)
    return out


def compute_loop_rows(model: pin.Model, data: pin.Data, lp, cols: np.ndarray | None = None
                      ) -> tuple[np.ndarray, np.ndarray]:
    """(f_k, J_k) of one loop from the kinematics in ``data`` (joint Jacobians and frame
    placements already computed), J_k restricted to the columns ``cols`` if given."""
    rot_t = data.oMf[lp.pred_frame].rotation.T
    diff = (pin.getFrameJacobian(model, data, lp.succ_frame, LWA)
            - pin.getFrameJacobian(model, data, lp.pred_frame, LWA))
    if cols is not None:
        diff = diff[:, cols]
    f = lp.rows @ compute_loop_gap(data, lp)
    if lp.kind == "point":
        return f, lp.rows @ (rot_t @ diff[:3])
    return f, lp.rows @ np.vstack([rot_t @ diff[:3], rot_t @ diff[3:]])


def compute_jacobian(robot: ModelData, s: np.ndarray) -> np.ndarray:
    """J(s) = ∂f/∂s, shape (n_constraints, nq), exact at assembled configurations."""
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, s)
    pin.updateFramePlacements(model, data)
    out = np.empty((robot.n_constraints, model.nv))
    for lp in robot.loops:
        out[lp.row_slice] = compute_loop_rows(model, data, lp)[1]
    return out


def sigma_min_2x2(blocks: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(σ_min, det) of (..., 2, 2) blocks of J_z, in closed form: σ_min² is the smaller root
    of σ⁴ - |B|_F² σ² + det² = 0 (the formula of the kernels; the compiled kernel's
    :func:`~hybrid_pin.kernels.compiled_math.block_sigma` is its compiled form)."""
    a, b, c, d = blocks[..., 0, 0], blocks[..., 0, 1], blocks[..., 1, 0], blocks[..., 1, 1]
    det = a * d - b * c
    fro = a * a + b * b + c * c + d * d
    disc = np.sqrt(np.maximum(fro * fro - 4.0 * det * det, 0.0))
    return np.sqrt(np.maximum((fro - disc) / 2.0, 0.0)), det


def check_jz_conditioning(robot: ModelData, jz: np.ndarray) -> float:
    """Raise :class:`SingularConfigurationError` naming the loop whose J_z block is singular.

    Returns the smallest singular value over the loop blocks (or of J_z when loops are coupled).
    """
    if jz.shape[0] != jz.shape[1]:
        raise SingularConfigurationError("<all>", 0.0, SINGULAR_TOL)
    if robot.sequential:
        groups = robot.block_groups  # loops with diagonal blocks of equal size, stacked
        worst = np.inf
        for loops_g, rows_g, cols_g in groups:
            blocks = jz[rows_g[:, :, None], cols_g[:, None, :]]  # (k, r, r)
            sig = np.linalg.svd(blocks, compute_uv=False)[:, -1]
            singular = np.flatnonzero(~(sig >= SINGULAR_TOL))
            if singular.size:  # the first in loop order: a dead centre upstream is the cause
                k = int(singular[0])  # of any below it (their blocks read its z)
                raise SingularConfigurationError(loops_g[k].name, float(sig[k]), SINGULAR_TOL)
            worst = min(worst, float(sig.min()))
        return worst
    sig = np.linalg.svd(jz, compute_uv=False)
    if sig[-1] < SINGULAR_TOL:
        # name the loop whose own rows became dependent: the left singular vector w of the
        # smallest singular value (wᵀ J_z ≈ 0, the combination of closure rows z cannot
        # satisfy, i.e. the constraint force direction z cannot carry) lies on its rows. The
        # right null vector would not do: J_z v ≈ 0 on every loop's rows at once.
        u_mat, _, _ = np.linalg.svd(jz)
        w = u_mat[:, -1]
        weight = [float(np.linalg.norm(w[lp.row_slice])) for lp in robot.loops]
        name = robot.loops[int(np.argmax(weight))].name if robot.loops else "<none>"
        raise SingularConfigurationError(name, float(sig[-1]), SINGULAR_TOL)
    return float(sig[-1])


def split_inverse(amat: np.ndarray, nc: int, u_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, H) from A = [J; S_u] (nq, nq), S_u the rows of u (``u_idx``): A⁻¹ = [H, R] with
    R = [E; -J_z⁻¹ J_u] (nq, n) and H = [0; J_z⁻¹] (nq, nc) in configuration rows (one inverse
    for both: ṡ = R u̇, a Newton step s - H f, Ṙu̇ = -H γ); the rows of u set exactly (E, 0)
    rather than to the inverse's round-off. LinAlgError if A is singular."""
    inv = np.linalg.inv(amat)
    r_map, h_map = inv[:, nc:], inv[:, :nc]
    r_map[u_idx] = np.eye(len(u_idx))
    h_map[u_idx] = 0.0
    return r_map, h_map


def compute_drift(robot: ModelData, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """γ = J̇(s, ṡ) ṡ from the classical accelerations of the closure frames (s̈ = 0)."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, s, ds, robot.zero_v)
    pin.updateFramePlacements(model, data)
    out = np.empty(robot.n_constraints)
    for lp in robot.loops:
        out[lp.row_slice] = compute_loop_drift(model, data, lp)
    return out


def compute_loop_drift(model: pin.Model, data: pin.Data, lp) -> np.ndarray:
    """γ_k of one loop from the kinematics in ``data`` (forwardKinematics with s̈ = 0 and frame
    placements already computed)."""
    ap = pin.getFrameClassicalAcceleration(model, data, lp.pred_frame, LWA)
    as_ = pin.getFrameClassicalAcceleration(model, data, lp.succ_frame, LWA)
    rot_t = data.oMf[lp.pred_frame].rotation.T
    lin = rot_t @ (as_.linear - ap.linear)
    if lp.kind == "point":
        return lp.rows @ lin
    return lp.rows @ np.concatenate([lin, rot_t @ (as_.angular - ap.angular)])


def _worst_row(robot: ModelData, rows: np.ndarray) -> tuple[str, float]:
    """(loop, |value|) of the largest entry of a vector over the closure rows (NaN ignored,
    the first row when all are NaN)."""
    k = int(np.nanargmax(np.abs(rows))) if np.isfinite(rows).any() else 0
    return robot.loop_at_row(k).name, float(np.abs(rows[k]))


def check_assembled(robot: ModelData, f: np.ndarray, sample: int | None = None,
                     data: pin.Data | None = None, gap: tuple[str, float] | None = None
                     ) -> None:
    """Raise :class:`NotAssembledError` naming the loop when max |f| > STATE_TOL, or when a
    loop with ``full_check`` has a full closure gap (all six components) above it.

    ``data`` holds the frame placements of the state f was evaluated at, or ``gap`` is the
    (loop, max |gap|) of :func:`compute_full_check` there (the compiled engine's
    ``full_gap``); one is required when the robot has ``full_check`` loops (their rows alone
    do not prove closure).
    """
    # (f·f <= STATE_TOL² bounds every |f_i|: one dot product decides the usual case)
    if f.size and not f.dot(f) <= STATE_TOL * STATE_TOL \
            and not float(np.abs(f).max()) <= STATE_TOL:
        raise NotAssembledError(*_worst_row(robot, f), STATE_TOL, sample)
    if robot.full_check_loops:
        if gap is None and data is None:
            raise TypeError("check_assembled: the robot has loops with full_check "
                            f"{[lp.name for lp in robot.full_check_loops]}; pass the data "
                            "holding the frame placements of the state")
        name, worst = gap if gap is not None else compute_full_check(robot, data)
        if not worst <= STATE_TOL:
            raise NotAssembledError(name, worst, STATE_TOL, sample)


def check_velocity(robot: ModelData, jds: np.ndarray, ds: np.ndarray,
                    sample: int | None = None) -> None:
    """Raise :class:`IncompatibleVelocityError` naming the loop when |J ṡ| is not round-off."""
    if jds.size and jds.dot(jds) <= VELOCITY_TOL * VELOCITY_TOL:  # below the smallest tol
        return
    tol = float(velocity_tol(float(np.abs(ds).max()) if ds.size else 1.0))
    if jds.size and not float(np.abs(jds).max()) <= tol:
        raise IncompatibleVelocityError(*_worst_row(robot, jds), tol, sample)


# ----------------------------------------------------------------------------- assembly mode
def mode_value(n: np.ndarray, a: np.ndarray, b: np.ndarray, m: np.ndarray):
    """n · ((A - M) × (B - M)) [m²] for the cut axis n, the pivots A, B and the cut point M in
    the world, each (3,) or (N, 3): the assembly-mode label of :mod:`hybrid_pin.assembly`,
    whose sign flips when the loop is mirrored across the line AB (the one formula of both
    kernels)."""
    a0, a1, a2 = a[..., 0] - m[..., 0], a[..., 1] - m[..., 1], a[..., 2] - m[..., 2]
    b0, b1, b2 = b[..., 0] - m[..., 0], b[..., 1] - m[..., 1], b[..., 2] - m[..., 2]
    return (n[..., 0] * (a1 * b2 - a2 * b1) + n[..., 1] * (a2 * b0 - a0 * b2)
            + n[..., 2] * (a0 * b1 - a1 * b0))


def mode_sign(value):
    """+1, -1, or 0 when |value| < MODE_FLAT_TOL (a flat triangle AMB: a dead centre), for a
    :func:`mode_value`; for an array of them a NaN (a sample given up on) counts as flat."""
    if np.ndim(value) == 0:
        v = float(value)
        return 0 if abs(v) < MODE_FLAT_TOL else (1 if v > 0 else -1)
    v = np.nan_to_num(np.asarray(value, dtype=float), nan=0.0)
    return np.where(np.abs(v) < MODE_FLAT_TOL, 0, np.sign(v)).astype(int)


def unit_axis(lp) -> np.ndarray:
    """The loop's cut axis n in its closure frame C, normalised."""
    axis = np.asarray(lp.record.axis, dtype=float)
    return axis / np.linalg.norm(axis)


def compute_loop_mode_points(data: pin.Data, lp, axis: np.ndarray | None = None
                             ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(n, A, B, M) of one loop's assembly-mode label in the world from the placements in
    ``data``: the pin axis, the nearest pivots on each side and the cut point, or where
    ``lp.mode_b`` is set (:mod:`hybrid_pin.mode_point`: a loop solving a pivot R and a slide of
    axis d) A = R and B = R + 1 m · (n × d) (``axis``: the loop's :func:`unit_axis`, if known)."""
    n = data.oMf[lp.pred_frame].rotation @ (unit_axis(lp) if axis is None else axis)
    if lp.mode_b is None:
        a, b = data.oMi[lp.pivot_pred].translation, data.oMi[lp.pivot_succ].translation
    else:
        a = data.oMi[lp.mode_b[0]].translation
        b = a + np.cross(n, data.oMi[lp.mode_b[1]].rotation @ lp.mode_b[2])
    return n, a, b, data.oMf[lp.succ_frame].translation


def compute_loop_mode_value(data: pin.Data, lp, axis: np.ndarray | None = None) -> float:
    """:func:`mode_value` of one loop from the placements in ``data`` (``axis``: its
    :func:`unit_axis`, if already known), at the points of :func:`compute_loop_mode_points`."""
    return float(mode_value(*compute_loop_mode_points(data, lp, axis)))


def compute_assembly_modes(robot: ModelData, s: np.ndarray, loops=None) -> dict[str, int]:
    """Assembly mode (+1, -1, or 0 at a dead centre) of every loop (or of ``loops``) at
    configuration s."""
    pin.framesForwardKinematics(robot.model, robot.data, s)
    return {lp.name: mode_sign(compute_loop_mode_value(robot.data, lp))
            for lp in (robot.loops if loops is None else loops)}
