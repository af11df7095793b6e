"""Kernels: where the closure kinematics are evaluated, behind one interface.

A kernel evaluates, for given states of one model, what the algebra of
:mod:`hybrid_pin.closures` is built on: the closure rows f and their Jacobian J, the drift
γ = J̇ṡ, the assembly modes and σ_min of the diagonal J_z blocks (:class:`Kernel`). The
formulas of the mode and of σ_min are the ones of :mod:`hybrid_pin.closures`
(:func:`~hybrid_pin.closures.mode_value`, :func:`~hybrid_pin.closures.sigma_min_2x2`); the two
implementations differ in how they evaluate the kinematics:

* :class:`~hybrid_pin.kernels.stacked.LoopKernel`: one state on Pinocchio, all loops stacked
  in one pass, its own ``pin.Data`` (any loop: point, 6d, spatial);
* :class:`~hybrid_pin.kernels.batch.BatchKernel`: N states at once in numpy (planar point
  closures with a block-triangular J_z).

:func:`select` is the one place that decides which serves a call of N samples. Each model's
kernels are built on first use and kept in its data (:class:`hybrid_pin.model.HybridData`).
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from hybrid_pin.kernels.batch import BatchKernel
from hybrid_pin.kernels.stacked import LoopKernel
from hybrid_pin.model import HybridModel
from hybrid_pin.tolerances import BATCH_MIN_SAMPLES

__all__ = ["Kernel", "LoopKernel", "BatchKernel", "stacked_kernel", "batch_kernel", "select",
           "BATCH_MIN_SAMPLES"]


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


def stacked_kernel(model: HybridModel) -> LoopKernel:
    """The stacked Pinocchio kernel of ``model``'s hybrid data (built once)."""
    kernels = model.hybrid_data.kernels
    kern = kernels.get("stacked")
    if kern is None:
        kern = kernels["stacked"] = LoopKernel(model)
    return kern


def batch_kernel(model: HybridModel) -> BatchKernel:
    """The numpy batch kernel of ``model``'s hybrid data (built once; see
    :meth:`BatchKernel.supports`)."""
    kernels = model.hybrid_data.kernels
    kern = kernels.get("batch")
    if kern is None:
        kern = kernels["batch"] = BatchKernel(model)
    return kern


def select(model: HybridModel, n_samples: int) -> LoopKernel | BatchKernel:
    """The kernel for a call over ``n_samples`` states: the batch kernel from
    :data:`BATCH_MIN_SAMPLES` samples on when it supports the model, else the stacked one."""
    if n_samples >= BATCH_MIN_SAMPLES and BatchKernel.supports(model):
        return batch_kernel(model)
    return stacked_kernel(model)
