"""
A simulation that keeps its loops closed
========================================

*"I integrate ``constraintDynamics`` and after a few seconds my closed chain comes apart."*
Integrating s̈ of the full configuration lets the closure residual f(s) drift: the constraint
holds on the acceleration only, and integration errors accumulate (Baumgarte terms slow the
drift, they do not remove it). :meth:`hybrid_pin.reduction.ReducedDynamics.simulate` integrates
the minimal-form dynamics M̄ü + C̄u̇ + Ḡ = τ_u in the actuated coordinates u only (RK4) and
re-closes z from u at every stage, so the loops are closed to round-off at every step.

Below: the forging robot for 0.3 s under its holding forces at the start pose while its two
revolute joints swing, both ways, with the same step.
The checks: our residual stays at round-off, the naive one grows; and the energy balance (an
oracle independent of the integrator's algebra) holds on ours.
"""

import matplotlib.pyplot as plt
import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
dyn = ReducedDynamics(robot)
u0 = np.array([0.0, 0.1, 0.15, 0.0])
T, dt = 0.3, 2e-3  # [s]
du0 = np.array([0.5, 0.0, 0.0, 0.5])  # [rad/s, m/s, m/s, rad/s]
hold = dyn.inverse_dynamics(u0, np.zeros(4), np.zeros(4)).tau_u
run = dyn.simulate(u0, du0, hold, t_end=T, dt=dt)

# %%
# The naive way: semi-implicit Euler on Pinocchio's constrained accelerations of all of s.
model, data = robot.model, robot.model.createData()
pin.initConstraintDynamics(model, data, robot.constraint_models, robot.constraint_datas)
prox = pin.ProximalSettings(1e-14, 1e-12, 50)
s = robot.assemble(u0)
ds = robot.velocity(s, du0)
tau = np.zeros(model.nv)
tau[list(robot.u_idx)] = hold
naive = []
for _ in range(len(run.t) - 1):
    dds = pin.constraintDynamics(model, data, s, ds, tau,
                                 robot.constraint_models, robot.constraint_datas, prox)
    ds = ds + dt * dds
    s = pin.integrate(model, s, dt * ds)
    naive.append(np.abs(robot.residual(s)).max())

fig, ax = plt.subplots(figsize=(6, 3.2))
ax.semilogy(run.t, np.maximum(np.abs(run.residual), 1e-17), label="ReducedDynamics.simulate")
ax.semilogy(run.t[1:], naive, label="Euler on constraintDynamics")
ax.set_xlabel("t [s]")
ax.set_ylabel("closure residual max|f(s)| [m]")
ax.legend()
fig.tight_layout()

print("largest residual: ours", np.abs(run.residual).max(), " naive", max(naive))
#: a closed state is closed to round-off; the naive drift (growing with time) is orders above
assert np.abs(run.residual).max() < 1e-12 and max(naive) > 1e4 * np.abs(run.residual).max()

# %%
# Energy balance: kinetic + potential energy minus the work of τ_u is constant.
energy = run.kinetic + run.potential - run.work
print("energy drift [J]:", np.ptp(energy), "of", np.abs(run.potential).max())
#: RK4 at dt = 2 ms over 0.3 s: the drift is the integrator's error, far below 1e-6 of the energy
assert np.ptp(energy) < 1e-6 * np.abs(run.potential).max()
