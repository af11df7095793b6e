"""The stacked Pinocchio kernel: all loops of one state at once, preallocated, nothing rebuilt.

It evaluates the quantities of :mod:`hybrid_pin.closures` (its per-loop functions are the one
implementation of f, J and γ on Pinocchio) for all loops of one state on its own ``pin.Data``
(one ``computeJointJacobians`` per Newton iteration, whatever m), and keeps what the per-state
callers reuse: f and J, A = [J; S_u] for R and H from one inverse, the det-sign branch monitor.
It only evaluates: the quick Newton on it is :mod:`hybrid_pin.assembly.quick`'s. Where the
compiled kernel serves (:mod:`.compiled`, every loop), it takes the per-state calls and this
kernel is its fallback and its self-check's reference.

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
    compute_loop_drift,
    compute_loop_mode_value,
    compute_loop_rows,
    mode_sign,
    sigma_min_2x2,
    split_inverse,
    unit_axis,
)
from hybrid_pin.kernels.compiled import CompiledKernel
from hybrid_pin.model_data import ModelData

__all__ = ["LoopKernel"]


class LoopKernel:
    """All-loops closure kernel of one robot (its own pin.Data, made once)."""

    def __init__(self, robot: ModelData) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # its own: the kernel's buffer
        self.loops = robot.loops
        nc, nv = robot.n_constraints, robot.model.nv
        self.nc, self.nv = nc, nv
        self.f = np.zeros(nc)
        # J lives in the top rows of A = [J; S_u] (S_u: the rows of u): J_z is square (the
        # model refuses any other), so A⁻¹ = [[0; J_z⁻¹], R] in configuration order, one
        # inverse for both (velocity_maps)
        self._amat = np.zeros((nv, nv))
        self._amat[nc + np.arange(len(robot.u_idx)), robot.u_idx] = 1.0
        self.J = self._amat[:nc]
        self.amat = self._amat  # A = [J; S_u] (the compiled step writes J into it)
        self.gamma = np.zeros(nc)
        self.zero_v = np.zeros(nv)
        self.u_idx, self.z_idx = robot.u_idx, robot.z_idx
        self.axes = [unit_axis(lp) for lp in self.loops]
        self.wanted = [lp.assembly_mode for lp in self.loops]
        self.full_check = bool(robot.full_check_loops)  # loops whose rows do not imply closure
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
        if self.monitor and self.loops:  # flat indices of the diagonal J_z blocks in J (one take)
            zcol = self.z_idx[self.blk_cols]  # (m, 2) configuration columns
            self.blk_flat = (self.blk_rows[:, :, None] * nv + zcol[:, None, :]).reshape(-1)
        self._compiled: CompiledKernel | None | bool = False  # built on first use
        #: the last evaluation was this kernel's own (its pin.Data), not a compiled one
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
        # a copy or a pickle is a new kernel of the robot (its own pin.Data)
        return (LoopKernel, (self.robot,))

    # ---------------------------------------------------------------- f and J
    def evaluate(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f(s) and J(s) into preallocated arrays (returned; valid until the next call): one
        ``computeJointJacobians`` pass, then every loop's rows
        (:func:`hybrid_pin.closures.compute_loop_rows`)."""
        model, data = self.model, self.data
        pin.computeJointJacobians(model, data, s)
        pin.updateFramePlacements(model, data)
        f, jac = self.f, self.J
        self.python_state = True
        for lp in self.loops:
            f[lp.row_slice], jac[lp.row_slice] = compute_loop_rows(model, data, lp)
        return f, jac

    def velocity_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, H) from J of the last evaluation, configuration rows: R = [E; -J_z⁻¹ J_u]
        (nq, n), ṡ = R u̇, and H = [0; J_z⁻¹] (nq, nc), so that a Newton step is s - H f and
        Ṙu̇ = -H γ: the two column blocks of A⁻¹, A = [J; S_u] (one inverse). The caller has
        checked the conditioning; raises LinAlgError for a singular J_z."""
        ck = self.compiled
        if ck is not None:
            maps = ck.velocity_maps(self._amat)
            if maps is not None:
                return maps
        return split_inverse(self._amat, self.nc, self.u_idx)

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
        blocks = (self.J.take(self.blk_flat).reshape(-1, 2, 2) if jz is None
                  else jz[self.blk_rows[:, :, None], self.blk_cols[:, None, :]])
        smin, det = sigma_min_2x2(blocks)
        worst = float(smin.min())  # (NaN if a block is NaN)
        sign = np.sign(det).tolist()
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
        """γ = J̇ ṡ from the classical accelerations of the closure frames with s̈ = 0
        (:func:`hybrid_pin.closures.compute_loop_drift`).

        Args:
            s, ds: (nq,) assembled state with J ṡ = 0.
            same_state: the last :meth:`evaluate` was at this s (its frame placements are
                reused).
        """
        model, data = self.model, self.data
        same_state = same_state and self.python_state
        pin.forwardKinematics(model, data, s, ds, self.zero_v)
        if not same_state:
            pin.updateFramePlacements(model, data)
        g = self.gamma
        for lp in self.loops:
            g[lp.row_slice] = compute_loop_drift(model, data, lp)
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
