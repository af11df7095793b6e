"""Analytic derivatives of the minimal-form dynamics (Eq. 17) with respect to u, u̇, ü and τ_u.

Symbols as in :mod:`hybrid_pin.reduction.dynamics` (configuration order unless ``_u``):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
s(u)         the assembled configuration of the per-state path; ∂s/∂u = R          (25)
ṡ, s̈         R u̇ and R ü + Ṙu̇, Ṙu̇ = -H γ(s, ṡ), H = [0; J_z⁻¹]                     (15)
τ'           τ_tree(s, ṡ, s̈) - τ_ext(s): Pinocchio's rnea minus the loads' Jᵀ F    (10)
τ_u          Rᵀ τ'                                                                 (17)
μ            Hᵀ τ' (= -λ): τ' = Jᵀ μ + S_uᵀ τ_u
B            ∂(J(s) ṡ)/∂s at fixed ṡ, (nc, nq)
A            ∂(J(s) s̈ + γ(s, ṡ))/∂s at fixed ṡ, s̈, (nc, nq)
G_v          ∂γ/∂ṡ, (nc, nq)
Φ(s,ṡ,s̈)     τ' - J(s)ᵀ μ with μ frozen: Φ = S_uᵀ τ_u at the state
===========  ====================================================================  =========

Derivation. With [J; S_u]⁻¹ = [H, R] (S_u: the rows of u), ∂R/∂u_k = -H (∂J/∂u_k) R, where
∂J/∂u_k = Σ_i ∂J/∂s_i R_ik. Differentiating J ṡ = 0 and J s̈ + γ = 0 along s(u):

* ∂ṡ/∂u = -H B R,              ∂ṡ/∂u̇ = R;
* ∂s̈/∂u = -H (A R + G_v ∂ṡ/∂u),  ∂s̈/∂u̇ = -H G_v R,  ∂s̈/∂ü = R;
* (∂R/∂u_k)ᵀ τ' = -Rᵀ ∂(Jᵀ μ)/∂s R e_k, so with Φ:
  ∂τ_u/∂u = Rᵀ (Φ_s R + ∂τ/∂ṡ ∂ṡ/∂u + M ∂s̈/∂u),  ∂τ_u/∂u̇ = Rᵀ (∂τ/∂ṡ R + M ∂s̈/∂u̇),
  ∂τ_u/∂ü = Rᵀ M R = M̄.

The forward dynamics ü = M̄⁻¹ (τ_u + Rᵀ τ_ext - C̄u̇ - Ḡ) is the inverse of τ_u(u, u̇, ü) in ü,
so at ü = FD(u, u̇, τ_u): ∂ü/∂x = -M̄⁻¹ ∂τ_u/∂x for x = u, u̇ and ∂ü/∂τ_u = M̄⁻¹ (the identity of
Pinocchio's ABA derivatives).

Who computes what. The tree: one ``pin.computeRNEADerivatives`` at (s, ṡ, s̈) with the loads and
the closure forces μ as external forces (∂τ/∂s, ∂τ/∂ṡ, M: Pinocchio's, never reimplemented);
Pinocchio holds an external force fixed in its joint's frame, so the loads given in world axes
and the closure force on the successor side (fixed in the predecessor's frame C) get their
rotation term (F × ω) added here. The closures: B, A and G_v from Pinocchio's LOCAL frame
velocity and acceleration derivatives (``getFrameAccelerationDerivatives``) of the two
closure frames, turned into the rows of :mod:`hybrid_pin.closures` (``f = P R_Cᵀ (p_succ -
p_pred)``, the ``6d`` rows with ``R_Cᵀ (ω_succ - ω_pred)``): with Q = R_Cᵀ R_succ and a local
vector x of each frame (linear velocity, classical acceleration, angular velocity or
acceleration), the row quantity is y = Q x_succ - x_pred and
∂y/∂s = Q ∂x_succ/∂s - ∂x_pred/∂s - [Q x_succ]× J_rel, J_rel = R_Cᵀ (J_ω,succ - J_ω,pred).
Every closure kind of the package (planar and spatial point loops, 6d welds) is served by these
rows. No finite differences, no complex steps.

The derivative forms take u and u̇ (and ü or τ_u) and assemble s(u) on the per-state path (the
warm step from the last state or from ``guess``), as :meth:`ReducedDynamics.inverse_dynamics`
does; :meth:`ReducedDynamics.forward_dynamics` takes an assembled state (s, ṡ) instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.closure_derivatives import (
    ClosureFrames,
    compute_closure_derivatives,
    frame_derivatives,
    mm,
    mv,
    skew,
)
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.reduction.fast import finite_result
from hybrid_pin.reduction.loads import ResolvedLoads
from hybrid_pin.reduction.terms import solve_spd, symmetrize_upper

__all__ = [
    "InverseDynamicsDerivatives",
    "ForwardDynamicsDerivatives",
    "DerivativeBuffers",
    "compute_minimal_derivatives",
    "inverse_dynamics_derivatives",
    "forward_dynamics_derivatives",
]

LOCAL = pin.ReferenceFrame.LOCAL
LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


@dataclass(frozen=True)
class InverseDynamicsDerivatives:
    """τ_u(u, u̇, ü) and its partial derivatives at one state (arrays owned by the caller).

    Attributes:
        tau_u: (n,) the τ_u differentiated [N·m on revolute u, N on prismatic u].
        dtau_du: (n, n) ∂τ_u/∂u [N·m/rad, N/m, ...].
        dtau_ddu: (n, n) ∂τ_u/∂u̇ [N·m·s/rad, N·s/m, ...].
        dtau_dddu: (n, n) ∂τ_u/∂ü = M̄ [kg·m², kg, ...].
        s: (nq,) the assembled configuration used [rad, m].
    """

    tau_u: np.ndarray
    dtau_du: np.ndarray
    dtau_ddu: np.ndarray
    dtau_dddu: np.ndarray
    s: np.ndarray


@dataclass(frozen=True)
class ForwardDynamicsDerivatives:
    """ü(u, u̇, τ_u) and its partial derivatives at one state (arrays owned by the caller).

    Attributes:
        ddu: (n,) ü [rad/s², m/s²].
        dddu_du: (n, n) ∂ü/∂u [1/s²].
        dddu_ddu: (n, n) ∂ü/∂u̇ [1/s].
        dddu_dtau: (n, n) ∂ü/∂τ_u = M̄⁻¹.
        s: (nq,) the assembled configuration used [rad, m].
    """

    ddu: np.ndarray
    dddu_du: np.ndarray
    dddu_ddu: np.ndarray
    dddu_dtau: np.ndarray
    s: np.ndarray


class DerivativeBuffers:
    """Preallocated buffers of the derivatives of one robot's dynamics: the external forces
    (joint-local, ``F`` (njoints, 6) and Pinocchio's vector of them) and the closure frames'
    derivatives (:class:`~hybrid_pin.closure_derivatives.ClosureFrames`).

    Args:
        robot: the hybrid model.
    """

    def __init__(self, robot) -> None:
        model = robot.model
        self.fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            self.fext.append(pin.Force.Zero())
        self.F = np.zeros((model.njoints, 6))
        self.cf = ClosureFrames(robot)
        frames = [model.frames[f] for f in self.cf.frames]
        self.parents = np.array([f.parentJoint for f in frames], dtype=np.int64)
        self.jmf_rot = np.array([f.placement.rotation for f in frames]).reshape(-1, 3, 3)
        self.jmf_trans = np.array([f.placement.translation for f in frames]).reshape(-1, 3)
        self.loop_joints = sorted(set(self.parents.tolist()))
        self.touched: list[int] = []

    def push(self, joints: list[int]) -> None:
        """Pinocchio's external forces of ``joints`` from ``F`` (the others stay zero)."""
        fext, F = self.fext, self.F
        for j in self.touched:
            if j not in joints:
                fext[j] = pin.Force.Zero()
        for j in joints:
            fext[j] = pin.Force(F[j])
        self.touched = joints


def _load_forces(model: pin.Model, data: pin.Data, ext: ResolvedLoads | None,
                 ws: DerivativeBuffers) -> tuple[list, list]:
    """The loads into ``ws.F`` as joint-local forces (at the current ``data.oMf``); returns
    their joints and the world-axes ones as (frame, f_local, m_local) for their rotation term."""
    world: list[tuple[int, np.ndarray, np.ndarray]] = []
    joints: list[int] = []
    if ext is None:
        return joints, world
    for fid, ref, w in ext.items:
        frame = model.frames[fid]
        if ref == LWA:
            rot_t = data.oMf[fid].rotation.T
            f_loc, m_loc = rot_t @ w[:3], rot_t @ w[3:]
            world.append((fid, f_loc, m_loc))
        else:
            f_loc, m_loc = w[:3], w[3:]
        ws.F[frame.parentJoint] += frame.placement.act(pin.Force(f_loc, m_loc)).vector
        joints.append(frame.parentJoint)
    return joints, world


@jit
def closure_forces(rows6, loop_rows, rot, jmf_rot, jmf_trans, parents, mu, F):
    """Add to F (njoints, 6), joint-local, the closure forces of μ: W = Pᵀ μ (in C) on the
    successor at its cut point and -W on the predecessor (Φ = τ' - Jᵀ μ is rnea with them)."""
    tmp = np.empty((6, 3))  # rows: f, m in C; in world; in the frame of the side
    for k in range(loop_rows.shape[0]):
        r0, nr = loop_rows[k, 0], loop_rows[k, 1]
        for c in range(3):
            f, m = 0.0, 0.0
            for r in range(nr):
                f += rows6[r0 + r, c] * mu[r0 + r]
                m += rows6[r0 + r, 3 + c] * mu[r0 + r]
            tmp[0, c], tmp[1, c] = f, m
        ip, i_s = 2 * k, 2 * k + 1
        for a in range(3):  # world: R_C (f, m)
            tmp[2, a] = rot[ip, a, 0] * tmp[0, 0] + rot[ip, a, 1] * tmp[0, 1] + rot[ip, a, 2] * tmp[0, 2]
            tmp[3, a] = rot[ip, a, 0] * tmp[1, 0] + rot[ip, a, 1] * tmp[1, 1] + rot[ip, a, 2] * tmp[1, 2]
        for side in range(2):
            i = i_s if side == 1 else ip
            for a in range(3):
                if side == 1:  # successor axes: R_succᵀ R_C (f, m)
                    tmp[4, a] = rot[i, 0, a] * tmp[2, 0] + rot[i, 1, a] * tmp[2, 1] + rot[i, 2, a] * tmp[2, 2]
                    tmp[5, a] = rot[i, 0, a] * tmp[3, 0] + rot[i, 1, a] * tmp[3, 1] + rot[i, 2, a] * tmp[3, 2]
                else:  # -W on the predecessor, in C = its frame
                    tmp[4, a], tmp[5, a] = -tmp[0, a], -tmp[1, a]
            j = parents[i]
            fj0 = jmf_rot[i, 0, 0] * tmp[4, 0] + jmf_rot[i, 0, 1] * tmp[4, 1] + jmf_rot[i, 0, 2] * tmp[4, 2]
            fj1 = jmf_rot[i, 1, 0] * tmp[4, 0] + jmf_rot[i, 1, 1] * tmp[4, 1] + jmf_rot[i, 1, 2] * tmp[4, 2]
            fj2 = jmf_rot[i, 2, 0] * tmp[4, 0] + jmf_rot[i, 2, 1] * tmp[4, 1] + jmf_rot[i, 2, 2] * tmp[4, 2]
            t0, t1, t2 = jmf_trans[i, 0], jmf_trans[i, 1], jmf_trans[i, 2]
            F[j, 0] += fj0
            F[j, 1] += fj1
            F[j, 2] += fj2
            for a in range(3):
                F[j, 3 + a] += jmf_rot[i, a, 0] * tmp[5, 0] + jmf_rot[i, a, 1] * tmp[5, 1] \
                    + jmf_rot[i, a, 2] * tmp[5, 2]
            F[j, 3] += t1 * fj2 - t2 * fj1
            F[j, 4] += t2 * fj0 - t0 * fj2
            F[j, 5] += t0 * fj1 - t1 * fj0


@jit
def closure_force_rotation(rows6, loop_rows, Q, j_rel, jac, mu, phi_q):
    """phi_q -= J_succᵀ [[f]× Qᵀ J_rel; [m]× Qᵀ J_rel] (LOCAL, successor axes): the force on the
    successor is fixed in C, which turns with the predecessor, not with the successor."""
    nv = phi_q.shape[1]
    qj = np.empty((3, nv))
    rotm = np.empty((6, nv))
    w = np.empty(6)
    ws = np.empty(6)
    for k in range(loop_rows.shape[0]):
        r0, nr = loop_rows[k, 0], loop_rows[k, 1]
        for c in range(6):
            acc = 0.0
            for r in range(nr):
                acc += rows6[r0 + r, c] * mu[r0 + r]
            w[c] = acc
        qk = Q[k]
        for a in range(3):  # successor axes: Qᵀ (f, m), Qᵀ J_rel
            ws[a] = qk[0, a] * w[0] + qk[1, a] * w[1] + qk[2, a] * w[2]
            ws[3 + a] = qk[0, a] * w[3] + qk[1, a] * w[4] + qk[2, a] * w[5]
            for c in range(nv):
                qj[a, c] = qk[0, a] * j_rel[k, 0, c] + qk[1, a] * j_rel[k, 1, c] \
                    + qk[2, a] * j_rel[k, 2, c]
        for blk in range(2):
            for a in range(3):
                a1, a2 = (a + 1) % 3, (a + 2) % 3
                for c in range(nv):  # ([y]× qj)[a] = y[a1] qj[a2] - y[a2] qj[a1]
                    rotm[3 * blk + a, c] = ws[3 * blk + a1] * qj[a2, c] - ws[3 * blk + a2] * qj[a1, c]
        js = jac[2 * k + 1]
        for i in range(phi_q.shape[0]):
            for c in range(nv):
                acc = 0.0
                for r in range(6):
                    acc += js[r, i] * rotm[r, c]
                phi_q[i, c] -= acc


@jit
def project_derivatives(R, H, B, A, Gv, phi_q, dv, M, tau_prime, d_u, d_du, m_bar, tau_u, rows6,
                        loop_rows, Q, j_rel, jac, mu):
    """The chain rule of the module docstring: ∂τ_u/∂u, ∂τ_u/∂u̇, M̄ and τ_u = Rᵀ τ', after the
    closure forces' rotation term on phi_q (:func:`closure_force_rotation`; one compiled call)."""
    closure_force_rotation(rows6, loop_rows, Q, j_rel, jac, mu, phi_q)
    rt = R.T.copy()
    ds_du = -mm(H, mm(B, R))
    dds_du = -mm(H, mm(A, R) + mm(Gv, ds_du))
    dds_ddu = -mm(H, mm(Gv, R))
    mr = mm(M, R)
    d_u[:] = mm(rt, mm(phi_q, R) + mm(dv, ds_du) + mm(M, dds_du))
    d_du[:] = mm(rt, mm(dv, R) + mm(M, dds_ddu))
    mb = mm(rt, mr)
    m_bar[:] = 0.5 * (mb + mb.T)
    tau_u[:] = mv(rt, tau_prime)


def compute_minimal_derivatives(robot, model: pin.Model, data: pin.Data, s: np.ndarray,
                                ds: np.ndarray, dds: np.ndarray, R: np.ndarray, H: np.ndarray,
                                ext: ResolvedLoads | None, ws: DerivativeBuffers,
                                tau_prime: np.ndarray | None = None
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(τ_u, ∂τ_u/∂u, ∂τ_u/∂u̇, M̄) at the assembled state (s, ṡ, s̈) (module docstring).

    Args:
        robot: the hybrid model (its loops and rows).
        model, data: the tree the dynamics runs on (the payload's copy with a payload).
        s, ds, dds: (nq,) s, ṡ = R u̇, s̈ = R ü + Ṙu̇.
        R, H: (nq, n) and (nq, nc) velocity maps at s.
        ext: the loads bound to ``model``, or None.
        ws: the derivative buffers of the robot.
        tau_prime: (nq,) τ' if known (rnea minus τ_ext at the state), else one rnea here.
    """
    ws.F[:] = 0.0
    cf = ws.cf
    pin.framesForwardKinematics(model, data, s)  # (rnea does not update data.oMi)
    load_joints, world = _load_forces(model, data, ext, ws)
    if tau_prime is None:
        if load_joints:
            ws.push(load_joints)
            tau_prime = pin.rnea(model, data, s, ds, dds, ws.fext).copy()  # (data.tau)
        else:
            tau_prime = pin.rnea(model, data, s, ds, dds).copy()
    cf.gather_rotations(data)
    mu = H.T @ tau_prime
    compiled = frame_derivatives
    compiled(closure_forces)(cf.rows6, cf.loop_rows, cf.rot, ws.jmf_rot, ws.jmf_trans,
                             ws.parents, mu, ws.F)
    ws.push(sorted(set(load_joints) | set(ws.loop_joints)))
    dq, dv, M = pin.computeRNEADerivatives(model, data, s, ds, dds, ws.fext)
    # (copies: Pinocchio's buffers; this call fills both triangles of data.M)
    phi_q, dv, M = dq.copy(), dv.copy(), M.copy()
    compute_closure_derivatives(model, data, cf, ds, dds, rotations=False)
    for fid, f_loc, m_loc in world:  # a world-axes load does not turn with its body
        j_f = pin.getFrameJacobian(model, data, fid, LOCAL)
        phi_q -= j_f.T @ np.vstack([skew(f_loc) @ j_f[3:], skew(m_loc) @ j_f[3:]])
    n = R.shape[1]
    d_u, d_du, m_bar, tau_u = np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty(n)
    compiled(project_derivatives)(R, H, cf.B, cf.A, cf.Gv, phi_q, dv, M, tau_prime, d_u, d_du,
                                  m_bar, tau_u, cf.rows6, cf.loop_rows, cf.Q, cf.j_rel, cf.jac,
                                  mu)
    return tau_u, d_u, d_du, m_bar


def inverse_dynamics_derivatives(engine, ws: DerivativeBuffers, u, du, ddu, guess=None,
                                 loads=None, payload=None, check_limits: bool = True
                                 ) -> InverseDynamicsDerivatives:
    """Body of :meth:`hybrid_pin.reduction.ReducedDynamics.inverse_dynamics_derivatives`
    (arguments, errors)."""
    model, data = engine.payloads.tree(engine.model, engine.data, payload)
    ext = engine.payloads.bind(model, loads)
    s, H = engine.lift_checked(u, du, ddu, guess, check_limits)
    buf = engine.buffers  # (views: nothing below writes them)
    tau_u, d_u, d_du, m_bar = compute_minimal_derivatives(
        engine.robot, model, data, s, buf.ds, buf.dds, buf.R, H, ext, ws)
    where = lambda: f"u = {np.asarray(u).tolist()}, du = {np.asarray(du).tolist()}"  # noqa: E731
    finite_result("tau_u", tau_u, where)
    finite_result("dtau_du", d_u.ravel(), where)
    finite_result("dtau_ddu", d_du.ravel(), where)
    return InverseDynamicsDerivatives(tau_u=tau_u, dtau_du=d_u, dtau_ddu=d_du, dtau_dddu=m_bar,
                                      s=s)


def forward_dynamics_derivatives(engine, ws: DerivativeBuffers, u, du, tau_u, guess=None,
                                 loads=None, payload=None, check_limits: bool = True
                                 ) -> ForwardDynamicsDerivatives:
    """Body of :meth:`hybrid_pin.reduction.ReducedDynamics.forward_dynamics_derivatives`
    (arguments, errors)."""
    tau_u = engine.check_vector("tau_u", tau_u, engine.n)
    model, data = engine.payloads.tree(engine.model, engine.data, payload)
    ext = engine.payloads.bind(model, loads)
    s, H = engine.lift_checked(u, du, np.zeros(engine.n), guess, check_limits)
    buf = engine.buffers
    R, ds, rdot_du = buf.R.copy(), buf.ds.copy(), buf.dds.copy()  # s̈ of ü = 0 is Ṙu̇
    ws.F[:] = 0.0
    if ext is not None:
        pin.framesForwardKinematics(model, data, s)
    load_joints, _ = _load_forces(model, data, ext, ws)
    if load_joints:
        ws.push(load_joints)
        h0 = pin.rnea(model, data, s, ds, rdot_du, ws.fext)  # τ' at ü = 0
    else:
        h0 = pin.rnea(model, data, s, ds, rdot_du)
    M = symmetrize_upper(pin.crba(model, data, s), np.empty((engine.nq, engine.nq)))
    m_bar = R.T @ M @ R
    m_bar = 0.5 * (m_bar + m_bar.T)
    where = lambda: f"u = {np.asarray(u).tolist()}, tau_u = {tau_u.tolist()}"  # noqa: E731
    ddu = finite_result("ddu", solve_spd(m_bar, tau_u - R.T @ h0), where)
    dds = rdot_du + R @ ddu
    tau_prime = h0 + M @ (R @ ddu)
    _, d_u, d_du, m_bar = compute_minimal_derivatives(engine.robot, model, data, s, ds, dds, R, H,
                                                      ext, ws, tau_prime)
    m_inv = solve_spd_matrix(m_bar)
    out_u, out_du = -m_inv @ d_u, -m_inv @ d_du
    finite_result("dddu_du", out_u.ravel(), where)
    finite_result("dddu_ddu", out_du.ravel(), where)
    return ForwardDynamicsDerivatives(ddu=ddu, dddu_du=out_u, dddu_ddu=out_du, dddu_dtau=m_inv,
                                      s=s)


def solve_spd_matrix(m_bar: np.ndarray) -> np.ndarray:
    """M̄⁻¹ (symmetrized) of a reduced mass matrix already found positive definite (by the
    Cholesky solve of ü)."""
    inv = np.linalg.inv(m_bar)
    return 0.5 * (inv + inv.T)
