"""Pinocchio's closure kinematics: the test oracle of the compiled closure engine.

Each quantity straight from Pinocchio's own calls, loop by loop, in the definitions of
:mod:`hybrid_pin.closures` (closure frame C on the predecessor side, rotation R_C in the world;
P the loop's rows):

* placements ``oMi`` of every joint (``pin.forwardKinematics``);
* f = P [R_Cᵀ (p_succ - p_pred); log3(R_Cᵀ R_succ)] from ``oMf`` and ``pin.log3``;
* J = P [R_Cᵀ (J_succ - J_pred)] from the frame Jacobians (``getFrameJacobian``,
  LOCAL_WORLD_ALIGNED);
* γ = P [R_Cᵀ (a_succ - a_pred); R_Cᵀ (α_succ - α_pred)] from the classical accelerations
  (``getFrameClassicalAcceleration``) with s̈ = 0;
* the full gap (all components, no row selection) of the loops with ``full_check``.

No function of the package is called: a fresh ``pin.Data`` per call, the loop records only.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _data(robot, s: np.ndarray, ds: np.ndarray | None = None) -> pin.Data:
    model = robot.model
    data = model.createData()
    if ds is None:
        pin.computeJointJacobians(model, data, s)
    else:
        pin.forwardKinematics(model, data, s, ds, np.zeros(model.nv))
    pin.updateFramePlacements(model, data)
    return data


def placements(robot, s: np.ndarray) -> list[pin.SE3]:
    """oMi of every joint (index 0: the world) at s."""
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, s)
    return [pin.SE3(m) for m in data.oMi]


def loop_gap(data: pin.Data, lp) -> np.ndarray:
    """R_Cᵀ (p_succ - p_pred) [m], then log3(R_Cᵀ R_succ) [rad] for a 6d loop."""
    o_p, o_s = data.oMf[lp.pred_frame], data.oMf[lp.succ_frame]
    lin = o_p.rotation.T @ (o_s.translation - o_p.translation)
    if lp.kind == "point":
        return lin
    return np.concatenate([lin, pin.log3(o_p.rotation.T @ o_s.rotation)])


def loop_rows(model: pin.Model, data: pin.Data, lp) -> tuple[np.ndarray, np.ndarray]:
    """(f_k, J_k) of one loop (anything with ``kind``, ``rows``, ``pred_frame``,
    ``succ_frame``) from the kinematics in ``data`` (joint Jacobians and frame placements
    computed)."""
    rot_t = data.oMf[lp.pred_frame].rotation.T
    diff = (pin.getFrameJacobian(model, data, lp.succ_frame, LWA)
            - pin.getFrameJacobian(model, data, lp.pred_frame, LWA))
    rows = [rot_t @ diff[:3]] if lp.kind == "point" else [rot_t @ diff[:3], rot_t @ diff[3:]]
    return lp.rows @ loop_gap(data, lp), lp.rows @ np.vstack(rows)


def loop_drift(model: pin.Model, data: pin.Data, lp) -> np.ndarray:
    """γ_k of one loop from the kinematics in ``data`` (forwardKinematics with s̈ = 0 and the
    frame placements computed)."""
    a_p = pin.getFrameClassicalAcceleration(model, data, lp.pred_frame, LWA)
    a_s = pin.getFrameClassicalAcceleration(model, data, lp.succ_frame, LWA)
    rot_t = data.oMf[lp.pred_frame].rotation.T
    lin = rot_t @ (a_s.linear - a_p.linear)
    if lp.kind == "point":
        return lp.rows @ lin
    return lp.rows @ np.concatenate([lin, rot_t @ (a_s.angular - a_p.angular)])


def loop_residuals(robot, s: np.ndarray) -> dict[str, np.ndarray]:
    """f of every loop at s, by loop name [m, rad]."""
    f = residual(robot, s)
    return {lp.name: f[lp.row_slice] for lp in robot.loops}


def residual(robot, s: np.ndarray) -> np.ndarray:
    """f(s), (n_constraints,) [m, rad]."""
    data = _data(robot, s)
    out = np.empty(robot.n_constraints)
    for lp in robot.loops:
        out[lp.row_slice] = lp.rows @ loop_gap(data, lp)
    return out


def jacobian(robot, s: np.ndarray) -> np.ndarray:
    """J(s), (n_constraints, nv) (exact derivative of f where the loops are closed)."""
    model, data = robot.model, _data(robot, s)
    out = np.empty((robot.n_constraints, model.nv))
    for lp in robot.loops:
        out[lp.row_slice] = loop_rows(model, data, lp)[1]
    return out


def drift(robot, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """γ = J̇ ṡ, (n_constraints,), from the classical accelerations with s̈ = 0."""
    model, data = robot.model, _data(robot, s, ds)
    out = np.empty(robot.n_constraints)
    for lp in robot.loops:
        out[lp.row_slice] = loop_drift(model, data, lp)
    return out


def full_gap(robot, s: np.ndarray) -> tuple[str, float]:
    """(loop, max |gap|) of the worst loop with ``full_check`` at s; ("", 0.0) without one."""
    data = _data(robot, s)
    name, worst = "", 0.0
    for lp in robot.loops:
        if lp.full_check:
            gap = float(np.max(np.abs(loop_gap(data, lp))))
            if gap > worst or not name:
                name, worst = lp.name, gap
    return name, worst


def velocity_maps(robot, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(R, H) at s in configuration rows from the oracle's J and numpy's solve: R = [E; -J_z⁻¹
    J_u] (nq, n) (ṡ = R u̇, the Lemma, Eq. 25) and H = [0; J_z⁻¹] (nq, nc)."""
    jac = jacobian(robot, s)
    u_idx, z_idx = np.asarray(robot.u_idx), np.asarray(robot.z_idx)
    jz_inv = np.linalg.inv(jac[:, z_idx])
    r_map = np.zeros((robot.nq, len(u_idx)))
    r_map[u_idx] = np.eye(len(u_idx))
    r_map[z_idx] = -jz_inv @ jac[:, u_idx]
    h_map = np.zeros((robot.nq, robot.n_constraints))
    h_map[z_idx] = jz_inv
    return r_map, h_map


def r_map(robot, s: np.ndarray) -> np.ndarray:
    """R of the Lemma at s, (nq, n)."""
    return velocity_maps(robot, s)[0]


def velocity(robot, s: np.ndarray, du: np.ndarray) -> np.ndarray:
    """ṡ = R u̇ at s, configuration order."""
    return r_map(robot, s) @ du


def acceleration(robot, s: np.ndarray, ds: np.ndarray, ddu: np.ndarray) -> np.ndarray:
    """s̈ = R ü - H γ (Eq. 15, Ṙu̇ = -H γ) at an assembled state with J ṡ = 0."""
    r, h = velocity_maps(robot, s)
    return r @ ddu - h @ drift(robot, s, ds)


def frame_acceleration_derivatives(model, data, frames) -> tuple[np.ndarray, ...]:
    """(vdq, adq, adv, jac), each (len(frames), 6, nv): Pinocchio's LOCAL
    ``getFrameAccelerationDerivatives`` of each frame, after its derivative pass in ``data``
    (``computeRNEADerivatives`` or ``computeForwardKinematicsDerivatives``); and (len(frames),
    3, 3) the frames' rotations (``framesForwardKinematics`` is not needed: the placements
    are rebuilt from ``oMi``)."""
    out = [np.array(x) for x in zip(*(pin.getFrameAccelerationDerivatives(model, data, f,
                                                                           pin.LOCAL)
                                      for f in frames))]
    rot = np.array([(data.oMi[model.frames[f].parentJoint] * model.frames[f].placement).rotation
                    for f in frames])
    return (*out, rot)
