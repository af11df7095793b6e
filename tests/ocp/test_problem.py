"""Solving a problem (hybrid_pin.ocp.problem, .solution, .replay): a tiny forging problem solved
by crocoddyl's FDDP / BoxFDDP whose optimal τ_u, replayed open-loop on the package's own
simulator (ReducedDynamics.simulate, RK4 at 1 ms: an integrator independent of crocoddyl's),
reaches the goal; the knots are closed; the force bounds hold and are active when tight; the
stroke limits hold."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging, requires

pytest.importorskip("crocoddyl")

from hybrid_pin.exceptions import HybridPinError  # noqa: E402
from hybrid_pin.ocp import problem_from_dict, solve_problem  # noqa: E402
from hybrid_pin.ocp.replay import replay_on_mujoco, replay_on_simulator  # noqa: E402

U0 = [0.0, 0.15, 0.12, 0.0]  # [rad, m, m, rad]
U1 = [0.15, 0.17, 0.135, 0.1]
#: every knot re-assembled from its u: the package's own closing tolerance is 1e-12
TOL_CLOSURE = 1e-10
#: the goal's terminal cost (weight 1e6) against the effort of a 0.3 s move: the optimum
#: leaves the tip this close [m]
TOL_GOAL = 1e-4
#: replay on our RK4 at 1 ms against crocoddyl's RK4 at 30 ms under the same held τ_u: the
#: optimiser's own integration error over 0.3 s [rad or m] (measured 1.1e-7 rad, 2.5e-7 m)
TOL_REPLAY_U = 1e-5
TOL_REPLAY_TIP = 1e-5  # [m]
#: MuJoCo's soft loops (impedance 0.9999) and its RK4 at 0.25 ms, open-loop for 0.3 s, on top
#: of the optimiser's integration error [m] (measured 2.5e-7, the same as our simulator's)
TOL_MUJOCO_TIP = 1e-5


def _spec(robot, iterations=100):
    goal = robot.frame_position(robot.assemble(U1))
    raw = {"horizon": 0.3, "dt": 0.03, "integrator": "rk4", "frame": "E",
           "start": {"u": U0}, "goal": {"position": goal.tolist()},
           "solver": {"max_iterations": iterations}}
    return problem_from_dict(raw, robot=robot), goal


@pytest.fixture(scope="module")
def solved():
    spec, goal = _spec(forging())
    return solve_problem(spec), goal


def test_solution_reaches_the_goal_closed_at_every_knot(solved):
    sol, goal = solved
    assert sol.converged and sol.feasible
    assert sol.residual.max() < TOL_CLOSURE
    assert np.linalg.norm(sol.tip[-1] - goal) < TOL_GOAL
    summary = sol.summary()
    assert summary["limits_respected"] and summary["max_closure_residual"] < TOL_CLOSURE


def test_replay_on_the_simulator_follows_the_optimised_path(solved):
    sol, goal = solved
    rep = replay_on_simulator(sol)
    assert rep.u_error < TOL_REPLAY_U
    assert rep.tip_error < TOL_REPLAY_TIP
    assert np.linalg.norm(rep.tip[-1] - goal) < TOL_GOAL + TOL_REPLAY_TIP


@requires("mujoco")
def test_replay_on_mujoco_follows_the_optimised_path(solved):
    sol, _ = solved
    rep = replay_on_mujoco(sol)
    assert rep.tip_error < TOL_MUJOCO_TIP


def test_tight_force_bounds_hold_and_are_active():
    robot = forging().copy()
    # q22's cylinder may push at most 3 kN here: the free optimum needs more (measured 5.5 kN)
    idx = robot.model.joints[robot.model.getJointId("q22")].idx_v
    robot.model.effortLimit[idx] = 3000.0
    spec, _ = _spec(robot, iterations=10)  # BoxFDDP keeps every iterate within the bounds
    sol = solve_problem(spec)
    k = list(robot.u_names).index("q22")
    assert np.abs(sol.tau[:, k]).max() <= 3000.0 + 1e-6
    assert np.isclose(np.abs(sol.tau[:, k]).max(), 3000.0, rtol=1e-6)  # the bound is active
    assert sol.force_margin.min() >= -1e-6


def test_plain_fddp_and_euler_without_force_bounds():
    """limits.forces false: crocoddyl's SolverFDDP (no control bounds) on Euler knots."""
    robot = forging()
    goal = robot.frame_position(robot.assemble(U1))
    spec = problem_from_dict({"horizon": 0.3, "dt": 0.03, "integrator": "euler", "frame": "E",
                              "start": {"u": U0}, "goal": {"position": goal.tolist()},
                              "limits": {"forces": False}}, robot=robot)
    sol = solve_problem(spec)
    assert sol.converged and sol.residual.max() < TOL_CLOSURE
    assert np.linalg.norm(sol.tip[-1] - goal) < TOL_GOAL


def test_payload_and_tool_force_are_in_the_dynamics():
    """A problem with a payload and a tool force: its optimal τ_u replayed on the simulator
    with the same loads follows the knots (the optimiser's model carries them), and the
    unloaded simulator does not (they matter)."""
    from hybrid_pin.reduction import ReducedDynamics

    robot = forging()
    goal = robot.frame_position(robot.assemble(U1))
    spec = problem_from_dict({"horizon": 0.3, "dt": 0.03, "frame": "E", "start": {"u": U0},
                              "goal": {"position": goal.tolist()}, "payload": 40.0,
                              "tool_force": [0.0, 0.0, -300.0]}, robot=robot)
    sol = solve_problem(spec)
    assert sol.converged and np.linalg.norm(sol.tip[-1] - goal) < TOL_GOAL
    assert replay_on_simulator(sol).tip_error < TOL_REPLAY_TIP
    free = ReducedDynamics(robot).simulate(sol.U[0], sol.dU[0], sol.tau[0], spec.dt, 1e-3)
    assert np.abs(free.U[-1] - sol.U[1]).max() > 100 * TOL_REPLAY_U
    with pytest.raises(HybridPinError, match="payload or tool force"):
        replay_on_mujoco(sol)


def test_a_goal_in_u_reports_its_error_per_joint():
    """A goal given in u: the summary reports the final u's error per actuated joint (the goal
    position error is null: there is none). Oracle: the optimal τ_u replayed on the simulator
    ends at U1 plus that error, within the replay's tolerance."""
    robot = forging()
    spec = problem_from_dict({"horizon": 0.3, "dt": 0.03, "frame": "E", "start": {"u": U0},
                              "goal": {"u": U1}}, robot=robot)
    sol = solve_problem(spec)
    summary = sol.summary()
    err = summary["goal_u_error [rad or m]"]
    assert summary["goal_error [m]"] is None and list(err) == list(robot.u_names)
    replayed = replay_on_simulator(sol).U[-1]
    assert np.abs(replayed - np.array(U1) - np.array(list(err.values()))).max() < TOL_REPLAY_U
    assert max(abs(v) for v in err.values()) < 0.05  # (it goes most of the way there)
