"""
When ``constraintDynamics`` returns NaN
=======================================

*"``pin.constraintDynamics`` on my closed chain returns NaN (or ``inf``), without an error."*
A planar four-bar closed by a 3D point constraint (``CONTACT_3D``) has one redundant row:
the loop cannot move along the pin axis, so the row along it is identically zero in the
constraint Jacobian and the KKT matrix of the constrained dynamics is singular. With the
proximal parameter ``mu = 0`` the solver factorises that singular matrix: the multipliers
blow up (1e30, ``inf``) and at some states the NaN spreads to s̈. Two ways out:

* give the solver a small proximal regularisation (``pin.ProximalSettings(accuracy, mu > 0,
  max_iter)``): it then converges to the least-squares multipliers;
* or keep only the independent rows: hybrid_pin selects the rows of each loop's plane in the
  cut frame and reduces the dynamics to the actuated coordinates
  (:meth:`hybrid_pin.reduction.ReducedDynamics.forward_dynamics`), where no singular system
  appears.
"""

import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/forging/forging.yaml")
s = robot.assemble(np.array([0.3, 0.1, 0.15, 0.0]))
tau = np.zeros(robot.model.nv)  # no actuator force: the arm falls


def constrained(s, ds, mu, max_iter):
    """Pinocchio's s̈ and lambda_c with the proximal settings (1e-14, mu, max_iter)."""
    data = robot.model.createData()
    pin.initConstraintDynamics(robot.model, data, robot.constraint_models, robot.constraint_datas)
    prox = pin.ProximalSettings(1e-14, mu, max_iter)
    dds = pin.constraintDynamics(robot.model, data, s, ds, tau, robot.constraint_models,
                                 robot.constraint_datas, prox)
    return dds.copy(), data.lambda_c.copy()


# %%
# The rank of the stacked 3D point-constraint Jacobian is below its row count: one row per
# planar loop is redundant.
data = robot.model.createData()
pin.computeJointJacobians(robot.model, data, s)
Jc = pin.getConstraintsJacobian(robot.model, data, robot.constraint_models,
                                [cm.createData() for cm in robot.constraint_models])
rows = Jc.shape[0]
print(f"{len(robot.constraint_models)} loops, {rows} rows, rank {np.linalg.matrix_rank(Jc)}")

# %%
# Twenty seeded assembled states, the arm falling from each: with ``mu = 0`` (and one
# iteration) some s̈ are NaN, and the multipliers ``lambda_c`` reach 1e30 or overflow even where
# s̈ is finite — the undetermined axial force; with ``mu = 1e-12`` everything is finite and
# bounded, and s̈ matches hybrid_pin's reduced forward dynamics, which never forms the
# singular system.
rng = np.random.default_rng(0)
dyn = ReducedDynamics(robot)
nan_states, lam_bad, lam_good, gap = 0, 0.0, 0.0, 0.0
for _ in range(20):
    u = np.array([rng.uniform(-1, 1), rng.uniform(0.05, 0.25), rng.uniform(0.05, 0.25),
                  rng.uniform(-1, 1)])
    s = robot.assemble(u)
    ds = robot.velocity(s, 0.1 * rng.normal(size=4))
    bad, lam0 = constrained(s, ds, mu=0.0, max_iter=1)
    good, lam1 = constrained(s, ds, mu=1e-12, max_iter=50)
    nan_states += not np.all(np.isfinite(bad))
    lam_bad = max(lam_bad, float(np.abs(lam0).max()) if np.all(np.isfinite(lam0)) else np.inf)
    lam_good = max(lam_good, float(np.abs(lam1).max()))
    ddu = dyn.forward_dynamics(s, ds, np.zeros(robot.n_u))
    gap = max(gap, float(np.abs(good[list(robot.u_idx)] - ddu).max()))
print(f"mu = 0:     {nan_states} of 20 states with a NaN in s̈, largest |lambda_c| {lam_bad:.3g}")
print(f"mu = 1e-12: largest |lambda_c| {lam_good:.3g} N, largest |ü - ü_hybrid_pin| {gap:.2g}")
assert np.linalg.matrix_rank(Jc) < rows
assert nan_states > 0 or lam_bad > 1e20  # the symptom: garbage multipliers or NaN
#: two solvers of the same dynamics at assembled, well-conditioned states agree to near round-off
TOL = 1e-8
assert lam_good < 1e6 and gap < TOL
