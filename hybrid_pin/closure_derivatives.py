"""Second-order kinematics of the closure rows: ∂(J ṡ)/∂s, ∂(J s̈ + γ)/∂s and ∂γ/∂ṡ.

The companion of :mod:`hybrid_pin.closures` (same rows, same kinds; symbols there and in
:mod:`hybrid_pin.reduction.derivatives`): the rows of a loop are ``P R_Cᵀ (p_succ - p_pred)``
(``point``) and, for ``6d``, ``P [·; R_Cᵀ (ω_succ - ω_pred)]`` at the velocity level. From
Pinocchio's LOCAL frame derivatives (``getFrameAccelerationDerivatives``, exact derivatives of
the LOCAL frame velocity and spatial acceleration; its LOCAL_WORLD_ALIGNED ones are not the
derivatives of the world-axes vectors) of the two closure frames, with Q = R_Cᵀ R_succ
(C is the predecessor's closure frame) and x a LOCAL vector of each frame (linear velocity of
the origin, its classical acceleration, angular velocity or acceleration), the row quantity is
y = Q x_succ - x_pred and

    ∂y/∂s = Q ∂x_succ/∂s - ∂x_pred/∂s - [Q x_succ]× J_rel,   J_rel = R_Cᵀ (J_ω,succ - J_ω,pred)

(the last term: R_C turns with the predecessor, x_succ with the successor). The classical
acceleration of an origin is a + ω × v (LOCAL), differentiated by the product rule. Every
closure kind of the package (planar and spatial point loops, 6d welds) is served.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

__all__ = ["skew", "frame_terms", "compute_closure_derivatives"]

LOCAL = pin.ReferenceFrame.LOCAL


def skew(x: np.ndarray) -> np.ndarray:
    """[x]×, the (3, 3) matrix of x × ·."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def frame_terms(model: pin.Model, data: pin.Data, fid: int):
    """LOCAL quantities of frame ``fid`` after Pinocchio's kinematics derivatives: the linear
    velocity and the classical acceleration of its origin and the angular velocity and
    acceleration, each with ∂/∂s (and the accelerations with ∂/∂ṡ), and its LOCAL Jacobian."""
    v_dq, a_dq, a_dv, jac = pin.getFrameAccelerationDerivatives(model, data, fid, LOCAL)
    vel = pin.getFrameVelocity(model, data, fid, LOCAL)
    acc = pin.getFrameAcceleration(model, data, fid, LOCAL)
    lin, ang = vel.linear, vel.angular
    sk_w, sk_v = skew(ang), skew(lin)
    a_cl = acc.linear + np.cross(ang, lin)  # classical acceleration of the origin
    a_cl_dq = a_dq[:3] + sk_w @ v_dq[:3] - sk_v @ v_dq[3:]
    a_cl_dv = a_dv[:3] + sk_w @ jac[:3] - sk_v @ jac[3:]
    return (lin, v_dq[:3], ang, v_dq[3:], a_cl, a_cl_dq, acc.angular, a_dq[3:],
            a_cl_dv, a_dv[3:], jac)


def _row_derivative(Q: np.ndarray, ts, tp, j_rel: np.ndarray, k: int) -> np.ndarray:
    """∂(Q x_succ - x_pred)/∂s for the quantity at index ``k`` of :func:`frame_terms`."""
    return Q @ ts[k + 1] - tp[k + 1] - skew(Q @ ts[k]) @ j_rel


def compute_closure_derivatives(model: pin.Model, data: pin.Data, loops, nc: int
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """(B, A, G_v, per-loop (Q, J_rel, J_succ LOCAL)) of the closure rows (module docstring)
    from Pinocchio's kinematics derivatives in ``data`` (``computeRNEADerivatives`` or
    ``computeForwardKinematicsDerivatives`` at (s, ṡ, s̈), frame placements updated)."""
    nv = model.nv
    B, A, Gv = np.empty((nc, nv)), np.empty((nc, nv)), np.empty((nc, nv))
    extra = []
    for lp in loops:
        tp = frame_terms(model, data, lp.pred_frame)
        ts = frame_terms(model, data, lp.succ_frame)
        Q = data.oMf[lp.pred_frame].rotation.T @ data.oMf[lp.succ_frame].rotation
        j_rel = Q @ ts[10][3:] - tp[10][3:]  # R_Cᵀ (J_ω,succ - J_ω,pred), in C
        b = _row_derivative(Q, ts, tp, j_rel, 0)
        a = _row_derivative(Q, ts, tp, j_rel, 4)
        g = Q @ ts[8] - tp[8]
        if lp.kind != "point":
            b = np.vstack([b, _row_derivative(Q, ts, tp, j_rel, 2)])
            a = np.vstack([a, _row_derivative(Q, ts, tp, j_rel, 6)])
            g = np.vstack([g, Q @ ts[9] - tp[9]])
        rows = lp.rows
        B[lp.row_slice] = rows @ b
        A[lp.row_slice] = rows @ a
        Gv[lp.row_slice] = rows @ g
        extra.append((Q, j_rel, ts[10]))
    return B, A, Gv, extra
