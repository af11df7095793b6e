"""
Actuator forces along the forging motion (the paper's Fig. 10)
==============================================================

:meth:`~hybrid_pin.reduction.ReducedDynamics.inverse_dynamics_trajectory` along the paper's
motion: the assembly is warm-started from sample to sample and the closure kinematics of all
samples are evaluated together (the batch route). τ1 and τ4 are torques [N m], F12 and F22 the
cylinder forces [N].
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
t = np.linspace(0.0, 15.0, 151)  # [s]
U, dU, ddU = paper_input(t)
tau, S = ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU)

labels = ["τ1 [N m]", "F12 [N]", "F22 [N]", "τ4 [N m]"]
fig, axes = plt.subplots(2, 2, figsize=(8, 5), sharex=True)
for ax, k in zip(axes.flat, range(4)):
    ax.plot(t, tau[:, k])
    ax.set_ylabel(labels[k])
for ax in axes[1]:
    ax.set_xlabel("t [s]")
fig.suptitle("τ_u = Rᵀ rnea(s, ṡ, s̈) along the motion")
fig.tight_layout()
print("peak |τ_u|:", {k: round(float(v), 1) for k, v in zip(robot.u_names, np.abs(tau).max(axis=0))})
