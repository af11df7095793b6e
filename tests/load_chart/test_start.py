"""The load chart's start pose on an arm that does not close at the middle of its ranges.

Oracle: the closure residual of the returned state by Pinocchio's placements
(tests/_closure_oracle.py), and the grid points the chart reaches from it, placed at their
(r, h) by Pinocchio's forward kinematics. The arm: the mini excavator with its boom cylinder's
declared stroke widened to [0.5, 1.5] m, whose loop closes only for strokes up to ~0.81 m
(the closed form ``check`` prints, and the description's comment): the middle, 1.0 m, does not.
"""

from __future__ import annotations

import numpy as np
import pytest
from _closure_oracle import residual
from _descriptions import excavator_with_boom_stroke

from hybrid_pin import build_robot, spec_from_dict
from hybrid_pin.exceptions import LoopClosureError
from hybrid_pin.load_chart import compute_load_chart
from hybrid_pin.load_chart.start import start_pose

#: the state closes as any assembled state: the solver's tolerance, with round-off slack [m]
CLOSED_TOL = 1e-9
#: the IK's placement of the tool point (its tolerance 1e-12 m, a little slack) [m]
TOOL_TOL = 1e-10


def _excavator(lower: float, upper: float):
    return build_robot(spec_from_dict(excavator_with_boom_stroke(lower, upper)))


@pytest.fixture(scope="module")
def wide():
    return _excavator(0.5, 1.5)


def test_a_start_pose_that_closes_is_found_away_from_the_middle(wide):
    fixed = {"q1": 0.0, "q4": 0.0}
    with pytest.raises(LoopClosureError):
        wide.assemble(np.array([0.0, 1.0, 0.225, 0.0]))  # the middle does not close
    u, s = start_pose(wide, fixed)
    k = wide.u_names.index("boom_stroke")
    assert 0.5 <= u[k] < 1.0 and u[0] == 0.0 and u[3] == 0.0
    assert np.abs(residual(wide, s)).max() < CLOSED_TOL
    p0 = wide.frame_position(s)  # grid points at and beside the start's tool point
    radii, height = [float(np.hypot(p0[0], p0[1])) - d for d in (0.1, 0.0)], float(p0[2])
    chart = compute_load_chart(wide, radii, [height], fix={"q4": 0.0})
    assert chart.reachable.all()
    for j, r in enumerate(radii):
        p = wide.frame_position(chart.S[0, j])
        assert abs(np.hypot(p[0], p[1]) - r) < TOOL_TOL and abs(p[2] - height) < TOOL_TOL


@pytest.mark.hostile
def test_no_start_pose_says_it_is_the_charts_start():
    beyond = _excavator(0.8, 1.5)  # closes only in [0.8, ~0.81] m: at no fraction tried
    with pytest.raises(LoopClosureError, match=r"boom_cyl.*load chart's start pose.*tried"):
        compute_load_chart(beyond, [2.0], [0.5], fix={"q4": 0.0})
