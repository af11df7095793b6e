"""
The forging robot's kinematics (the paper's Figs. 8-9)
======================================================

The paper's input motion (q1 = πt/15, q12 = 0.1 + 0.01t, q22 = 0.15 + 0.005t, q4 = πt/15),
assembled at every sample: the dependent joints z follow from the loop closures, and the end
effector's path follows from s. ``hybrid-pin forging kinematics`` writes the same as CSV and
figures; here 61 samples over the paper's 15 s.
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.paper import paper_input

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
t = np.linspace(0.0, 15.0, 61)  # [s]
U, dU, ddU = paper_input(t)
S = robot.assemble_trajectory(U)
E = np.array([robot.frame_position(s) for s in S])  # [m]
Z = S[:, list(robot.z_idx)]

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.4))
for k, name in enumerate("xyz"):
    ax1.plot(t, E[:, k], label=name)
ax1.set(xlabel="t [s]", ylabel="end effector [m]", title="end effector (world)")
ax1.legend()
for k, name in enumerate(robot.z_names):
    ax2.plot(t, Z[:, k], label=name)
ax2.set(xlabel="t [s]", ylabel="z [rad]", title="dependent joints")
ax2.legend(fontsize=7, ncol=2)
fig.tight_layout()
print("largest closure residual along the motion:",
      max(np.abs(robot.residual(s)).max() for s in S))
