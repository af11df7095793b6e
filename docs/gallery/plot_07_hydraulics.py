"""
Cylinder pressures and flows along a motion
===========================================

:func:`hybrid_pin.compute_hydraulics` turns the actuator forces and stroke rates of the
described cylinders into the pressurised chamber, its pressure, the flow the valve must supply
and the hydraulic power. Here the loader crane raises its main boom (lift stroke 0.2 → 0.8 m in
3 s, a smooth step) with 300 kg at the hook.
"""

import matplotlib.pyplot as plt
import numpy as np

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/examples/loader_crane/loader_crane.yaml")
t = np.linspace(0.0, 3.0, 61)  # [s]
x = t / t[-1]
shape, rate, acc = 10 * x**3 - 15 * x**4 + 6 * x**5, (30 * x**2 - 60 * x**3 + 30 * x**4) / 3.0, \
    (60 * x - 180 * x**2 + 120 * x**3) / 9.0
U = np.tile([0.0, 0.2, 0.3, 1.0], (t.size, 1))
dU, ddU = np.zeros_like(U), np.zeros_like(U)
U[:, 1] += 0.6 * shape
dU[:, 1], ddU[:, 1] = 0.6 * rate, 0.6 * acc
tau, S = ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU, payload=300.0)
states = hybrid_pin.compute_hydraulics(robot, tau, dU)

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.3))
for st in states:
    ax1.plot(t, st.pressure / 1e5, label=st.cylinder.name)
    ax2.plot(t, st.flow * 6e4, label=st.cylinder.name)
ax1.set(xlabel="t [s]", ylabel="chamber pressure [bar]")
ax2.set(xlabel="t [s]", ylabel="valve flow [L/min]")
ax1.legend()
fig.tight_layout()
