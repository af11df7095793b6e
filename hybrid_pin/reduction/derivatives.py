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

Who computes what. The tree: one ``pin.computeRNEADerivatives`` at (s, ṡ, s̈) with the loads as
external forces (τ' in its ``data.tau``, ∂τ/∂s, ∂τ/∂ṡ, M: Pinocchio's, never reimplemented);
Pinocchio holds an external force fixed in its joint's frame, so the loads given in world axes
get their rotation term (F × ω) added here. The closure forces μ enter ∂τ/∂s as
∂(Jᵀ μ)/∂s, in two parts: each side's force held fixed in its joint's frame,
G_ik = (S_i × S_k)·F for joints i before k on that joint's support (the term Pinocchio gives an
external force; :func:`~.derivative_algebra.closure_force_term`), and the successor side's
rotation term (its force is fixed in the predecessor's frame C). The closures: B, A and G_v
from the LOCAL frame velocity and acceleration derivatives of the two closure frames (those of Pinocchio's
``getFrameAccelerationDerivatives``, computed in one compiled call from the world kinematics
``computeRNEADerivatives`` leaves in its data: :mod:`hybrid_pin.closure_derivatives`), turned
into the rows of :mod:`hybrid_pin.closures` (``f = P R_Cᵀ (p_succ - p_pred)``, the ``6d`` rows
with ``R_Cᵀ (ω_succ - ω_pred)``): with Q = R_Cᵀ R_succ and a local
vector x of each frame (linear velocity, classical acceleration, angular velocity or
acceleration), the row quantity is y = Q x_succ - x_pred and
∂y/∂s = Q ∂x_succ/∂s - ∂x_pred/∂s - [Q x_succ]× J_rel, J_rel = R_Cᵀ (J_ω,succ - J_ω,pred).
Every closure kind of the package (planar and spatial point loops, 6d welds) is served by these
rows. No finite differences, no complex steps.

Calls per state: Pinocchio's ``computeRNEADerivatives`` (and ``rnea`` and ``crba`` for the
forward form; ``framesForwardKinematics`` where there are loads); the algebra after it in one
compiled call (the closure frames' derivatives, μ and the closure forces' term, the rows'
derivatives, the chain rule: ``chain_derivatives``; ``forward_state``, ``invert_derivatives``
for the forward form), which reads the world kinematics from views of Pinocchio's own vectors
(:mod:`.derivative_buffers`): no ``pin.Force`` or ``SE3`` is built or read per call.

The derivative forms take u and u̇ (and ü or τ_u) and assemble s(u) on the per-state path (the
warm step from the last state or from ``guess``), as :meth:`ReducedDynamics.inverse_dynamics`
does; :meth:`ReducedDynamics.forward_dynamics` takes an assembled state (s, ṡ) instead.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.closure_derivatives import skew
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.reduction.derivative_algebra import (
    chain_derivatives,
    forward_state,
    invert_derivatives,
)
from hybrid_pin.reduction.derivative_buffers import DerivativeBuffers, tree_forces
from hybrid_pin.reduction.fast import finite_result
from hybrid_pin.reduction.terms import (
    not_positive_definite,
    project,
    reduced_mass_of,
    solve_spd,
    symmetrize_upper,
)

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


def compute_minimal_derivatives(robot, model: pin.Model, data: pin.Data, s: np.ndarray,
                                ds: np.ndarray, dds: np.ndarray, R: np.ndarray, H: np.ndarray,
                                ws: DerivativeBuffers, tau_prime: np.ndarray | None, world: list,
                                loaded: bool
                                ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """(τ_u, ∂τ_u/∂u, ∂τ_u/∂u̇, M̄, all finite) at the assembled state (s, ṡ, s̈) (module
    docstring), after :func:`~.derivative_buffers.tree_forces` at s.

    Args:
        robot: the hybrid model (its loops and rows).
        model, data: the tree the dynamics runs on (the payload's copy with a payload).
        s, ds, dds: (nq,) s, ṡ = R u̇, s̈ = R ü + Ṙu̇.
        R, H: (nq, n) and (nq, nc) velocity maps at s.
        ws: the derivative buffers of the robot (``ws.F`` holds the loads).
        tau_prime: (nq,) τ' (rnea minus τ_ext at the state), or None: then the τ' of
            Pinocchio's derivative pass here (its ``data.tau``, the loads as external forces).
        world, loaded: the world-axes loads (:func:`~.derivative_buffers.load_forces`) and
            whether there are loads (both from ``tree_forces``).
    """
    cf = ws.cf
    dq, dv, M = pin.computeRNEADerivatives(model, data, s, ds, dds, ws.fext) if loaded \
        else pin.computeRNEADerivatives(model, data, s, ds, dds)
    # (views of Pinocchio's buffers, read only; this call fills both triangles of data.M)
    if tau_prime is None:
        tau_prime = data.tau  # (read only below)
    w_corr = ws.no_correction
    for fid, f_loc, m_loc in world:  # a world-axes load does not turn with its body
        j_f = pin.getFrameJacobian(model, data, fid, LOCAL)
        term = j_f.T @ np.vstack([skew(f_loc) @ j_f[3:], skew(m_loc) @ j_f[3:]])
        w_corr = term if w_corr.size == 0 else w_corr + term
    n = R.shape[1]
    out = np.empty((3 * n + 1, n))  # ∂τ_u/∂u, ∂τ_u/∂u̇, M̄, τ_u: views of one new array
    ov, oa, o_rot, o_trans = cf.world_kinematics(data)
    ok = chain_derivatives(
        data.J, ov, oa, o_rot, o_trans, cf.parents, cf.jmf_rot, cf.jmf_trans, cf.support,
        cf.idx_v, cf.fd, cf.rot, cf.rows6, cf.loop_rows, ds, dds, cf.bag, cf.Q, cf.j_rel, R, H,
        dq, dv, M, tau_prime, out, w_corr)
    return out[3 * n], out[:n], out[n:2 * n], out[2 * n:3 * n], bool(ok)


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
    tau_u, d_u, d_du, m_bar, ok = compute_minimal_derivatives(
        engine.robot, model, data, s, buf.ds, buf.dds, buf.R, H, ws, None, world, loaded)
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
    if not forward_state(pin.crba(model, data, s), R, h0, tau_u, buf.dds,
                                            ws.M, ddu, dds, tau_prime):
        M = symmetrize_upper(pin.crba(model, data, s), ws.M)  # (names the failure)
        finite_result("ddu", solve_spd(reduced_mass_of(R, M), tau_u - project(R, h0)), where)
        raise HybridPinError(f"the forward dynamics at {where()} failed in the compiled solve "
                             "but not in numpy's (a bug: please report it)")
    _, d_u, d_du, m_bar, ok = compute_minimal_derivatives(engine.robot, model, data, s, ds, dds,
                                                          R, H, ws, tau_prime, world, loaded)
    m_inv, out_u, out_du = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    if not (invert_derivatives(m_bar, d_u, d_du, m_inv, out_u, out_du) and ok):
        if not np.isfinite(m_bar).all() or np.linalg.eigvalsh(m_bar).min() <= 0.0:
            raise not_positive_definite(m_bar)
        finite_result("dddu_du", out_u.ravel(), where)
        finite_result("dddu_ddu", out_du.ravel(), where)
    return ForwardDynamicsDerivatives(ddu=ddu, dddu_du=out_u, dddu_ddu=out_du, dddu_dtau=m_inv,
                                      s=s)
