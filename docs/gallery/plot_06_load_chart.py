"""
A load chart of the loader crane
================================

:func:`hybrid_pin.compute_load_chart`: at each point of an outreach × height grid the arm is
placed by inverse kinematics (the telescope held), the holding forces are split into the arm's
own and those per kg of payload, and the rated capacity is the largest payload for which every
cylinder stays within its push and pull limits. A coarse grid here; ``hybrid-pin load-chart``
writes the full chart with the governing limit per point.
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin

robot = hybrid_pin.load("../../robots/examples/loader_crane/loader_crane.yaml")
radius = np.linspace(1.5, 6.0, 7)  # [m]
height = np.linspace(0.5, 6.0, 6)  # [m]
chart = hybrid_pin.compute_load_chart(robot, radius, height, fix={"q_tele": 1.5})
cap = np.where(chart.reachable, chart.capacity, np.nan)
fig, ax = plt.subplots(figsize=(6, 4))
mesh = ax.pcolormesh(radius, height, cap.T if cap.shape == (radius.size, height.size) else cap,
                     shading="nearest", cmap="magma")
fig.colorbar(mesh, label="rated capacity [kg]")
ax.set(xlabel="outreach [m]", ylabel="height [m]", title="telescope out 1.5 m")
fig.tight_layout()
print("reachable points:", int(np.sum(chart.reachable)), "of", chart.reachable.size)
