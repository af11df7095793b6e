"""The checks of a closed state and the assembly-mode label: what the closure engine's numbers
are judged by.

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
  carry ``full_check`` and accepted states are checked on all six components, the engine's
  ``full_gap``)

J = P · R_Cᵀ (J_succ - J_pred), the exact derivative of f at assembled configurations, where
the two copies coincide (a planar loop's cut points given apart along the pin are brought onto
one plane at build: :func:`hybrid_pin.topology.onto_pin_plane`); γ = P · R_Cᵀ (a_succ - a_pred)
from the classical accelerations of the two closure frames with s̈ = 0 (the terms with Ṙ_C
vanish because the relative velocity of the two copies is zero, J ṡ = 0). These are computed
once in the package, by the closure engine (:mod:`hybrid_pin.kernels.compiled_math`; at a
state a caller gives, :mod:`hybrid_pin.kernels.at_state`); Pinocchio's placements, frame
Jacobians and classical accelerations are their oracle in the tests
(``tests/_closure_oracle.py``). This module holds what judges them: the residual, velocity and
dead-centre checks, and the assembly-mode label read from Pinocchio's placements.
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
    "check_jz_conditioning",
    "check_assembled",
    "check_velocity",
    "compute_assembly_modes",
    "compute_loop_mode_value",
    "compute_loop_mode_points",
    "mode_value",
    "mode_sign",
    "unit_axis",
    "MODE_FLAT_TOL",
    "SINGULAR_TOL",
    "STATE_TOL",
    "VELOCITY_TOL",
    "velocity_tol",
]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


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


def _worst_row(robot: ModelData, rows: np.ndarray) -> tuple[str, float]:
    """(loop, |value|) of the largest entry of a vector over the closure rows (NaN ignored,
    the first row when all are NaN)."""
    k = int(np.nanargmax(np.abs(rows))) if np.isfinite(rows).any() else 0
    return robot.loop_at_row(k).name, float(np.abs(rows[k]))


def check_assembled(robot: ModelData, f: np.ndarray, sample: int | None = None,
                     gap: tuple[str, float] | None = None) -> None:
    """Raise :class:`NotAssembledError` naming the loop when max |f| > STATE_TOL, or when a
    loop with ``full_check`` has a full closure gap (all six components) above it.

    ``gap`` is the (loop, max |gap|) of the state f was evaluated at (the engine's
    ``full_gap``); it is required when the robot has ``full_check`` loops (their rows alone
    do not prove closure).
    """
    # (f·f <= STATE_TOL² bounds every |f_i|: one dot product decides the usual case)
    if f.size and not f.dot(f) <= STATE_TOL * STATE_TOL \
            and not float(np.abs(f).max()) <= STATE_TOL:
        raise NotAssembledError(*_worst_row(robot, f), STATE_TOL, sample)
    if robot.full_check_loops:
        if gap is None:
            raise TypeError("check_assembled: the robot has loops with full_check "
                            f"{[lp.name for lp in robot.full_check_loops]}; pass the full "
                            "gap of the state")
        name, worst = gap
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
