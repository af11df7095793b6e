"""The compiled algebra of Eq. (17) at one state (numba; :mod:`hybrid_pin.kernels.compiled_math`
has the kinematics): the projections M̄ = Rᵀ M R, C̄ u̇ and Ḡ of the tree terms from Pinocchio,
and the Cholesky solve of M̄ ü = rhs: the package's one implementation of each (numpy's
products and solves are their oracle in the tests).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_pin.kernels.compiled_math import jit

__all__ = ["project", "reduced_mass", "project_force", "project_state", "project_loaded_state",
           "cholesky_solve", "solve_projected"]


@jit
def project(mu, rmap, h, g, m_out, mbar, cg):
    """The projections of Eq. (17): M from the upper triangle of mu (pin.crba), M̄ = Rᵀ M R,
    cg[0] = Rᵀ (h - g) (C̄ u̇ with h = M Ṙu̇ + C ṡ + g) and cg[1] = Rᵀ g (Ḡ)."""
    nq, n = rmap.shape
    for i in range(nq):
        for k in range(i, nq):
            m_out[i, k] = m_out[k, i] = mu[i, k]
    reduced_mass(m_out, rmap, mbar)
    for a in range(n):
        c0, c1 = 0.0, 0.0
        for i in range(nq):
            c0 += rmap[i, a] * (h[i] - g[i])
            c1 += rmap[i, a] * g[i]
        cg[0, a], cg[1, a] = c0, c1


@jit
def reduced_mass(m_full, rmap, mbar):
    """M̄ = Rᵀ M R (symmetric) from the full symmetric M: the one form of it."""
    nq, n = rmap.shape
    tmp = np.empty((nq, n))
    for i in range(nq):
        for k in range(n):
            acc = 0.0
            for j in range(nq):
                acc += m_full[i, j] * rmap[j, k]
            tmp[i, k] = acc
    for a in range(n):
        for b in range(a, n):
            acc = 0.0
            for i in range(nq):
                acc += rmap[i, a] * tmp[i, b]
            mbar[a, b] = mbar[b, a] = acc


@jit
def project_force(rmap, tau, out):
    """out = Rᵀ τ (τ_u of Eq. 17); False when an entry is not finite."""
    nq, n = rmap.shape
    ok = True
    for a in range(n):
        acc = 0.0
        for i in range(nq):
            acc += rmap[i, a] * tau[i]
        out[a] = acc
        ok = ok and acc - acc == 0.0
    return ok


@jit
def project_state(rmap, tau, lw, s, out, state):
    """The end of an inverse-dynamics call in one call: out = Rᵀ τ (τ_u of Eq. 17) with R the
    first n = len(out) columns of rmap ((nq, >= n)), and state = [s; ṡ; s̈] (rows 0 and 2 of
    the lift rows lw); False when an entry of τ_u is not finite."""
    nq = rmap.shape[0]
    ok = project_force(rmap[:, :out.shape[0]], tau, out)
    for i in range(nq):
        state[0, i], state[1, i], state[2, i] = s[i], lw[0, i], lw[2, i]
    return ok


@jit
def project_loaded_state(rmap, tau, jac, w, lw, s, out, state):
    """:func:`project_state` with loads: out = Rᵀ (τ - Jᵀ w), τ_ext = Jᵀ w of the loads (jac
    (m, nq) their stacked frame Jacobians, w (m,) their wrenches); tau is left as it is."""
    nq = rmap.shape[0]
    for i in range(nq):
        acc = tau[i]
        for r in range(w.shape[0]):
            acc -= jac[r, i] * w[r]
        state[1, i] = acc  # (row 1 as scratch for τ - Jᵀ w)
    return project_state(rmap, state[1], lw, s, out, state)


@jit
def cholesky_solve(a, b, x):
    """x from A x = b by the Cholesky factorization A = L Lᵀ (the package's one SPD solve:
    :func:`hybrid_pin.reduction.terms.solve_spd` calls it); False when a pivot is not positive
    (A not positive definite, or NaN)."""
    n = b.shape[0]
    low = np.zeros((n, n))
    for j in range(n):
        d = a[j, j]
        for k in range(j):
            d -= low[j, k] * low[j, k]
        if not d > 0.0:
            return False
        ljj = low[j, j] = math.sqrt(d)
        for i in range(j + 1, n):
            v = a[i, j]
            for k in range(j):
                v -= low[i, k] * low[j, k]
            low[i, j] = v / ljj
    for i in range(n):
        v = b[i]
        for k in range(i):
            v -= low[i, k] * x[k]
        x[i] = v / low[i, i]
    for i in range(n - 1, -1, -1):
        v = x[i]
        for k in range(i + 1, n):
            v -= low[k, i] * x[k]
        x[i] = v / low[i, i]
    return True



@jit
def solve_projected(mu, rmap, h, tau_u, m_out, x):
    """Forward dynamics of Eq. (17) from the tree terms in one call: M from the upper triangle
    of mu (pin.crba) into m_out, M̄ = Rᵀ M R, x = ü from M̄ ü = τ_u - Rᵀ h (h = M Ṙu̇ + C ṡ + g,
    pin.rnea at (s, ṡ, Ṙu̇)) by :func:`cholesky_solve`; False when M̄ is not positive definite
    or an entry of ü is not finite (the caller's full path then names it)."""
    n = x.shape[0]
    mbar, cg = np.empty((n, n)), np.empty((2, n))
    project(mu, rmap, h, np.zeros(rmap.shape[0]), m_out, mbar, cg)
    rhs = np.empty(n)
    for a in range(n):
        rhs[a] = tau_u[a] - cg[0, a]
    if not cholesky_solve(mbar, rhs, x):
        return False
    acc = 0.0
    for a in range(n):
        acc += x[a] * 0.0
    return acc == 0.0
