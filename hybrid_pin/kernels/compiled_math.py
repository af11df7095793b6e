"""The compiled arithmetic of :class:`hybrid_pin.kernels.compiled.CompiledKernel` (numba).

Plain loops over small arrays, compiled once per machine (``cache=True``) by numba: the
kinematics of a tree of 1-DoF revolute and prismatic joints (any axis), the closure rows f = P
[R_Cᵀ (p_succ - p_pred); log(R_Cᵀ R_succ)] (the log for a ``6d`` loop) and J = P [R_Cᵀ (J_succ
- J_pred)] (point, and for 6d angular, Jacobians of the two copies), the drift γ = P [R_Cᵀ
(a_succ - a_pred); R_Cᵀ (α_succ - α_pred)] from the classical accelerations of the two copies
of the cut point with s̈ = 0, the full closure gap of the loops with ``full_check``
(:func:`full_gap`), the quick Newton on z and (:mod:`.compiled_linalg`) the block solve with
J_z. The equations are those of :mod:`hybrid_pin.closures` (its docstring); this module is
their one implementation in the package (Pinocchio's placements, frame Jacobians and classical
accelerations are the tests' oracle, ``tests/_closure_oracle.py``).

Spatial algebra in world coordinates at the world origin: the motion of a body is (ω, v_O), v_O
the velocity of the body point at the origin; a revolute joint of world axis a through o moves
with (a, o × a) q̇, a prismatic one with (0, a) q̇; with s̈ = 0 the body accelerations add
v × (S q̇) joint by joint, and a body point x has the classical acceleration
a_O + α × x + ω × (v_O + ω × x).

The model travels in a few 2-D arrays (few arguments: a call from Python costs ~0.1 µs per
argument), built by :class:`~hybrid_pin.kernels.compiled.CompiledKernel`:

* ``ji`` (nj, 3) int: parent, type (0 revolute, 1 prismatic), q index of every joint;
* ``jf`` (nj, 15): local axis, placement in the parent (rotation row-major, translation);
* ``li`` (m, 14) int: joint of the closure frame on the predecessor and on the successor side,
  rank, first row, then (row, column) in J of the 2x2 block's a, b, c, d (with the monitor),
  kind (0 point, 1 6d), full_check (1: its full gap is checked at accepted states);
* ``lf`` (m, 60): placement of the two closure frames on their joints (rotation row-major,
  translation; predecessor, successor), the rows P (row-major, 6 x 6, zero padded; a point
  loop's in the first three columns);
* ``kw`` (nj, 27) work: world rotation, origin, axis; ω, v_O, α, a_O (drift).

Without numba installed, or with ``HYBRID_PIN_COMPILED=0`` when hybrid_pin is imported, the
functions stay plain Python (the same engine, uncompiled: :mod:`.compiled_cache`).
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_pin.kernels.compiled_cache import NUMBA, cache_off_reason, jit
from hybrid_pin.kernels.compiled_linalg import block_solve, log3, solve_z

__all__ = ["NUMBA", "cache_off_reason", "jit", "CLOSED", "FAILED", "UNDECIDED", "REFUSED",
           "forward_kinematics",
           "closure_rows", "block_sigma", "quick_newton", "block_solve", "closure_drift", "full_gap",
           "log3"]

#: statuses of :func:`quick_newton`: closed (in the calibrated branch, clear of a dead
#: centre), not converged, or closed but for the caller to decide (signs, σ_min); and of a
#: warm step whose inputs it refused (not finite, or outside the limits: nothing changed)
CLOSED, FAILED, UNDECIDED, REFUSED = 0, 1, 2, 4


@jit
def forward_kinematics(ji, jf, q, kw):
    """World rotation kw[j, 0:9], origin kw[j, 9:12] and axis kw[j, 12:15] of every joint."""
    nj = ji.shape[0]
    for i in range(15):
        kw[0, i] = 0.0
    kw[0, 0] = kw[0, 4] = kw[0, 8] = 1.0
    r0 = np.empty(9)
    for j in range(1, nj):
        p = ji[j, 0]
        for i in range(3):
            acc = kw[p, 9 + i]
            for k in range(3):
                acc += kw[p, 3 * i + k] * jf[j, 12 + k]
                r0[3 * i + k] = (kw[p, 3 * i] * jf[j, 3 + k] + kw[p, 3 * i + 1] * jf[j, 6 + k]
                                 + kw[p, 3 * i + 2] * jf[j, 9 + k])
            kw[j, 9 + i] = acc
        ax, ay, az = jf[j, 0], jf[j, 1], jf[j, 2]
        for i in range(3):
            kw[j, 12 + i] = r0[3 * i] * ax + r0[3 * i + 1] * ay + r0[3 * i + 2] * az
        x = q[ji[j, 2]]
        if ji[j, 1] == 0:  # revolute: R0 · Rot(a, x), Rodrigues
            c, s_ = math.cos(x), math.sin(x)
            t = 1.0 - c
            m00, m01, m02 = t * ax * ax + c, t * ax * ay - s_ * az, t * ax * az + s_ * ay
            m10, m11, m12 = t * ax * ay + s_ * az, t * ay * ay + c, t * ay * az - s_ * ax
            m20, m21, m22 = t * ax * az - s_ * ay, t * ay * az + s_ * ax, t * az * az + c
            for i in range(3):
                a0, a1, a2 = r0[3 * i], r0[3 * i + 1], r0[3 * i + 2]
                kw[j, 3 * i] = a0 * m00 + a1 * m10 + a2 * m20
                kw[j, 3 * i + 1] = a0 * m01 + a1 * m11 + a2 * m21
                kw[j, 3 * i + 2] = a0 * m02 + a1 * m12 + a2 * m22
        else:  # prismatic: translation x·a in the joint frame
            for i in range(9):
                kw[j, i] = r0[i]
            for i in range(3):
                kw[j, 9 + i] += kw[j, 12 + i] * x


@jit
def _loop_blocks(kw, li, lf, k, blk, pp, ps, rc):
    """Loop k: B = P diag(R_Cᵀ, R_Cᵀ) into blk (rank rows; columns 0:3 act on a linear, 3:6 on
    an angular world vector; 3:6 zero for a point loop), the two copies pp (pred), ps (succ)
    of the cut point and R_C into rc, world coordinates."""
    jp, js = li[k, 0], li[k, 1]
    for i in range(3):
        pp[i] = kw[jp, 9 + i] + kw[jp, 3 * i] * lf[k, 9] + kw[jp, 3 * i + 1] * lf[k, 10] \
            + kw[jp, 3 * i + 2] * lf[k, 11]
        ps[i] = kw[js, 9 + i] + kw[js, 3 * i] * lf[k, 21] + kw[js, 3 * i + 1] * lf[k, 22] \
            + kw[js, 3 * i + 2] * lf[k, 23]
        for c in range(3):  # R_C = R_jp · F (F = lf[k, 0:9])
            rc[i, c] = (kw[jp, 3 * i] * lf[k, c] + kw[jp, 3 * i + 1] * lf[k, 3 + c]
                        + kw[jp, 3 * i + 2] * lf[k, 6 + c])
    ncol = 6 if li[k, 12] == 1 else 3
    for r in range(li[k, 2]):  # B[r, h + i] = Σ_c P[r, h + c] R_C[i, c]
        for h in range(0, ncol, 3):
            for i in range(3):
                acc = 0.0
                for c in range(3):
                    acc += lf[k, 24 + 6 * r + h + c] * rc[i, c]
                blk[r, h + i] = acc


@jit
def _gap(kw, li, lf, k, pp, ps, rc, lin, ang, rel):
    """The full closure gap of loop k (its blocks computed: pp, ps, rc): R_Cᵀ (ps - pp) into
    lin [m] and, for a 6d loop, log(R_Cᵀ R_succ) into ang [rad] (rel: 3x3 scratch)."""
    for i in range(3):
        lin[i] = rc[0, i] * (ps[0] - pp[0]) + rc[1, i] * (ps[1] - pp[1]) + rc[2, i] * (ps[2] - pp[2])
    if li[k, 12] != 1:
        return
    js = li[k, 1]
    for i in range(3):
        for c in range(3):  # R_Cᵀ R_succ, R_succ = R_js · F_succ (lf[k, 12:21])
            acc = 0.0
            for a in range(3):
                rsac = (kw[js, 3 * a] * lf[k, 12 + c] + kw[js, 3 * a + 1] * lf[k, 15 + c]
                        + kw[js, 3 * a + 2] * lf[k, 18 + c])
                acc += rc[a, i] * rsac
            rel[i, c] = acc
    log3(rel, ang)


@jit
def full_gap(li, lf, kw):
    """(loop index, max |gap|) of the worst loop that carries ``full_check`` (li[k, 13]), all
    components of its full gap (:func:`_gap`), at the state whose kinematics are in kw;
    (-1, 0.0) when there is none; a NaN gap counts as infinite."""
    blk = np.empty((12, 6))  # (views laid out as closure_rows' own: one compile of the parts)
    pp, ps, rc, rel = blk[6, :3], blk[6, 3:], blk[7:10, :3], blk[7:10, 3:]
    lin, ang = blk[10, :3], blk[10, 3:]
    ang[:] = 0.0
    worst, name = 0.0, -1
    for k in range(li.shape[0]):
        if li[k, 13] != 1:
            continue
        _loop_blocks(kw, li, lf, k, blk, pp, ps, rc)
        _gap(kw, li, lf, k, pp, ps, rc, lin, ang, rel)
        g = 0.0
        for i in range(3):
            g = max(g, abs(lin[i]), abs(ang[i]))
        if not (g == g and g < math.inf):  # NaN or inf
            g = math.inf
        if g > worst or name < 0:
            worst, name = g, k
    return name, worst


@jit
def closure_rows(ji, jf, li, lf, q, kw, f, jac, blk):
    """f and J of all loops at q (the kinematics left in kw; blk: (12, 6) scratch): per loop
    f = P [R_Cᵀ (p_succ - p_pred); log(R_Cᵀ R_succ)] (the log for a 6d loop) and
    J = P [R_Cᵀ (J_succ - J_pred)] from the point (and angular) Jacobians of the two copies."""
    forward_kinematics(ji, jf, q, kw)
    jac[:, :] = 0.0
    pp, ps, rc, rel = blk[6, :3], blk[6, 3:], blk[7:10, :3], blk[7:10, 3:]
    lin, ang = blk[10, :3], blk[10, 3:]
    for k in range(li.shape[0]):
        _loop_blocks(kw, li, lf, k, blk, pp, ps, rc)
        r0, rank, six = li[k, 3], li[k, 2], li[k, 12] == 1
        if six:
            _gap(kw, li, lf, k, pp, ps, rc, lin, ang, rel)
            for r in range(rank):
                acc = 0.0
                for c in range(3):
                    acc += lf[k, 24 + 6 * r + c] * lin[c] + lf[k, 27 + 6 * r + c] * ang[c]
                f[r0 + r] = acc
        else:
            d0, d1, d2 = ps[0] - pp[0], ps[1] - pp[1], ps[2] - pp[2]
            for r in range(rank):
                f[r0 + r] = blk[r, 0] * d0 + blk[r, 1] * d1 + blk[r, 2] * d2
        for side in range(2):
            x0, x1, x2 = (ps[0], ps[1], ps[2]) if side == 1 else (pp[0], pp[1], pp[2])
            sign = 1.0 if side == 1 else -1.0
            j = li[k, side]
            while j > 0:
                a0, a1, a2 = kw[j, 12], kw[j, 13], kw[j, 14]
                rev = ji[j, 1] == 0
                if rev:  # a × (x - o_j)
                    dx, dy, dz = x0 - kw[j, 9], x1 - kw[j, 10], x2 - kw[j, 11]
                    c0, c1, c2 = a1 * dz - a2 * dy, a2 * dx - a0 * dz, a0 * dy - a1 * dx
                else:
                    c0, c1, c2 = a0, a1, a2
                c = ji[j, 2]
                for r in range(rank):
                    jac[r0 + r, c] += sign * (blk[r, 0] * c0 + blk[r, 1] * c1 + blk[r, 2] * c2)
                if six and rev:  # the angular column: a
                    for r in range(rank):
                        jac[r0 + r, c] += sign * (blk[r, 3] * a0 + blk[r, 4] * a1
                                                  + blk[r, 5] * a2)
                j = ji[j, 0]


@jit
def block_sigma(li, jac, out_sign):
    """Smallest σ_min over the 2x2 diagonal J_z blocks and the signs of their dets into
    out_sign, in closed form: σ_min² is the smaller root of σ⁴ - |B|_F² σ² + det² = 0."""
    worst = math.inf
    for k in range(li.shape[0]):
        a = jac[li[k, 4], li[k, 5]]
        b = jac[li[k, 6], li[k, 7]]
        c = jac[li[k, 8], li[k, 9]]
        d = jac[li[k, 10], li[k, 11]]
        det = a * d - b * c
        fro = a * a + b * b + c * c + d * d
        disc = math.sqrt(max(fro * fro - 4.0 * det * det, 0.0))
        smin = math.sqrt(max((fro - disc) / 2.0, 0.0))
        if not smin >= worst and worst == worst:
            worst = smin
        out_sign[k] = 1.0 if det > 0.0 else (-1.0 if det < 0.0 else 0.0 * det)
    return worst


@jit
def quick_newton(ji, jf, li, lf, zidx, det_sign, s, par, kw, f, jac, sign):
    """Newton on z in place from s (u set), as :func:`hybrid_pin.assembly.quick.quick_newton`
    with the det-sign branch monitor; par = (tol, polish_tol, singular_tol, max_residual,
    iters, out: max |f| at the returned state). Returns (status, σ_min); f, J of s in f, jac
    when CLOSED."""
    tol, polish_tol, singular_tol, max_residual = par[0], par[1], par[2], par[3]
    n = zidx.shape[0]
    dz = np.empty(n)
    scratch = np.empty((n, n + 1))
    blk = np.empty((12, 6))
    full = False  # a loop whose rows do not imply closure: its full gap is checked too
    for k in range(li.shape[0]):
        full = full or li[k, 13] == 1
    polished = False
    for _ in range(int(par[4])):
        closure_rows(ji, jf, li, lf, s, kw, f, jac, blk)
        ff = 0.0
        err = 0.0
        for i in range(f.shape[0]):
            ff += f[i] * f[i]
        if not ff < polish_tol * polish_tol:
            for i in range(f.shape[0]):
                e = abs(f[i])
                if not e <= err:
                    err = e
            if tol > err >= polish_tol and not polished:
                polished = True
                if not solve_z(jac, zidx, f, dz, scratch):
                    return FAILED, math.nan
                for i in range(n):
                    s[zidx[i]] -= dz[i]
                continue
        if err < tol and full and not full_gap(li, lf, kw)[1] < tol:
            return FAILED, math.nan  # rows closed, full gap open (another branch)
        if err < tol:
            worst = block_sigma(li, jac, sign)
            if not worst >= singular_tol:
                return UNDECIDED, worst
            for k in range(sign.shape[0]):
                if sign[k] != det_sign[k]:
                    return UNDECIDED, worst
            err = 0.0
            for i in range(f.shape[0]):
                err = max(err, abs(f[i]))
            par[5] = err  # max |f| at the returned state
            return CLOSED, worst
        if not err <= max_residual:
            return FAILED, math.nan
        if not solve_z(jac, zidx, f, dz, scratch):
            return FAILED, math.nan
        for i in range(n):
            s[zidx[i]] -= dz[i]
    return FAILED, math.nan


@jit
def closure_drift(ji, li, lf, ds, kw, gamma):
    """γ = J̇ ṡ of all loops at the state whose kinematics are in kw: per loop
    P [R_Cᵀ (a_succ - a_pred); R_Cᵀ (α_succ - α_pred)] (the angular rows for a 6d loop), from
    the classical accelerations of the two copies of the cut point with s̈ = 0."""
    nj = ji.shape[0]
    for i in range(15, 27):
        kw[0, i] = 0.0
    for j in range(1, nj):
        p, qd = ji[j, 0], ds[ji[j, 2]]
        a0, a1, a2 = kw[j, 12], kw[j, 13], kw[j, 14]
        if ji[j, 1] == 0:
            o0, o1, o2 = kw[j, 9], kw[j, 10], kw[j, 11]
            w0, w1, w2 = a0 * qd, a1 * qd, a2 * qd
            v0, v1, v2 = (o1 * a2 - o2 * a1) * qd, (o2 * a0 - o0 * a2) * qd, (o0 * a1 - o1 * a0) * qd
        else:
            w0, w1, w2 = 0.0, 0.0, 0.0
            v0, v1, v2 = a0 * qd, a1 * qd, a2 * qd
        om0, om1, om2 = kw[p, 15] + w0, kw[p, 16] + w1, kw[p, 17] + w2
        ve0, ve1, ve2 = kw[p, 18] + v0, kw[p, 19] + v1, kw[p, 20] + v2
        kw[j, 15], kw[j, 16], kw[j, 17] = om0, om1, om2
        kw[j, 18], kw[j, 19], kw[j, 20] = ve0, ve1, ve2
        # (ω, v) × (sω, sv) = (ω × sω, ω × sv + v × sω)
        kw[j, 21] = kw[p, 21] + om1 * w2 - om2 * w1
        kw[j, 22] = kw[p, 22] + om2 * w0 - om0 * w2
        kw[j, 23] = kw[p, 23] + om0 * w1 - om1 * w0
        kw[j, 24] = kw[p, 24] + om1 * v2 - om2 * v1 + ve1 * w2 - ve2 * w1
        kw[j, 25] = kw[p, 25] + om2 * v0 - om0 * v2 + ve2 * w0 - ve0 * w2
        kw[j, 26] = kw[p, 26] + om0 * v1 - om1 * v0 + ve0 * w1 - ve1 * w0
    blk = np.empty((12, 6))  # (views laid out as closure_rows' own: one compile of the parts)
    pp, ps, rc = blk[6, :3], blk[6, 3:], blk[7:10, :3]
    acc = np.empty((2, 6))
    for k in range(li.shape[0]):
        _loop_blocks(kw, li, lf, k, blk, pp, ps, rc)
        for side in range(2):
            j = li[k, side]
            x0, x1, x2 = (ps[0], ps[1], ps[2]) if side == 1 else (pp[0], pp[1], pp[2])
            om0, om1, om2 = kw[j, 15], kw[j, 16], kw[j, 17]
            al0, al1, al2 = kw[j, 21], kw[j, 22], kw[j, 23]
            vp0 = kw[j, 18] + om1 * x2 - om2 * x1
            vp1 = kw[j, 19] + om2 * x0 - om0 * x2
            vp2 = kw[j, 20] + om0 * x1 - om1 * x0
            acc[side, 0] = kw[j, 24] + al1 * x2 - al2 * x1 + om1 * vp2 - om2 * vp1
            acc[side, 1] = kw[j, 25] + al2 * x0 - al0 * x2 + om2 * vp0 - om0 * vp2
            acc[side, 2] = kw[j, 26] + al0 * x1 - al1 * x0 + om0 * vp1 - om1 * vp0
            acc[side, 3], acc[side, 4], acc[side, 5] = al0, al1, al2  # (zero for the world)
        r0 = li[k, 3]
        d0, d1, d2 = acc[1, 0] - acc[0, 0], acc[1, 1] - acc[0, 1], acc[1, 2] - acc[0, 2]
        e0, e1, e2 = acc[1, 3] - acc[0, 3], acc[1, 4] - acc[0, 4], acc[1, 5] - acc[0, 5]
        six = li[k, 12] == 1
        for r in range(li[k, 2]):
            g = blk[r, 0] * d0 + blk[r, 1] * d1 + blk[r, 2] * d2
            if six:  # the angular rows: R_Cᵀ (α_succ - α_pred)
                g += blk[r, 3] * e0 + blk[r, 4] * e1 + blk[r, 5] * e2
            gamma[r0 + r] = g
