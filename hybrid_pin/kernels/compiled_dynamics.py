"""The compiled dynamics of the tree (numba): τ = rnea(s, ṡ, s̈), M = crba(s), and the fused
per-state calls of the inverse dynamics (τ_u = Rᵀ τ) and of a simulator stage (ü from Eq. 17).

The recursive Newton-Euler algorithm in world coordinates at the world origin, with the
conventions of :mod:`hybrid_pin.kernels.compiled_math` (a body's motion (ω, v_O), a force
(n_O, f) paired with it by ω·n_O + v_O·f): joint by joint from the root

    V_j = V_p + S_j q̇_j,   A_j = A_p + S_j q̈_j + V_j × S_j q̇_j,   A_0 = (0, -g),

then the body's force f_j = I_j A_j + V_j ×* I_j V_j, with I_j the body's spatial inertia at the
world origin (mass m, centre of mass c, rotational inertia I_c about it), which needs only
p = m (v_O + ω × c) and L_O = I_c ω + c × p of a motion; from the leaves back
τ_j = S_jᵀ f_j + armature_j q̈_j and f_p += f_j. It is the arithmetic of ``pin.rnea`` (armature
included), written for the tree ``compiled_math`` already serves; the kernel checks it against
``pin.rnea`` at random states before it uses it (:class:`hybrid_pin.kernels.compiled.CompiledKernel`).

The inertias travel in ``bi`` (nj, 14): mass, the centre of mass in the joint frame (3), the
rotational inertia about it in the joint frame (3 x 3, row-major), the joint's armature; row 0
(the universe) holds the gravity vector in columns 1-3.

The mass matrix is the composite-rigid-body algorithm in the same world coordinates: with the
subtree's inertia at the world origin (mass m, first moment h = m c, rotational inertia I_O about
the origin: sums over the subtree, no transforms), F = I S_j = (I_O a + h × b, m b + a × h) for
S_j = (a, b), and M[j, k] = S_k · F for k = j and each ancestor of j; plus the armature on the
diagonal (as ``pin.crba``).

:func:`step_inverse` is the whole warm inverse dynamics of one state, :func:`step_forward` a
whole simulator stage (:func:`hybrid_pin.kernels.compiled_calls.step`, then these).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_pin.kernels import compiled_calls as cc
from hybrid_pin.kernels import compiled_terms as ct
from hybrid_pin.kernels.compiled_math import CLOSED, forward_kinematics, jit

__all__ = ["inertia_array", "rnea_at", "rnea", "crba_at", "crba", "step_inverse", "step_forward",
           "NONFINITE", "REFUSED"]

#: statuses of :func:`step_inverse` and :func:`step_forward` (beside compiled_math's): the step
#: closed, but τ_u is not finite or M̄ not positive definite (the step is taken); the inputs are
#: refused (not finite, or u outside the limits; nothing changed)
NONFINITE, REFUSED = 3, 4


def inertia_array(model: pin.Model) -> np.ndarray | None:
    """``bi`` of the module docstring for ``model``; None if its gravity has an angular part
    (the compiled recursion assumes a pure linear gravity)."""
    if np.any(model.gravity.angular != 0.0):
        return None
    bi = np.zeros((model.njoints, 14))
    bi[0, 1:4] = model.gravity.linear
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        bi[j, 0] = inertia.mass
        bi[j, 1:4] = inertia.lever
        bi[j, 4:13] = np.asarray(inertia.inertia).ravel()
        bi[j, 13] = model.armature[model.joints[j].idx_v]
    return bi


@jit
def _cross(a0, a1, a2, b0, b1, b2):
    return a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0


@jit
def rnea_at(ji, kw, bi, v, a, tau):
    """τ into tau at the configuration whose kinematics kw holds (kw[j, 0:15]: world rotation,
    origin, axis of every joint, as compiled_math.forward_kinematics leaves them)."""
    nj = ji.shape[0]
    mv = np.zeros((nj, 12))  # per joint: ω, v_O, α, a_O
    fw = np.zeros((nj, 6))  # per joint: n_O, f
    mv[0, 9], mv[0, 10], mv[0, 11] = -bi[0, 1], -bi[0, 2], -bi[0, 3]
    for j in range(1, nj):
        p, qi = ji[j, 0], ji[j, 2]
        s0, s1, s2, s3, s4, s5 = _motion(ji, kw, j)
        qd, qdd = v[qi], a[qi]
        w0, w1, w2 = mv[p, 0] + s0 * qd, mv[p, 1] + s1 * qd, mv[p, 2] + s2 * qd
        u0, u1, u2 = mv[p, 3] + s3 * qd, mv[p, 4] + s4 * qd, mv[p, 5] + s5 * qd
        # V_j × (S q̇) = (ω × ω_s, ω × v_s + v × ω_s)
        c0, c1, c2 = _cross(w0, w1, w2, s0 * qd, s1 * qd, s2 * qd)
        d0, d1, d2 = _cross(w0, w1, w2, s3 * qd, s4 * qd, s5 * qd)
        e0, e1, e2 = _cross(u0, u1, u2, s0 * qd, s1 * qd, s2 * qd)
        al0, al1, al2 = mv[p, 6] + s0 * qdd + c0, mv[p, 7] + s1 * qdd + c1, mv[p, 8] + s2 * qdd + c2
        ao0 = mv[p, 9] + s3 * qdd + d0 + e0
        ao1 = mv[p, 10] + s4 * qdd + d1 + e1
        ao2 = mv[p, 11] + s5 * qdd + d2 + e2
        mv[j, 0], mv[j, 1], mv[j, 2], mv[j, 3], mv[j, 4], mv[j, 5] = w0, w1, w2, u0, u1, u2
        mv[j, 6], mv[j, 7], mv[j, 8], mv[j, 9], mv[j, 10], mv[j, 11] = al0, al1, al2, ao0, ao1, ao2
        # the body: c = o + R lever, I_c = R I Rᵀ (world)
        m = bi[j, 0]
        cx, cy, cz = _world_com(kw, bi, j)
        iw0, iw1, iw2 = _world_inertia_times(kw, bi, j, w0, w1, w2)  # I_c ω (world)
        ia0, ia1, ia2 = _world_inertia_times(kw, bi, j, al0, al1, al2)  # I_c α (world)
        # momentum of V: p = m (v_O + ω × c), L = I_c ω + c × p
        x0, x1, x2 = _cross(w0, w1, w2, cx, cy, cz)
        p0, p1, p2 = m * (u0 + x0), m * (u1 + x1), m * (u2 + x2)
        y0, y1, y2 = _cross(cx, cy, cz, p0, p1, p2)
        l0, l1, l2 = iw0 + y0, iw1 + y1, iw2 + y2
        # I A: p_A = m (a_O + α × c), L_A = I_c α + c × p_A
        x0, x1, x2 = _cross(al0, al1, al2, cx, cy, cz)
        q0, q1, q2 = m * (ao0 + x0), m * (ao1 + x1), m * (ao2 + x2)
        y0, y1, y2 = _cross(cx, cy, cz, q0, q1, q2)
        # f = I A + V ×* (I V), V ×* (L, p) = (ω × L + v × p, ω × p)
        g0, g1, g2 = _cross(w0, w1, w2, l0, l1, l2)
        h0, h1, h2 = _cross(u0, u1, u2, p0, p1, p2)
        k0, k1, k2 = _cross(w0, w1, w2, p0, p1, p2)
        fw[j, 0], fw[j, 1], fw[j, 2] = ia0 + y0 + g0 + h0, ia1 + y1 + g1 + h1, ia2 + y2 + g2 + h2
        fw[j, 3], fw[j, 4], fw[j, 5] = q0 + k0, q1 + k1, q2 + k2
    for j in range(nj - 1, 0, -1):
        p, qi = ji[j, 0], ji[j, 2]
        s0, s1, s2, s3, s4, s5 = _motion(ji, kw, j)
        t = s0 * fw[j, 0] + s1 * fw[j, 1] + s2 * fw[j, 2] + s3 * fw[j, 3] + s4 * fw[j, 4] \
            + s5 * fw[j, 5]
        tau[qi] = t + bi[j, 13] * a[qi]
        for i in range(6):
            fw[p, i] += fw[j, i]


@jit
def _world_com(kw, bi, j):
    """The centre of mass of joint j's body in the world: c = o + R lever."""
    b1, b2, b3 = bi[j, 1], bi[j, 2], bi[j, 3]
    return (kw[j, 9] + kw[j, 0] * b1 + kw[j, 1] * b2 + kw[j, 2] * b3,
            kw[j, 10] + kw[j, 3] * b1 + kw[j, 4] * b2 + kw[j, 5] * b3,
            kw[j, 11] + kw[j, 6] * b1 + kw[j, 7] * b2 + kw[j, 8] * b3)


@jit
def _world_inertia_times(kw, bi, j, x0, x1, x2):
    """R I Rᵀ x: x into joint j's frame (Rᵀ x), times its local inertia, back to the world."""
    l0 = kw[j, 0] * x0 + kw[j, 3] * x1 + kw[j, 6] * x2
    l1 = kw[j, 1] * x0 + kw[j, 4] * x1 + kw[j, 7] * x2
    l2 = kw[j, 2] * x0 + kw[j, 5] * x1 + kw[j, 8] * x2
    h0 = bi[j, 4] * l0 + bi[j, 5] * l1 + bi[j, 6] * l2
    h1 = bi[j, 7] * l0 + bi[j, 8] * l1 + bi[j, 9] * l2
    h2 = bi[j, 10] * l0 + bi[j, 11] * l1 + bi[j, 12] * l2
    return (kw[j, 0] * h0 + kw[j, 1] * h1 + kw[j, 2] * h2,
            kw[j, 3] * h0 + kw[j, 4] * h1 + kw[j, 5] * h2,
            kw[j, 6] * h0 + kw[j, 7] * h1 + kw[j, 8] * h2)


@jit
def crba_at(ji, kw, bi, mass):
    """M (nv, nv, both triangles) into mass at the configuration whose kinematics kw holds."""
    nj = ji.shape[0]
    mass[:, :] = 0.0
    ci = np.zeros((nj, 10))  # per joint, its subtree: m, h (3), I_O (xx, xy, xz, yy, yz, zz)
    ic = np.empty((3, 3))
    for j in range(1, nj):
        m = bi[j, 0]
        cx, cy, cz = _world_com(kw, bi, j)
        # I_c (world) = R I Rᵀ, column by column, then I_O = I_c + m (|c|² E - c cᵀ)
        for c in range(3):
            e0, e1, e2 = (1.0 if c == 0 else 0.0), (1.0 if c == 1 else 0.0), (1.0 if c == 2 else 0.0)
            ic[0, c], ic[1, c], ic[2, c] = _world_inertia_times(kw, bi, j, e0, e1, e2)
        cc2 = cx * cx + cy * cy + cz * cz
        ci[j, 0] = m
        ci[j, 1], ci[j, 2], ci[j, 3] = m * cx, m * cy, m * cz
        ci[j, 4] = ic[0, 0] + m * (cc2 - cx * cx)
        ci[j, 5] = ic[0, 1] - m * cx * cy
        ci[j, 6] = ic[0, 2] - m * cx * cz
        ci[j, 7] = ic[1, 1] + m * (cc2 - cy * cy)
        ci[j, 8] = ic[1, 2] - m * cy * cz
        ci[j, 9] = ic[2, 2] + m * (cc2 - cz * cz)
    for j in range(nj - 1, 1, -1):  # composite: the subtree's sums (children after parents)
        p = ji[j, 0]
        if p > 0:
            for i in range(10):
                ci[p, i] += ci[j, i]
    for j in range(nj - 1, 0, -1):
        a0, a1, a2, b0, b1, b2 = _motion(ji, kw, j)
        m, h0, h1, h2 = ci[j, 0], ci[j, 1], ci[j, 2], ci[j, 3]
        xx, xy, xz, yy, yz, zz = ci[j, 4], ci[j, 5], ci[j, 6], ci[j, 7], ci[j, 8], ci[j, 9]
        e0, e1, e2 = _cross(h0, h1, h2, b0, b1, b2)
        n0 = xx * a0 + xy * a1 + xz * a2 + e0
        n1 = xy * a0 + yy * a1 + yz * a2 + e1
        n2 = xz * a0 + yz * a1 + zz * a2 + e2
        e0, e1, e2 = _cross(a0, a1, a2, h0, h1, h2)
        f0, f1, f2 = m * b0 + e0, m * b1 + e1, m * b2 + e2
        qj = ji[j, 2]
        k = j
        while k > 0:  # M[j, k] = S_k · F for k = j and its ancestors
            c0, c1, c2, d0, d1, d2 = _motion(ji, kw, k)
            qk = ji[k, 2]
            mass[qj, qk] = mass[qk, qj] = (c0 * n0 + c1 * n1 + c2 * n2 + d0 * f0 + d1 * f1
                                           + d2 * f2)
            k = ji[k, 0]
        mass[qj, qj] += bi[j, 13]


@jit
def _motion(ji, kw, j):
    """S_j = (a, b) of joint j in world coordinates at the origin: (a, o × a) revolute,
    (0, a) prismatic."""
    ax, ay, az = kw[j, 12], kw[j, 13], kw[j, 14]
    if ji[j, 1] == 0:
        b0, b1, b2 = _cross(kw[j, 9], kw[j, 10], kw[j, 11], ax, ay, az)
        return ax, ay, az, b0, b1, b2
    return 0.0, 0.0, 0.0, ax, ay, az


@jit
def crba(ji, jf, bi, q, kw, mass):
    """M = crba(q) into mass (the kinematics of q into kw first)."""
    forward_kinematics(ji, jf, q, kw)
    crba_at(ji, kw, bi, mass)


@jit
def rnea(ji, jf, bi, q, v, a, kw, tau):
    """τ = rnea(q, v, a) into tau (the kinematics of q into kw first)."""
    forward_kinematics(ji, jf, q, kw)
    rnea_at(ji, kw, bi, v, a, tau)


@jit
def step_inverse(ji, jf, li, lf, ix, sg, kw, st, prev, prev_u, u, pred, hmap, amat, f, s, bi,
                 tau, du, ddu, lw, tau_u, lim):
    """The warm step to u with the lift (compiled_calls.step, du and ddu given), then τ at
    (s, ṡ, s̈) into tau and τ_u = Rᵀ τ into tau_u. First, nothing changed yet: REFUSED unless
    u, u̇, ü are finite and, with lim (2, n) not (2, 0), lim[0] <= u <= lim[1]. Returns the
    step's status, REFUSED, or NONFINITE when it closed but τ_u is not finite."""
    n = u.shape[0]
    sq = 0.0
    for i in range(n):
        sq += u[i] * u[i] + du[i] * du[i] + ddu[i] * ddu[i]
        if lim.shape[1] == n and not lim[0, i] <= u[i] <= lim[1, i]:
            return REFUSED
    if not np.isfinite(sq):
        return REFUSED
    status = cc.step(ji, jf, li, lf, ix, sg, kw, st, prev, prev_u, u, pred, hmap, amat, f, s,
                     du, ddu, lw)
    if status != CLOSED:
        return status
    rnea_at(ji, kw, bi, lw[0], lw[2], tau)
    total = 0.0
    for k in range(n):
        acc = 0.0
        for i in range(s.shape[0]):
            acc += pred[i, k] * tau[i]
        tau_u[k] = acc
        total += acc * acc
    if not np.isfinite(total):
        return NONFINITE
    return CLOSED


@jit
def step_forward(ji, jf, li, lf, ix, sg, kw, st, prev, prev_u, u, pred, hmap, amat, f, s, bi,
                 tau, du, lw, tau_u, mass, red):
    """One simulator stage: the warm step to u with the lift of u̇ (compiled_calls.step), then
    h = rnea(s, ṡ, Ṙu̇) = M Ṙu̇ + C ṡ + g into tau, M = crba(s) into mass, and into red
    (n + 2, n): M̄ = Rᵀ M R (rows :n), C̄u̇ + Ḡ = Rᵀ h (row n), ü from M̄ ü = τ_u - C̄u̇ - Ḡ
    (row n + 1, a Cholesky solve). Returns the step's status, or NONFINITE when it closed but
    M̄ is not positive definite or ü is not finite."""
    status = cc.step(ji, jf, li, lf, ix, sg, kw, st, prev, prev_u, u, pred, hmap, amat, f, s,
                     du, du[:0], lw)
    if status != CLOSED:
        return status
    n = u.shape[0]
    rnea_at(ji, kw, bi, lw[0], lw[1], tau)
    crba_at(ji, kw, bi, mass)
    ct.project(mass, pred[:, :n], tau, np.zeros(tau.shape[0]), mass, red[:n], red[n:n + 2])
    rhs = np.empty(n)
    for k in range(n):
        rhs[k] = tau_u[k] - red[n, k]
    if not ct.cholesky_solve(red[:n], rhs, red[n + 1]):
        return NONFINITE
    total = 0.0
    for k in range(n):
        total += red[n + 1, k] * red[n + 1, k]
    return CLOSED if np.isfinite(total) else NONFINITE
