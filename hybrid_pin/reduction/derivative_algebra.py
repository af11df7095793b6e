"""The compiled algebra of the minimal-form derivatives (:mod:`hybrid_pin.reduction.derivatives`:
symbols, derivation and who calls what): the closure forces μ = Hᵀ τ' as joint-local external
forces, the chain rule formed on R's n columns (:func:`project_derivatives`, with the closure
forces' rotation term), s̈ and τ' at ü (:func:`lifted_accelerations`), the forward solve
(:func:`forward_state`) and ∂ü/∂x = -M̄⁻¹ ∂τ_u/∂x (:func:`invert_derivatives`). Compiled with
numba where :func:`hybrid_pin.kernels.compiled.compiled_algebra` serves, the same functions in
Python otherwise (:func:`hybrid_pin.closure_derivatives.frame_derivatives`)."""

from __future__ import annotations

import numpy as np

from hybrid_pin.closure_derivatives import closure_row_derivatives, local_frame_derivatives
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.kernels.compiled_terms import cholesky_solve, solve_projected

__all__ = ["closure_forces", "force_rotation_term", "project_derivatives", "chain_derivatives",
           "lifted_accelerations", "forward_state", "invert_derivatives"]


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
def force_rotation_term(rows6, loop_rows, Q, j_rel, jac, mu, R, d_u):
    """d_u -= Rᵀ J_succᵀ [[f]× Qᵀ J_rel; [m]× Qᵀ J_rel] R per loop (LOCAL, successor axes,
    formed on R's n columns): the force on the successor is fixed in C, which turns with the
    predecessor, not with the successor."""
    nq, n = R.shape
    w, ws = np.empty(6), np.empty(6)
    jr, qj, rot, js = np.empty((3, n)), np.empty((3, n)), np.empty((6, n)), np.empty((6, n))
    for k in range(loop_rows.shape[0]):
        r0, nr, ncol = loop_rows[k, 0], loop_rows[k, 1], loop_rows[k, 2]
        cols = loop_rows[k, 3:3 + ncol]  # (J_rel and J_succ are zero off these columns)
        for c in range(6):
            acc = 0.0
            for r in range(nr):
                acc += rows6[r0 + r, c] * mu[r0 + r]
            w[c] = acc
        qk, jk, jsk = Q[k], j_rel[k], jac[2 * k + 1]
        for b in range(n):
            for a in range(3):
                acc = 0.0
                for t in range(ncol):
                    acc += jk[a, cols[t]] * R[cols[t], b]
                jr[a, b] = acc
            for a in range(6):
                acc = 0.0
                for t in range(ncol):
                    acc += jsk[a, cols[t]] * R[cols[t], b]
                js[a, b] = acc
        for a in range(3):  # successor axes: Qᵀ (f, m), Qᵀ J_rel R
            ws[a] = qk[0, a] * w[0] + qk[1, a] * w[1] + qk[2, a] * w[2]
            ws[3 + a] = qk[0, a] * w[3] + qk[1, a] * w[4] + qk[2, a] * w[5]
            for b in range(n):
                qj[a, b] = qk[0, a] * jr[0, b] + qk[1, a] * jr[1, b] + qk[2, a] * jr[2, b]
        for blk in range(2):
            for a in range(3):
                a1, a2 = (a + 1) % 3, (a + 2) % 3
                for b in range(n):  # ([y]× qj)[a] = y[a1] qj[a2] - y[a2] qj[a1]
                    rot[3 * blk + a, b] = ws[3 * blk + a1] * qj[a2, b] - ws[3 * blk + a2] * qj[a1, b]
        for a in range(n):
            for b in range(n):
                acc = 0.0
                for r in range(6):
                    acc += js[r, a] * rot[r, b]
                d_u[a, b] -= acc


@jit
def project_derivatives(R, H, B, A, Gv, dq, dv, M, tau_prime, d_u, d_du, m_bar, tau_u, rows6,
                        loop_rows, Q, j_rel, jac, mu, w_corr):
    """The chain rule of the module docstring, formed on R's n columns: with X = Rᵀ M,
    Y = Rᵀ ∂τ/∂ṡ, ∂ṡ/∂u = -H B R and T = A R + G_v ∂ṡ/∂u,
    ∂τ_u/∂u = Rᵀ Φ_s R + Y ∂ṡ/∂u - X H T, ∂τ_u/∂u̇ = Y R - X H G_v R, M̄ = X R and
    τ_u = Rᵀ τ'; Φ_s = dq - w_corr (w_corr: the world loads' rotation term, or (0, 0)) minus
    the closure forces' rotation term (:func:`force_rotation_term`). dq, dv, M are read, never
    written. False when an entry of τ_u, ∂τ_u/∂u or ∂τ_u/∂u̇ is not finite."""
    nq, n = R.shape
    nc = H.shape[1]
    br, t, gr = np.empty((nc, n)), np.empty((nc, n)), np.empty((nc, n))
    dsdu, pr = np.empty((nq, n)), np.empty((nq, n))
    x, y, xh = np.empty((n, nq)), np.empty((n, nq)), np.empty((n, nc))
    for k in range(loop_rows.shape[0]):  # (a loop's rows are zero off its columns)
        r0, nr, ncol = loop_rows[k, 0], loop_rows[k, 1], loop_rows[k, 2]
        for r in range(r0, r0 + nr):
            for b in range(n):
                sb, sa, sg = 0.0, 0.0, 0.0
                for c in range(ncol):
                    i = loop_rows[k, 3 + c]
                    rib = R[i, b]
                    sb += B[r, i] * rib
                    sa += A[r, i] * rib
                    sg += Gv[r, i] * rib
                br[r, b], t[r, b], gr[r, b] = sb, sa, sg
    corr = w_corr.shape[0] > 0
    for i in range(nq):
        for b in range(n):
            acc, p = 0.0, 0.0
            for r in range(nc):
                acc -= H[i, r] * br[r, b]
            for j in range(nq):
                p += (dq[i, j] - w_corr[i, j]) * R[j, b] if corr else dq[i, j] * R[j, b]
            dsdu[i, b], pr[i, b] = acc, p
    for r in range(nc):
        for b in range(n):
            acc = t[r, b]
            for i in range(nq):
                acc += Gv[r, i] * dsdu[i, b]
            t[r, b] = acc
    for a in range(n):
        for j in range(nq):
            sx, sy = 0.0, 0.0
            for i in range(nq):
                sx += R[i, a] * M[i, j]
                sy += R[i, a] * dv[i, j]
            x[a, j], y[a, j] = sx, sy
        for r in range(nc):
            acc = 0.0
            for j in range(nq):
                acc += x[a, j] * H[j, r]
            xh[a, r] = acc
    for a in range(n):
        for b in range(n):
            su, sdu, sm = 0.0, 0.0, 0.0
            for i in range(nq):
                su += R[i, a] * pr[i, b] + y[a, i] * dsdu[i, b]
                sdu += y[a, i] * R[i, b]
                sm += x[a, i] * R[i, b]
            for r in range(nc):
                su -= xh[a, r] * t[r, b]
                sdu -= xh[a, r] * gr[r, b]
            d_u[a, b], d_du[a, b], m_bar[a, b] = su, sdu, sm
    force_rotation_term(rows6, loop_rows, Q, j_rel, jac, mu, R, d_u)
    acc = 0.0
    for a in range(n):
        for b in range(a + 1, n):
            m_bar[a, b] = m_bar[b, a] = 0.5 * (m_bar[a, b] + m_bar[b, a])
        s = 0.0
        for i in range(nq):
            s += R[i, a] * tau_prime[i]
        tau_u[a] = s
        acc += s * 0.0
        for b in range(n):
            acc += d_u[a, b] * 0.0 + d_du[a, b] * 0.0
    return acc == 0.0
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
        for a in range(n):  # (element by element: an array assignment would compile numba's
            m_inv[a, j] = col[a]  # shape-mismatch error text, ~6 s of a fresh compile)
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


@jit
def chain_derivatives(jw, ov, oa, o_rot, o_trans, parents, jmf_rot, jmf_trans, support, idx_v,
                      vdq, adq, adv, jac, rot, rows6, loop_rows, ds, dds, B, A, Gv, Q, j_rel, R,
                      H, dq, dv, M, tau_prime, d_u, d_du, m_bar, tau_u, mu, w_corr):
    """After Pinocchio's derivative pass, in one compiled call: the closure frames' LOCAL
    derivatives (:func:`~hybrid_pin.closure_derivatives.local_frame_derivatives`, their
    rotations already in rot), the rows' B, A, G_v
    (:func:`~hybrid_pin.closure_derivatives.closure_row_derivatives`) and the chain rule
    (:func:`project_derivatives`, whose result it returns)."""
    local_frame_derivatives(jw, ov, oa, o_rot, o_trans, parents, jmf_rot, jmf_trans, support,
                            idx_v, vdq, adq, adv, jac, rot, False)
    closure_row_derivatives(rows6, loop_rows, rot, vdq, adq, adv, jac, ds, dds, B, A, Gv, Q,
                            j_rel)
    return project_derivatives(R, H, B, A, Gv, dq, dv, M, tau_prime, d_u, d_du, m_bar, tau_u,
                               rows6, loop_rows, Q, j_rel, jac, mu, w_corr)
