"""Small dense linear algebra of the compiled engine (numba): the inverse of A = [J; S_u], the
Newton solve with J_z and the logarithm of a rotation, each in plain loops over small arrays
(:mod:`hybrid_pin.kernels.compiled_math` and :mod:`.compiled_calls` call them)."""

from __future__ import annotations

import math

from hybrid_pin.kernels.compiled_cache import jit

__all__ = ["log3", "pivot", "solve_z", "invert"]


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
def solve_z(jac, zidx, f, dz, a):
    """dz = J_z⁻¹ f by Gaussian elimination with partial pivoting (a: (nz, nz+1) scratch);
    False if J_z is singular."""
    n = zidx.shape[0]
    for i in range(n):
        for k in range(n):
            a[i, k] = jac[i, zidx[k]]
        a[i, n] = f[i]
    for c in range(n):
        piv = pivot(a, c, n)
        if piv < 0:
            return False
        if piv != c:
            for k in range(n + 1):
                a[c, k], a[piv, k] = a[piv, k], a[c, k]
        for i in range(c + 1, n):
            m = a[i, c] / a[c, c]
            if m != 0.0:
                for k in range(c, n + 1):
                    a[i, k] -= m * a[c, k]
    for i in range(n - 1, -1, -1):
        v = a[i, n]
        for k in range(i + 1, n):
            v -= a[i, k] * dz[k]
        dz[i] = v / a[i, i]
    return True


@jit
def invert(amat, out):
    """out = A⁻¹ by Gauss-Jordan elimination with partial pivoting; False if singular."""
    n = amat.shape[0]
    a = amat.copy()
    for i in range(n):
        for k in range(n):
            out[i, k] = 1.0 if i == k else 0.0
    for c in range(n):
        piv = pivot(a, c, n)
        if piv < 0:
            return False
        if piv != c:
            for k in range(n):
                a[c, k], a[piv, k] = a[piv, k], a[c, k]
                out[c, k], out[piv, k] = out[piv, k], out[c, k]
        d = 1.0 / a[c, c]
        for k in range(n):
            a[c, k] *= d
            out[c, k] *= d
        for i in range(n):
            if i != c:
                m = a[i, c]
                if m != 0.0:
                    for k in range(n):
                        a[i, k] -= m * a[c, k]
                        out[i, k] -= m * out[c, k]
    return True
