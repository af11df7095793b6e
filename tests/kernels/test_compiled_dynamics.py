"""Tests of hybrid_pin.kernels.compiled_dynamics: the compiled rnea and crba (issue 13).

Oracles: ``pin.rnea`` and ``pin.crba`` (Pinocchio's recursions, second algorithms) at random
states; the closed forms of a pendulum and a vertical slider. Tolerances: 1e-12 relative to the
size of τ (the same sums in another order); the closed forms 1e-12 relative."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from _arms import arm, compiled_switched_off, forging, pinocchio_robot, rel

from hybrid_pin.kernels import compiled_dynamics as cdyn
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available, tree_arrays
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")


TOL = 1e-12
DYN_TOL = 1e-9
POINT_ARMS = ("forging", "A", "B", "C", "D", "A_cylinder", "mixed")


def compiled_model(model: pin.Model) -> tuple:
    """(ji, jf, bi) of ``model`` for the compiled recursions (it must be served)."""
    tree = tree_arrays(model)
    bi = cdyn.inertia_array(model)
    assert tree is not None and bi is not None
    return (*tree, bi)


def compiled_tau(model: pin.Model, q, v, a) -> np.ndarray:
    tau = np.zeros(model.nv)
    cdyn.rnea(*compiled_model(model), np.asarray(q, float), np.asarray(v, float),
              np.asarray(a, float), np.zeros((model.njoints, 27)), tau)
    return tau


@pytest.mark.parametrize("name", POINT_ARMS)
def test_rnea_equals_pinocchio(name):
    """At random (q, v, a), with the arm's own inertias, then with armature and a tilted
    gravity: the compiled recursion against pin.rnea."""
    model = (forging() if name == "forging" else arm(name)).model.copy()
    data = model.createData()
    rng = np.random.default_rng(11)
    for trial in range(20):
        if trial == 10:
            model.armature[:] = rng.uniform(0.0, 2.0, model.nv)
            model.gravity.linear = np.array([1.5, -2.0, -9.0])
        q, v, a = (rng.uniform(-2.0, 2.0, model.nv) for _ in range(3))
        assert rel(compiled_tau(model, q, v, a), pin.rnea(model, data, q, v, a)) < TOL


def compiled_mass(model: pin.Model, q) -> np.ndarray:
    mass = np.full((model.nv, model.nv), np.nan)  # (every entry must be written)
    cdyn.crba(*compiled_model(model), np.asarray(q, float), np.zeros((model.njoints, 27)), mass)
    return mass


@pytest.mark.parametrize("name", POINT_ARMS)
def test_crba_equals_pinocchio(name):
    """At random q, with the arm's own inertias, then with armature: the compiled composite
    rigid bodies against pin.crba (whose upper triangle is M), both triangles."""
    model = (forging() if name == "forging" else arm(name)).model.copy()
    data = model.createData()
    rng = np.random.default_rng(12)
    for trial in range(20):
        if trial == 10:
            model.armature[:] = rng.uniform(0.0, 2.0, model.nv)
        q = rng.uniform(-2.0, 2.0, model.nv)
        want = np.triu(pin.crba(model, data, q))
        want = want + np.triu(want, 1).T
        assert rel(compiled_mass(model, q), want) < TOL


def one_joint_model(joint: pin.JointModel, mass: float, com, inertia_c, gravity) -> pin.Model:
    model = pin.Model()
    jid = model.addJoint(0, joint, pin.SE3.Identity(), "j")
    model.appendBodyToJoint(jid, pin.Inertia(mass, np.asarray(com, float),
                                             np.asarray(inertia_c, float)), pin.SE3.Identity())
    model.gravity.linear = np.asarray(gravity, float)
    return model


def test_rnea_closed_forms():
    """A pendulum about z under gravity -y: M = I_zz + m l², τ = M q̈ + m g l cos q
    (l = arm_l); a slider along z under gravity -z: M = m, τ = m (q̈ + g). Neither depends on
    v for one joint (no Coriolis)."""
    m, arm_l, izz, g = 2.5, 0.7, 0.3, 9.81
    pend = one_joint_model(pin.JointModelRZ(), m, [arm_l, 0.0, 0.0], np.diag([0.1, 0.2, izz]),
                           [0.0, -g, 0.0])
    slider = one_joint_model(pin.JointModelPZ(), m, [0.1, 0.2, 0.3], np.diag([0.1, 0.2, 0.3]),
                             [0.0, 0.0, -g])
    assert abs(compiled_mass(pend, [0.4])[0, 0] - (izz + m * arm_l * arm_l)) <= TOL
    assert abs(compiled_mass(slider, [0.4])[0, 0] - m) <= TOL
    for q, v, a in ((0.3, 1.2, -0.4), (-2.0, -3.0, 5.0), (1.0, 0.0, 0.0)):
        want = (izz + m * arm_l * arm_l) * a + m * g * arm_l * math.cos(q)
        assert abs(compiled_tau(pend, [q], [v], [a])[0] - want) <= TOL * max(1.0, abs(want))
        want = m * (a + g)
        assert abs(compiled_tau(slider, [q], [v], [a])[0] - want) <= TOL * max(1.0, abs(want))


def test_rnea_declined_where_it_differs(monkeypatch):
    """A planted wrong mass: its self-check fails and the compiled rnea alone is not used
    (the step still is); the dynamics stay those of the Pinocchio path. A gravity with an
    angular part: not served at all."""
    robot = forging().copy()
    other = pinocchio_robot(forging(), monkeypatch)
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    ck = stacked_kernel(robot).compiled
    assert ck is not None and ck.bi is not None
    ck.bi[2, 0] *= 2.0
    assert ck.self_check() and ck.bi is None
    U, dU, ddU = paper_input(np.arange(10) * 1e-3)
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
        assert rel(a.tau_u, b.tau_u) < DYN_TOL
    model = forging().model.copy()
    model.gravity.angular = np.array([0.0, 0.0, 1.0])
    assert cdyn.inertia_array(model) is None
