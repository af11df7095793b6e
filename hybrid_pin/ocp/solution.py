"""A solved optimal control problem and what it reports: per knot u, u̇, τ_u, the frame's
position and the closure residual, and a summary (cost, iterations, convergence, largest
residual, limit margins).

The knots of a solution are re-assembled from their u (warm, along the trajectory) and each
one's closure residual max |f(s)| [m, rad] is recorded (:func:`hybrid_pin.kernels.at_state.state_rows`),
so a reader sees that every knot is a state of the closed-loop arm, not only that the
optimiser's own model says so. Margins: per actuated joint the smallest distance of u to its
position limits over the knots [rad, m] (negative: violated), and of τ_u to its force limits
[N·m, N].
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from hybrid_pin.kernels.at_state import state_rows
from hybrid_pin.kinematics import compute_frame_position
from hybrid_pin.ocp.bounds import control_bounds
from hybrid_pin.ocp.problem_file import OcpSpec
from hybrid_pin.ocp.state import MinimalState
from hybrid_pin.reduction.limits import actuated_limits

__all__ = ["OcpSolution", "report_solution"]


@dataclass(frozen=True)
class OcpSolution:
    """The solution of an :class:`OcpSpec` (arrays over the N + 1 knots, τ_u over N).

    Attributes:
        t: (N+1,) knot times [s]; U, dU: (N+1, n) u [rad, m] and u̇; tau: (N, n) τ_u [N·m, N]
            (held over each interval); S: (N+1, nq) assembled configurations; tip: (N+1, 3)
            the frame's world position [m]; residual: (N+1,) max |f(s)| per knot [m, rad].
        cost, iterations, converged, stop: crocoddyl's total cost, iterations, its stopping
            test passed, and its last stopping criterion; feasible: no gaps between knots.
        wall: solve time [s]; position_margin (n,) [rad, m], force_margin (n,) [N·m, N]:
            smallest distance to a limit over the knots (negative: violated).
        rejected: trial states of the line search that did not assemble (NaN cost).
    """

    spec: OcpSpec
    t: np.ndarray
    U: np.ndarray
    dU: np.ndarray
    tau: np.ndarray
    S: np.ndarray
    tip: np.ndarray
    residual: np.ndarray
    cost: float
    iterations: int
    converged: bool
    stop: float
    feasible: bool
    wall: float
    position_margin: np.ndarray
    force_margin: np.ndarray
    rejected: int = 0

    def summary(self) -> dict[str, Any]:
        """A JSON-able summary (units in the keys)."""
        spec, names = self.spec, list(self.spec.robot.u_names)
        goal = goal_u = None  # (the spec holds a goal position or a goal u)
        if spec.goal_position is not None:
            goal = float(np.linalg.norm(self.tip[-1] - spec.goal_position))
        elif spec.goal_u is not None:
            goal_u = dict(zip(names, (self.U[-1] - spec.goal_u).tolist()))
        waypoints = [{"time [s]": wp.time, "knot": k,
                      "error [m]": float(np.linalg.norm(self.tip[k] - wp.position))}
                     for wp, k in zip(spec.waypoints, spec.waypoint_knots())]
        return {
            "robot": spec.robot.name, "frame": spec.frame, "knots": spec.knots,
            "dt [s]": spec.dt, "horizon [s]": spec.horizon, "integrator": spec.integrator,
            "cost": self.cost, "iterations": self.iterations, "converged": self.converged,
            "stop": self.stop, "feasible": self.feasible, "solve_time [s]": self.wall,
            "rejected_trial_states": self.rejected,
            "max_closure_residual": float(self.residual.max()),
            "goal_error [m]": goal, "goal_u_error [rad or m]": goal_u,
            "waypoints": waypoints,
            "final_speed": float(np.abs(self.dU[-1]).max()),
            "position_margin": dict(zip(names, self.position_margin.tolist())),
            "force_margin": dict(zip(names, self.force_margin.tolist())),
            "payload [kg]": spec.payload,
            "tool_force [N]": None if spec.tool_force is None else spec.tool_force.tolist(),
            "limits_respected": bool((self.position_margin >= 0).all()
                                     and (self.force_margin >= 0).all()),
        }


def report_solution(spec: OcpSpec, state: MinimalState, solver: Any, *, converged: bool,
                    wall: float) -> OcpSolution:
    """The :class:`OcpSolution` of a crocoddyl solver's last iterate on ``spec``."""
    robot, n = spec.robot, spec.robot.n_u
    X = np.array(solver.xs)
    tau = np.array(solver.us).reshape(spec.knots, n)
    U, dU = X[:, :n].copy(), X[:, n:].copy()
    S = np.array([state.assemble(u).copy() for u in U])
    residual = np.array([float(np.abs(state_rows(robot, s)[0]).max()) if robot.loops else 0.0
                         for s in S])
    tip = np.array([compute_frame_position(robot, s, spec.frame) for s in S])
    lo, hi = actuated_limits(robot)
    flo, fhi = control_bounds(robot)
    return OcpSolution(
        spec=spec, t=np.arange(spec.knots + 1) * spec.dt, U=U, dU=dU, tau=tau, S=S, tip=tip,
        residual=residual, cost=float(solver.cost), iterations=int(solver.iter),
        converged=converged, stop=float(solver.stop), feasible=bool(solver.isFeasible),
        wall=wall, position_margin=np.minimum(U - lo, hi - U).min(axis=0),
        force_margin=np.minimum(tau - flo, fhi - tau).min(axis=0), rejected=state.rejected)
