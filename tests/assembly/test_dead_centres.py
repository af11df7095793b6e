"""Dead centres between sampled poses (:mod:`hybrid_pin.assembly.dead_centres`).

* A parallelogram whose change point lies inside its input's range: located at the closed-form
  angle (the crank parallel to the ground link), from either side, and named.
* The example crank-rockers (Grashof: they never reach a dead centre, by their geometry) and the
  spatial Bennett loop (a 6d weld) give none over their declared ranges.
* The coupled bipod (two loops sharing their dependent joints) passes a fold inside its stroke
  ranges and leaves its declared assembly mode at a regular pose: the mode triangle, computed
  in the test from Pinocchio's placements along the trajectory solver's states, goes to zero
  at the located stroke.
"""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from hybrid_pin import examples
from hybrid_pin.assembly.dead_centres import DEAD_CENTRE_TOL, find_dead_centres
from hybrid_pin.robot import build_robot
from hybrid_pin.spec import spec_from_dict

#: half the final bracket plus the ~1e-5 rad band where the solver refuses to close
LOCATE_ATOL = DEAD_CENTRE_TOL / 2 + 2e-5
#: a linear extrapolation over 4 mm from 2 mm short of a regular zero of the triangle: its
#: curvature term, O((2e-3)² / 1e-2) for a triangle varying on ~1 cm, plus the bracket 1e-4
MODE_ZERO_ATOL = 1e-3
#: pitch [rad] of both ground pivots of the parallelogram: the change point moves to q2 = PITCH
PITCH = -0.3


def _ranges(robot) -> tuple[np.ndarray, np.ndarray]:
    """Declared ranges of u, one turn for an unbounded revolute."""
    lo = np.maximum(robot.model.lowerPositionLimit[robot.u_idx], -np.pi)
    hi = np.minimum(robot.model.upperPositionLimit[robot.u_idx], np.pi)
    return lo, hi


def _pitched_parallelogram() -> dict:
    arm = examples.single_loop_arm("B")
    for joint in (arm["main_links"][1]["joint"], arm["loops"][0]["lk1"]["joint"]):
        joint["origin"]["rpy"] = [0.0, PITCH, 0.0]
    arm["main_links"][1]["joint"]["limits"] = {"lower": -0.4, "upper": 1.2}
    return arm


def _change_point(arm: dict) -> float:
    """q2 with l2 parallel to the ground link O-G: l2's direction R_y(pitch) R_y(-q2) x has the
    angle pitch - q2 in the arm plane (positive towards -z); G - O has the angle phi."""
    o = np.array(arm["main_links"][1]["joint"]["origin"]["xyz"], float)
    g = np.array(arm["loops"][0]["lk1"]["joint"]["origin"]["xyz"], float)
    phi = math.atan2(-(g - o)[2], (g - o)[0])
    roots = [PITCH - phi + k * math.pi for k in range(-3, 4)]
    return next(r for r in roots if -0.4 < r < 1.2)


@pytest.mark.parametrize("q2_base", [0.8, -0.38], ids=["from_above", "from_below"])
def test_a_parallelogram_change_point_is_located_at_its_closed_form(q2_base):
    arm = _pitched_parallelogram()
    robot = build_robot(spec_from_dict(arm))
    lo, hi = _ranges(robot)
    found = find_dead_centres(robot, [np.array([0.0, q2_base, 0.0])], lo, hi)
    assert [(d.loop, d.joint) for d in found] == [("parallelogram", "q2")]
    assert found[0].value == pytest.approx(_change_point(arm), abs=LOCATE_ATOL)
    assert found[0].closes_beyond  # a change of branch: the loop closes on its far side


@pytest.mark.parametrize("name", ["A", "B", "C", "D", "A_cylinder", "mixed", "bennett"])
def test_arms_without_a_dead_centre_in_their_ranges_get_none(name):
    arm = examples.bennett_arm() if name == "bennett" else (
        examples.mixed_arm() if name == "mixed" else
        examples.single_loop_arm(name[0], cylinder=name == "A_cylinder"))
    robot = build_robot(spec_from_dict(arm))
    lo, hi = _ranges(robot)
    assert find_dead_centres(robot, [0.5 * (lo + hi)], lo, hi) == []


def _triangle(robot, s: np.ndarray, name: str) -> float:
    """n · ((A - M) × (B - M)) of a loop from Pinocchio's placements (computed here)."""
    lp = next(lp for lp in robot.loops if lp.name == name)
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, s)
    axis = np.asarray(lp.record.axis, float)
    n = data.oMf[lp.pred_frame].rotation @ (axis / np.linalg.norm(axis))
    m = data.oMf[lp.succ_frame].translation
    a, b = data.oMi[lp.pivot_pred].translation - m, data.oMi[lp.pivot_succ].translation - m
    return float(n @ np.cross(a, b))


def test_the_coupled_bipod_leaves_its_declared_mode_where_located():
    """The bipod's branch from the middle of its strokes ends at a regular pose (σ_min stays
    well above zero) where a loop's assembly-mode triangle AMB goes flat: the triangle, computed
    here along the trajectory solver's states short of it, extrapolates linearly to zero
    within MODE_ZERO_ATOL of the located stroke."""
    robot = build_robot(spec_from_dict(examples.coupled_arm()))
    lo, hi = _ranges(robot)
    mid = 0.5 * (lo + hi)
    found = [d for d in find_dead_centres(robot, [mid], lo, hi) if not d.singular]
    assert found
    for dc in found:
        k = robot.u_names.index(dc.joint)
        back = -np.sign(dc.value - mid[k])
        pts = (dc.value + back * 6e-3, dc.value + back * 2e-3)
        U = np.tile(dc.u, (61, 1))
        U[:, k] = np.linspace(mid[k], pts[0], 61)
        s1 = robot.assemble_trajectory(U)[-1]
        U2 = np.tile(dc.u, (5, 1))
        U2[:, k] = np.linspace(pts[0], pts[1], 5)
        s2 = robot.assemble_trajectory(U2, s1)[-1]
        t1, t2 = _triangle(robot, s1, dc.loop), _triangle(robot, s2, dc.loop)
        zero = pts[1] - t2 * (pts[1] - pts[0]) / (t2 - t1)
        assert zero == pytest.approx(dc.value, abs=MODE_ZERO_ATOL), (dc, t1, t2)


def test_the_walk_takes_newton_steps_and_searches_only_its_last_bracket(monkeypatch):
    """The walk's steps are Newton from the first-order continuation; the seeded robust search
    (``assemble_warm``, up to a CPU second per failed step on the coupled bipod) runs for a
    step of the final width only: at most once per walk that ends at a dead centre, plus the
    cold start of each base and each located centre's ``closes_beyond``. Before, every halved
    step searched (``hybrid-pin check`` of the bipod: 727 searches, 24 s)."""
    from hybrid_pin.assembly import dead_centres

    robot = build_robot(spec_from_dict(examples.coupled_arm()))
    lo, hi = _ranges(robot)
    calls = {"warm": 0, "cold": 0}
    real = dead_centres.assemble_warm

    def counted(rob, u, guess):
        calls["cold" if guess is None else "warm"] += 1
        return real(rob, u, guess)

    monkeypatch.setattr(dead_centres, "assemble_warm", counted)
    found = find_dead_centres(robot, [0.5 * (lo + hi)], lo, hi)
    walks = 2 * robot.n_u
    assert found  # (the bipod's fold and mode flips, located as in the test above)
    assert calls["warm"] <= walks, calls
    assert calls["cold"] <= 1 + walks, calls
