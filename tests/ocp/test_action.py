"""The action model's analytic derivatives (hybrid_pin.ocp.action, .residuals) against
crocoddyl's own finite differences (``DifferentialActionModelNumDiff``) at random assembled
states, and its forward dynamics against ReducedDynamics.forward_dynamics (an independent
route: the full state s, ṡ given, no tracker)."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import arm, forging, random_u
from _closure_oracle import velocity as compute_velocity
from _descriptions import slider_crank_arm

import hybrid_pin

crocoddyl = pytest.importorskip("crocoddyl")

from hybrid_pin.ocp import (  # noqa: E402
    DifferentialActionModelMinimal,
    MinimalState,
    ResidualModelFramePositionMinimal,
    limit_cost,
)

#: crocoddyl's NumDiff is a forward difference with a step ~1.5e-8 (sqrt of eps): its
#: truncation (h |f''|) and round-off (eps |f| / h) errors are each ~1e-8 relative to the
#: matrix's scale, times the curvature of ü; measured worst 4e-7 (forging), so 1e-5 leaves
#: room and still fails any wrong term (those are O(1) relative)
TOL_NUMDIFF = 1e-5
#: the cost's gradient: NumDiff differences the total cost ℓ, whose round-off eps·ℓ/h ~ 1e-8·ℓ
#: is large against the small ∂ℓ/∂τ of a 1e-4 effort weight (measured worst 1.3e-5)
TOL_NUMDIFF_COST = 1e-4
#: the action model's ü against ReducedDynamics.forward_dynamics at the same assembled state:
#: two routes through the same terms of Eq. (17) (tracker's compiled step vs a full solve)
TOL_FD = 1e-10
ARMS = ("forging", "A_cylinder", "mixed")
STATES = 5  # random states per arm (derivatives of 3n columns each)


def _robot(name):
    return forging() if name == "forging" else arm(name)


def _model(robot, frame):
    state = MinimalState(robot)
    n = state.n
    costs = crocoddyl.CostModelSum(state, n)
    costs.addCost("effort", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelControl(state, n)), 1e-4)
    costs.addCost("state", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelState(state, np.zeros(2 * n), n)), 1.0)
    costs.addCost("tip", crocoddyl.CostModelResidual(
        state, ResidualModelFramePositionMinimal(state, frame, [0.3, 0.1, 0.8], n)), 10.0)
    costs.addCost("limits", limit_cost(state, 0.02), 100.0)
    return DifferentialActionModelMinimal(state, costs), state


def _rel(a, b):
    return float(np.linalg.norm(a - b) / max(np.linalg.norm(b), 1e-12))


@pytest.mark.property
@pytest.mark.parametrize("name", ARMS)
def test_calc_diff_matches_crocoddyl_numdiff(name):
    robot = _robot(name)
    frame = robot.model.frames[robot.ee_frame].name
    model, state = _model(robot, frame)
    numdiff = crocoddyl.DifferentialActionModelNumDiff(model, False)
    data, nd_data = model.createData(), numdiff.createData()
    rng = np.random.default_rng(7)
    worst = {}
    for _ in range(STATES):
        u = random_u(name, rng)
        x = np.concatenate([u, rng.normal(0.0, 0.3, state.n)])
        tau = rng.normal(0.0, 50.0, state.n)
        model.calc(data, x, tau)
        model.calcDiff(data, x, tau)
        numdiff.calc(nd_data, x, tau)
        numdiff.calcDiff(nd_data, x, tau)
        for key in ("Fx", "Fu", "Lx", "Lu"):
            worst[key] = max(worst.get(key, 0.0), _rel(getattr(data, key), getattr(nd_data, key)))
        # the state of the model's calc is assembled, and its ü is Eq. (17) there
        s = data.s
        assert np.abs(robot.residual(s)).max() < 1e-10
        ddu = state.dynamics.forward_dynamics(s, compute_velocity(robot, s, x[state.n:]), tau)
        assert _rel(data.xout, ddu) < TOL_FD
    assert max(worst["Fx"], worst["Fu"]) < TOL_NUMDIFF, worst
    assert max(worst["Lx"], worst["Lu"]) < TOL_NUMDIFF_COST, worst


def test_terminal_node_has_the_cost_only():
    robot = forging()
    model, state = _model(robot, "E")
    numdiff = crocoddyl.DifferentialActionModelNumDiff(model, False)
    data, nd_data = model.createData(), numdiff.createData()
    x = np.concatenate([np.array([0.3, 0.17, 0.15, 0.1]), np.full(4, 0.1)])
    model.calc(data, x)
    model.calcDiff(data, x)
    numdiff.calc(nd_data, x)
    numdiff.calcDiff(nd_data, x)
    assert _rel(data.Lx, nd_data.Lx) < TOL_NUMDIFF
    assert data.cost == pytest.approx(nd_data.cost, rel=1e-14)


@pytest.mark.hostile
def test_unassembled_trial_state_is_a_nan_not_an_exception():
    """A solver's trial step beyond a loop's closable range must be rejected by crocoddyl's
    line search (NaN cost), not abort the solve with a Python exception."""
    robot = forging()
    model, state = _model(robot, "E")
    data = model.createData()
    x = np.concatenate([np.array([0.3, 0.9, 0.15, 0.1]), np.zeros(4)])  # q12 far beyond
    model.calc(data, x, np.zeros(4))
    assert np.isnan(data.cost) and np.isnan(data.xout).all()
    assert state.rejected == 1 and "theta1" in str(state.last_rejection)
    model.calc(data, np.full(8, np.nan), np.zeros(4))
    assert state.rejected == 2 and "non-finite" in str(state.last_rejection)


@pytest.mark.hostile
def test_frame_residual_names_the_frame():
    robot = forging()
    state = MinimalState(robot)
    with pytest.raises(hybrid_pin_errors().MissingReferenceError, match="gripper.*'E'"):
        ResidualModelFramePositionMinimal(state, "gripper", [0, 0, 1])
    with pytest.raises(ValueError, match="reference"):
        ResidualModelFramePositionMinimal(state, "E", [0, 0])


def hybrid_pin_errors():
    import hybrid_pin.exceptions

    return hybrid_pin.exceptions


@pytest.mark.property
def test_loaded_model_matches_numdiff_and_the_loaded_dynamics():
    """With a payload and a tool force (calc through forward_dynamics with the loads, calcDiff
    through their analytic derivatives): F_x, F_u against NumDiff; the loads change ü."""
    from hybrid_pin.reduction import ExternalLoad

    robot = forging()
    state = MinimalState(robot)
    n = state.n
    loads = [ExternalLoad(frame="E", force=(30.0, -20.0, -150.0), reference="world")]
    costs = crocoddyl.CostModelSum(state, n)
    costs.addCost("effort", crocoddyl.CostModelResidual(
        state, crocoddyl.ResidualModelControl(state, n)), 1e-4)
    model = DifferentialActionModelMinimal(state, costs, loads=loads, payload=12.0)
    numdiff = crocoddyl.DifferentialActionModelNumDiff(model, False)
    data, nd_data = model.createData(), numdiff.createData()
    rng = np.random.default_rng(11)
    for _ in range(3):
        x = np.concatenate([random_u("forging", rng), rng.normal(0.0, 0.3, n)])
        tau = rng.normal(0.0, 50.0, n)
        model.calc(data, x, tau)
        model.calcDiff(data, x, tau)
        numdiff.calc(nd_data, x, tau)
        numdiff.calcDiff(nd_data, x, tau)
        assert _rel(data.Fx, nd_data.Fx) < TOL_NUMDIFF
        assert _rel(data.Fu, nd_data.Fu) < TOL_NUMDIFF
        s = data.s
        unloaded = state.dynamics.forward_dynamics(s, compute_velocity(robot, s, x[n:]), tau)
        assert _rel(data.xout, unloaded) > 1e-3  # the loads do act


@pytest.mark.hostile
def test_a_second_thread_is_an_error_not_a_rejected_step(monkeypatch):
    """crocoddyl with nthreads > 1 would call one state's models from two threads: the
    dynamics' guard raises ConcurrentUseError, which must reach the caller (a NaN would make
    the solver silently reject good steps)."""
    from hybrid_pin.exceptions import ConcurrentUseError

    robot = forging()
    model, state = _model(robot, "E")
    data = model.createData()

    def busy(*args):
        raise ConcurrentUseError("Tracker", "forward_dynamics")

    monkeypatch.setattr(state.tracker, "forward_dynamics", busy)
    x = np.concatenate([np.array([0.3, 0.17, 0.15, 0.1]), np.zeros(4)])
    with pytest.raises(ConcurrentUseError, match="second thread"):
        model.calc(data, x, np.zeros(4))
    assert state.rejected == 0


def test_a_single_actuator_arm_matches_numdiff_and_solves():
    """n = 1 (an in-line slider-crank driven at its crank): eigenpy hands crocoddyl's 1-row F_x
    and 1-column L_xu over as 1-D arrays, which the compiled copy could not index (a numba
    TypingError in every calcDiff). F_x, F_u, L_x against crocoddyl's NumDiff, and an FDDP
    solve (whose backward pass reads F_x from crocoddyl's data) converges."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(slider_crank_arm(-1)))
    model, state = _model(robot, "wrist")
    numdiff = crocoddyl.DifferentialActionModelNumDiff(model, False)
    data, nd_data = model.createData(), numdiff.createData()
    x, tau = state.x_of([0.4]), np.array([2.0])
    x[1] = 0.7
    model.calc(data, x, tau)
    model.calcDiff(data, x, tau)
    numdiff.calc(nd_data, x, tau)
    numdiff.calcDiff(nd_data, x, tau)
    assert _rel(data.Fx, nd_data.Fx) < TOL_NUMDIFF and _rel(data.Fu, nd_data.Fu) < TOL_NUMDIFF
    assert _rel(data.Lx, nd_data.Lx) < TOL_NUMDIFF_COST
    knot = crocoddyl.IntegratedActionModelEuler(model, 0.02)
    terminal = crocoddyl.IntegratedActionModelEuler(model, 0.0)
    solver = crocoddyl.SolverFDDP(crocoddyl.ShootingProblem(state.x_of([0.4]), [knot] * 8,
                                                            terminal))
    assert solver.solve([], [], 50)
