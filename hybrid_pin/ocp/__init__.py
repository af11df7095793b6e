"""Optimal control of hybrid arms on crocoddyl, in minimal coordinates (the ``[ocp]`` extra).

In minimal coordinates the loops disappear from the optimal control problem: the state is
x = [u, u̇], the control τ_u, and every knot is assembled by construction.

* :mod:`~hybrid_pin.ocp.state`: :class:`MinimalState`, the crocoddyl state with the robot's
  dynamics and warm start;
* :mod:`~hybrid_pin.ocp.action`: :class:`DifferentialActionModelMinimal`, Eq. (17) as a
  crocoddyl differential action model (analytic F_x, F_u);
* :mod:`~hybrid_pin.ocp.residuals`: a tree frame's position through the loops as a residual;
* :mod:`~hybrid_pin.ocp.bounds`: force limits as control bounds, stroke and angle limits as a
  barrier cost;
* :mod:`~hybrid_pin.ocp.problem_file`, :mod:`~hybrid_pin.ocp.problem`,
  :mod:`~hybrid_pin.ocp.solution`: a problem file, its crocoddyl problem, its solution and
  report (``hybrid-pin optimize``);
* :mod:`~hybrid_pin.ocp.replay`: an optimal τ_u(t) replayed on the simulator and on MuJoCo.

Importing it without crocoddyl raises :class:`~hybrid_pin.exceptions.MissingDependencyError`
(``pip install 'hybrid_pin[ocp]'``).
"""

from hybrid_pin.ocp.action import DifferentialActionDataMinimal, DifferentialActionModelMinimal
from hybrid_pin.ocp.bounds import control_bounds, limit_cost, state_limits
from hybrid_pin.ocp.problem import build_problem, effort_scale, effort_scale_of, solve_problem
from hybrid_pin.ocp.problem_file import OcpSpec, Waypoint, Weights, load_problem, problem_from_dict
from hybrid_pin.ocp.residuals import ResidualModelFramePositionMinimal
from hybrid_pin.ocp.solution import OcpSolution, report_solution
from hybrid_pin.ocp.state import MinimalState

__all__ = [
    "DifferentialActionDataMinimal",
    "DifferentialActionModelMinimal",
    "MinimalState",
    "OcpSolution",
    "OcpSpec",
    "ResidualModelFramePositionMinimal",
    "Waypoint",
    "Weights",
    "build_problem",
    "control_bounds",
    "effort_scale",
    "effort_scale_of",
    "limit_cost",
    "load_problem",
    "problem_from_dict",
    "report_solution",
    "solve_problem",
    "state_limits",
]
