"""The robot's limits in an optimal control problem: force limits as control bounds, stroke and
angle limits as a barrier cost on the state.

* :func:`control_bounds`: (lower, upper) of τ_u from :func:`hybrid_pin.actuators.effort_bounds`
  (the one owner of actuator force limits: push and pull of a described cylinder), for
  ``model.u_lb``/``model.u_ub`` and ``crocoddyl.SolverBoxFDDP``;
* :func:`limit_cost`: a ``crocoddyl.CostModelResidual`` with a quadratic barrier
  (``ActivationModelQuadraticBarrier``) on u outside [lower + margin, upper − margin] of the
  actuated joints' position limits (:func:`hybrid_pin.reduction.limits.actuated_limits`), zero
  inside; u̇ unbounded. A penalty, not a hard constraint: its weight sets how far past the
  inner bound a solution may lean (the margin keeps the hard limit clear).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.exceptions import SpecError
from hybrid_pin.model_data import ModelData
from hybrid_pin.ocp._croco import crocoddyl
from hybrid_pin.ocp.state import MinimalState
from hybrid_pin.reduction.limits import actuated_limits

__all__ = ["control_bounds", "limit_cost", "state_limits"]


def control_bounds(robot: ModelData) -> tuple[np.ndarray, np.ndarray]:
    """(n,) lower and upper τ_u [N·m, N]: :func:`~hybrid_pin.actuators.effort_bounds`."""
    return effort_bounds(robot)


def state_limits(robot: ModelData, margin: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """(2n,) lower and upper x = [u, u̇]: the actuated joints' limits shrunk by ``margin``
    [rad or m] on each side (±inf where a joint has none), u̇ unbounded.

    Raises:
        SpecError: ``margin`` negative or not smaller than half a joint's range (naming it).
    """
    lo, hi = actuated_limits(robot)
    if not (np.isfinite(margin) and margin >= 0):
        raise SpecError("margin", margin, "a finite margin >= 0 [rad or m]")
    narrow = np.isfinite(lo) & np.isfinite(hi) & (hi - lo <= 2 * margin)
    if narrow.any():
        k = int(np.argmax(narrow))
        raise SpecError("margin", margin, f"less than half the range of {robot.u_names[k]} "
                        f"([{lo[k]:.6g}, {hi[k]:.6g}])")
    inf = np.full(robot.n_u, np.inf)
    return np.concatenate([lo + margin, -inf]), np.concatenate([hi - margin, inf])


def limit_cost(state: MinimalState, margin: float = 0.0) -> Any:
    """The barrier cost on u outside the limits shrunk by ``margin`` (see the module
    docstring): 0.5 Σ (u − bound)² beyond a bound, to be added with a weight."""
    lo, hi = state_limits(state.robot, margin)
    activation = crocoddyl.ActivationModelQuadraticBarrier(crocoddyl.ActivationBounds(lo, hi))
    residual = crocoddyl.ResidualModelState(state, np.zeros(2 * state.n), state.n)
    return crocoddyl.CostModelResidual(state, activation, residual)
