"""
Pin forces and their frames
===========================

*"What does ``lambda_c`` mean — which force, on which body, in which frame?"* In Pinocchio the
multipliers of a ``RigidConstraintModel`` are the contact force in the constraint's frame; on a
planar loop closed by a 3D point constraint one of its rows (along the pin axis) is redundant,
so that component is not determined. :meth:`hybrid_pin.reduction.ReducedDynamics.reaction_forces`
reports the determined part with a stated convention, per loop, in the cut frame C on the
predecessor side with n the pin axis:

* e1 = n × x_C / ‖n × x_C‖ and e2 = n × e1, so (e1, e2, n) is right-handed;
* ``[F_e1, F_e2]`` [N] is the force the pin exerts on the **successor** body (the predecessor
  receives the opposite).

We check it with a free-body moment balance on the boom of a cylinder crane held at rest: the
boom turns freely about its foot joint ``q2``, so the pin force and the boom's weight have zero
moment about that axis.
"""

import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

robot = hybrid_pin.load("../../robots/examples/loader_crane/loader_crane.yaml")
print("loops:", [loop.name for loop in robot.loops], " u:", robot.u_names)

# %%
# Hold the crane still at its reference pose and take the pin forces.
dyn = ReducedDynamics(robot)
u = np.array([0.5 * (lo + hi) if np.isfinite(lo + hi) else 0.0
              for lo, hi in zip(robot.model.lowerPositionLimit[list(robot.u_idx)],
                                robot.model.upperPositionLimit[list(robot.u_idx)])])
zero = np.zeros(robot.n_u)
res = dyn.inverse_dynamics(u, zero, zero)
forces = dyn.reaction_forces(res.s, res.ds, zero)
print({k: np.round(v, 1) for k, v in forces.items()})

# %%
# The frame C of each loop in the world, from Pinocchio's constraint model (joint 1 is the
# predecessor side), and the force in world axes by the convention above.
data = robot.model.createData()
pin.forwardKinematics(robot.model, data, res.s)
pin.computeJointJacobians(robot.model, data, res.s)


def pin_force_world(k, loop):
    cm = robot.constraint_models[k]
    oMc = data.oMi[cm.joint1_id] * cm.joint1_placement
    n = np.asarray(loop.record.axis, dtype=float)
    n /= np.linalg.norm(n)
    ref = np.array([1.0, 0, 0]) if abs(n[0]) < 0.9 else np.array([0, 1.0, 0])
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(n, e1)
    f_c = forces[loop.name][0] * e1 + forces[loop.name][1] * e2
    return oMc.translation, oMc.rotation @ f_c


# %%
# The lift cylinder's rod eye pins the main boom; the main boom turns about ``q_main``.
# Moment about that axis of everything acting on the boom and what hangs from it — the lift
# pin's force, the weights of the boom and its children, the fold cylinder's barrel pin
# cancelling inside — must vanish. We take the subtree of ``q_main`` as one free body: its
# external forces are gravity and the pins of loops that cross its boundary.
model = robot.model
jq = model.getJointId("q_main")
subtree = set(model.subtrees[jq])
g = model.gravity.linear  # [m/s²]
origin = data.oMi[jq].translation
J = pin.getJointJacobian(model, data, jq, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
axis = J[3:, model.joints[jq].idx_v]  # the joint's unit axis in world
weights = np.zeros(3)
for i in subtree:  # weights, about the joint origin
    com = data.oMi[i].act(model.inertias[i].lever)
    weights += np.cross(com - origin, model.inertias[i].mass * g)
pins = np.zeros(3)
for k, loop in enumerate(robot.loops):  # pins with one side inside the subtree
    succ = robot.constraint_models[k].joint2_id in subtree
    pred = robot.constraint_models[k].joint1_id in subtree
    if succ != pred:
        p, f = pin_force_world(k, loop)
        pins += np.cross(p - origin, f if succ else -f)
print(f"about q_main's axis: weights {weights @ axis:.3f} N m, pins {pins @ axis:.3f} N m")
#: a balance of moments of ~1e4 N m computed in double precision
TOL = 1e-9
assert abs((weights + pins) @ axis) < TOL * abs(weights @ axis)
