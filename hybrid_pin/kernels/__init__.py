"""Kernels: the one closure engine and what its callers hold of one state.

* :mod:`~hybrid_pin.kernels.compiled_math` (numba): the closure rows f and their Jacobian J,
  the drift γ = J̇ṡ, the full gap, σ_min and the det signs of the 2x2 J_z blocks, the quick
  Newton, the block solve with J_z (:mod:`~hybrid_pin.kernels.compiled_linalg`); its entry
  points (:mod:`~hybrid_pin.kernels.compiled_calls`) and the kernel that holds the model's
  arrays for them (:class:`~hybrid_pin.kernels.compiled.CompiledKernel`); the same math walked
  over the N states of a trajectory (:mod:`~hybrid_pin.kernels.compiled_batch`); the
  projections of Eq. (17) (:mod:`~hybrid_pin.kernels.compiled_terms`);
* :class:`~hybrid_pin.kernels.stacked.LoopKernel`: the buffers of one state (f, J, A), the
  det-sign monitor's calibration and the geometric branch check (Pinocchio's placements for
  the mode label, :func:`hybrid_pin.closures.mode_value`);
* :mod:`~hybrid_pin.kernels.at_state`: f, J, R, H, ṡ, γ, s̈ at one state a caller gives: the
  one owner for those callers.

Each model's kernel is built on first use and kept in its data
(:class:`hybrid_pin.model.HybridData`).
"""

from __future__ import annotations

from hybrid_pin.kernels.stacked import LoopKernel
from hybrid_pin.model_data import ModelData

__all__ = ["LoopKernel", "stacked_kernel"]


def stacked_kernel(model: ModelData) -> LoopKernel:
    """The closure kernel of ``model``'s hybrid data (built once)."""
    kernels = model.hybrid_data.kernels
    kern = kernels.get("stacked")
    if kern is None:
        kern = kernels["stacked"] = LoopKernel(model)
    return kern
