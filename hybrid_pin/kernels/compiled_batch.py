"""The compiled engine over N states: a trajectory's closure kinematics in one compiled call.

The per-state math of :mod:`hybrid_pin.kernels.compiled_math` (``quick_newton`` with its
det-sign branch monitor, ``closure_rows``, ``closure_drift``) walked over the samples of a
trajectory inside one compiled loop, so that a trajectory pays one call from Python per chunk
instead of one per sample. R and Ṙu̇ come from the per-state call's own functions
(``compiled_calls.r_map``, ``compiled_calls.rdot``: the one block solve with J_z, O(cycle) per
loop). The tree's
dynamics stay Pinocchio's (one ``rnea``, or ``crba`` and ``rnea``, per sample, called by
:mod:`hybrid_pin.reduction.trajectory`); the projections and the Cholesky solve are those of
:mod:`hybrid_pin.kernels.compiled_terms` (τ_u = Rᵀτ of a chunk in one compiled loop,
:func:`project_forces`; M̄ and the solve per state, :func:`project_solve`).

Symbols (the paper's Eqs. 13-17, configuration order): s = (u, z), f(s) the closure rows,
J = [J_u J_z] = ∂f/∂s, R = [E; -J_z⁻¹ J_u] (ṡ = R u̇), γ = J̇ ṡ (s̈ = 0), Ṙu̇ = [0; -J_z⁻¹ γ],
s̈ = R ü + Ṙu̇, τ_u = Rᵀ τ.

Arrays of a walk (``ji``, ``jf``, ``li``, ``lf``, ``kw`` as in :mod:`compiled_math`): ``bl``
the block layout of J_z (:func:`hybrid_pin.kernels.compiled.block_layout`), ``ix`` the z then
the u configuration indices, ``sg`` (2, m) the calibrated det signs and the signs of the last
check, ``par`` the quick Newton's parameters (``compiled_math.quick_newton``).
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.kernels import compiled_calls as cc
from hybrid_pin.kernels import compiled_math as cm
from hybrid_pin.kernels import compiled_terms as ct
from hybrid_pin.kernels.compiled_math import CLOSED, jit

__all__ = ["walk", "at_states", "project_forces", "project_solve"]


@jit
def walk(ji, jf, li, lf, bl, ix, sg, kw, par, U, dU, ddU, S, dS, ddS, R, base, r_prev, k0, k1,
         given):
    """Samples k0 ≤ k < k1 of a trajectory, one after the other: (first sample not closed, its
    status), (k1, CLOSED) when all closed.

    Each sample starts from the predictor s_{k-1} + R_{k-1} (u_k - u_{k-1}) (first order:
    ``r_prev`` holds R_{k-1}, S[k-1] the state; a second-order term along u̇ was measured to
    save no Newton iteration here: the residual check takes a second pass either way) and is
    closed by ``compiled_math.quick_newton`` (the residual and the det-sign branch monitor
    checked at the returned state); then R into R[k - base] and ṡ, s̈
    into dS[k], ddS[k] (u̇, ü from dU, ddU). With ``given``, S[k0] is a closed state given by the
    caller (no Newton). A sample the quick Newton does not close (FAILED) or does not accept
    (UNDECIDED: another det sign, or σ_min below the tolerance) stops the walk: S[k] then holds
    its last iterate for the caller's verdict (:mod:`hybrid_pin.assembly.trajectory`)."""
    n, nv = U.shape[1], S.shape[1]
    nc = ix.shape[0] - n
    f, jac = np.zeros(nc), np.zeros((nc, nv))
    blk = np.empty((12, 6))
    gamma = np.empty(nc)
    s, step = np.empty(nv), np.empty(n)
    zidx = ix[:nc]
    for k in range(k0, k1):
        if given and k == k0:
            for i in range(nv):
                s[i] = S[k, i]
            cm.closure_rows(ji, jf, li, lf, s, kw, f, jac, blk)
        else:
            for a in range(n):
                step[a] = U[k, a] - U[k - 1, a]
            cc.predict(S[k - 1], r_prev, step, n, s)
            for a in range(n):
                s[ix[nc + a]] = U[k, a]
            status, _ = cm.quick_newton(ji, jf, li, lf, zidx, sg[0], s, par, kw, f, jac, sg[1])
            if status != CLOSED:
                for i in range(nv):
                    S[k, i] = s[i]
                return k, status
        rk = R[k - base]
        if not cc.r_map(bl, ix, jac, rk):
            return k, cm.FAILED
        ds, dds = dS[k], ddS[k]
        for i in range(nv):
            acc = 0.0
            for a in range(n):
                acc += rk[i, a] * dU[k, a]
            ds[i] = acc
        cm.closure_drift(ji, li, lf, ds, kw, gamma)
        cc.rdot(bl, ix, jac, gamma, dds)
        for i in range(nv):
            acc = dds[i]
            for a in range(n):
                acc += rk[i, a] * ddU[k, a]
                r_prev[i, a] = rk[i, a]
            dds[i] = acc
            S[k, i] = s[i]
    return k1, CLOSED


@jit
def at_states(ji, jf, li, lf, bl, ix, kw, S, dS, err, sigma, vres, R, rdot):
    """At N given states (S, ṡ = dS): max |f| into err, the smallest σ_min of the diagonal J_z
    blocks into sigma, J ṡ into vres (N, nc), R into R and Ṙu̇ into rdot (N, nv), for the
    forward dynamics (Eq. 17). R and Ṙu̇ are those of a closed state (the block solve
    reads the cycle columns only): the caller refuses a state that is not (its err). A state
    whose diagonal block is singular gets NaN in R and rdot (and its σ_min, zero)."""
    nc, nv = vres.shape[1], S.shape[1]
    f, jac = np.zeros(nc), np.zeros((nc, nv))
    blk, sign = np.empty((12, 6)), np.empty(li.shape[0])
    gamma = np.empty(nc)
    for k in range(S.shape[0]):
        cm.closure_rows(ji, jf, li, lf, S[k], kw, f, jac, blk)
        e = 0.0
        for r in range(nc):
            if not abs(f[r]) <= e:
                e = abs(f[r])
        err[k] = e
        sigma[k] = cm.block_sigma(li, jac, sign)
        for r in range(nc):
            acc = 0.0
            for i in range(nv):
                acc += jac[r, i] * dS[k, i]
            vres[k, r] = acc
        if not cc.r_map(bl, ix, jac, R[k]):
            R[k, :, :] = np.nan
            rdot[k, :] = np.nan
            continue
        cm.closure_drift(ji, li, lf, dS[k], kw, gamma)
        cc.rdot(bl, ix, jac, gamma, rdot[k])


@jit
def project_forces(R, TAU, out):
    """out[k] = R[k]ᵀ TAU[k] (τ_u of Eq. 17, ``compiled_terms.project_force``) for every row:
    the first row with an entry that is not finite, or -1."""
    for k in range(TAU.shape[0]):
        if not ct.project_force(R[k], TAU[k], out[k]):
            return k
    return -1


@jit
def project_solve(mu, rmap, h, tau_u, m_out, mbar, cg, x):
    """ü of Eq. (17) at one state: M̄ = Rᵀ M R and C̄u̇ + Ḡ = Rᵀ h (``compiled_terms.project``
    with h = rnea(s, ṡ, Ṙu̇)), then M̄ ü = τ_u - C̄u̇ - Ḡ (``compiled_terms.cholesky_solve``)
    into x; False when M̄ is not positive definite."""
    ct.project(mu, rmap, h, np.zeros(h.shape[0]), m_out, mbar, cg)
    for a in range(tau_u.shape[0]):
        cg[1, a] = tau_u[a] - cg[0, a]
    return ct.cholesky_solve(mbar, cg[1], x)
