"""
Inverse dynamics on the actuated joints only
============================================

*"My arm has closed loops: how do I get the torques of the actuated joints only? ``rnea`` gives
a torque on every joint, the passive ones too."* On a closed-loop arm the passive joints cannot
take torque; the loops carry it. With u the actuated and z the dependent coordinates and the
velocity map R (ṡ = R u̇, from the loop Jacobian), the actuator forces are the projection
τ_u = Rᵀ rnea(s, ṡ, s̈) (the paper's Eq. 17) at a state that satisfies the loops.
:meth:`hybrid_pin.reduction.ReducedDynamics.inverse_dynamics` does it: it closes the loops
for u, lifts u̇ and ü to ṡ and s̈, runs one Pinocchio ``rnea`` and projects.

The check: apply those τ_u on the actuated joints (zero on the passive ones) to Pinocchio's own
constrained forward dynamics, ``pin.constraintDynamics``, and get back the ü we asked for.
"""

import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
dyn = ReducedDynamics(robot)
u = np.array([0.3, 0.1, 0.15, 0.2])  # [rad, m, m, rad]: q1, q12, q22, q4
du = np.array([0.2, 0.01, -0.02, 0.3])
ddu = np.array([0.5, 0.05, 0.02, -0.4])
res = dyn.inverse_dynamics(u, du, ddu)
print("tau_u [N m, N, N, N m] =", res.tau_u)

# %%
# The same state in Pinocchio: τ on the actuated joints of q's order, zero on the others.
tau = np.zeros(robot.model.nv)
tau[list(robot.u_idx)] = res.tau_u
data = robot.model.createData()
pin.initConstraintDynamics(robot.model, data, robot.constraint_models, robot.constraint_datas)
prox = pin.ProximalSettings(1e-14, 1e-12, 50)  # mu > 0: see the NaN recipe
dds = pin.constraintDynamics(robot.model, data, res.s, res.ds, tau, robot.constraint_models,
                             robot.constraint_datas, prox)
print("ü asked     ", ddu)
print("ü Pinocchio ", dds[list(robot.u_idx)])
#: agreement of two solvers of the same equations, each at round-off on this well-conditioned state
TOL = 1e-8
assert np.allclose(dds[list(robot.u_idx)], ddu, rtol=TOL, atol=TOL)
assert np.allclose(dds, res.dds, rtol=TOL, atol=TOL)  # and the whole s̈, passive joints too

# %%
# What ``rnea`` alone would say: a torque on every joint, passive ones included — the answer
# of an open tree, not of this arm.
print("rnea on the tree:", pin.rnea(robot.model, robot.model.createData(), res.s, res.ds, res.dds))
