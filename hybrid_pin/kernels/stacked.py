"""The robot's closure kernel: the buffers of one state and the branch checks, on the engine.

:class:`LoopKernel` holds what the per-state callers reuse of one state, all loops stacked: f
and J, R and H from the engine's block solve, the det-sign branch monitor and its calibration,
the geometric branch check. Every number in it comes from the one closure engine
(:class:`hybrid_pin.kernels.compiled.CompiledKernel`, :mod:`.compiled_math`); the assembly
modes are read from Pinocchio's frame placements (:func:`hybrid_pin.closures.mode_value`, the
one formula of the label).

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

from hybrid_pin.closures import compute_loop_mode_value, mode_sign, unit_axis
from hybrid_pin.kernels import compiled_math as cm
from hybrid_pin.kernels.compiled import CompiledKernel
from hybrid_pin.model_data import ModelData

__all__ = ["LoopKernel"]


class LoopKernel:
    """All-loops closure kernel of one robot (its own pin.Data for the mode points)."""

    def __init__(self, robot: ModelData) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # its own: the mode points' placements
        self.loops = robot.loops
        nc, nv = robot.n_constraints, robot.model.nv
        self.nc, self.nv = nc, nv
        self.f = np.zeros(nc)
        self.J = np.zeros((nc, nv))  # (J_z square: the model refuses any other)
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
        self._signs = np.zeros(len(self.loops))  # (the det signs of the last branch check)
        self._s = np.zeros(robot.model.nq)  # the state of the last evaluate
        self._compiled: CompiledKernel | None | bool = False  # built on first use

    @property
    def compiled(self) -> CompiledKernel | None:
        """The closure engine of this robot (:mod:`.compiled`), None without loops."""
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
        call of the engine (:meth:`CompiledKernel.rows`); s is kept for :meth:`modes`."""
        ck = self.compiled
        assert ck is not None  # (a kernel of a robot with loops)
        np.copyto(self._s, s)
        ck.rows(self._s, self.f, self.J)
        return self.f, self.J

    def velocity_maps(self) -> tuple[np.ndarray, np.ndarray]:
        """(R, H) from J of the last evaluation, configuration rows: R = [E; -J_z⁻¹ J_u]
        (nq, n), ṡ = R u̇, and H = [0; J_z⁻¹] (nq, nc), so that a Newton step is s - H f and
        Ṙu̇ = -H γ (the engine's block solve, :func:`~.compiled_calls.maps`). The caller has
        checked the conditioning; raises LinAlgError for a singular J_z."""
        ck = self.compiled
        if ck is None:  # no loops: ṡ = u̇
            return np.eye(self.nv), np.zeros((self.nv, 0))
        maps = ck.velocity_maps(self.J)
        if maps is None:
            raise np.linalg.LinAlgError("J_z is singular")
        return maps

    def modes(self) -> list[int]:
        """Geometric assembly modes of all loops at the state of the last :meth:`evaluate`
        (Pinocchio's frame placements there)."""
        data = self.data
        pin.framesForwardKinematics(self.model, data, self._s)
        return [mode_sign(compute_loop_mode_value(data, lp, axis))
                for lp, axis in zip(self.loops, self.axes)]

    def branch_ok(self, tol: float) -> tuple[bool, float]:
        """Conditioning and branch of the state of the last :meth:`evaluate`.

        Args:
            tol: σ_min below which a block is a dead centre [m/rad].

        Returns (ok, σ_min), σ_min also kept as ``last_sigma`` (NaN without the monitor).
        ``ok`` is False when a block is singular or a loop left its mode (the caller then uses
        the robust solver, which raises the typed error).
        """
        if not self.monitor:
            self.last_sigma = np.nan
            return self.modes() == self.wanted, np.nan
        ck = self.compiled
        assert ck is not None
        worst = float(cm.block_sigma(ck.li, self.J, self._signs))  # (NaN if a block is NaN)
        sign = self._signs.tolist()
        self.last_sigma = worst
        if not worst >= tol:
            return False, worst
        if self.det_sign is not None and self.all_structural and sign == self.det_sign:
            return True, worst
        if self.modes() != self.wanted:
            return False, worst
        self.det_sign = sign  # (re)calibrate: the geometric check passed
        return True, worst
