"""The compiled algebra of the minimal-form derivatives (:mod:`hybrid_pin.reduction.derivatives`:
symbols, derivation and who calls what): the closure forces μ = Hᵀ τ' and their term in
∂τ/∂s (:func:`closure_force_term`), the chain rule formed on R's n columns
(:func:`project_derivatives`, with the closure forces' rotation term), s̈ and τ' at ü
(:func:`lifted_accelerations`), the forward solve (:func:`forward_state`) and
∂ü/∂x = -M̄⁻¹ ∂τ_u/∂x (:func:`invert_derivatives`). Compiled with numba (plain
Python with ``HYBRID_PIN_COMPILED=0``)."""

from __future__ import annotations

import numpy as np

from hybrid_pin.closure_derivatives import closure_row_derivatives, local_frame_derivatives
from hybrid_pin.kernels import compiled_terms as ct
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.kernels.compiled_terms import cholesky_solve, solve_projected

__all__ = ["closure_force_term", "force_rotation_term", "project_derivatives", "chain_derivatives",
           "lifted_accelerations", "forward_state", "invert_derivatives"]


@jit
def closure_force_term(H, tau_prime, rows6, loop_rows, rot, pos, support, idx_v, jw, wc, corr):
    """Per loop the wrench W = Pᵀ μ (in C, μ = Hᵀ τ') into wc (m, 6), then add to corr (nq, nq)
    G = ∂(Σ J_jᵀ F_j)/∂s of the closure forces held fixed in their joints' frames (the term
    Pinocchio's ``computeRNEADerivatives`` gives an external force): F = R_C W in world axes at
    the successor frame's origin and -F at the predecessor's. For a spatial force F fixed in
    the body of joint j and i, k on j's support, ∂S_i/∂s_k = S_k × S_i (k before i) and
    ∂F/∂s_k = S_k ×* F, so ∂(S_iᵀ F)/∂s_k = (S_i × S_k)·F for i before k and zero otherwise
    (the two terms cancel for k before i; formed as -S_k·(S_i ×* F)). S_k: the world motion
    columns of ``jw`` (data.J), [v; ω] at the origin; rot, pos: the closure frames' rotations
    and origins (world; pred at 2k: R_C), from
    :func:`~hybrid_pin.closure_derivatives.local_frame_derivatives`."""
    fw, y = np.empty(6), np.empty(6)
    for k in range(loop_rows.shape[0]):
        r0, nr = loop_rows[k, 0], loop_rows[k, 1]
        w = wc[k]
        w[:] = 0.0
        for r in range(r0, r0 + nr):
            mu = 0.0
            for i in range(H.shape[0]):
                mu += H[i, r] * tau_prime[i]
            for c in range(6):
                w[c] += rows6[r, c] * mu
        rc = rot[2 * k]
        for side in range(2):
            i = 2 * k + side
            sign = 1.0 if side == 1 else -1.0
            p0, p1, p2 = pos[i, 0], pos[i, 1], pos[i, 2]
            for a in range(3):  # world axes: f = R_C f_C, n = R_C m_C + p × f
                fw[a] = sign * (rc[a, 0] * w[0] + rc[a, 1] * w[1] + rc[a, 2] * w[2])
                fw[3 + a] = sign * (rc[a, 0] * w[3] + rc[a, 1] * w[4] + rc[a, 2] * w[5])
            fw[3] += p1 * fw[2] - p2 * fw[1]
            fw[4] += p2 * fw[0] - p0 * fw[2]
            fw[5] += p0 * fw[1] - p1 * fw[0]
            for t in range(support.shape[1]):
                ji = support[i, t]
                if ji < 0:
                    break
                ci = idx_v[ji]
                v0, v1, v2 = jw[0, ci], jw[1, ci], jw[2, ci]
                o0, o1, o2 = jw[3, ci], jw[4, ci], jw[5, ci]
                # (S_i × S_k)·F = -S_k·(S_i ×* F), S_i ×* F = [ω × f; ω × n + v × f]
                y[0] = o1 * fw[2] - o2 * fw[1]
                y[1] = o2 * fw[0] - o0 * fw[2]
                y[2] = o0 * fw[1] - o1 * fw[0]
                y[3] = o1 * fw[5] - o2 * fw[4] + v1 * fw[2] - v2 * fw[1]
                y[4] = o2 * fw[3] - o0 * fw[5] + v2 * fw[0] - v0 * fw[2]
                y[5] = o0 * fw[4] - o1 * fw[3] + v0 * fw[1] - v1 * fw[0]
                for t2 in range(t + 1, support.shape[1]):
                    jk = support[i, t2]
                    if jk < 0:
                        break
                    ck = idx_v[jk]
                    acc = 0.0
                    for a in range(6):
                        acc += jw[a, ck] * y[a]
                    corr[ci, ck] -= acc


@jit
def force_rotation_term(loop_rows, Q, j_rel, jac, wc, R, d_u):
    """d_u -= Rᵀ J_succᵀ [[f]× Qᵀ J_rel; [m]× Qᵀ J_rel] R per loop (LOCAL, successor axes,
    formed on R's n columns; (f, m) = W, the loop's wrench in C, ``wc[k]``): the force on the
    successor is fixed in C, which turns with the predecessor, not with the successor."""
    nq, n = R.shape
    ws = np.empty(6)
    jr, qj, rot, js = np.empty((3, n)), np.empty((3, n)), np.empty((6, n)), np.empty((6, n))
    for k in range(loop_rows.shape[0]):
        ncol = loop_rows[k, 2]
        cols = loop_rows[k, 3:3 + ncol]  # (J_rel and J_succ are zero off these columns)
        w = wc[k]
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
def project_derivatives(R, H, bag, dq, dv, M, tau_prime, out, loop_rows, Q, j_rel, fd, wc, corr):
    """The chain rule of the module docstring, formed on R's n columns: with X = Rᵀ M,
    Y = Rᵀ ∂τ/∂ṡ, ∂ṡ/∂u = -H B R and T = A R + G_v ∂ṡ/∂u,
    ∂τ_u/∂u = Rᵀ Φ_s R + Y ∂ṡ/∂u - X H T, ∂τ_u/∂u̇ = Y R - X H G_v R, M̄ = Rᵀ M R and
    τ_u = Rᵀ τ' (those two by :mod:`hybrid_pin.kernels.compiled_terms`); Φ_s = dq - corr
    (corr: the closure forces' term of :func:`closure_force_term` plus the world loads'
    rotation term) minus the closure forces' rotation term (:func:`force_rotation_term`). dq,
    dv, M are read, never written. ``bag``: B, A, G_v (3, nc, nq); ``fd``: the frames'
    derivatives (their J_L in ``fd[3]``); ``wc``: the loops' wrenches W
    (:func:`closure_force_term`); ``out`` (3n + 1, n): ∂τ_u/∂u,
    ∂τ_u/∂u̇, M̄ and τ_u (one array, one argument). False when an entry of τ_u, ∂τ_u/∂u or
    ∂τ_u/∂u̇ is not finite."""
    nq, n = R.shape
    B, A, Gv = bag[0], bag[1], bag[2]
    d_u, d_du, m_bar, tau_u = out[0:n], out[n:2 * n], out[2 * n:3 * n], out[3 * n]
    nc = H.shape[1]
    br, t, gr = np.empty((nc, n)), np.empty((nc, n)), np.empty((nc, n))
    dsdu = np.zeros((nq, n))
    x, y, z, xh = np.zeros((n, nq)), np.zeros((n, nq)), np.zeros((n, nq)), np.zeros((n, nc))
    # (products in axpy form: the innermost loop runs along a row; R's rows of u hold one 1
    # and H's rows of u are zero, so their zero entries are skipped)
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
    for i in range(nq):  # ∂ṡ/∂u = -H B R
        for r in range(nc):
            h = H[i, r]
            if h != 0.0:
                for b in range(n):
                    dsdu[i, b] -= h * br[r, b]
    for k in range(loop_rows.shape[0]):  # T = A R + G_v ∂ṡ/∂u
        r0, nr, ncol = loop_rows[k, 0], loop_rows[k, 1], loop_rows[k, 2]
        for r in range(r0, r0 + nr):
            for c in range(ncol):
                i = loop_rows[k, 3 + c]
                g = Gv[r, i]
                for b in range(n):
                    t[r, b] += g * dsdu[i, b]
    for i in range(nq):  # X = Rᵀ M, Y = Rᵀ ∂τ/∂ṡ, Z = Rᵀ Φ_s (before the rotation term)
        for a in range(n):
            ria = R[i, a]
            if ria != 0.0:
                for j in range(nq):
                    x[a, j] += ria * M[i, j]
                    y[a, j] += ria * dv[i, j]
                    z[a, j] += ria * (dq[i, j] - corr[i, j])
    for a in range(n):
        for j in range(nq):
            xa = x[a, j]
            for r in range(nc):
                xh[a, r] += xa * H[j, r]
    for a in range(n):
        for b in range(n):
            d_u[a, b], d_du[a, b] = 0.0, 0.0
        for i in range(nq):
            za, ya = z[a, i], y[a, i]
            for b in range(n):
                rib = R[i, b]
                d_u[a, b] += za * rib + ya * dsdu[i, b]
                d_du[a, b] += ya * rib
        for r in range(nc):
            xr = xh[a, r]
            for b in range(n):
                d_u[a, b] -= xr * t[r, b]
                d_du[a, b] -= xr * gr[r, b]
    force_rotation_term(loop_rows, Q, j_rel, fd[3], wc, R, d_u)
    ct.reduced_mass(M, R, m_bar)  # (the one form of M̄ = Rᵀ M R, and of τ_u = Rᵀ τ')
    ok = ct.project_force(R, tau_prime, tau_u)
    acc = 0.0
    for a in range(n):
        for b in range(n):
            acc += d_u[a, b] * 0.0 + d_du[a, b] * 0.0
    return ok and acc == 0.0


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
                      fd, rot, rows6, loop_rows, ds, dds, bag, Q, j_rel, R, H, dq, dv, M,
                      tau_prime, out, w_corr):
    """After Pinocchio's derivative pass (the loads only as external forces), in one compiled
    call: the closure frames' LOCAL derivatives, rotations and origins
    (:func:`~hybrid_pin.closure_derivatives.local_frame_derivatives`), the loops' wrenches and
    the closure forces' term (:func:`closure_force_term`, added to w_corr: the world loads'
    rotation term, or (0, 0) for none), the rows' B, A, G_v
    (:func:`~hybrid_pin.closure_derivatives.closure_row_derivatives`) and the chain rule
    (:func:`project_derivatives`, whose result it returns)."""
    pos = np.empty((parents.shape[0], 3))
    local_frame_derivatives(jw, ov, oa, o_rot, o_trans, parents, jmf_rot, jmf_trans, support,
                            idx_v, fd, rot, pos, True)
    nq = R.shape[0]
    corr = np.zeros((nq, nq))
    if w_corr.shape[0] > 0:
        for i in range(nq):
            for j in range(nq):
                corr[i, j] = w_corr[i, j]
    wc = np.empty((loop_rows.shape[0], 6))
    closure_force_term(H, tau_prime, rows6, loop_rows, rot, pos, support, idx_v, jw, wc, corr)
    closure_row_derivatives(rows6, loop_rows, rot, fd, ds, dds, bag, Q, j_rel)
    return project_derivatives(R, H, bag, dq, dv, M, tau_prime, out, loop_rows, Q, j_rel, fd, wc,
                               corr)
