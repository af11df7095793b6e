"""Analytic derivatives of the minimal-form dynamics (Eq. 17) with respect to u, u̇, ü and τ_u.

Symbols as in :mod:`hybrid_pin.reduction.dynamics` (configuration order unless ``_u``):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
s(u)         the assembled configuration of the per-state path; ∂s/∂u = R          (25)
ṡ, s̈         R u̇ and R ü + Ṙu̇, Ṙu̇ = -H γ(s, ṡ), H = [0; J_z⁻¹] (A⁻¹ = [H, R])    (15)
τ'           τ_tree(s, ṡ, s̈) - τ_ext(s): Pinocchio's rnea minus the loads' Jᵀ F     (10)
τ_u          Rᵀ τ'                                                                 (17)
μ            Hᵀ τ' (= -λ): τ' = Jᵀ μ + S_uᵀ τ_u
B            ∂(J(s) ṡ)/∂s at fixed ṡ, (nc, nq)
A            ∂(J(s) s̈ + γ(s, ṡ))/∂s at fixed ṡ, s̈, (nc, nq)
G_v          ∂γ/∂ṡ, (nc, nq)
Φ(s,ṡ,s̈)     τ' - J(s)ᵀ μ with μ frozen: Φ = S_uᵀ τ_u at the state
===========  ====================================================================  =========

Derivation. With A = [J; S_u] and A⁻¹ = [H, R], ∂R/∂u_k = -H (∂J/∂u_k) R, where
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

from hybrid_pin.closure_derivatives import compute_closure_derivatives, skew
from hybrid_pin.reduction.fast import finite_result
from hybrid_pin.reduction.loads import ResolvedLoads
from hybrid_pin.reduction.terms import solve_spd, symmetrize_upper

__all__ = [
    "InverseDynamicsDerivatives",
    "ForwardDynamicsDerivatives",
    "DerivativeWorkspace",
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


class DerivativeWorkspace:
    """Preallocated external-force vector of one dynamics (joint-local forces, reset per call).

    Args:
        njoints: Pinocchio's number of joints (the universe included).
    """

    def __init__(self, njoints: int) -> None:
        self.fext = pin.StdVec_Force()
        for _ in range(njoints):
            self.fext.append(pin.Force.Zero())
        self.touched: set[int] = set()

    def clear(self) -> None:
        """Zero the forces set by the last call."""
        for j in self.touched:
            self.fext[j] = pin.Force.Zero()
        self.touched.clear()

    def add(self, joint: int, force: pin.Force) -> None:
        """Add a force (in the joint's frame, about its origin) to joint ``joint``."""
        self.fext[joint] = self.fext[joint] + force
        self.touched.add(joint)


def _load_forces(model: pin.Model, data: pin.Data, ext: ResolvedLoads | None,
                 ws: DerivativeWorkspace) -> list:
    """The loads into ``ws`` as joint-local forces (at the current ``data.oMf``); returns the
    world-axes ones as (frame, f_local, m_local) for their rotation term."""
    world: list[tuple[int, np.ndarray, np.ndarray]] = []
    if ext is None:
        return world
    for fid, ref, w in ext.items:
        frame = model.frames[fid]
        if ref == LWA:
            rot_t = data.oMf[fid].rotation.T
            f_loc, m_loc = rot_t @ w[:3], rot_t @ w[3:]
            world.append((fid, f_loc, m_loc))
        else:
            f_loc, m_loc = w[:3], w[3:]
        ws.add(frame.parentJoint, frame.placement.act(pin.Force(f_loc, m_loc)))
    return world


def compute_minimal_derivatives(robot, model: pin.Model, data: pin.Data, s: np.ndarray,
                                ds: np.ndarray, dds: np.ndarray, R: np.ndarray, H: np.ndarray,
                                ext: ResolvedLoads | None, ws: DerivativeWorkspace,
                                tau_prime: np.ndarray | None = None
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(τ_u, ∂τ_u/∂u, ∂τ_u/∂u̇, M̄) at the assembled state (s, ṡ, s̈) (module docstring).

    Args:
        robot: the hybrid model (its loops and rows).
        model, data: the tree the dynamics runs on (the payload's copy with a payload).
        s, ds, dds: (nq,) s, ṡ = R u̇, s̈ = R ü + Ṙu̇.
        R, H: (nq, n) and (nq, nc) velocity maps at s.
        ext: the loads bound to ``model``, or None.
        ws: the external-force workspace.
        tau_prime: (nq,) τ' if known (rnea minus τ_ext at the state), else one rnea here.
    """
    ws.clear()
    pin.framesForwardKinematics(model, data, s)
    world = _load_forces(model, data, ext, ws)
    if tau_prime is None:
        tau_prime = (pin.rnea(model, data, s, ds, dds) if not ws.touched
                     else pin.rnea(model, data, s, ds, dds, ws.fext))
    mu = H.T @ tau_prime
    for lp in robot.loops:  # +W on the successor, -W on the predecessor (W = Pᵀ μ, in C)
        w_c = lp.rows.T @ mu[lp.row_slice]
        f_c, m_c = w_c[:3], (w_c[3:] if lp.kind != "point" else np.zeros(3))
        fp, fs = model.frames[lp.pred_frame], model.frames[lp.succ_frame]
        q_t = data.oMf[lp.succ_frame].rotation.T @ data.oMf[lp.pred_frame].rotation
        ws.add(fp.parentJoint, fp.placement.act(pin.Force(-f_c, -m_c)))
        ws.add(fs.parentJoint, fs.placement.act(pin.Force(q_t @ f_c, q_t @ m_c)))
    dq, dv, _ = pin.computeRNEADerivatives(model, data, s, ds, dds, ws.fext)
    phi_q = dq.copy()
    M = symmetrize_upper(data.M, np.empty_like(data.M))
    pin.updateFramePlacements(model, data)
    B, Aq, Gv, extra = compute_closure_derivatives(model, data, robot.loops, robot.n_constraints)
    for lp, (Q, j_rel, j_s) in zip(robot.loops, extra):  # the successor force turns with C
        w_c = lp.rows.T @ mu[lp.row_slice]
        f_s = Q.T @ w_c[:3]
        rot = np.vstack([skew(f_s) @ (Q.T @ j_rel),
                         skew(Q.T @ w_c[3:]) @ (Q.T @ j_rel) if lp.kind != "point"
                         else np.zeros_like(j_rel)])
        phi_q -= j_s.T @ rot
    for fid, f_loc, m_loc in world:  # a world-axes load does not turn with its body
        j_f = pin.getFrameJacobian(model, data, fid, LOCAL)
        phi_q -= j_f.T @ np.vstack([skew(f_loc) @ j_f[3:], skew(m_loc) @ j_f[3:]])
    rt = R.T
    ds_du = -H @ (B @ R)
    dds_du = -H @ (Aq @ R + Gv @ ds_du)
    dds_ddu = -H @ (Gv @ R)
    dtau_du = rt @ (phi_q @ R + dv @ ds_du + M @ dds_du)
    dtau_ddu = rt @ (dv @ R + M @ dds_ddu)
    m_bar = rt @ M @ R
    return rt @ tau_prime, dtau_du, dtau_ddu, 0.5 * (m_bar + m_bar.T)


def inverse_dynamics_derivatives(engine, ws: DerivativeWorkspace, u, du, ddu, guess=None,
                                 loads=None, payload=None, check_limits: bool = True
                                 ) -> InverseDynamicsDerivatives:
    """Body of :meth:`ReducedDynamics.inverse_dynamics_derivatives` (arguments, errors)."""
    model, data = engine.payloads.tree(engine.model, engine.data, payload)
    ext = engine.payloads.bind(model, loads)
    s, H = engine.lift_checked(u, du, ddu, guess, check_limits)
    buf = engine.buffers
    R = buf.R.copy()
    tau_u, d_u, d_du, m_bar = compute_minimal_derivatives(
        engine.robot, model, data, s, buf.ds.copy(), buf.dds.copy(), R, H, ext, ws)
    where = lambda: f"u = {np.asarray(u).tolist()}, du = {np.asarray(du).tolist()}"  # noqa: E731
    finite_result("tau_u", tau_u, where)
    finite_result("dtau_du", d_u.ravel(), where)
    finite_result("dtau_ddu", d_du.ravel(), where)
    return InverseDynamicsDerivatives(tau_u=tau_u, dtau_du=d_u, dtau_ddu=d_du, dtau_dddu=m_bar,
                                      s=s)


def forward_dynamics_derivatives(engine, ws: DerivativeWorkspace, u, du, tau_u, guess=None,
                                 loads=None, payload=None, check_limits: bool = True
                                 ) -> ForwardDynamicsDerivatives:
    """Body of :meth:`ReducedDynamics.forward_dynamics_derivatives` (arguments, errors)."""
    tau_u = engine.check_vector("tau_u", tau_u, engine.n)
    model, data = engine.payloads.tree(engine.model, engine.data, payload)
    ext = engine.payloads.bind(model, loads)
    s, H = engine.lift_checked(u, du, np.zeros(engine.n), guess, check_limits)
    buf = engine.buffers
    R, ds, rdot_du = buf.R.copy(), buf.ds.copy(), buf.dds.copy()  # s̈ of ü = 0 is Ṙu̇
    ws.clear()
    pin.framesForwardKinematics(model, data, s)
    _load_forces(model, data, ext, ws)
    h0 = (pin.rnea(model, data, s, ds, rdot_du) if not ws.touched
          else pin.rnea(model, data, s, ds, rdot_du, ws.fext))  # τ' at ü = 0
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
    """M̄⁻¹ by Cholesky (:func:`~hybrid_pin.reduction.terms.solve_spd` column by column is the
    positive-definiteness check), symmetrized."""
    n = m_bar.shape[0]
    inv = np.column_stack([solve_spd(m_bar, e) for e in np.eye(n)])
    return 0.5 * (inv + inv.T)
