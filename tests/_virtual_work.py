"""Holding forces by virtual work: an oracle for statics, independent of the rnea route.

τ_u = −Rᵀ Σ_i J_iᵀ (m_i g): J_i is the translational Jacobian of body i's centre of mass (and
of a point payload at the tool point), from Pinocchio's joint Jacobians; R is the loops'
velocity map built here from the closure Jacobian split (ṡ_u = u̇, ṡ_z = −J_z⁻¹ J_u u̇).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin


def virtual_work_tau(robot, s: np.ndarray, payload: float = 0.0) -> np.ndarray:
    """(n_u,) τ_u [N, N·m] holding the arm and ``payload`` [kg] at the tool point still at s."""
    model, data = robot.model, robot.model.createData()
    pin.computeJointJacobians(model, data, s)
    pin.updateFramePlacements(model, data)
    g = model.gravity.linear
    q_gen = np.zeros(model.nv)  # generalised gravity force Σ J_iᵀ f_i
    for j in range(1, model.njoints):
        jac = pin.getJointJacobian(model, data, j, pin.LOCAL_WORLD_ALIGNED)
        c = data.oMi[j].act(model.inertias[j].lever) - data.oMi[j].translation
        j_point = jac[:3] - pin.skew(c) @ jac[3:]  # v_c = v_o + ω × c
        q_gen += j_point.T @ (model.inertias[j].mass * g)
    j_tool = pin.getFrameJacobian(model, data, robot.ee_frame, pin.LOCAL_WORLD_ALIGNED)[:3]
    q_gen += j_tool.T @ (payload * g)
    j_u, j_z = robot.split_jacobian(s)
    r = np.zeros((model.nv, robot.n_u))
    r[robot.u_idx] = np.eye(robot.n_u)
    r[robot.z_idx] = -np.linalg.solve(j_z, j_u)
    return -r.T @ q_gen
