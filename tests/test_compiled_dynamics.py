"""The compiled tree dynamics (hybrid_pin.kernels.compiled_dynamics, issue 13: rnea and crba)
and the fused per-state calls of ReducedDynamics.inverse_dynamics and of a simulator stage
(hybrid_pin.reduction.fast).

Oracles: ``pin.rnea`` and ``pin.crba`` (Pinocchio's recursions, second algorithms) at random
states; the closed forms of a pendulum and a vertical slider; and, end to end, the same robot
with the compiled kernel switched off (Pinocchio and numpy only). The input checks the fused call does in
compiled code are compared with the errors of the full path (the same typed error, nothing
changed in the warm start).

Tolerances: rnea and crba against Pinocchio 1e-12 relative to the size of τ (the same sums in another
order); the closed forms 1e-12 relative; dynamics along a motion 1e-9 (as tests/test_compiled).
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest
from _arms import arm, compiled_switched_off, forging, pinocchio_robot, rel

from hybrid_pin.exceptions import HybridPinError, JointLimitError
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


def scaled_inertias(robot, factor: float) -> None:
    model = robot.model
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                        inertia.inertia * factor)


def test_a_new_dynamics_reads_edited_inertias(monkeypatch):
    """Inertias and gravity edited in place after the robot was used: a new ReducedDynamics
    gives the τ_u of the Pinocchio path on the same edit (not the stale compiled copy)."""
    robot = forging().copy()
    U, dU, ddU = paper_input(np.arange(5) * 1e-3)
    first = ReducedDynamics(robot)
    for k in range(3):
        first.inverse_dynamics(U[k], dU[k], ddU[k])
    other = pinocchio_robot(forging(), monkeypatch)
    for r in (robot, other):
        scaled_inertias(r, 1.25)
        r.model.gravity.linear = np.array([0.5, 0.0, -9.0])
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
        assert rel(a.tau_u, b.tau_u) < DYN_TOL


def test_inverse_dynamics_is_one_compiled_call(monkeypatch):
    """Along the Fig. 10 motion every warm call after the first takes the fused call, and its
    τ_u and lifted state are those of the Pinocchio path."""
    robot = forging().copy()
    other = pinocchio_robot(forging(), monkeypatch)
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    taken = []
    inner = fast.stepper.inverse_compiled

    def spy(*args):
        out = inner(*args)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(fast.stepper, "inverse_compiled", spy)
    U, dU, ddU = paper_input(np.arange(30) * 1e-3)
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
        for x, y in ((a.tau_u, b.tau_u), (a.s, b.s), (a.ds, b.ds), (a.dds, b.dds)):
            assert rel(x, y) < DYN_TOL
    assert taken[1:] == [True] * (U.shape[0] - 1)


def warm_dynamics(robot=None):
    """A ReducedDynamics warm after two Fig. 10 ticks, and the third tick's (u, u̇, ü)."""
    rd = ReducedDynamics(robot if robot is not None else forging().copy())
    U, dU, ddU = paper_input(np.arange(3) * 1e-3)
    for k in range(2):
        rd.inverse_dynamics(U[k], dU[k], ddU[k], check_limits=False)
    return rd, U[2], dU[2], ddU[2]


@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_refused_inputs_raise_and_change_nothing(which, bad):
    """A non-finite u, u̇ or ü from a warm start: the full path's ValueError naming it, and
    the warm start as it was."""
    rd, *args = warm_dynamics()
    prev = rd.stepper.prev.copy()
    args[which] = args[which].copy()
    args[which][1] = bad
    with pytest.raises(ValueError, match=("u", "du", "ddu")[which] + " has non-finite"):
        rd.inverse_dynamics(*args)
    assert np.array_equal(rd.stepper.prev, prev)


def test_limits_from_a_warm_start():
    """u beyond an actuated limit: JointLimitError naming the joint (nothing changed); with
    check_limits=False the same τ_u as a robot without that limit."""
    robot = forging().copy()
    rd, u, du, ddu = warm_dynamics()
    name = robot.u_names[0]
    jid = robot.model.getJointId(name)
    robot.model.upperPositionLimit[robot.model.joints[jid].idx_q] = u[0] - 0.01
    limited, _, _, _ = warm_dynamics(robot)
    prev = limited.stepper.prev.copy()
    with pytest.raises(JointLimitError, match=name):
        limited.inverse_dynamics(u, du, ddu)
    assert np.array_equal(limited.stepper.prev, prev)
    free = limited.inverse_dynamics(u, du, ddu, check_limits=False)
    assert rel(free.tau_u, rd.inverse_dynamics(u, du, ddu).tau_u) < DYN_TOL


def test_other_input_types_take_the_full_path():
    """Lists, float32 and a strided view give the same τ_u as float64 arrays."""
    rd, u, du, ddu = warm_dynamics()
    want = warm_dynamics()[0].inverse_dynamics(u, du, ddu).tau_u
    for conv in (lambda x: x.tolist(), lambda x: x.astype(np.float32).astype(np.float64),
                 lambda x: np.repeat(x, 2)[::2]):
        rd2, *_ = warm_dynamics()
        got = rd2.inverse_dynamics(conv(u), conv(du), conv(ddu)).tau_u
        assert rel(got, want) < 1e-6  # (float32 rounds u to 6e-8 relative)
    with pytest.raises(ValueError, match="u has shape"):
        rd.inverse_dynamics(u[:-1], du, ddu)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_overflowing_forces_raise():
    """u̇ so large that τ_u overflows: HybridPinError, not an inf or a NaN returned."""
    rd, u, du, ddu = warm_dynamics()
    with pytest.raises(HybridPinError, match="tau_u is not finite"):
        rd.inverse_dynamics(u, np.array([1.2e154, 0.0, 0.0, 0.0]), ddu)


def test_simulator_stages_are_one_compiled_call(monkeypatch):
    """Every RK4 stage of a forging simulation after the first takes the fused call, and the
    run is that of the Pinocchio path (0.1 s, state by state, energies and work)."""
    robot = forging().copy()
    other = pinocchio_robot(forging(), monkeypatch)
    U, dU, ddU = paper_input(np.array([0.0]))
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    tau = fast.inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
    taken = []
    inner = fast.stage_acceleration

    def spy(*args):
        out = inner(*args)
        taken.append(out is not None)
        return out

    monkeypatch.setattr(fast, "stage_acceleration", spy)
    a = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3)
    with compiled_switched_off(monkeypatch):
        b = slow.simulate(U[0], dU[0], tau, 0.1, 1e-3)
    assert len(taken) == 4 * 100 + 1 and all(taken[1:])
    for field in ("U", "dU", "S", "kinetic", "potential", "work", "sigma_min"):
        assert rel(getattr(a, field), getattr(b, field)) < DYN_TOL, field


def test_payload_takes_the_pinocchio_path(monkeypatch):
    """A payload swaps the dynamics' model for a loaded copy: the fused calls (whose inertias
    are the robot's) decline, and simulate and inverse dynamics with a payload are those of
    the Pinocchio path on the same payload, while the unloaded run differs from them."""
    robot = forging().copy()
    other = pinocchio_robot(forging(), monkeypatch)
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    U, dU, ddU = paper_input(np.arange(3) * 1e-3)
    tau = fast.inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
    a = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3, payload=50.0)
    bare = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3)
    with compiled_switched_off(monkeypatch):
        b = slow.simulate(U[0], dU[0], tau, 0.1, 1e-3, payload=50.0)
    assert rel(a.dU, b.dU) < DYN_TOL and rel(a.work, b.work) < DYN_TOL
    assert rel(bare.dU, b.dU) > 1e-4  # (the payload matters: the comparison can fail)
    for k in range(U.shape[0]):
        x = fast.inverse_dynamics(U[k], dU[k], ddU[k], payload=50.0)
        with compiled_switched_off(monkeypatch):
            y = slow.inverse_dynamics(U[k], dU[k], ddU[k], payload=50.0)
        assert rel(x.tau_u, y.tau_u) < DYN_TOL


def test_refresh_reads_an_edit_in_place(monkeypatch):
    """Inertias and gravity edited in place on a robot a ReducedDynamics already uses: after
    refresh() its τ_u is that of the Pinocchio path on the same edit."""
    robot = forging().copy()
    other = pinocchio_robot(forging(), monkeypatch)
    fast, slow = ReducedDynamics(robot), ReducedDynamics(other)
    U, dU, ddU = paper_input(np.arange(6) * 1e-3)
    for k in range(3):
        fast.inverse_dynamics(U[k], dU[k], ddU[k])
    for r in (robot, other):
        scaled_inertias(r, 3.0)
        r.model.gravity.linear = np.array([0.0, 0.0, -1.62])
    fast.refresh()
    for k in range(3, U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        with compiled_switched_off(monkeypatch):
            b = slow.inverse_dynamics(U[k], dU[k], ddU[k])
        assert rel(a.tau_u, b.tau_u) < DYN_TOL
