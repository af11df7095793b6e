"""
The four loop types, assembled
==============================

The paper's loop types A-D (Figs. 3-4) differ in which members form the tree and which pin is
cut (:doc:`/guide/loops`). :func:`hybrid_pin.examples.single_loop_arm` builds one small arm per
type; each is assembled at the middle of its actuated ranges and drawn in its plane: joint
origins joined along the tree (blue), the two cut bodies drawn out to the cut pin (green),
the pin's two copies marked red and gold (they coincide).
"""

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.examples import LOOP_TYPES, single_loop_arm

fig, axes = plt.subplots(1, 4, figsize=(11, 3))
for ax, kind in zip(axes, LOOP_TYPES):
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(single_loop_arm(kind)))
    lo = robot.model.lowerPositionLimit[list(robot.u_idx)]
    hi = robot.model.upperPositionLimit[list(robot.u_idx)]
    u = np.where(np.isfinite(lo + hi), 0.5 * (lo + hi), 0.0)
    s = robot.assemble(u)
    data = robot.model.createData()
    pin.forwardKinematics(robot.model, data, s)
    for j in range(1, robot.model.njoints):
        a, b = data.oMi[robot.model.parents[j]].translation, data.oMi[j].translation
        ax.plot([a[0], b[0]], [a[2], b[2]], "o-", color="tab:blue")
    for cm in robot.constraint_models:
        p1 = (data.oMi[cm.joint1_id] * cm.joint1_placement).translation
        p2 = (data.oMi[cm.joint2_id] * cm.joint2_placement).translation
        for joint, point in ((cm.joint1_id, p1), (cm.joint2_id, p2)):  # the bodies to the pin
            origin = data.oMi[joint].translation
            ax.plot([origin[0], point[0]], [origin[2], point[2]], "-", color="tab:green")
        ax.plot(*p1[[0, 2]], "o", ms=9, color="tab:red")
        ax.plot(*p2[[0, 2]], "o", ms=5, color="gold")
    ax.set(title=f"type {kind}", aspect="equal", xticks=[], yticks=[])
fig.tight_layout()
