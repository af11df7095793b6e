"""Build and solve an :class:`~hybrid_pin.ocp.problem_file.OcpSpec` with crocoddyl.

:func:`build_problem` turns the spec into a ``crocoddyl.ShootingProblem`` of N = horizon / dt
knots on one :class:`~hybrid_pin.ocp.state.MinimalState`: each running knot a
:class:`~hybrid_pin.ocp.action.DifferentialActionModelMinimal` integrated by
``IntegratedActionModelRK`` (four stages) or ``IntegratedActionModelEuler``, with the costs

=====================  =====================================================  ============
cost                   residual, activation                                   weight
=====================  =====================================================  ============
effort                 τ_u / τ_max (ResidualModelControl, weighted quad)      ``effort``
velocity               u̇ (ResidualModelState, weighted quad on u̇)             ``velocity``
limits                 u beyond limits ∓ margin (quadratic barrier)           ``limits``
waypoint (its knot)    p_frame − p_wp (ResidualModelFramePositionMinimal)     ``waypoints``
goal (terminal)        p_frame − p_goal, or u − u_goal                        ``goal``
terminal velocity      u̇                                                      ``terminal_velocity``
=====================  =====================================================  ============

(crocoddyl's integrators multiply running costs by dt.) The actuators' force limits
(:func:`hybrid_pin.ocp.bounds.control_bounds`) are the control bounds of every running model.
:func:`solve_problem` starts from gravity compensation (x_k = x0, τ_k = τ_u(u0, 0, 0)) and runs
``SolverBoxFDDP`` (``SolverFDDP`` without force bounds) to crocoddyl's stopping test, then
reports the solution (:mod:`hybrid_pin.ocp.solution`).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from hybrid_pin.model_data import ModelData
from hybrid_pin.ocp._croco import crocoddyl
from hybrid_pin.ocp.action import DifferentialActionModelMinimal
from hybrid_pin.ocp.bounds import control_bounds, limit_cost
from hybrid_pin.ocp.problem_file import OcpSpec
from hybrid_pin.ocp.residuals import ResidualModelFramePositionMinimal
from hybrid_pin.ocp.solution import OcpSolution, report_solution
from hybrid_pin.ocp.state import MinimalState

__all__ = ["build_problem", "effort_scale", "effort_scale_of", "solve_problem"]


def effort_scale(spec: OcpSpec) -> np.ndarray:
    """(n,) τ_max of the spec's robot (:func:`effort_scale_of`)."""
    return effort_scale_of(spec.robot)


def effort_scale_of(robot: ModelData) -> np.ndarray:
    """(n,) τ_max: the larger force limit of each actuator [N·m, N], 1 where unlimited."""
    lo, hi = control_bounds(robot)
    scale = np.maximum(np.abs(lo), np.abs(hi))
    return np.where(np.isfinite(scale) & (scale > 0), scale, 1.0)


def _weighted_state(state: MinimalState, u_weight: float, du_weight: float,
                    reference: np.ndarray | None = None) -> Any:
    n = state.n
    w = np.concatenate([np.full(n, u_weight), np.full(n, du_weight)])
    ref = np.zeros(2 * n) if reference is None else reference
    return crocoddyl.CostModelResidual(state, crocoddyl.ActivationModelWeightedQuad(w),
                                       crocoddyl.ResidualModelState(state, ref, n))


def _costs(spec: OcpSpec, state: MinimalState, *, terminal: bool,
           waypoint: np.ndarray | None = None) -> Any:
    n, w = state.n, spec.weights
    costs = crocoddyl.CostModelSum(state, n)
    if w.limits > 0:
        costs.addCost("limits", limit_cost(state, spec.limit_margin), w.limits)
    if not terminal:
        act = crocoddyl.ActivationModelWeightedQuad(effort_scale(spec) ** -2.0)
        costs.addCost("effort", crocoddyl.CostModelResidual(
            state, act, crocoddyl.ResidualModelControl(state, n)), w.effort)
        if w.velocity > 0:
            costs.addCost("velocity", _weighted_state(state, 0.0, 1.0), w.velocity)
        if waypoint is not None:
            costs.addCost("waypoint", crocoddyl.CostModelResidual(
                state, ResidualModelFramePositionMinimal(state, spec.frame, waypoint, n)),
                w.waypoints)
        return costs
    if spec.goal_position is not None:
        costs.addCost("goal", crocoddyl.CostModelResidual(
            state, ResidualModelFramePositionMinimal(state, spec.frame, spec.goal_position, n)),
            w.goal)
    else:
        assert spec.goal_u is not None  # (the spec holds one of the two)
        ref = np.concatenate([spec.goal_u, np.zeros(n)])
        costs.addCost("goal", _weighted_state(state, 1.0, 0.0, ref), w.goal)
    costs.addCost("terminal_velocity", _weighted_state(state, 0.0, 1.0), w.terminal_velocity)
    return costs


def _integrated(spec: OcpSpec, dam: DifferentialActionModelMinimal, dt: float) -> Any:
    if spec.integrator == "euler":
        return crocoddyl.IntegratedActionModelEuler(dam, dt)
    return crocoddyl.IntegratedActionModelRK(dam, crocoddyl.RKType.four, dt)


def build_problem(spec: OcpSpec, state: MinimalState | None = None, *, loads=None,
                  payload: float | None = None) -> tuple[Any, MinimalState]:
    """(``crocoddyl.ShootingProblem``, its state) for ``spec`` (see the module docstring).

    Args:
        spec: the problem.
        state: the :class:`MinimalState` to build on (default: a new one for ``spec.robot``).
        loads, payload: as in :meth:`hybrid_pin.reduction.ReducedDynamics.forward_dynamics`.
    """
    state = MinimalState(spec.robot) if state is None else state
    lo, hi = control_bounds(spec.robot)

    def running(waypoint: np.ndarray | None = None) -> Any:
        dam = DifferentialActionModelMinimal(
            state, _costs(spec, state, terminal=False, waypoint=waypoint), loads=loads,
            payload=payload)
        if spec.force_bounds:
            dam.u_lb, dam.u_ub = lo, hi
        return _integrated(spec, dam, spec.dt)

    plain = running()
    models = [plain] * spec.knots
    for wp, k in zip(spec.waypoints, spec.waypoint_knots()):
        models[k] = running(wp.position)
    terminal = _integrated(spec, DifferentialActionModelMinimal(
        state, _costs(spec, state, terminal=True), loads=loads, payload=payload), 0.0)
    x0 = state.x_of(spec.u0)
    return crocoddyl.ShootingProblem(x0, models, terminal), state


def solve_problem(spec: OcpSpec, state: MinimalState | None = None, *,
                  init: tuple[list[np.ndarray], list[np.ndarray]] | None = None,
                  callbacks: list[Any] | None = None) -> OcpSolution:
    """Solve ``spec`` (see the module docstring) with its payload and tool force, and report
    the solution.

    Args:
        spec: the problem.
        state: the state to build on (default: a new one).
        init: (xs, us) to start from (default: gravity compensation at u0).
        callbacks: crocoddyl callbacks (e.g. ``crocoddyl.CallbackVerbose()``).
    """
    loads = spec.loads()
    problem, state = build_problem(spec, state, loads=loads, payload=spec.payload)
    x0 = problem.x0
    if init is None:
        tau_g = state.dynamics.inverse_dynamics(spec.u0, np.zeros(state.n), np.zeros(state.n),
                                                loads=loads, payload=spec.payload,
                                                check_limits=False).tau_u
        xs = [x0.copy() for _ in range(spec.knots + 1)]
        us = [tau_g.copy() for _ in range(spec.knots)]
    else:
        xs, us = init
    solver = crocoddyl.SolverBoxFDDP(problem) if spec.force_bounds else \
        crocoddyl.SolverFDDP(problem)
    solver.th_stop = spec.stop
    if callbacks:
        solver.setCallbacks(callbacks)
    start = time.perf_counter()
    converged = bool(solver.solve(xs, us, spec.max_iterations, False))
    wall = time.perf_counter() - start
    return report_solution(spec, state, solver, converged=converged, wall=wall)
