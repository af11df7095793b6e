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
rotation term (F × ω) added here. The closures: B, A and G_v from the LOCAL frame velocity
and acceleration derivatives of the two closure frames (those of Pinocchio's
``getFrameAccelerationDerivatives``, computed in one compiled call from the world kinematics
``computeRNEADerivatives`` leaves in its data: :mod:`hybrid_pin.closure_derivatives`), turned
into the rows of :mod:`hybrid_pin.closures` (``f = P R_Cᵀ (p_succ - p_pred)``, the ``6d`` rows
with ``R_Cᵀ (ω_succ - ω_pred)``): with Q = R_Cᵀ R_succ and a local
vector x of each frame (linear velocity, classical acceleration, angular velocity or
acceleration), the row quantity is y = Q x_succ - x_pred and
∂y/∂s = Q ∂x_succ/∂s - ∂x_pred/∂s - [Q x_succ]× J_rel, J_rel = R_Cᵀ (J_ω,succ - J_ω,pred).
Every closure kind of the package (planar and spatial point loops, 6d welds) is served by these
rows. No finite differences, no complex steps.

Calls per state: Pinocchio's ``framesForwardKinematics``, ``rnea`` (and ``crba`` for the forward
form) and ``computeRNEADerivatives``; the algebra between them in compiled calls
(``closure_forces``, the closure frames' and rows' derivatives, ``project_derivatives``;
``forward_state``, ``invert_derivatives``), which read the frame rotations from and write the
closure forces into views of Pinocchio's own vectors (:mod:`.derivative_buffers`): no
``pin.Force`` or ``SE3`` is built or read per call.

The derivative forms take u and u̇ (and ü or τ_u) and assemble s(u) on the per-state path (the
warm step from the last state or from ``guess``), as :meth:`ReducedDynamics.inverse_dynamics`
does; :meth:`ReducedDynamics.forward_dynamics` takes an assembled state (s, ṡ) instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.closure_derivatives import compute_closure_derivatives, frame_derivatives, mm, skew
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.kernels.compiled_terms import cholesky_solve, solve_projected
from hybrid_pin.reduction.derivative_buffers import DerivativeBuffers, tree_forces
from hybrid_pin.reduction.fast import finite_result
from hybrid_pin.reduction.terms import not_positive_definite, solve_spd, symmetrize_upper

__all__ = [
    "InverseDynamicsDerivatives",
    "ForwardDynamicsDerivatives",
    "DerivativeBuffers",
    "compute_minimal_derivatives",
    "inverse_dynamics_derivatives",
    "forward_dynamics_derivatives",
]

LOCAL = pin.ReferenceFrame.LOCAL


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


@jit
def closure_forces(H, tau_prime, mu, rows6, loop_rows, rot, jmf_rot, jmf_trans, parents, F,
                   oMf_rot, frame_ids):
    """The closure frames' rotations into rot from oMf_rot (all frames' rotations, a view of
    ``data.oMf``) when it has rows (else rot holds them already), μ = Hᵀ τ' into mu, then add
    to F (njoints, 6), joint-local, the closure forces of μ: W = Pᵀ μ (in C) on the successor
    at its cut point and -W on the predecessor (Φ = τ' - Jᵀ μ is rnea with them)."""
    if oMf_rot.shape[0] > 0:
        for i in range(frame_ids.shape[0]):
            for a in range(3):
                for b in range(3):
                    rot[i, a, b] = oMf_rot[frame_ids[i], a, b]
    for r in range(mu.shape[0]):
        acc = 0.0
        for i in range(H.shape[0]):
            acc += H[i, r] * tau_prime[i]
        mu[r] = acc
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
    closure forces' rotation term on phi_q (:func:`closure_force_rotation`; one compiled call);
    False when an entry of τ_u, ∂τ_u/∂u or ∂τ_u/∂u̇ is not finite."""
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
    acc = 0.0
    for a in range(tau_u.shape[0]):
        t = 0.0
        for i in range(R.shape[0]):
            t += R[i, a] * tau_prime[i]
        tau_u[a] = t
        acc += t * 0.0
        for b in range(tau_u.shape[0]):
            acc += d_u[a, b] * 0.0 + d_du[a, b] * 0.0
    return acc == 0.0


@jit
def lifted_accelerations(R, dds0, M, h0, ddu, dds, tau_prime):
    """s̈ = s̈₀ + R ü (s̈₀ = Ṙu̇) and τ' = h₀ + M R ü at ü (M the full mass matrix, h₀ = rnea at
    s̈₀), into dds and tau_prime."""
    nq, n = R.shape
    rddu = np.empty(nq)
    for i in range(nq):
        acc = 0.0
        for a in range(n):
            acc += R[i, a] * ddu[a]
        rddu[i] = acc
        dds[i] = dds0[i] + acc
    for i in range(nq):
        acc = h0[i]
        for j in range(nq):
            acc += M[i, j] * rddu[j]
        tau_prime[i] = acc


@jit
def forward_state(mu_crba, R, h0, tau_u, dds0, M, ddu, dds, tau_prime):
    """ü of Eq. (17) (:func:`~hybrid_pin.kernels.compiled_terms.solve_projected`: M from the
    upper triangle of pin.crba into M, M̄ ü = τ_u - Rᵀ h0), then s̈ and τ' at that ü
    (:func:`lifted_accelerations`); False when M̄ is not positive definite or ü is not finite."""
    if not solve_projected(mu_crba, R, h0, tau_u, M, ddu):
        return False
    lifted_accelerations(R, dds0, M, h0, ddu, dds, tau_prime)
    return True


@jit
def invert_derivatives(m_bar, d_u, d_du, m_inv, out_u, out_du):
    """M̄⁻¹ (Cholesky, symmetrized) into m_inv and ∂ü/∂x = -M̄⁻¹ ∂τ_u/∂x (x = u, u̇) into out_u,
    out_du; False when M̄ is not positive definite or an entry is not finite."""
    n = m_bar.shape[0]
    e, col = np.zeros(n), np.empty(n)
    for j in range(n):
        e[:] = 0.0
        e[j] = 1.0
        if not cholesky_solve(m_bar, e, col):
            return False
        m_inv[:, j] = col
    acc = 0.0
    for a in range(n):
        for b in range(a + 1, n):
            m_inv[a, b] = m_inv[b, a] = 0.5 * (m_inv[a, b] + m_inv[b, a])
    for a in range(n):
        for b in range(n):
            su, sdu = 0.0, 0.0
            for k in range(n):
                su += m_inv[a, k] * d_u[k, b]
                sdu += m_inv[a, k] * d_du[k, b]
            out_u[a, b], out_du[a, b] = -su, -sdu
            acc += su * 0.0 + sdu * 0.0
    return acc == 0.0


def compute_minimal_derivatives(robot, model: pin.Model, data: pin.Data, s: np.ndarray,
                                ds: np.ndarray, dds: np.ndarray, R: np.ndarray, H: np.ndarray,
                                ws: DerivativeBuffers, tau_prime: np.ndarray, world: list
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """(τ_u, ∂τ_u/∂u, ∂τ_u/∂u̇, M̄, all finite) at the assembled state (s, ṡ, s̈) (module
    docstring), after :func:`~.derivative_buffers.tree_forces` at s.

    Args:
        robot: the hybrid model (its loops and rows).
        model, data: the tree the dynamics runs on (the payload's copy with a payload).
        s, ds, dds: (nq,) s, ṡ = R u̇, s̈ = R ü + Ṙu̇.
        R, H: (nq, n) and (nq, nc) velocity maps at s.
        ws: the derivative buffers of the robot (``ws.F`` holds the loads).
        tau_prime: (nq,) τ' (rnea minus τ_ext at the state).
        world: the world-axes loads (:func:`~.derivative_buffers.load_forces`).
    """
    cf = ws.cf
    view = cf.rotation_view(data)
    if view is None:
        cf.gather_rotations(data)
    frame_derivatives(closure_forces)(H, tau_prime, ws.mu, cf.rows6, cf.loop_rows, cf.rot,
                                      cf.jmf_rot, cf.jmf_trans, cf.parents, ws.F,
                                      ws.no_rotations if view is None else view, cf.frame_ids)
    ws.sync()
    dq, dv, M = pin.computeRNEADerivatives(model, data, s, ds, dds, ws.fext)
    # (views of Pinocchio's buffers; this call fills both triangles of data.M. ∂τ/∂s is
    # copied: the terms added below fall outside the tree's pattern, which Pinocchio keeps)
    phi_q = ws.phi_q
    np.copyto(phi_q, dq)
    compute_closure_derivatives(model, data, cf, ds, dds, rotations=False)
    for fid, f_loc, m_loc in world:  # a world-axes load does not turn with its body
        j_f = pin.getFrameJacobian(model, data, fid, LOCAL)
        phi_q -= j_f.T @ np.vstack([skew(f_loc) @ j_f[3:], skew(m_loc) @ j_f[3:]])
    n = R.shape[1]
    d_u, d_du, m_bar, tau_u = np.empty((n, n)), np.empty((n, n)), np.empty((n, n)), np.empty(n)
    ok = frame_derivatives(project_derivatives)(
        R, H, cf.B, cf.A, cf.Gv, phi_q, dv, M, tau_prime, d_u, d_du, m_bar, tau_u, cf.rows6,
        cf.loop_rows, cf.Q, cf.j_rel, cf.jac, ws.mu)
    return tau_u, d_u, d_du, m_bar, bool(ok)


def inverse_dynamics_derivatives(engine, ws: DerivativeBuffers, u, du, ddu, guess=None,
                                 loads=None, payload=None, check_limits: bool = True
                                 ) -> InverseDynamicsDerivatives:
    """Body of :meth:`hybrid_pin.reduction.ReducedDynamics.inverse_dynamics_derivatives`
    (arguments, errors)."""
    model, data = engine.payloads.tree(engine.model, engine.data, payload)
    ext = engine.payloads.bind(model, loads)
    s, H = engine.lift_checked(u, du, ddu, guess, check_limits)
    buf = engine.buffers  # (views: nothing below writes them)
    loaded, world = tree_forces(model, data, s, ext, ws)
    tau_prime = pin.rnea(model, data, s, buf.ds, buf.dds, ws.fext) if loaded \
        else pin.rnea(model, data, s, buf.ds, buf.dds)  # (a copy of data.tau)
    tau_u, d_u, d_du, m_bar, ok = compute_minimal_derivatives(
        engine.robot, model, data, s, buf.ds, buf.dds, buf.R, H, ws, tau_prime, world)
    if not ok:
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
    R, ds = buf.R, buf.ds  # (views: nothing below writes them; s̈ of ü = 0 is Ṙu̇)
    loaded, world = tree_forces(model, data, s, ext, ws)
    h0 = pin.rnea(model, data, s, ds, buf.dds, ws.fext) if loaded \
        else pin.rnea(model, data, s, ds, buf.dds)  # τ' at ü = 0
    n = engine.n
    ddu, dds, tau_prime = np.empty(n), ws.dds, ws.tau_prime
    where = lambda: f"u = {np.asarray(u).tolist()}, tau_u = {tau_u.tolist()}"  # noqa: E731
    if not frame_derivatives(forward_state)(pin.crba(model, data, s), R, h0, tau_u, buf.dds,
                                            ws.M, ddu, dds, tau_prime):
        M = symmetrize_upper(pin.crba(model, data, s), ws.M)  # (names the failure)
        m_bar = R.T @ M @ R
        finite_result("ddu", solve_spd(0.5 * (m_bar + m_bar.T), tau_u - R.T @ h0), where)
        raise HybridPinError(f"the forward dynamics at {where()} failed in the compiled solve "
                             "but not in numpy's (a bug: please report it)")
    _, d_u, d_du, m_bar, ok = compute_minimal_derivatives(engine.robot, model, data, s, ds, dds,
                                                          R, H, ws, tau_prime, world)
    m_inv, out_u, out_du = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    if not (frame_derivatives(invert_derivatives)(m_bar, d_u, d_du, m_inv, out_u, out_du) and ok):
        if not np.isfinite(m_bar).all() or np.linalg.eigvalsh(m_bar).min() <= 0.0:
            raise not_positive_definite(m_bar)
        finite_result("dddu_du", out_u.ravel(), where)
        finite_result("dddu_ddu", out_du.ravel(), where)
    return ForwardDynamicsDerivatives(ddu=ddu, dddu_du=out_u, dddu_ddu=out_du, dddu_dtau=m_inv,
                                      s=s)
