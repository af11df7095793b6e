"""
Simulating the cylinder crane of the tutorial
=============================================

:meth:`~hybrid_pin.reduction.ReducedDynamics.simulate` integrates M̄ü + C̄u̇ + Ḡ = τ_u with
RK4 in the actuated coordinates, the loop re-closed at every stage. The tutorial's slewing
boom is held at 20° and then given 2 % more cylinder force than holding needs: it rises. The
energy balance (kinetic + potential − work of τ_u) stays constant to round-off.
"""

import matplotlib.pyplot as plt
import numpy as np
import yaml

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

text = open("../getting-started/tutorial.md", encoding="utf-8").read()
spec = yaml.safe_load(text.split("```yaml\n", 1)[1].split("```", 1)[0])  # the tutorial's arm
robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))
dyn = ReducedDynamics(robot)
pose = hybrid_pin.pose_to_u(robot, {"q1": 0.0, "q2": "20deg"})
hold = dyn.inverse_dynamics(pose.u, np.zeros(2), np.zeros(2)).tau_u
run = dyn.simulate(pose.u, np.zeros(2), hold * [1.0, 1.02], t_end=1.0, dt=1e-3)

fig, (ax1, ax2) = plt.subplots(1, 2, figsize=(9, 3.3))
ax1.plot(run.t, run.U[:, 1] * 1e3)
ax1.set(xlabel="t [s]", ylabel="lift stroke [mm]")
balance = run.kinetic + run.potential - run.work
ax2.plot(run.t, balance - balance[0])
ax2.set(xlabel="t [s]", ylabel="energy balance drift [J]")
fig.tight_layout()
print("closure residual at most", np.abs(run.residual).max())
