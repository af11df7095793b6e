"""The force limits of the actuated joints: one owner for "how hard may actuator k push and pull".

A plain actuated joint has one symmetric limit, the URDF's ``<limit effort>`` (read by
Pinocchio into ``model.effortLimit``): τ_k ∈ [−effort, +effort] [N m or N]. A hydraulic cylinder
pushes harder than it pulls (p·A_bore against p·(A_bore − A_rod)); its two limits are kept as
``(lower, upper)`` bounds. Every check that compares a force with a limit (statics, studies, the
load chart, the MJCF actuator ranges) asks :func:`effort_bounds` and nothing else.

=========  ====================================================================================
symbol     meaning
=========  ====================================================================================
τ_u        generalised force of the actuated joints [N m on a revolute, N on a prismatic]
lower      (n,) most negative τ_u allowed (pull on a cylinder) [N m or N], ≤ 0
upper      (n,) most positive τ_u allowed (push on a cylinder) [N m or N], ≥ 0
=========  ====================================================================================
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.model_data import ModelData

__all__ = ["effort_bounds"]


def effort_bounds(robot: ModelData) -> tuple[np.ndarray, np.ndarray]:
    """(n,) lower and upper force limits of the actuated joints, order of ``robot.u_names``.

    Args:
        robot: the hybrid model.

    Returns:
        ``(lower, upper)`` [N m or N]: −effort and +effort of each joint's URDF limit (an
        unlimited joint gives ±inf, and so does effort 0: a URDF joint with no ``<limit>``, such
        as a ``continuous`` one, loads with effort 0, which no actuator means); for the stroke
        joint of a described cylinder (an ``<hp:cylinder>`` record of the URDF) −pull and
        +push, τ > 0 extending it. A hand-written loop carries no cylinder record: its stroke
        keeps the symmetric limit, whatever the direction of its prismatic axis.
    """
    model = robot.model
    effort = np.array([model.effortLimit[model.joints[model.getJointId(u)].idx_v]
                       for u in robot.u_names], dtype=float)
    effort[effort == 0.0] = np.inf  # no <limit> stated, not a zero-force actuator
    lower, upper = -effort, effort.copy()
    for cyl in robot.records.cylinders:
        if cyl.joint in robot.u_names:
            k = robot.u_names.index(cyl.joint)
            lower[k], upper[k] = -cyl.pull, cyl.push
    return lower, upper
