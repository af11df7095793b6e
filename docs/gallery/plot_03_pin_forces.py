"""
Pin forces of the forging robot's loops
=======================================

The multipliers λ of the paper's Eq. (10), as the force each cut pin exerts on its successor
body, along the paper's motion: two in-plane components per loop in the cut frame C (the
convention is in :doc:`/guide/dynamics`; the axial component of a planar loop is not determined
by the dynamics and is not reported).
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
dyn = ReducedDynamics(robot)
t = np.linspace(0.0, 15.0, 31)  # [s]
U, dU, ddU = paper_input(t)
forces = {loop.name: [] for loop in robot.loops}
for u, du, ddu in zip(U, dU, ddU):
    res = dyn.inverse_dynamics(u, du, ddu)
    for name, f in dyn.reaction_forces(res.s, res.ds, ddu).items():
        forces[name].append(f)

fig, axes = plt.subplots(1, len(forces), figsize=(11, 3), sharex=True)
for ax, (name, f) in zip(axes, forces.items()):
    f = np.array(f) / 1e3
    ax.plot(t, f[:, 0], label="along e1")
    ax.plot(t, f[:, 1], label="along e2")
    ax.set(title=name, xlabel="t [s]")
axes[0].set_ylabel("pin force on the successor [kN]")
axes[0].legend(fontsize=8)
fig.tight_layout()
