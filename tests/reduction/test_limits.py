"""Tests of hybrid_pin.reduction.limits: actuated position limits (issue 14 item 6).

Inverse dynamics and simulation refuse to run past an actuated joint's limits and name the
first sample (or step) and joint (:class:`hybrid_pin.JointLimitError`)."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import arm, forging

import hybrid_pin
from hybrid_pin import JointLimitError, ReducedDynamics
from hybrid_pin.paper.dynamics import paper_input

#: samples of the trajectories
BATCH_SAMPLES = 60
#: cylinder stroke limits of the A_cylinder example arm [m]
QK2_LIMITS = (0.0, 0.25)


def _stroke_motion(n_samples: int, lo: float, hi: float) -> tuple[np.ndarray, ...]:
    """A ramp of the cylinder stroke qk2 from lo to hi [m], q1 = q3 = 0, at rest."""
    U = np.zeros((n_samples, 3))
    U[:, 1] = np.linspace(lo, hi, n_samples)
    return U, np.zeros_like(U), np.zeros_like(U)


def route(request, name: str) -> None:
    """The compiled walk, or the stepped route (the per-state stepper, sample after sample)."""
    import hybrid_pin.assembly.trajectory as assembly_trajectory

    if name == "stepped":
        request.getfixturevalue("stepped")
    assert assembly_trajectory.walks(arm("A_cylinder")) == (name == "walked")


@pytest.mark.parametrize("name", ["walked", "stepped"])
def test_trajectory_past_a_stroke_limit_names_sample_and_joint(name: str, request) -> None:
    robot = arm("A_cylinder")
    assert robot.u_names == ("q1", "qk2", "q3")
    route(request, name)
    n_samples = BATCH_SAMPLES
    U, dU, ddU = _stroke_motion(n_samples, 0.1, 0.3)
    first = int(np.argmax(U[:, 1] > QK2_LIMITS[1]))
    with pytest.raises(JointLimitError, match=rf"'qk2'.* sample {first}\b") as info:
        ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU)
    err = info.value
    assert (err.joint, err.sample, err.limits) == ("qk2", first, QK2_LIMITS)
    assert err.value == pytest.approx(U[first, 1], abs=0.0)
    assert isinstance(err, hybrid_pin.HybridPinError) and isinstance(err, ValueError)


@pytest.mark.parametrize("name", ["walked", "stepped"])
def test_lower_limit_and_unchecked_route(name: str, request) -> None:
    """Below the lower limit too; ``check_limits=False`` computes, and inside the limits the
    result is the same with and without the check (the check changes no number)."""
    robot = arm("A_cylinder")
    route(request, name)
    n_samples = BATCH_SAMPLES
    rd = ReducedDynamics(robot)
    U, dU, ddU = _stroke_motion(n_samples, 0.05, -0.01)
    with pytest.raises(JointLimitError, match="'qk2'.*below its lower limit"):
        rd.inverse_dynamics_trajectory(U, dU, ddU)
    tau, _ = rd.inverse_dynamics_trajectory(U, dU, ddU, check_limits=False)
    assert np.isfinite(tau).all()
    inside = _stroke_motion(n_samples, QK2_LIMITS[0], QK2_LIMITS[1])  # ends exactly on both
    a, _ = rd.inverse_dynamics_trajectory(*inside)
    b, _ = rd.inverse_dynamics_trajectory(*inside, check_limits=False)
    assert np.array_equal(a, b)


def test_per_state_inverse_dynamics_checks_one_state() -> None:
    rd = ReducedDynamics(arm("A_cylinder"))
    zero = np.zeros(3)
    with pytest.raises(JointLimitError, match=r"'qk2' leaves its limits: value 0\.26") as info:
        rd.inverse_dynamics(np.array([0.0, 0.26, 0.0]), zero, zero)
    assert info.value.sample is None
    assert np.isfinite(rd.inverse_dynamics(np.array([0.0, 0.26, 0.0]), zero, zero,
                                           check_limits=False).tau_u).all()


def test_forging_fig10_motion_is_inside_the_limits() -> None:
    """The paper's Fig. 10 input (q12 0.1..0.25 in [0, 0.35], q22 0.15..0.225 in [0, 0.29])."""
    robot = forging()
    t = np.linspace(0.0, 15.0, BATCH_SAMPLES)
    U, dU, ddU = (np.array(a) for a in zip(*(paper_input(tk) for tk in t)))
    np.testing.assert_allclose([U[:, 1].min(), U[:, 1].max(), U[:, 2].min(), U[:, 2].max()],
                               [0.1, 0.25, 0.15, 0.225], atol=1e-12)
    tau, _ = ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU)
    assert np.isfinite(tau).all()


def test_simulation_stops_at_the_end_stop_with_the_partial_run() -> None:
    """A constant push on the cylinder: the run stops at the first step past 0.25 m."""
    rd = ReducedDynamics(arm("A_cylinder"))
    u0, tau, dt = np.array([0.0, 0.2, 0.0]), np.array([0.0, 2000.0, 0.0]), 0.01
    with pytest.raises(JointLimitError, match=r"'qk2'.*at t = [0-9.]+ s \(step \d+\)") as info:
        rd.simulate(u0, np.zeros(3), tau, 1.0, dt)
    err = info.value
    part = err.result
    assert err.joint == "qk2" and err.value > QK2_LIMITS[1]
    assert err.time == pytest.approx(err.sample * dt)
    assert len(part.t) == err.sample and part.t[-1] == pytest.approx(err.time - dt)
    assert np.all(part.U[:, 1] <= QK2_LIMITS[1])
    # the same run without the stop goes past the limit: the stop is what changed
    free = rd.simulate(u0, np.zeros(3), tau, err.time, dt, stop_at_limits=False)
    assert free.U[-1, 1] == pytest.approx(err.value, rel=1e-9)
    np.testing.assert_allclose(free.U[:len(part.t)], part.U, rtol=0, atol=1e-12)


def test_simulation_refuses_a_start_outside_the_limits() -> None:
    rd = ReducedDynamics(arm("A_cylinder"))
    with pytest.raises(JointLimitError, match=r"'qk2'.*t = 0 s \(step 0\)"):
        rd.simulate(np.array([0.0, 0.3, 0.0]), np.zeros(3), np.zeros(3), 0.1, 0.01)
