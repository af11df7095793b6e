"""The entry points of the compiled kernel: one call per per-state request.

Calling compiled code from Python costs about 0.1 µs per argument, so each request is one call:
:func:`rows` (f and J at a state), :func:`at_state` (f, J, σ_min, R, H and, with ṡ, J ṡ, γ
and Ṙu̇ at a state given by the caller), :func:`lift` (ṡ, γ, Ṙu̇, s̈ at the state of the last
call), :func:`quick` (the quick Newton from a start) and :func:`step`, a whole warm
step of :class:`hybrid_pin.assembly.TrajectoryStepper` (its predictor, the quick Newton with
the branch monitor, R and H, and with u̇ given the lift and the predictor's record of Ṙu̇,
``note_drift``). R, H and Ṙu̇ come from one block solve with J_z
(:func:`~.compiled_linalg.block_solve`: :func:`maps`, :func:`r_map`, :func:`rdot`, also the
walk's over N states). The model arrays (``ji``, ``jf``, ``li``, ``lf``) and the work array
``kw`` are described in :mod:`hybrid_pin.kernels.compiled_math`; ``ix`` is the z indices then
the u indices, ``sg`` (2, m) the calibrated det signs and the signs of the last check, ``bl``
the block layout of J_z (:func:`hybrid_pin.kernels.compiled.block_layout`).

The stepper's state array ``st`` (float64, layout :data:`ST`): its flags and scalars, the quick
Newton's parameters, the predictor's coefficients (n + 2) and the last u̇ (n).
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.kernels import compiled_math as cm
from hybrid_pin.kernels.compiled_math import CLOSED, FAILED, REFUSED, UNDECIDED, jit

__all__ = ["ST", "ST_PAR", "ST_COEF", "st_size", "pack_model", "stepper_arrays", "rows", "lift",
           "quick", "step", "at_state", "maps", "r_map", "rdot", "predict",
           "CLOSED", "FAILED", "UNDECIDED", "REFUSED"]

#: the stepper's flags and scalars in ``st`` (flags are 1.0 / 0.0)
ST = {"rdot_ok": 0, "du_sq": 1, "before_ok": 2, "before_pending": 3, "h_before": 4, "h": 5,
      "taylor": 6, "taylor_max": 7, "sigma": 8}
#: first index of the quick Newton's parameters (tol, polish_tol, singular_tol, max_residual,
#: iters, then its output max |f|) in ``st``, and of the predictor's coefficients (then u̇
#: from ST_COEF + n + 2)
ST_PAR, ST_COEF = 9, 15


def st_size(n: int) -> int:
    """Length of the stepper's state array for n actuated coordinates."""
    return ST_COEF + 2 * n + 2


@jit
def rows(ji, jf, li, lf, q, kw, f, jac):
    """f and J at q (the kinematics of q kept in kw)."""
    cm.closure_rows(ji, jf, li, lf, q, kw, f, jac, np.empty((12, 6)))


@jit
def lift(ji, li, lf, bl, ix, kw, jac, rmap, du, ddu, lw):
    """At the state of the last call (J in jac), lw rows: ṡ = R u̇, Ṙu̇ = [0; -J_z⁻¹ γ],
    s̈ = R ü + Ṙu̇ (ddu not empty), γ (first nc entries)."""
    nq, n = rmap.shape[0], du.shape[0]
    nc = jac.shape[0]
    for i in range(nq):
        acc = 0.0
        for k in range(n):
            acc += rmap[i, k] * du[k]
        lw[0, i] = acc
    cm.closure_drift(ji, li, lf, lw[0], kw, lw[3, :nc])
    rdot(bl, ix, jac, lw[3, :nc], lw[1])
    if ddu.shape[0] == n:
        for i in range(nq):
            acc = lw[1, i]
            for k in range(n):
                acc += rmap[i, k] * ddu[k]
            lw[2, i] = acc


@jit
def predict(prev, cols, coef, ncol, s):
    """The predictor s = prev + Σ_k cols[:, k] coef[k] over the first ncol columns: the one
    form of it (the stepper's: [R | Ṙu̇ | Ṙu̇ before] with [Δu, Taylor coefficients]; the
    walk's: R with Δu)."""
    for i in range(prev.shape[0]):
        acc = 0.0
        for k in range(ncol):
            acc += cols[i, k] * coef[k]
        s[i] = prev[i] + acc


@jit
def rdot(bl, ix, jac, gamma, out):
    """Ṙu̇ = [0; -J_z⁻¹ γ] into out (nv,) (:func:`~.compiled_linalg.block_solve`: the one
    form of it, one state or N); False if a diagonal block of J_z is singular."""
    nc = gamma.shape[0]
    ok = cm.block_solve(bl, jac, gamma.reshape((nc, 1)), out.reshape((out.shape[0], 1)))
    for i in range(nc):  # (solved with γ: the sign after)
        out[ix[i]] = -out[ix[i]]
    for a in range(ix.shape[0] - nc):
        out[ix[nc + a]] = 0.0
    return ok


@jit
def r_map(bl, ix, jac, rmap):
    """R = [E; -J_z⁻¹ J_u] into rmap (nv, n), the rows of u exactly E
    (:func:`~.compiled_linalg.block_solve`: the one form of it, one state or N); False if a
    diagonal block of J_z is singular."""
    nc, n = jac.shape[0], rmap.shape[1]
    rhs = np.empty((nc, n))
    for r in range(nc):
        for a in range(n):
            rhs[r, a] = -jac[r, ix[nc + a]]
    if not cm.block_solve(bl, jac, rhs, rmap):
        return False
    for a in range(n):
        for b in range(n):
            rmap[ix[nc + a], b] = 1.0 if a == b else 0.0
    return True


@jit
def maps(bl, ix, jac, rmap, hmap):
    """R (:func:`r_map`) and H = [0; J_z⁻¹] into rmap and hmap (nv, nc), by the one block
    solve; False if a diagonal block of J_z is singular."""
    nc = jac.shape[0]
    eye = np.zeros((nc, nc))
    for r in range(nc):
        eye[r, r] = 1.0
    if not cm.block_solve(bl, jac, eye, hmap):
        return False
    for a in range(ix.shape[0] - nc):
        for r in range(nc):
            hmap[ix[nc + a], r] = 0.0
    return r_map(bl, ix, jac, rmap)


@jit
def quick(ib, fb, s, u, par, f, jac):
    """The quick Newton in place on s (u set there, or from u when not empty): (status, σ_min);
    the model arrays packed in ib, fb (:func:`pack_model`)."""
    ji, jf, li, lf, ix, sg, kw, _ = _model(ib, fb, s.shape[0])
    nz = f.shape[0]
    for i in range(u.shape[0]):
        s[ix[nz + i]] = u[i]
    return cm.quick_newton(ji, jf, li, lf, ix[:nz], sg[0], s, par, kw, f, jac, sg[1])


@jit
def _inputs_ok(prev, u, du, ddu, lim):
    """Every entry of prev, u, du, ddu finite and u within lim ((2, n), or (2, 0): none)."""
    acc = 0.0
    for i in range(prev.shape[0]):
        acc += prev[i] * 0.0
    for arr in (u, du, ddu):
        for i in range(arr.shape[0]):
            acc += arr[i] * 0.0
    if acc != 0.0:  # (x * 0 is NaN for an inf or a NaN entry)
        return False
    if lim.shape[1] == u.shape[0]:
        for i in range(u.shape[0]):
            if not lim[0, i] <= u[i] <= lim[1, i]:
                return False
    return True


def pack_model(ji: np.ndarray, jf: np.ndarray, li: np.ndarray, lf: np.ndarray, ix: np.ndarray,
               sg: np.ndarray, kw: np.ndarray, bl: np.ndarray) -> tuple[np.ndarray, ...]:
    """The compiled kernel's arrays packed for :func:`step` (calling compiled code costs per
    argument): (ib, fb, ji, jf, li, lf, ix, sg, kw, bl), ib = [nj, m, ji, li, ix, G, width of
    bl, bl] (int64) and fb = [jf, lf, sg, kw] (float64) flat, the eight arrays C-contiguous
    views of them."""
    nj, m = ji.shape[0], li.shape[0]
    ib = np.concatenate([[nj, m], ji.ravel(), li.ravel(), ix, list(bl.shape),
                         bl.ravel()]).astype(np.int64)
    fb = np.concatenate([jf.ravel(), lf.ravel(), sg.ravel(), kw.ravel()])
    ends = np.cumsum([2, 3 * nj, 14 * m, ix.shape[0], 15 * nj, 60 * m, 2 * m, 27 * nj])
    return (ib, fb, ib[ends[0]:ends[1]].reshape(nj, 3), fb[:ends[4] - ends[3]].reshape(nj, 15),
            ib[ends[1]:ends[2]].reshape(m, 14),
            fb[ends[4] - ends[3]:ends[5] - ends[3]].reshape(m, 60), ib[ends[2]:ends[3]],
            fb[ends[5] - ends[3]:ends[6] - ends[3]].reshape(2, m),
            fb[ends[6] - ends[3]:].reshape(nj, 27), ib[ends[3] + 2:].reshape(bl.shape))


def stepper_arrays(nq: int, n: int, nc: int) -> tuple[np.ndarray, ...]:
    """A stepper's arrays packed for :func:`step`: (work, st, pred, hmap), work =
    [st, pred, hmap] flat (zeros), st (st_size(n),), pred (nq, n + 2) and hmap (nq, nc) its
    C-contiguous views."""
    ns, npr = st_size(n), nq * (n + 2)
    work = np.zeros(ns + npr + nq * nc)
    return (work, work[:ns], work[ns:ns + npr].reshape(nq, n + 2),
            work[ns + npr:].reshape(nq, nc))


@jit
def _model(ib, fb, nq):
    """The arrays of :func:`pack_model` from its flat buffers: (ji, jf, li, lf, ix, sg, kw,
    bl)."""
    nj, m = ib[0], ib[1]
    a, b = 2 + 3 * nj, 2 + 3 * nj + 14 * m
    c, d, e = 15 * nj, 15 * nj + 60 * m, 15 * nj + 62 * m
    g, w = ib[b + nq], ib[b + nq + 1]
    return (ib[2:a].reshape((nj, 3)), fb[:c].reshape((nj, 15)), ib[a:b].reshape((m, 14)),
            fb[c:d].reshape((m, 60)), ib[b:b + nq], fb[d:e].reshape((2, m)),
            fb[e:e + 27 * nj].reshape((nj, 27)), ib[b + nq + 2:b + nq + 2 + g * w].reshape((g, w)))


@jit
def _stepper(work, nq, n, nc):
    """The arrays of :func:`stepper_arrays` from its flat buffer: (st, pred, hmap)."""
    ns, npr = ST_COEF + 2 * n + 2, nq * (n + 2)
    return (work[:ns], work[ns:ns + npr].reshape((nq, n + 2)),
            work[ns + npr:ns + npr + nq * nc].reshape((nq, nc)))


@jit
def step(ib, fb, work, jac, f, prev, prev_u, u, s, du, ddu, lw, lim):
    """One warm step from (prev, prev_u) to u into s (see the module docstring); with u̇
    (du not empty) also the lift into lw and the record of u̇, Ṙu̇ for the next predictor.
    Returns the quick Newton's status; the stepper's maps and flags change only when CLOSED
    (but for the Taylor flag st[6], cleared first). The model arrays come packed in ib, fb
    (:func:`pack_model`), the stepper's st, pred, hmap in work (:func:`stepper_arrays`): fewer
    arguments, a cheaper call. First the inputs are checked: REFUSED (nothing else changed)
    when prev, u, u̇ or ü has an entry that is not finite, or u lies outside ``lim`` ((2, n)
    lower and upper; (2, 0): none)."""
    n, nq, nc = u.shape[0], prev.shape[0], f.shape[0]
    ji, jf, li, lf, ix, sg, kw, bl = _model(ib, fb, nq)
    st, pred, hmap = _stepper(work, nq, n, nc)
    st[6] = 0.0
    if not _inputs_ok(prev, u, du, ddu, lim):
        return REFUSED
    coef = st[ST_COEF:ST_COEF + n + 2]
    du_prev = st[ST_COEF + n + 2:ST_COEF + 2 * n + 2]
    sq = 0.0
    for i in range(n):
        coef[i] = u[i] - prev_u[i]
        sq += coef[i] * coef[i]
    tmax = st[7]
    taylor = st[0] > 0.5 and st[1] > 0.0 and sq <= tmax * tmax
    ncol, h = n, 0.0
    if taylor:
        hd = 0.0
        for i in range(n):
            hd += coef[i] * du_prev[i]
        h = hd / st[1]
        hb = st[4]
        c3 = 0.0
        if st[2] > 0.5 and hb != 0.0 and abs(h) <= 4.0 * abs(hb):
            c3 = h * h * h / (6.0 * hb)
        coef[n] = 0.5 * h * h + c3
        coef[n + 1] = -c3
        ncol = n + 2
    predict(prev, pred, coef, ncol, s)
    for i in range(n):
        s[ix[nc + i]] = u[i]
    status, sigma = cm.quick_newton(ji, jf, li, lf, ix[:nc], sg[0], s, st[9:15], kw, f,
                                    jac, sg[1])
    if status != CLOSED:
        return status
    if not maps(bl, ix, jac, pred[:, :n], hmap):
        return FAILED
    st[8] = sigma
    st[3] = 1.0 if taylor else 0.0  # Ṙu̇ of the state left becomes "before" at the next record
    st[4] = h
    st[5], st[6] = h, st[3]
    st[0] = st[2] = 0.0
    if du.shape[0] == n:
        lift(ji, li, lf, bl, ix, kw, jac, pred[:, :n], du, ddu, lw)
        if st[3] > 0.5:  # note_drift: the previous record becomes the state before
            for i in range(nq):
                pred[i, n + 1] = pred[i, n]
            st[2], st[3] = 1.0, 0.0
        sq = 0.0
        for i in range(nq):
            pred[i, n] = lw[1, i]
        for i in range(n):
            du_prev[i] = du[i]
            sq += du[i] * du[i]
        st[1], st[0] = sq, 1.0
    return CLOSED


@jit
def at_state(ji, jf, li, lf, bl, ix, monitor, sg, kw, s, ds, f, jac, rmap, hmap, lw):
    """At a state given by the caller: f and J (into f, jac), σ_min and the det signs of the
    2x2 blocks (sg[1]; with ``monitor``, else NaN), R and H, and with ṡ (ds not empty) J ṡ
    (lw[4], first nc entries), γ (lw[3]) and Ṙu̇ (lw[1]). Returns (σ_min, J_z regular)."""
    nc = f.shape[0]
    cm.closure_rows(ji, jf, li, lf, s, kw, f, jac, np.empty((12, 6)))
    sigma = cm.block_sigma(li, jac, sg[1]) if monitor else np.nan
    if not maps(bl, ix, jac, rmap, hmap):
        return sigma, False
    nv = jac.shape[1]
    if ds.shape[0] == nv:
        for r in range(nc):
            acc = 0.0
            for i in range(nv):
                acc += jac[r, i] * ds[i]
            lw[4, r] = acc
        cm.closure_drift(ji, li, lf, ds, kw, lw[3, :nc])
        rdot(bl, ix, jac, lw[3, :nc], lw[1])
    return sigma, True


@jit
def at_state_checked(ib, fb, monitor, s, ds, f, jac, rmap, hmap, lw, out):
    """:func:`at_state` with ṡ for a caller that checked only the types and shapes: False,
    nothing evaluated, when s or ṡ has an entry that is not finite; else out = (σ_min, A
    regular, max |f|, max |J ṡ|, max |ṡ|) for the caller's checks, and True. The model arrays
    come packed in ib, fb (:func:`pack_model`: fewer arguments, a cheaper call)."""
    ji, jf, li, lf, ix, sg, kw, bl = _model(ib, fb, s.shape[0])
    acc = 0.0
    for i in range(s.shape[0]):
        acc += s[i] * 0.0 + ds[i] * 0.0
    if acc != 0.0:  # (x * 0 is NaN for an inf or a NaN entry)
        return False
    sigma, regular = at_state(ji, jf, li, lf, bl, ix, monitor, sg, kw, s, ds, f, jac, rmap,
                              hmap, lw)
    fmax, jmax, dmax = 0.0, 0.0, 0.0
    for r in range(f.shape[0]):
        fmax = max(fmax, abs(f[r]))
        jmax = max(jmax, abs(lw[4, r]))
    for i in range(ds.shape[0]):
        dmax = max(dmax, abs(ds[i]))
    out[0], out[1], out[2], out[3], out[4] = sigma, 1.0 if regular else 0.0, fmax, jmax, dmax
    return True
