"""Hostile input to the public API (found by a review): every call either returns finite
numbers or raises a typed error / ValueError naming the offending field; none returns NaN."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import robot_by_name

import hybrid_pin
from hybrid_pin.reduction import ReducedDynamics

NAN = float("nan")


@pytest.fixture(scope="module")
def arm_a():
    robot = robot_by_name("A")
    return robot, ReducedDynamics(robot), robot.assemble(np.array([0.1, 0.5, 0.2]))


def _cases(robot, rd, s):
    u = [0.1, 0.5, 0.2]
    z0 = np.zeros(3)
    U = np.tile(u, (100, 1))
    ddU = np.zeros_like(U)
    ddU[40, 0] = NAN
    S, dS = np.tile(s, (100, 1)), np.zeros((100, robot.nq))
    dS[40, 0] = np.inf
    s_nan = s.copy()
    s_nan[robot.z_idx[0]] = NAN
    return [
        ("velocity NaN du", lambda: robot.velocity(s, [NAN, 0, 0]), ValueError, "du"),
        ("velocity NaN s", lambda: robot.velocity(s_nan, z0), ValueError, "s has non-finite"),
        ("ID NaN ddu", lambda: rd.inverse_dynamics(u, z0, [NAN, 0, 0]), ValueError, "ddu"),
        ("ID inf du", lambda: rd.inverse_dynamics(u, [np.inf, 0, 0], z0), ValueError, "du"),
        ("ID huge du", lambda: rd.inverse_dynamics(u, [1e200, 0, 0], z0),
         hybrid_pin.HybridPinError, "tau_u is not finite"),
        ("FD huge tau", lambda: rd.forward_dynamics(s, np.zeros(robot.nq), [1e308, 0, 0]),
         hybrid_pin.HybridPinError, "ddu is not finite"),
        ("FD NaN tau", lambda: rd.forward_dynamics(s, np.zeros(robot.nq), [NAN, 0, 0]),
         ValueError, "tau_u"),
        ("ID traj NaN ddU[40]", lambda: rd.inverse_dynamics_trajectory(U, np.zeros_like(U), ddU),
         ValueError, "ddU has non-finite entries at sample 40"),
        ("FD traj inf dS[40]", lambda: rd.forward_dynamics_trajectory(S, dS, np.zeros((100, 3))),
         ValueError, "dS has non-finite entries at sample 40"),
        ("guess wrong length", lambda: robot.assemble(u, np.zeros(3)), ValueError, "guess"),
        ("trajectory guess NaN", lambda: robot.assemble_trajectory(U[:5], np.full(robot.nq, NAN)),
         ValueError, "guess"),
        ("simulate t_end inf", lambda: rd.simulate(u, z0, z0, np.inf, 1e-3), ValueError, "t_end"),
        ("simulate dt tiny", lambda: rd.simulate(u, z0, z0, 1.0, 1e-300), ValueError, "steps"),
        ("simulate tau shape", lambda: rd.simulate(u, z0, lambda t: np.zeros(2), 0.01, 1e-3),
         ValueError, r"tau_of_t\(0\)"),
        ("simulate NaN tau", lambda: rd.simulate(u, z0, [NAN, 0, 0], 0.01, 1e-3), ValueError,
         "tau_of_t"),
        ("simulate huge tau", lambda: rd.simulate(u, z0, [1e300, 0, 0], 0.01, 1e-3),
         hybrid_pin.HybridPinError, "diverged"),
    ]


@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # overflow on the way to "diverged"
def test_hostile_inputs_raise_named_errors(arm_a):
    robot, rd, s = arm_a
    for label, call, error, match in _cases(robot, rd, s):
        with pytest.raises(error, match=match):
            call()
        print("ok:", label)


def test_trajectory_errors_name_the_sample():
    """A stroke beyond the closable range from sample 50 on (batch path) and from sample 5
    (per-sample path): the LoopClosureError carries the sample; NaN in U is named with its
    sample; the closable range reported does not depend on the stroke asked for."""
    robot = robot_by_name("A_cylinder")
    ranges = set()
    for n in (10, 100):
        U = np.tile([0.1, 0.1, 0.2], (n, 1))
        U[n // 2:, 1] = 0.6
        with pytest.raises(hybrid_pin.LoopClosureError, match="cyl") as err:
            robot.assemble_trajectory(U)
        assert err.value.sample == n // 2
        ranges.add(err.value.closable_range)
        U[n // 2:, 1] = 0.1
        U[3, 2] = NAN
        with pytest.raises(ValueError, match="U has non-finite entries at sample 3"):
            robot.assemble_trajectory(U)
    for stroke in (1e6, -1e6, 1e17):
        with pytest.raises(hybrid_pin.LoopClosureError) as err:
            robot.assemble([0.1, stroke, 0.2])
        ranges.add(err.value.closable_range)
    lows, highs = [r[1] for r in ranges], [r[2] for r in ranges]
    assert {r[0] for r in ranges} == {"qk2"}
    assert max(lows) - min(lows) < 1e-12 and max(highs) - min(highs) < 1e-12, ranges


@pytest.mark.parametrize("q2", [0.0, 1e-9, 2 * np.pi])
def test_cold_assembly_at_a_dead_centre_names_the_loop(q2):
    """Arm B's parallelogram exactly flat, from the neutral configuration: the damped Newton
    meets an exactly singular system; the typed error names the loop (was a bare LinAlgError)."""
    with pytest.raises(hybrid_pin.SingularConfigurationError, match="parallelogram"):
        robot_by_name("B").assemble([0.2, q2, 0.1])
