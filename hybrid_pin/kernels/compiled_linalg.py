"""Small dense linear algebra of the compiled engine (numba): the block solve with J_z (R, H and
Ṙu̇), the Newton solve with J_z and the logarithm of a rotation, each in plain loops over small arrays
(:mod:`hybrid_pin.kernels.compiled_math` and :mod:`.compiled_calls` call them)."""

from __future__ import annotations

import math

import numpy as np

from hybrid_pin.kernels.compiled_cache import jit

__all__ = ["log3", "pivot", "gauss", "solve_z", "block_solve"]


@jit
def log3(r, out):
    """out = log(r) [rad], the rotation vector of the 3x3 rotation r (as ``pin.log3``): the
    angle from atan2(|w|, (tr r - 1)/2), w the axial vector of (r - rᵀ)/2, and the axis from
    w, or near π from the symmetric part (r + rᵀ)/2 = cos θ I + (1 - cos θ) n nᵀ."""
    c = 0.5 * (r[0, 0] + r[1, 1] + r[2, 2] - 1.0)
    w0, w1, w2 = 0.5 * (r[2, 1] - r[1, 2]), 0.5 * (r[0, 2] - r[2, 0]), 0.5 * (r[1, 0] - r[0, 1])
    sn = math.sqrt(w0 * w0 + w1 * w1 + w2 * w2)
    theta = math.atan2(sn, c)
    if c > -0.99:
        t2 = theta * theta  # θ / sin θ, its series below 1e-4 rad
        k = 1.0 + t2 / 6.0 + 7.0 * t2 * t2 / 360.0 if theta < 1e-4 else theta / sn
        out[0], out[1], out[2] = k * w0, k * w1, k * w2
        return
    d = 1.0 - c
    i = 0
    for j in range(1, 3):
        if r[j, j] > r[i, i]:
            i = j
    ni = math.sqrt(max((r[i, i] - c) / d, 0.0))
    for j in range(3):
        out[j] = ni if j == i else (r[i, j] + r[j, i]) / (2.0 * d * ni)
    if out[0] * w0 + out[1] * w1 + out[2] * w2 < 0.0:
        theta = -theta
    for j in range(3):
        out[j] *= theta


@jit
def pivot(a, c, n):
    """Row of the largest |a[i, c]| for i ≥ c (partial pivoting), -1 if it is not > 0 (or NaN)."""
    piv, best = c, abs(a[c, c])
    for i in range(c + 1, n):
        if abs(a[i, c]) > best:
            piv, best = i, abs(a[i, c])
    return piv if best > 0.0 else -1


@jit
def gauss(a, r, w):
    """In place on the augmented a[:r, :r + w] = [A | B]: Gaussian elimination with partial
    pivoting, then back substitution, leaving X = A⁻¹ B in a[:r, r:r + w]; False if A is
    singular (a pivot that is not > 0, or NaN). The one dense solve of the engine."""
    for c in range(r):
        piv = pivot(a, c, r)
        if piv < 0:
            return False
        if piv != c:
            for k in range(r + w):
                a[c, k], a[piv, k] = a[piv, k], a[c, k]
        for i in range(c + 1, r):
            m = a[i, c] / a[c, c]
            if m != 0.0:
                for k in range(c, r + w):
                    a[i, k] -= m * a[c, k]
    for c in range(w):
        for i in range(r - 1, -1, -1):
            v = a[i, r + c]
            for k in range(i + 1, r):
                v -= a[i, k] * a[k, r + c]
            a[i, r + c] = v / a[i, i]
    return True


@jit
def solve_z(jac, zidx, f, dz, a):
    """dz = J_z⁻¹ f (:func:`gauss`; a: (nz, nz+1) scratch); False if J_z is singular."""
    n = zidx.shape[0]
    for i in range(n):
        for k in range(n):
            a[i, k] = jac[i, zidx[k]]
        a[i, n] = f[i]
    if not gauss(a, n, 1):
        return False
    for i in range(n):
        dz[i] = a[i, n]
    return True


@jit
def block_solve(bl, jac, rhs, out):
    """out[z] = J_z⁻¹ rhs (rhs (nc, w); only the z rows of out (nv, w) are written) by block
    forward substitution, group after group of ``bl`` in solve order
    (:func:`~hybrid_pin.kernels.compiled.block_layout`: a loop of a block-triangular J_z, or
    all the coupled loops as one block): per group b = rhs[rows] - J[rows, others] out[others],
    then the group's dense block solved by :func:`gauss` (a 2x2 block by Cramer's rule).
    ``others`` are the z on the group's cycles solved by earlier groups (the only other
    columns of its rows that are not zero: a rigid motion of a whole loop leaves its f
    unchanged). False when a diagonal block is singular (a pivot that is not > 0, or NaN).
    The one solve with J_z of R, H and Ṙu̇."""
    w = rhs.shape[1]
    wmax = bl[0, 2] if bl.shape[0] else 0
    a = np.empty((wmax, wmax + w))
    for g in range(bl.shape[0]):
        r, o, width = bl[g, 0], bl[g, 1], bl[g, 2]
        for i in range(r):
            row = bl[g, 3 + i]
            for j in range(r):
                a[i, j] = jac[row, bl[g, 3 + width + j]]
            for c in range(w):
                v = rhs[row, c]
                for t in range(o):
                    q = bl[g, 3 + 2 * width + t]
                    v -= jac[row, q] * out[q, c]
                a[i, r + c] = v
        if r == 2:  # (a loop's 2x2 block, the usual case: Cramer's rule)
            det = a[0, 0] * a[1, 1] - a[0, 1] * a[1, 0]
            if not det != 0.0:
                return False
            c0, c1 = bl[g, 3 + width], bl[g, 4 + width]
            for c in range(w):
                b0, b1 = a[0, 2 + c], a[1, 2 + c]
                out[c0, c] = (a[1, 1] * b0 - a[0, 1] * b1) / det
                out[c1, c] = (a[0, 0] * b1 - a[1, 0] * b0) / det
            continue
        if not gauss(a, r, w):
            return False
        for i in range(r):
            for c in range(w):
                out[bl[g, 3 + width + i], c] = a[i, r + c]
    return True
