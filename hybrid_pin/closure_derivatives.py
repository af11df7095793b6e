"""Second-order kinematics of the closure rows: ∂(J ṡ)/∂s, ∂(J s̈ + γ)/∂s and ∂γ/∂ṡ.

The companion of :mod:`hybrid_pin.closures` (same rows, same kinds; symbols there and in
:mod:`hybrid_pin.reduction.derivatives`): the rows of a loop are ``P R_Cᵀ (p_succ - p_pred)``
(``point``) and, for ``6d``, ``P [·; R_Cᵀ (ω_succ - ω_pred)]`` at the velocity level. From
the LOCAL frame derivatives of the two closure frames (those of Pinocchio's
``getFrameAccelerationDerivatives``: the exact derivatives of the LOCAL frame velocity and
spatial acceleration, and the LOCAL Jacobian J_L; computed here by
:func:`local_frame_derivatives` from the world kinematics Pinocchio's derivative pass leaves in
its data, one compiled call for all frames), with Q = R_Cᵀ R_succ (C is the predecessor's
closure frame) and x a LOCAL vector of each frame (linear velocity of the origin, its
classical acceleration a + ω × v, angular velocity or acceleration), the row quantity is
y = Q x_succ - x_pred and

    ∂y/∂s = Q ∂x_succ/∂s - ∂x_pred/∂s - [Q x_succ]× J_rel,   J_rel = R_Cᵀ (J_ω,succ - J_ω,pred)

(the last term: R_C turns with the predecessor, x_succ with the successor). The frame's LOCAL
velocity is J_L ṡ and its spatial acceleration J_L s̈ + ½ (∂a/∂ṡ) ṡ (the drift is quadratic
in ṡ). Every closure kind of the package (planar and spatial point loops, 6d welds) is served:
a point loop's rows are padded with zero angular columns.

:func:`closure_row_derivatives` is the one implementation of this algebra and
:func:`local_frame_derivatives` of the frames' derivatives (compiled with numba; plain Python
with ``HYBRID_PIN_COMPILED=0``); Pinocchio's own ``getFrameAccelerationDerivatives`` is the
tests' oracle.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np
import pinocchio as pin

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.compiled_math import jit

__all__ = ["skew", "element_view", "ClosureFrames",
           "closure_row_derivatives", "compute_closure_derivatives"]

#: the ``pin.Data`` objects whose views of the world kinematics a :class:`ClosureFrames` keeps
#: (the dynamics' own and the payload copies a controller alternates between)
VIEWS_KEPT = 8


def skew(x: np.ndarray) -> np.ndarray:
    """[x]×, the (3, 3) matrix of x × ·."""
    return np.array([[0.0, -x[2], x[1]], [x[2], 0.0, -x[0]], [-x[1], x[0], 0.0]])


def element_view(elements, attr: str, count: int, used: Iterable[int] | None = None
                 ) -> np.ndarray | None:
    """One (count, ...) numpy view of the arrays ``getattr(elements[i], attr)`` of a Pinocchio
    vector (``data.oMf`` and ``rotation``, a ``StdVec_Force`` and ``vector``), so one numpy or
    compiled call reads or writes them all without a Python→Pinocchio crossing per element.

    Pinocchio's std::vector keeps its elements at one stride, and each element's array is a
    view of it; the view is made only when every element's array is found at that stride with
    the first one's strides (checked here element by element: all of them, or with ``used``
    the first, second and last and those the caller will read or write), else None (the caller
    then copies element by element). The view aliases the vector's memory: the caller keeps
    the vector's owner (the ``pin.Data``, the force vector) alive and never resizes the vector.

    Args:
        elements: the Pinocchio vector (indexable, ``count`` elements).
        attr: the name of each element's numpy array.
        count: the number of elements.
        used: the indices the caller will use (fewer crossings to check), or None for all.
    """
    first = getattr(elements[0], attr)
    base = first.ctypes.data
    stride = getattr(elements[1], attr).ctypes.data - base if count > 1 else first.nbytes
    if stride <= 0 or not first.flags.writeable:
        return None
    checked = range(count) if used is None else sorted({0, min(1, count - 1), count - 1,
                                                          *(int(i) for i in used)})
    for i in checked:
        a = getattr(elements[i], attr)
        if a.ctypes.data != base + i * stride or a.strides != first.strides \
                or a.shape != first.shape:
            return None
    return np.lib.stride_tricks.as_strided(first, shape=(count, *first.shape),
                                           strides=(stride, *first.strides))


class ClosureFrames:
    """Buffers of the closure frames' derivatives of one robot (pred at 2k, succ at 2k + 1).

    Args:
        robot: the hybrid model (its loops, rows and number of rows).
    """

    def __init__(self, robot) -> None:
        nv, m, nc = robot.model.nv, len(robot.loops), robot.n_constraints
        self.frames = [f for lp in robot.loops for f in (lp.pred_frame, lp.succ_frame)]
        #: per frame, LOCAL ∂v/∂s, ∂a/∂s, ∂a/∂ṡ and J_L, (4, 2m, 6, nv): one array for the
        #: compiled calls (each array argument costs its dispatch ~0.1 μs), views below
        self.fd = np.zeros((4, 2 * m, 6, nv))
        self.vdq, self.adq, self.adv, self.jac = self.fd[0], self.fd[1], self.fd[2], self.fd[3]
        self.rot, self.pos = np.zeros((2 * m, 3, 3)), np.zeros((2 * m, 3))  # world R_f, origins
        self.rows6 = np.zeros((nc, 6))  # the rows P, a point loop's padded with zeros
        #: per loop: first row, number of rows, number of columns c, then the c velocity
        #: indices its two frames depend on (their supports' joints, ascending), -1 padded:
        #: every other column of its rows' B, A, Gv and J_rel is zero
        self.loop_rows = np.full((m, 3 + nv), -1, dtype=np.int64)
        model = robot.model
        self.bag = np.zeros((3, nc, nv))  # B, A, Gv (views below)
        self.B, self.A, self.Gv = self.bag[0], self.bag[1], self.bag[2]
        self.Q, self.j_rel = np.zeros((m, 3, 3)), np.zeros((m, 3, nv))
        for j in range(1, model.njoints):  # (the formulas of local_frame_derivatives: 1-DoF)
            if model.joints[j].nv != 1:
                raise HybridPinError(f"joint {model.names[j]!r} has {model.joints[j].nv} "
                                     "velocity coordinates; the closure derivatives take "
                                     "revolute and prismatic joints (1 each)")
        placed = [model.frames[f] for f in self.frames]
        self.parents = np.array([f.parentJoint for f in placed], dtype=np.int64)
        self.jmf_rot = np.array([f.placement.rotation for f in placed]).reshape(-1, 3, 3)
        self.jmf_trans = np.array([f.placement.translation for f in placed]).reshape(-1, 3)
        self.idx_v = np.array([0] + [model.joints[j].idx_v for j in range(1, model.njoints)],
                              dtype=np.int64)
        #: per frame, the joints supporting it (root first, the world left out), -1 padded
        self.support = np.full((2 * m, model.njoints), -1, dtype=np.int64)
        for i, f in enumerate(placed):
            sup = list(model.supports[f.parentJoint])[1:]
            self.support[i, :len(sup)] = sup
        for k, lp in enumerate(robot.loops):  # (the loop's columns: its two frames' supports)
            sl = lp.row_slice
            self.rows6[sl, :lp.rows.shape[1]] = lp.rows
            cols = sorted({int(self.idx_v[j]) for j in self.support[2 * k:2 * k + 2].ravel()
                           if j >= 0})
            self.loop_rows[k, :3] = (sl.start, sl.stop - sl.start, len(cols))
            self.loop_rows[k, 3:3 + len(cols)] = cols
        nj = model.njoints
        self.ov, self.oa = np.zeros((nj, 6)), np.zeros((nj, 6))
        self.o_rot, self.o_trans = np.zeros((nj, 3, 3)), np.zeros((nj, 3))
        #: id(data) -> (data, views of its ov, oa, oMi rotations, translations, or None)
        self.tree_views: dict[int, tuple[pin.Data, tuple | None]] = {}

    def world_kinematics(self, data: pin.Data) -> tuple:
        """(ov, oa, oMi rotations, oMi translations) of ``data``: views of its vectors
        (:func:`element_view`; kept for the last few ``data`` objects), else copies into this
        object's arrays."""
        entry = self.tree_views.get(id(data))
        if entry is None or entry[0] is not data:
            if len(self.tree_views) >= VIEWS_KEPT:
                self.tree_views.pop(next(iter(self.tree_views)))
            nj = self.ov.shape[0]
            views = (element_view(data.ov, "vector", nj), element_view(data.oa, "vector", nj),
                     element_view(data.oMi, "rotation", nj),
                     element_view(data.oMi, "translation", nj))
            entry = self.tree_views[id(data)] = (data, None if any(
                v is None for v in views) else views)
        if entry[1] is not None:
            return entry[1]
        for j in range(self.ov.shape[0]):
            self.ov[j], self.oa[j] = data.ov[j].vector, data.oa[j].vector
            self.o_rot[j], self.o_trans[j] = data.oMi[j].rotation, data.oMi[j].translation
        return self.ov, self.oa, self.o_rot, self.o_trans

    def gather(self, model: pin.Model, data: pin.Data, rotations: bool = True) -> None:
        """The closure frames' LOCAL velocity and acceleration derivatives and Jacobians
        (:func:`local_frame_derivatives`, and with ``rotations`` their rotations) into the
        buffers, from the world kinematics ``computeRNEADerivatives`` or
        ``computeForwardKinematicsDerivatives`` left in ``data`` (``J``, ``ov``, ``oa``,
        ``oMi``)."""
        ov, oa, o_rot, o_trans = self.world_kinematics(data)
        local_frame_derivatives(
            data.J, ov, oa, o_rot, o_trans, self.parents, self.jmf_rot, self.jmf_trans,
            self.support, self.idx_v, self.fd, self.rot, self.pos, rotations)


@jit
def local_frame_derivatives(jw, ov, oa, o_rot, o_trans, parents, jmf_rot, jmf_trans, support,
                            idx_v, fd, rot, pos, rotations):
    """Per closure frame f on joint b, the LOCAL derivatives of Pinocchio's
    ``getFrameAccelerationDerivatives`` from the world kinematics (motions [v; ω] at the world
    origin: S_k the column of joint k in ``jw`` = data.J, V_k = ov[k], A_k = oa[k]), for every
    joint k supporting b, with X_f the frame's placement: J_L e_k = X_f⁻¹ S_k,
    ∂v_L/∂q_k = X_f⁻¹ (V_k × S_k), ∂a_L/∂q̇_k = X_f⁻¹ (S_k × (V_b - 2 V_k)),
    ∂a_L/∂q_k = X_f⁻¹ (A_k × S_k + (V_b - V_k) × (S_k × V_k)) (revolute and prismatic
    joints; × the motion cross product). The frames' world origins into pos, and with
    ``rotations`` their rotations R_f into rot."""
    vdq, adq, adv, jac = fd[0], fd[1], fd[2], fd[3]
    m6, tw = np.empty((4, 6)), np.empty((3, 6))  # (rows filled in place: no temporaries)
    rf, pf = np.empty((3, 3)), np.empty(3)
    # S_k, V_k, A_k copied into rows of one C array: every _cross_to call then has one
    # signature (views of Pinocchio's arrays have other layouts: each one a compile more)
    sva = np.empty((3, 6))
    s_, vk, ak = sva[0], sva[1], sva[2]
    for i in range(parents.shape[0]):
        b = parents[i]
        for a in range(3):
            acc = o_trans[b, a]
            for c in range(3):
                acc += o_rot[b, a, c] * jmf_trans[i, c]
                rf[a, c] = o_rot[b, a, 0] * jmf_rot[i, 0, c] + o_rot[b, a, 1] * jmf_rot[i, 1, c] \
                    + o_rot[b, a, 2] * jmf_rot[i, 2, c]
            pf[a] = acc
            pos[i, a] = acc
        if rotations:
            for a in range(3):
                for c in range(3):
                    rot[i, a, c] = rf[a, c]
        vb = ov[b]  # (columns off the frame's support: zero since the buffers were made)
        for t in range(support.shape[1]):
            k = support[i, t]
            if k < 0:
                break
            col = idx_v[k]
            for a in range(6):
                s_[a], vk[a], ak[a] = jw[a, col], ov[k, a], oa[k, a]
            for a in range(6):  # tw: V_b - 2 V_k, V_b - V_k, then S_k × V_k
                m6[0, a], tw[0, a], tw[1, a] = s_[a], vb[a] - 2.0 * vk[a], vb[a] - vk[a]
            _cross_to(vk, s_, m6[1], 0.0)
            _cross_to(s_, tw[0], m6[2], 0.0)
            _cross_to(s_, vk, tw[2], 0.0)
            _cross_to(ak, s_, m6[3], 0.0)
            _cross_to(tw[1], tw[2], m6[3], 1.0)
            for blk in range(4):  # X_f⁻¹: ω_L = R_fᵀ ω, v_L = R_fᵀ (v + ω × p_f)
                w0, w1_, w2_ = m6[blk, 3], m6[blk, 4], m6[blk, 5]
                l0 = m6[blk, 0] + w1_ * pf[2] - w2_ * pf[1]
                l1 = m6[blk, 1] + w2_ * pf[0] - w0 * pf[2]
                l2 = m6[blk, 2] + w0 * pf[1] - w1_ * pf[0]
                out = jac[i] if blk == 0 else (vdq[i] if blk == 1 else (adv[i] if blk == 2
                                                                        else adq[i]))
                for a in range(3):
                    out[a, col] = rf[0, a] * l0 + rf[1, a] * l1 + rf[2, a] * l2
                    out[3 + a, col] = rf[0, a] * w0 + rf[1, a] * w1_ + rf[2, a] * w2_


@jit
def _cross_to(x, y, out, keep):
    """out = x × y (``keep`` 1.0: out += x × y; a float flag, as numba compiles one version per
    integer or boolean literal), the motion cross product of [v; ω] motions:
    [ω_x × v_y + v_x × ω_y; ω_x × ω_y]."""
    c = (x[4] * y[2] - x[5] * y[1] + x[1] * y[5] - x[2] * y[4],
         x[5] * y[0] - x[3] * y[2] + x[2] * y[3] - x[0] * y[5],
         x[3] * y[1] - x[4] * y[0] + x[0] * y[4] - x[1] * y[3],
         x[4] * y[5] - x[5] * y[4], x[5] * y[3] - x[3] * y[5], x[3] * y[4] - x[4] * y[3])
    for a in range(6):
        out[a] = out[a] + c[a] if keep > 0.5 else c[a]


@jit
def closure_row_derivatives(rows6, loop_rows, rot, fd, ds, dds, bag, Q, j_rel):
    """B = ∂(J ṡ)/∂s, A = ∂(J s̈ + γ)/∂s, Gv = ∂γ/∂ṡ (nc, nv) and per loop Q = R_Cᵀ R_succ and
    J_rel (module docstring) from the frames' LOCAL derivatives (ClosureFrames' arrays), on the
    columns ``loop_rows`` lists (the others written zero). A row p = [p_l; p_a] (in C) of
    ∂y/∂s is formed as (Qᵀ p)·∂x_succ/∂s - p·∂x_pred/∂s - (p × Q x_succ)·J_rel, block by
    block (p_l with the linear, p_a with the angular vectors)."""
    nv = ds.shape[0]
    vdq, adq, adv, jac = fd[0], fd[1], fd[2], fd[3]
    B, A, Gv = bag[0], bag[1], bag[2]
    x = np.empty((2, 12))    # per side: LOCAL v (6), spatial a (6)
    ls = np.empty((2, 18))   # per side, one column: ∂(v_lin, ω, a_cl, α)/∂s, ∂(a_cl, α)/∂ṡ
    vecs = np.empty((4, 3))  # Q (v_lin, ω, a_cl, α) of the successor
    wts = np.empty((6, 6, 3))  # per row: Qᵀ p_l, Qᵀ p_a, p_l × vecs[0], p_a × vecs[1], ...
    for k in range(loop_rows.shape[0]):
        r0, nr, ncol = loop_rows[k, 0], loop_rows[k, 1], loop_rows[k, 2]
        cols = loop_rows[k, 3:3 + ncol]
        ip, i_s = 2 * k, 2 * k + 1
        angular = np.any(rows6[r0:r0 + nr, 3:6] != 0.0)  # (a 6d loop; else those blocks unused)
        qk = Q[k]
        for a in range(3):
            for b in range(3):
                qk[a, b] = rot[ip, 0, a] * rot[i_s, 0, b] + rot[ip, 1, a] * rot[i_s, 1, b] \
                    + rot[ip, 2, a] * rot[i_s, 2, b]
        jr = j_rel[k]
        for a in range(3):
            for c in range(nv):
                jr[a, c] = 0.0
        for rr in range(nr):
            for c in range(nv):
                B[r0 + rr, c], A[r0 + rr, c], Gv[r0 + rr, c] = 0.0, 0.0, 0.0
        for t in range(ncol):
            c = cols[t]
            for a in range(3):
                jr[a, c] = qk[a, 0] * jac[i_s, 3, c] + qk[a, 1] * jac[i_s, 4, c] \
                    + qk[a, 2] * jac[i_s, 5, c] - jac[ip, 3 + a, c]
        for side in range(2):
            i = i_s if side == 1 else ip
            for r in range(6):
                v, acc = 0.0, 0.0
                for t in range(ncol):
                    c = cols[t]
                    v += jac[i, r, c] * ds[c]
                    acc += jac[i, r, c] * dds[c] + 0.5 * adv[i, r, c] * ds[c]
                x[side, r], x[side, 6 + r] = v, acc
        lin, ang = x[1, 0:3], x[1, 3:6]
        for r in range(3):
            r1, r2 = (r + 1) % 3, (r + 2) % 3
            vecs[2, r] = x[1, 6 + r] + ang[r1] * lin[r2] - ang[r2] * lin[r1]  # a_cl (scratch)
        for r in range(3):
            vecs[0, r] = qk[r, 0] * lin[0] + qk[r, 1] * lin[1] + qk[r, 2] * lin[2]
            vecs[1, r] = qk[r, 0] * ang[0] + qk[r, 1] * ang[1] + qk[r, 2] * ang[2]
            vecs[3, r] = qk[r, 0] * x[1, 9] + qk[r, 1] * x[1, 10] + qk[r, 2] * x[1, 11]
        a0, a1, a2 = vecs[2, 0], vecs[2, 1], vecs[2, 2]
        for r in range(3):
            vecs[2, r] = qk[r, 0] * a0 + qk[r, 1] * a1 + qk[r, 2] * a2
        for rr in range(nr):
            p = rows6[r0 + rr]
            for r in range(3):
                r1, r2 = (r + 1) % 3, (r + 2) % 3
                wts[rr, 0, r] = qk[0, r] * p[0] + qk[1, r] * p[1] + qk[2, r] * p[2]
                wts[rr, 1, r] = qk[0, r] * p[3] + qk[1, r] * p[4] + qk[2, r] * p[5]
                for blk in range(4):  # p_l × Q v_lin, p_a × Q ω, p_l × Q a_cl, p_a × Q α
                    o = 3 * (blk % 2)
                    wts[rr, 2 + blk, r] = p[o + r1] * vecs[blk, r2] - p[o + r2] * vecs[blk, r1]
        for t in range(ncol):
            c = cols[t]
            for side in range(2):
                i = i_s if side == 1 else ip
                lin, ang = x[side, 0:3], x[side, 3:6]
                for r in range(3):
                    r1, r2 = (r + 1) % 3, (r + 2) % 3
                    ls[side, r] = vdq[i, r, c]
                    # a_cl = a_lin + ω × v: its derivatives by the product rule
                    ls[side, 6 + r] = adq[i, r, c] + ang[r1] * vdq[i, r2, c] \
                        - ang[r2] * vdq[i, r1, c] \
                        - (lin[r1] * vdq[i, 3 + r2, c] - lin[r2] * vdq[i, 3 + r1, c])
                    ls[side, 12 + r] = adv[i, r, c] + ang[r1] * jac[i, r2, c] \
                        - ang[r2] * jac[i, r1, c] \
                        - (lin[r1] * jac[i, 3 + r2, c] - lin[r2] * jac[i, 3 + r1, c])
                    if angular:
                        ls[side, 3 + r] = vdq[i, 3 + r, c]
                        ls[side, 9 + r] = adq[i, 3 + r, c]
                        ls[side, 15 + r] = adv[i, 3 + r, c]
            for rr in range(nr):
                p = rows6[r0 + rr]
                b, a, g = 0.0, 0.0, 0.0
                for r in range(3):
                    wl, j = wts[rr, 0, r], jr[r, c]
                    b += wl * ls[1, r] - p[r] * ls[0, r] - wts[rr, 2, r] * j
                    a += wl * ls[1, 6 + r] - p[r] * ls[0, 6 + r] - wts[rr, 4, r] * j
                    g += wl * ls[1, 12 + r] - p[r] * ls[0, 12 + r]
                    if angular:
                        wa = wts[rr, 1, r]
                        b += wa * ls[1, 3 + r] - p[3 + r] * ls[0, 3 + r] - wts[rr, 3, r] * j
                        a += wa * ls[1, 9 + r] - p[3 + r] * ls[0, 9 + r] - wts[rr, 5, r] * j
                        g += wa * ls[1, 15 + r] - p[3 + r] * ls[0, 15 + r]
                B[r0 + rr, c], A[r0 + rr, c], Gv[r0 + rr, c] = b, a, g


def compute_closure_derivatives(model: pin.Model, data: pin.Data, cf: ClosureFrames,
                                ds: np.ndarray, dds: np.ndarray, rotations: bool = True
                                ) -> ClosureFrames:
    """B, A, Gv, Q and J_rel into ``cf`` at the state of ``data`` (Pinocchio's kinematics
    derivatives at (s, ṡ, s̈) and the frame placements computed; ``rotations=False``: ``cf.rot``
    already holds this state's); returns ``cf``."""
    cf.gather(model, data, rotations)
    closure_row_derivatives(
        cf.rows6, cf.loop_rows, cf.rot, cf.fd, ds, dds, cf.bag, cf.Q, cf.j_rel)
    return cf
