"""The worked problems of issue 25 (robots/forging/ocp/carry.yaml, robots/examples/
mini_excavator/ocp/dig.yaml) solved and their optimal τ_u(t) replayed open-loop on our
simulator (RK4 at 1 ms) and on MuJoCo (the MJCF export, soft loops, RK4 at 0.25 ms): the tip
follows the optimised path. Slow (a full solve each): ``pytest -m slow tests/ocp``. The
default run replays the tiny problem of test_problem.py."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import ROOT, requires

pytest.importorskip("crocoddyl")

from hybrid_pin.ocp import load_problem, solve_problem  # noqa: E402
from hybrid_pin.ocp.replay import replay_on_mujoco, replay_on_simulator  # noqa: E402

PROBLEMS = {
    "carry": ROOT / "robots" / "forging" / "ocp" / "carry.yaml",
    "dig": ROOT / "robots" / "examples" / "mini_excavator" / "ocp" / "dig.yaml",
}
#: every knot re-assembled from its u (the package closes to 1e-12): issue 25's target
TOL_CLOSURE = 1e-10
#: the terminal goal cost (weight 1e6) leaves the tip this close to the goal [m]
TOL_GOAL = 1e-3
#: open-loop replay over the whole motion, tip distance [m]: crocoddyl's RK4 at 20-30 ms
#: against RK4 at 1 ms (ours) or MuJoCo's soft loops at 0.25 ms, grown by the arm's own
#: gravity instability; issue 25's bound for MuJoCo (measured: see NOTES-ocp.md)
TOL_REPLAY_TIP = 1e-3


@pytest.mark.slow
@requires("mujoco")
@pytest.mark.parametrize("name", list(PROBLEMS))
def test_worked_problem_is_closed_bounded_and_replays(name):
    spec = load_problem(PROBLEMS[name])
    sol = solve_problem(spec)
    summary = sol.summary()
    assert sol.converged and sol.feasible
    assert sol.residual.max() <= TOL_CLOSURE
    assert summary["limits_respected"]
    assert summary["goal_error [m]"] < TOL_GOAL
    for wp, k in zip(spec.waypoints, spec.waypoint_knots()):
        assert np.linalg.norm(sol.tip[k] - wp.position) < TOL_GOAL
    for replay in (replay_on_simulator(sol), replay_on_mujoco(sol)):
        assert replay.tip_error < TOL_REPLAY_TIP, replay.engine
