"""Tests of hybrid_pin.reduction.fast: the fused per-state calls (issue 13).

The inverse dynamics and a simulator stage in one compiled call each, against the same robot
with the compiled kernel switched off (Pinocchio and numpy only); the input checks the fused
call does in compiled code give the errors of the full path (the same typed error, nothing
changed in the warm start); inputs numba would compile again for are copied. Tolerance:
dynamics along a motion 1e-9 relative."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import compiled_switched_off, forging, pinocchio_robot, rel

import hybrid_pin
from hybrid_pin.exceptions import HybridPinError, JointLimitError
from hybrid_pin.kernels import compiled
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

DYN_TOL = 1e-9


def scaled_inertias(robot, factor: float) -> None:
    model = robot.model
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                        inertia.inertia * factor)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_overflowing_forces_raise():
    """u̇ so large that τ_u overflows: HybridPinError, not an inf or a NaN returned."""
    rd, u, du, ddu = warm_dynamics()
    with pytest.raises(HybridPinError, match="tau_u is not finite"):
        rd.inverse_dynamics(u, np.array([1.2e154, 0.0, 0.0, 0.0]), ddu)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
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


@pytest.mark.hostile
def test_a_strided_u_is_copied_not_compiled_again(forging_robot):
    """A strided (non-contiguous) u would make numba compile its kernel again for that layout
    (2-4 s once inside a control loop); it is copied instead: the kernel keeps one signature."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    from hybrid_pin.kernels import compiled_dynamics

    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    zero = np.zeros(4)
    first = dyn.inverse_dynamics(u, zero, zero).tau_u
    before = len(compiled_dynamics.step_inverse.signatures)
    wide = np.zeros((4, 3))
    wide[:, 1] = u + 1e-4
    strided = wide[:, 1]
    assert not strided.flags.c_contiguous
    second = dyn.inverse_dynamics(strided, zero[::1], zero).tau_u
    assert len(compiled_dynamics.step_inverse.signatures) == before
    expected = hybrid_pin.ReducedDynamics(forging_robot.copy()).inverse_dynamics(
        np.ascontiguousarray(strided), zero, zero).tau_u
    np.testing.assert_allclose(second, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert not np.allclose(first, second)


def _compiled_signatures() -> int:
    """How many specialisations numba holds over every compiled kernel of the package."""
    from hybrid_pin.kernels import compiled_calls, compiled_dynamics, compiled_math, compiled_terms

    return sum(len(obj.signatures) for mod in (compiled_calls, compiled_dynamics, compiled_math,
                                               compiled_terms)
               for obj in vars(mod).values() if hasattr(obj, "signatures"))


@pytest.mark.hostile
def test_read_only_and_broadcast_inputs_are_copied_not_compiled_again(forging_robot):
    """A read-only array or a broadcast view is another numba type: copied, never compiled
    for (each first call took 4-5 s before); the answers equal those of plain arrays."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    s = forging_robot.assemble(u)
    ds = forging_robot.velocity(s, np.array([0.1, 0.01, 0.0, 0.0]))
    tau = dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4)).tau_u
    plain = dyn.forward_dynamics(s, ds, tau)
    dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4))
    before = _compiled_signatures()
    ro_s, ro_ds = s.copy(), ds.copy()
    ro_s.flags.writeable = ro_ds.flags.writeable = False
    zero_b = np.broadcast_to(0.0, (4,))
    np.testing.assert_array_equal(dyn.forward_dynamics(ro_s, ro_ds, tau), plain)
    dyn.forward_dynamics(s, np.broadcast_to(0.0, ds.shape), tau)
    dyn.inverse_dynamics(u, zero_b, zero_b)
    ro_u = u.copy()
    ro_u.flags.writeable = False
    dyn.inverse_dynamics(ro_u, np.zeros(4), np.zeros(4))
    assert _compiled_signatures() == before
