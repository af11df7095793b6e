"""Kernels: where the closure kinematics are evaluated, behind one interface.

A kernel evaluates, for given states of one model, what the algebra of
:mod:`hybrid_pin.closures` is built on: the closure rows f and their Jacobian J, the drift
γ = J̇ṡ, the assembly modes and σ_min of the diagonal J_z blocks (:class:`Kernel`). The
formulas of the mode and of σ_min are the ones of :mod:`hybrid_pin.closures`
(:func:`~hybrid_pin.closures.mode_value`, :func:`~hybrid_pin.closures.sigma_min_2x2`):

* :class:`~hybrid_pin.kernels.stacked.LoopKernel`: one state on Pinocchio, all loops stacked
  in one pass, its own ``pin.Data`` (any loop: point, 6d, spatial); its compiled form
  (:mod:`~hybrid_pin.kernels.compiled`, numba) evaluates the same quantities for every loop
  (point, 6d, full-check) and serves the per-state calls, and
  :mod:`~hybrid_pin.kernels.compiled_batch` walks the same compiled math over the N states of
  a trajectory;
* :mod:`~hybrid_pin.kernels.at_state`: f, J, R, H, ṡ, γ, s̈ at one state a caller gives, on
  the robot's kernel (its compiled form where it serves): the one owner for those callers.

Each model's kernel is built on first use and kept in its data
(:class:`hybrid_pin.model.HybridData`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from hybrid_pin.kernels.stacked import LoopKernel
from hybrid_pin.model_data import ModelData

__all__ = ["Kernel", "LoopKernel", "stacked_kernel"]


class Kernel(Protocol):
    """What a kernel evaluates for N states of its model (arrays in configuration order)."""

    def closure_rows(self, S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """f (N, nc) [m, rad] and J = ∂f/∂s (N, nc, nv) at the states S (N, nq)."""
        ...

    def closure_drift(self, S: np.ndarray, dS: np.ndarray) -> np.ndarray:
        """γ = J̇ ṡ (N, nc) at assembled states (S, dS) with J ṡ = 0."""
        ...

    def assembly_modes(self, S: np.ndarray) -> np.ndarray:
        """(N, m) assembly modes (+1, -1, 0 when flat) of the loops."""
        ...

    def block_sigma_min(self, S: np.ndarray) -> np.ndarray:
        """(N, m) smallest singular value of every loop's diagonal J_z block [m/rad]."""
        ...


def stacked_kernel(model: ModelData) -> LoopKernel:
    """The stacked Pinocchio kernel of ``model``'s hybrid data (built once)."""
    kernels = model.hybrid_data.kernels
    kern = kernels.get("stacked")
    if kern is None:
        kern = kernels["stacked"] = LoopKernel(model)
    return kern
