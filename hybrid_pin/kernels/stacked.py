"""The stacked Pinocchio kernel: all loops of one state at once, preallocated, nothing rebuilt.

The per-loop functions of :mod:`hybrid_pin.closures` are the reference; this kernel evaluates
the same quantities (with their formulas for the mode and σ_min) for all loops in one
kinematics pass on its own ``pin.Data`` (one ``computeJointJacobians`` per Newton iteration,
whatever m). It only evaluates: the quick Newton on it is :mod:`hybrid_pin.assembly.stepper`'s.

Equations as in :mod:`hybrid_pin.closures` (f, J = P R_Cᵀ (J_succ - J_pred), γ from the classical
accelerations of the closure frames). Point closures are evaluated as stacked arrays, 6d
closures loop by loop. When every loop is a planar point loop (the lean path, set up by
``_setup_lean``), one state costs a fixed handful of calls whatever m: the closure frames are
read through one strided view of ``data.oMf`` and J comes from ``data.J`` in three products;
γ comes from one Pinocchio point-anchor constraint per loop, whose ``calc`` gives the relative
classical acceleration of the two copies of the cut point in C: P times it is γ at a closed
state (up to terms of the size of the gap and of J ṡ: round-off).

Branch monitoring. For a loop whose own dependent coordinates are the two pivots A and B of its
assembly-mode triangle (a cylinder, a four-bar cut between its two driven links, the forging
robot's four loops), det J_kk of its diagonal J_z block is proportional to n·((A-M)×(B-M)): its
sign *is* the assembly mode up to a constant factor c_k, calibrated once by the geometric check,
compared at every sample (the geometric check when it changes, and at every sample for loops
without that structure).
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_pin.closures import (
    LWA,
    compute_loop_drift,
    compute_loop_mode_value,
    compute_loop_rows,
    mode_sign,
    sigma_min_2x2,
    sigma_min_2x2_values,
    unit_axis,
)
from hybrid_pin.kernels.compiled import CompiledKernel
from hybrid_pin.model import HybridModel

__all__ = ["LoopKernel"]


class LoopKernel:
    """All-loops closure kernel of one robot (its own pin.Data, made once)."""

    def __init__(self, robot: HybridModel) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # its own: the kernel's workspace
        self.loops = robot.loops
        nc, nv = robot.n_constraints, robot.model.nv
        self.nc, self.nv = nc, nv
        self.f = np.zeros(nc)
        # J lives in the top rows of A = [J; S_u] (S_u: the rows of u): with J_z square,
        # A⁻¹ = [[0; J_z⁻¹], R] in configuration order, one inverse for both (velocity_maps)
        self.square = nc == len(robot.z_idx)
        self._amat = np.zeros((nv, nv) if self.square else (nc, nv))
        if self.square:
            self._amat[nc + np.arange(len(robot.u_idx)), robot.u_idx] = 1.0
        self.J = self._amat[:nc]
        self.amat = self._amat  # A = [J; S_u] (the compiled step writes J into it)
        self._closed: np.ndarray | None = None  # the last state closed, and J there
        self._closed_jac = np.zeros((nc, nv))
        self.gamma = np.zeros(nc)
        self.zero_v = np.zeros(nv)
        self.u_idx, self.z_idx = robot.u_idx, robot.z_idx
        self.axes = [unit_axis(lp) for lp in self.loops]
        self.wanted = [lp.assembly_mode for lp in self.loops]
        self.full_check = bool(robot.full_check_loops)  # loops whose rows do not imply closure
        # stacked point loops (two rows each)
        self.point = [k for k, lp in enumerate(self.loops) if lp.kind == "point" and lp.rank == 2]
        self.other = [k for k in range(len(self.loops)) if k not in self.point]
        npt = len(self.point)
        self.P = np.array([self.loops[k].rows for k in self.point]).reshape(npt, 2, 3)
        self.pt_rows = np.array([np.arange(self.loops[k].row_slice.start,
                                           self.loops[k].row_slice.stop) for k in self.point],
                                dtype=int).reshape(npt, 2)
        self._rot = np.zeros((npt, 3, 3))
        self._dp = np.zeros((npt, 3))
        self._dj = np.zeros((npt, 3, nv))
        self._da = np.zeros((npt, 3))
        # diagonal blocks of J_z (own coordinates) for the det-sign branch monitor
        col = {int(q): i for i, q in enumerate(self.z_idx)}
        self.monitor = robot.sequential and all(lp.rank == 2 for lp in self.loops)
        if self.monitor:
            self.blk_rows = np.array([range(lp.row_slice.start, lp.row_slice.stop)
                                      for lp in self.loops], dtype=int)
            self.blk_cols = np.array([[col[q] for q in lp.own_z] for lp in self.loops], dtype=int)
            pivots = [{robot.model.joints[lp.pivot_pred].idx_q,
                       robot.model.joints[lp.pivot_succ].idx_q} for lp in self.loops]
            self.structural = np.array([set(lp.own_z) == pv for lp, pv in zip(self.loops, pivots)])
        self.all_structural = bool(self.monitor and self.structural.all())
        self.last_sigma = np.nan  # σ_min of the J_z blocks at the last branch check [m/rad]
        self.det_sign: list[float] | None = None  # calibrated c_k · mode_k signs
        # the lean per-state path: frame ids of the stacked point loops, and whether their rows
        # are all rows in loop order (then J is one (m, 2, nv) product, reshaped)
        self.pred_ids = [self.loops[k].pred_frame for k in self.point]
        self.succ_ids = [self.loops[k].succ_frame for k in self.point]
        self.frame_ids = self.pred_ids + self.succ_ids  # one sweep reads both
        self.all_point = npt == len(self.loops) and bool(
            npt == 0 or np.array_equal(self.pt_rows.ravel(), np.arange(nc)))
        self._block = np.zeros((npt, 2, 3))  # P R_Cᵀ of the last evaluation
        if self.all_point:  # f and J as (m, 2, 1) and (m, 2, nv) views (the rows in loop order)
            self._f3 = self.f.reshape(npt, 2, 1)
            self._j3 = self.J.reshape(npt, 2, nv)
        if self.monitor and self.loops:  # flat indices of the diagonal J_z blocks in J (one take)
            zcol = self.z_idx[self.blk_cols]  # (m, 2) configuration columns
            self.blk_flat = (self.blk_rows[:, :, None] * nv + zcol[:, None, :]).reshape(-1)
        self.lean = self.all_point and npt > 0 and self._setup_lean()
        self._compiled: CompiledKernel | None | bool = False  # built on first use
        #: the last evaluation was this kernel's own (P R_Cᵀ, pin.Data), not a compiled one
        self.python_state = True

    @property
    def compiled(self) -> CompiledKernel | None:
        """The compiled per-state kernel (:mod:`.compiled`), or None where it does not serve."""
        if self._compiled is False:
            self._compiled = CompiledKernel.build(self)
        return self._compiled  # type: ignore[return-value]

    @property
    def compiled_if_built(self) -> CompiledKernel | None:
        """:attr:`compiled` if it was built already, else None (nothing built)."""
        return self._compiled or None  # type: ignore[return-value]

    def __reduce__(self):
        # a copy or a pickle is a new kernel of the robot (the lean views are into its pin.Data)
        return (LoopKernel, (self.robot,))

    def _setup_lean(self) -> bool:
        """Views for the lean evaluation of planar point loops (see :meth:`evaluate`); False
        (the general evaluation) unless Pinocchio's frame placements are the expected array.

        ``data.oMf`` is a contiguous vector of SE3 (a column-major rotation, then the
        translation: 12 doubles, 96 bytes each) and eigenpy returns views into it; one strided
        view then reads every frame, and one ``take`` the closure frames of all loops. The
        layout is checked address by address here (never assumed): if it differs, the kernel
        keeps the per-frame reads.
        """
        model, data = self.model, self.data
        omf = data.oMf
        nf, npt, nv = model.nframes, len(self.point), self.nv

        def address(a: np.ndarray) -> int:
            return int(a.__array_interface__["data"][0])

        rot0 = omf[0].rotation
        base = address(rot0)
        for i in range(nf):
            rot, tr = omf[i].rotation, omf[i].translation
            if (rot.flags.owndata or tr.flags.owndata or rot.strides != (8, 24)
                    or address(rot) != base + 96 * i or address(tr) != base + 96 * i + 72):
                return False
        jw = data.J
        if jw.flags.owndata or jw.shape != (6, nv):  # data.J must be a view as well
            return False
        #: every frame placement: (nf, 12) = [rotation column by column, translation]
        self._placements = np.lib.stride_tricks.as_strided(rot0, shape=(nf, 12), strides=(96, 8),
                                                           writeable=False)
        self._world_jac = jw  # (6, nv) view of data.J: world spatial Jacobian [v_O; ω]
        # one take: per loop [succ frame, pred frame], 24 doubles
        self._take_ids = np.array([[s, p] for s, p in zip(self.succ_ids, self.pred_ids)],
                                  dtype=np.intp).reshape(-1)
        self._xbuf = np.zeros((2 * npt, 12))
        x4 = self._xbuf.reshape(npt, 24)
        self._rct = x4[:, 12:21].reshape(npt, 3, 3)  # R_Cᵀ (column-major R read row-major)
        self._t_succ, self._t_pred = x4[:, 9:12], x4[:, 21:24]
        self._dp3 = np.zeros((npt, 3, 1))
        # linear LOCAL_WORLD_ALIGNED Jacobian of a point p on a body: [I, -[p]x] (J ⊙ support)
        # per loop [I, -[p_succ]x, -I, [p_pred]x] @ [J ⊙ M_succ; J ⊙ M_pred] = J_succ - J_pred
        mask = np.zeros((npt, 2, 1, nv))
        for k, (fs, fp) in enumerate(zip(self.succ_ids, self.pred_ids)):
            for side, fid in enumerate((fs, fp)):
                for j in model.supports[model.frames[fid].parentJoint]:
                    if j:
                        mask[k, side, 0, model.joints[j].idx_v] = 1.0
        self._mask = mask
        self._jm = np.zeros((npt, 2, 6, nv))
        self._jm12 = self._jm.reshape(npt, 12, nv)
        skew = np.zeros((3, 3, 3))  # skew[i] = [e_i]x
        for i in range(3):
            e = np.eye(3)[i]
            skew[i] = [[0.0, -e[2], e[1]], [e[2], 0.0, -e[0]], [-e[1], e[0], 0.0]]
        gen = np.zeros((24, 3, 12))  # x4 row @ gen -> the p-dependent part of the 3x12 map
        for i in range(3):
            gen[9 + i, :, 3:6] = -skew[i]
            gen[21 + i, :, 9:12] = skew[i]
        self._gen = gen.reshape(24, 36)
        const = np.zeros((3, 12))
        const[:, 0:3], const[:, 6:9] = np.eye(3), -np.eye(3)
        self._const = const.reshape(36)
        self._lmap = np.zeros((npt, 36))
        self._lmap3 = self._lmap.reshape(npt, 3, 12)
        self._qmap = np.zeros((npt, 2, 12))
        # the drift: one Pinocchio point-anchor constraint per loop (C on the predecessor's
        # joint, the cut point on the successor's): its calc gives the relative classical
        # acceleration of the two copies in C, read through views that stay valid
        self._anchors = []
        for fp, fs in zip(self.pred_ids, self.succ_ids):
            pred, succ = model.frames[fp], model.frames[fs]
            anchor = pin.PointAnchorConstraintModel(model, pred.parentJoint, pred.placement,
                                                    succ.parentJoint, succ.placement)
            adata = anchor.createData()
            self._anchors.append((anchor.calc, adata, adata.constraint_acceleration_error))
        self._acc3 = np.zeros((npt, 3, 1))
        return True

    # ---------------------------------------------------------------- f and J
    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f(s) and J(s) into preallocated arrays (returned; valid until the next call).

        One ``computeJointJacobians`` pass; the point loops' frame data are read in one sweep
        and combined by stacked products (the per-state cost is Python call overhead, so the
        number of calls is what counts); P R_Cᵀ is kept for :meth:`drift` at the same state.
        """
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        f, jac = self.f, self.J
        self.python_state = True
        if self.lean:  # planar point loops only: eleven calls, whatever m (see _setup_lean)
            self._placements.take(self._take_ids, axis=0, out=self._xbuf)
            block = np.matmul(self.P, self._rct, out=self._block)          # P R_Cᵀ
            np.subtract(self._t_succ, self._t_pred, out=self._dp3[:, :, 0])
            np.matmul(block, self._dp3, out=self._f3)                      # f
            np.multiply(self._world_jac, self._mask, out=self._jm)
            np.matmul(self._xbuf.reshape(len(self.point), 24), self._gen, out=self._lmap)
            self._lmap += self._const
            np.matmul(block, self._lmap3, out=self._qmap)
            np.matmul(self._qmap, self._jm12, out=self._j3)                # J
            return f, jac
        if self.point:
            omf, npt = data.oMf, len(self.point)
            # one sweep over the frames: pred placements then succ placements, (2m, 4, 4)
            hom = np.array([omf[i].homogeneous for i in self.frame_ids])
            rot = hom[:npt, :3, :3]                                          # (m, 3, 3)
            dp = hom[npt:, :3, 3] - hom[:npt, :3, 3]                         # (m, 3) [m]
            jf = np.array([pin.getFrameJacobian(model, data, i, LWA)
                           for i in self.frame_ids])                         # (2m, 6, nv)
            dj = jf[npt:, :3] - jf[:npt, :3]                                 # (m, 3, nv)
            block = np.matmul(self.P, rot.transpose(0, 2, 1), out=self._block)  # rows of C
            if self.all_point:  # straight into f and J (views of their loop-order rows)
                np.matmul(block, dp[:, :, None], out=self._f3)
                np.matmul(block, dj, out=self._j3)
            else:
                f[self.pt_rows] = (block @ dp[:, :, None])[:, :, 0]
                jac[self.pt_rows] = block @ dj
        loops = self.loops
        for k in self.other:
            lp = loops[k]
            f[lp.row_slice], jac[lp.row_slice] = compute_loop_rows(model, data, lp)
        return f, jac

    def note_closed(self, s: np.ndarray) -> None:
        """Record s, closed by the last evaluation, and J there (copies): the warm start of
        :func:`hybrid_pin.assembly.robust.solve_assembly` (other users do not record)."""
        if self._closed is None:
            self._closed, self._closed_jac = s.copy(), self.J.copy()
        else:
            np.copyto(self._closed, s)
            np.copyto(self._closed_jac, self.J)

    def jacobian_at(self, s: np.ndarray) -> np.ndarray | None:
        """J at s if s is the state :meth:`note_closed` recorded last (equal entries), else None."""
        closed = self._closed
        if closed is None or closed.shape != s.shape or not (closed == s).all():
            return None
        return self._closed_jac

    def velocity_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, H) from J of the last evaluation, configuration rows: R = [E; -J_z⁻¹ J_u]
        (nq, n), ṡ = R u̇, and H = [0; J_z⁻¹] (nq, nc), so that a Newton step is s - H f and
        Ṙu̇ = -H γ: the two column blocks of A⁻¹, A = [J; S_u] (one inverse). The caller has
        checked the conditioning; raises LinAlgError for a singular (or non-square) J_z."""
        if not self.square:
            raise np.linalg.LinAlgError(f"J_z is {self.nc} x {len(self.z_idx)}, not square")
        ck = self.compiled
        if ck is not None:
            maps = ck.velocity_maps(self._amat)
            if maps is not None:
                return maps
        inv = np.linalg.inv(self._amat)
        return inv[:, self.nc:], inv[:, :self.nc]

    def modes(self) -> list[int]:
        """Geometric assembly modes of all loops from the kinematics of the last evaluation."""
        data = self.data
        return [mode_sign(compute_loop_mode_value(data, lp, axis))
                for lp, axis in zip(self.loops, self.axes)]

    def block_conditioning(self, jz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(σ_min, det) of every loop's 2x2 diagonal J_z block, in closed form."""
        return sigma_min_2x2(jz[self.blk_rows[:, :, None], self.blk_cols[:, None, :]])

    def branch_ok(self, jz: np.ndarray | None, tol: float) -> tuple[bool, float]:
        """Conditioning and branch of the state of the last evaluation.

        Args:
            jz: its J_z, or None: the diagonal blocks are then taken from ``self.J`` directly.
            tol: σ_min below which a block is a dead centre [m/rad].

        Returns (ok, σ_min), σ_min also kept as ``last_sigma`` (NaN without the monitor).
        ``ok`` is False when a block is singular or a loop left its mode (the caller then uses
        the robust solver, which raises the typed error).
        """
        if not self.monitor:
            self.last_sigma = np.nan
            return self.modes() == self.wanted, np.nan
        if jz is None:  # the per-state path: 4 floats a block, float arithmetic
            worst, sign = sigma_min_2x2_values(self.J.take(self.blk_flat).tolist())
        else:
            smin, det = sigma_min_2x2(jz[self.blk_rows[:, :, None], self.blk_cols[:, None, :]])
            worst, sign = float(smin.min()), np.sign(det).tolist()
        self.last_sigma = worst
        if worst < tol:
            return False, worst
        if self.det_sign is not None and self.all_structural and sign == self.det_sign:
            return True, worst
        if self.modes() != self.wanted:
            return False, worst
        self.det_sign = sign  # (re)calibrate: the geometric check passed
        return True, worst

    # ---------------------------------------------------------------- drift
    def drift(self, s: np.ndarray, ds: np.ndarray, same_state: bool = False) -> np.ndarray:
        """γ = J̇ ṡ (classical accelerations of the closure frames with s̈ = 0; on the lean
        path the point anchors' relative accelerations, see the module docstring).

        Args:
            s, ds: (nq,) assembled state with J ṡ = 0.
            same_state: the last :meth:`evaluate` was at this s (its P R_Cᵀ is reused).
        """
        model, data = self.model, self.data
        same_state = same_state and self.python_state
        pin.forwardKinematics(model, data, s, ds, self.zero_v)
        if self.lean:  # γ_k = P a_rel: the anchors' relative accelerations in C (_setup_lean)
            for calc, adata, _ in self._anchors:
                calc(model, data, adata)
            self._acc3[:, :, 0] = [acc for _, _, acc in self._anchors]
            np.matmul(self.P, self._acc3, out=self.gamma.reshape(len(self.point), 2, 1))
            return self.gamma
        g, loops = self.gamma, self.loops
        if not same_state or self.other:  # (the same s: the placements are still those of s)
            pin.updateFramePlacements(model, data)
        if self.point:
            if same_state:
                block = self._block
            else:
                rot = np.array([data.oMf[i].rotation for i in self.pred_ids])
                block = self.P @ rot.transpose(0, 2, 1)
            acc, npt = pin.getFrameClassicalAcceleration, len(self.point)
            lin = np.array([acc(model, data, i, LWA).linear for i in self.frame_ids])
            da = np.subtract(lin[npt:], lin[:npt], out=self._da)           # (m, 3)
            if self.all_point:
                np.matmul(block, da[:, :, None], out=self.gamma.reshape(npt, 2, 1))
            else:
                g[self.pt_rows] = (block @ da[:, :, None])[:, :, 0]
        for k in self.other:
            g[loops[k].row_slice] = compute_loop_drift(model, data, loops[k])
        return g

    # ---------------------------------------------------------------- the Kernel protocol
    def closure_rows(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f (N, nc) and J (N, nc, nv) at the N states S (N, nq), one state at a time."""
        S = np.atleast_2d(S)
        f = np.empty((S.shape[0], self.nc))
        jac = np.empty((S.shape[0], self.nc, self.nv))
        for k, s in enumerate(S):
            f[k], jac[k] = self.evaluate(s)
        return f, jac

    def closure_drift(self, S: np.ndarray, dS: np.ndarray) -> np.ndarray:
        """γ = J̇ ṡ (N, nc) at the N states (S, dS)."""
        S, dS = np.atleast_2d(S), np.atleast_2d(dS)
        return np.array([self.drift(s, ds).copy() for s, ds in zip(S, dS)]).reshape(len(S), self.nc)

    def assembly_modes(self, S: np.ndarray) -> np.ndarray:
        """(N, m) assembly modes at the N states S."""
        out = np.empty((len(S), len(self.loops)), dtype=int)
        for k, s in enumerate(np.atleast_2d(S)):
            pin.framesForwardKinematics(self.model, self.data, s)
            out[k] = self.modes()
        return out

    def block_sigma_min(self, S: np.ndarray) -> np.ndarray:
        """(N, m) σ_min of every loop's diagonal J_z block (its rows, its own z) at the N states
        S: closed form for 2x2 blocks, else the last singular value."""
        col = {int(q): i for i, q in enumerate(self.z_idx)}
        out = np.empty((len(S), len(self.loops)))
        for k, s in enumerate(np.atleast_2d(S)):
            _, jac = self.evaluate(s)
            jz = jac[:, self.z_idx]
            for i, lp in enumerate(self.loops):
                blk = jz[lp.row_slice][:, [col[q] for q in lp.own_z]]
                out[k, i] = (sigma_min_2x2(blk)[0] if blk.shape == (2, 2)
                             else np.linalg.svd(blk, compute_uv=False)[-1])
        return out
