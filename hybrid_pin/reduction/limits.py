"""Position limits of the actuated joints: the check that a motion stays inside them.

:func:`check_actuated_limits` finds the first sample (and in it the first actuated joint, in the
order of ``robot.u_names``) whose value lies outside ``[lowerPositionLimit, upperPositionLimit]``
of the Pinocchio model, and raises :class:`~hybrid_pin.exceptions.JointLimitError` naming it.
The inverse dynamics (per state and per trajectory) and the simulation run it unless asked not
to (``check_limits=False``, ``stop_at_limits=False``); a joint without limits (±inf) is never
out of them. Assembly itself does not enforce limits.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.exceptions import JointLimitError
from hybrid_pin.model_data import ModelData

__all__ = ["LIMIT_TOL", "actuated_limits", "check_actuated_limits", "first_violation",
           "slack_limits"]

#: slack on each limit [m or rad]: a sampled motion that ends exactly on a limit (a linspace
#: from lower to upper) may overshoot it by round-off; well below any mechanical tolerance
LIMIT_TOL = 1e-9


def actuated_limits(robot: ModelData) -> tuple[np.ndarray, np.ndarray]:
    """(n,) lower and upper position limits of the actuated joints [rad, m] (±inf: none)."""
    return (robot.model.lowerPositionLimit[robot.u_idx].copy(),
            robot.model.upperPositionLimit[robot.u_idx].copy())


def slack_limits(robot: ModelData) -> tuple[np.ndarray, np.ndarray]:
    """(n,) lower - LIMIT_TOL and upper + LIMIT_TOL: the bounds a value must stay within."""
    lo, hi = actuated_limits(robot)
    return lo - LIMIT_TOL, hi + LIMIT_TOL


def first_violation(robot: ModelData, U: np.ndarray) -> tuple[int, int] | None:
    """``(sample, column)`` of the first value of U (N, n) outside its limits, or None."""
    lo, hi = slack_limits(robot)
    U = np.atleast_2d(U)
    bad = (U < lo) | (U > hi)
    if not bad.any():
        return None
    k = int(np.argmax(bad.any(axis=1)))
    return k, int(np.argmax(bad[k]))


def check_actuated_limits(robot: ModelData, U: np.ndarray, *, single: bool = False,
                          offset: int = 0, time: float | None = None, result=None) -> None:
    """Raise JointLimitError at the first sample and joint of U outside the limits.

    Args:
        robot: the model whose ``lowerPositionLimit``/``upperPositionLimit`` apply.
        U: (N, n) or (n,) actuated coordinates [rad, m], order of ``robot.u_names``.
        single: U is one state: the error names no sample.
        offset: index of U's first row in the caller's numbering (a simulation step).
        time, result: passed to the error (a simulation's step time and partial result).

    Raises:
        JointLimitError: naming the joint, the sample, the value and the limits.
    """
    found = first_violation(robot, U)
    if found is None:
        return
    k, j = found
    lo, hi = actuated_limits(robot)
    value = float(np.atleast_2d(U)[k, j])
    raise JointLimitError(robot.u_names[j], None if single else offset + k, value,
                          (float(lo[j]), float(hi[j])), time=time, result=result)
