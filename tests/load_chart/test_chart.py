"""The load chart against virtual work: at every chart point the governing actuator is exactly
at its limit and no other beyond its own.

Oracle (computed in the tests, not by the code under test): the holding forces by virtual
work (tests/_virtual_work.py: Pinocchio's Jacobians of every body's centre of mass and R from
the closure Jacobian split). The chart's forces come from an inverse-dynamics rnea on the
payload model, a different path.
"""

from __future__ import annotations

import re

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import EXCAVATOR_YAML, forging
from _virtual_work import virtual_work_tau

from hybrid_pin import build_robot, spec_from_dict
from hybrid_pin.actuators import effort_bounds
from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError
from hybrid_pin.load_chart import (
    PROBE_MASS,
    compute_capacity,
    compute_load_chart,
    slew_axis,
    slew_axis_tilt,
)
from hybrid_pin.reduction import ReducedDynamics

#: virtual work against the rnea route: both are exact up to round-off on forces of ~1e4 N
VIRTUAL_WORK_RTOL = 1e-9
#: the IK places the tool point to its default tolerance (1e-12 m); a little slack
TOOL_TOL = 1e-10
#: linearity in the payload: two evaluations of the same rnea path, round-off only
LINEAR_RTOL = 1e-10
RADII = np.linspace(1.6, 2.9, 5)
HEIGHTS = np.linspace(-0.5, 1.4, 5)


def _governs_by_virtual_work(robot, chart, i: int, j: int) -> str:
    """Chart point (i, j)'s governing limit (returned) checked by virtual work: its actuator
    exactly at that limit at the rated capacity, no actuator beyond its own."""
    lower, upper = effort_bounds(robot)
    tau = virtual_work_tau(robot, chart.S[i, j], chart.capacity[i, j])
    name, side = chart.governing[i, j].split(":")
    k = robot.u_names.index(name)
    limit = upper[k] if side in ("push", "positive") else lower[k]
    assert abs(tau[k] - limit) <= VIRTUAL_WORK_RTOL * abs(limit), (i, j, tau, limit)
    slack = VIRTUAL_WORK_RTOL * np.maximum(np.abs(lower), np.abs(upper))
    assert np.all(tau <= upper + slack) and np.all(tau >= lower - slack), (i, j, tau)
    return str(chart.governing[i, j])


@pytest.fixture(scope="module")
def chart(excavator):
    return compute_load_chart(excavator, RADII, HEIGHTS, fix={"q4": 0.0})


def test_governing_actuator_exactly_at_its_limit_by_virtual_work(excavator, chart):
    ok = chart.reachable & np.isfinite(chart.capacity) & (chart.capacity > 0.0)
    assert ok.sum() >= 8, chart.reachable  # the test must see a real chart
    governing = set()
    for i, j in zip(*np.nonzero(ok), strict=True):
        s = chart.S[i, j]
        p = excavator.frame_position(s)
        assert abs(np.hypot(p[0], p[1]) - RADII[j]) < TOOL_TOL and abs(p[2] - HEIGHTS[i]) < TOOL_TOL
        governing.add(_governs_by_virtual_work(excavator, chart, i, j))
    assert len(governing) >= 2, governing  # more than one actuator governs somewhere


def test_a_pulling_cylinder_governs_the_forging_robot_by_virtual_work():
    """The forging robot (robots/forging, q4 held): its q22 cylinder governs by its pull limit
    over most of the chart, the other side of the bounds than the excavator's push."""
    robot = forging()
    chart = compute_load_chart(robot, np.linspace(0.3, 0.7, 3), np.linspace(1.05, 1.3, 3),
                               fix={"q4": 0.0})
    sides = set()
    for i, j in zip(*np.nonzero(chart.reachable & (chart.capacity > 0)), strict=True):
        sides.add(_governs_by_virtual_work(robot, chart, i, j).split(":")[1])
    assert "pull" in sides, chart.governing


def test_holding_forces_are_linear_in_the_payload(excavator, chart):
    dyn = ReducedDynamics(excavator)
    zero = np.zeros(excavator.n_u)
    i, j = map(int, np.argwhere(chart.reachable)[0])
    for m in (2.5, 0.37 * PROBE_MASS, 3.1 * PROBE_MASS):
        tau = dyn.inverse_dynamics(chart.U[i, j], zero, zero, guess=chart.S[i, j],
                                   payload=m).tau_u
        lin = chart.tau0[i, j] + m * chart.tau1[i, j]
        assert np.allclose(tau, lin, rtol=LINEAR_RTOL, atol=LINEAR_RTOL * np.abs(tau).max())


def test_capacity_of_hand_numbers():
    # actuator 0: 100 + 10 m <= 600 -> m <= 50 (push); actuator 1: -50 - 4 m >= -250 -> m <= 50
    # is not smaller; actuator 2 unloaded by the payload; actuator 3 already beyond unladen
    tau0 = np.array([100.0, -50.0, 7.0, 900.0])
    tau1 = np.array([10.0, -5.0, 0.0, 1.0])
    lower, upper = np.full(4, -250.0), np.array([600.0, 600.0, 600.0, 800.0])
    bound, side = compute_capacity(tau0, tau1, lower, upper)
    assert bound.tolist() == [50.0, 40.0, np.inf, 0.0]
    assert side.tolist() == [1, -1, 0, 1]


def test_the_slew_joint_is_held_at_zero(chart):
    assert chart.fixed == {"q4": 0.0, "q1": 0.0}
    ok = chart.reachable
    assert np.all(chart.U[ok][:, 0] == 0.0) and np.all(chart.U[ok][:, 3] == 0.0)
    assert chart.direction.tolist() == [1.0, 0.0, 0.0]


@pytest.mark.hostile
def test_a_redundant_arm_asks_for_a_fixed_joint(excavator):
    with pytest.raises(SpecError, match=r"--fix.*'boom_stroke', 'stick_stroke', 'q4'.*redundant"):
        compute_load_chart(excavator, [2.0], [0.5])


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("kwargs", "match", "error"), [
    ({"radius": np.linspace(1, 2, 101), "height": np.linspace(0, 1, 101)}, "--radius/--height",
     InputLimitError),
    ({"radius": [2.0, 1.0]}, "--radius.*increasing", SpecError),
    ({"height": [0.0, np.nan]}, "--height", SpecError),
    ({"fix": {"q9": 0.0}}, "--fix.*q9.*'q4'", MissingReferenceError),
    ({"fix": {"q4": 9.0}}, r"--fix q4.*\[-2.5, 0.7\]", SpecError),
    ({"fix": {"q4": 0.0}, "safety": 0.5}, "--safety.*at least 1", SpecError),
])
def test_bad_inputs_are_named(excavator, kwargs, match, error):
    args = {"radius": [2.0], "height": [0.5], **kwargs}
    with pytest.raises(error, match=match):
        compute_load_chart(excavator, args.pop("radius"), args.pop("height"), **args)


def test_an_unreachable_point_is_marked_not_raised(excavator):
    c = compute_load_chart(excavator, [2.2, 40.0], [0.5], fix={"q4": 0.0})
    assert c.reachable.tolist() == [[True, False]]
    assert np.isnan(c.capacity[0, 1]) and c.governing[0, 1] == ""


# --- a tool point off the arm's plane (a held tilt rotator) -------------------------------------
#: the tilt rotator: the bucket joint q4 turns about the stick's axis (x), the tooth 0.3 m below
TILT, TOOTH_DROP = 0.6, 0.3  # [rad], [m]
#: its lateral offset from the boom's plane, by hand: the drop turned by the tilt
LATERAL = TOOTH_DROP * np.sin(TILT)  # [m]
#: outreach [m]: one inside the lateral offset (unreachable), two of the arm's reach
RADII_TILT = (0.1, 1.8, 2.5)


def _tilt_rotator(first_axis=(0, 0, 1)):
    """The mini excavator with a tilt rotator instead of the bucket's curl joint (and its
    first joint about ``first_axis``: not vertical, the arm has no slew joint)."""
    data = yaml.safe_load(EXCAVATOR_YAML.read_text())
    bucket = next(link for link in data["main_links"] if link["joint"]["name"] == "q4")
    bucket["joint"]["axis"] = [1, 0, 0]
    data["main_links"][0]["joint"]["axis"] = list(first_axis)
    data["end_effector"]["xyz"] = [0.45, 0.0, -TOOTH_DROP]
    return build_robot(spec_from_dict(data))


@pytest.fixture(scope="module")
def tilt_rotator():
    return _tilt_rotator()


@pytest.fixture(scope="module")
def tilted_chart(tilt_rotator):
    return compute_load_chart(tilt_rotator, RADII_TILT, [0.0, 0.8], fix={"q4": TILT})


def test_a_held_tilt_reaches_the_grid_by_forward_kinematics(tilt_rotator, tilted_chart):
    model, data = tilt_rotator.model, tilt_rotator.model.createData()
    chart = tilted_chart
    assert chart.reachable[:, 1:].sum() >= 3, chart.reason  # the bug: 0 of N reachable
    for i, j in zip(*np.nonzero(chart.reachable), strict=True):
        pin.forwardKinematics(model, data, chart.S[i, j])
        pin.updateFramePlacements(model, data)
        p = data.oMf[tilt_rotator.ee_frame].translation
        # the excavator's slew axis is the world z axis: outreach = horizontal distance
        assert abs(np.hypot(p[0], p[1]) - RADII_TILT[j]) < TOOL_TOL, (i, j, p)
        assert abs(p[2] - chart.height[i]) < TOOL_TOL
        assert abs(abs(p[1]) - LATERAL) < TOOL_TOL  # slew held at 0: the offset is along y
        assert chart.U[i, j, 0] == 0.0 and chart.U[i, j, 3] == TILT
    assert np.allclose(np.abs(chart.lateral), LATERAL, rtol=0.0, atol=TOOL_TOL)


def test_a_held_tilt_capacity_by_virtual_work(tilt_rotator, tilted_chart):
    chart = tilted_chart
    ok = chart.reachable & np.isfinite(chart.capacity) & (chart.capacity > 0.0)
    assert ok.any(), chart.capacity
    for i, j in zip(*np.nonzero(ok), strict=True):
        _governs_by_virtual_work(tilt_rotator, chart, i, j)


def test_outreach_inside_the_lateral_offset_is_unreachable_with_a_reason(tilted_chart):
    chart = tilted_chart
    assert not chart.reachable[:, 0].any() and np.isnan(chart.capacity[:, 0]).all()
    text = f"{LATERAL:.4g}".replace(".", r"\.")
    for reason in chart.reason[:, 0]:
        assert re.search(rf"lateral offset of {text} m .*outreach below {text} m is "
                         r"unreachable", reason), reason
        assert "q4 = 0.6 rad" in reason and "q1 = 0 rad" in reason
    summary = chart.summary()
    assert sum(r["points"] for r in summary["unreachable"]) == \
        summary["points"] - summary["reachable"]
    assert all(r["reason"] for r in summary["unreachable"])


def test_an_out_of_reach_point_says_why(excavator):
    c = compute_load_chart(excavator, [2.2, 40.0], [0.5], fix={"q4": 0.0})
    assert c.reason[0, 0] == "" and c.reason[0, 1].startswith("out of reach")
    assert c.summary()["unreachable"] == [{"points": 1, "reason": c.reason[0, 1]}]
    assert c.normal is not None and c.lateral.tolist() == [0.0]  # the plane holds the axis


def test_no_slew_joint_and_a_rolled_plane_by_forward_kinematics():
    """q1 about x held at 0.1 rad (no slew joint: the outreach is taken from the vertical
    through q1's origin, the world z axis here): the arm's plane leans, so the lateral offset
    changes with the height; every reached point is where the grid asks."""
    robot = _tilt_rotator(first_axis=(1, 0, 0))
    assert slew_axis(robot)[1] is None
    chart = compute_load_chart(robot, RADII_TILT[1:], [0.0, 0.8], fix={"q1": 0.1, "q4": TILT})
    assert chart.reachable.sum() >= 2, chart.reason
    assert abs(chart.lateral[1] - chart.lateral[0]) > 0.05  # the plane leans: tan(0.1) x 0.8 m
    model, data = robot.model, robot.model.createData()
    for i, j in zip(*np.nonzero(chart.reachable), strict=True):
        pin.forwardKinematics(model, data, chart.S[i, j])
        pin.updateFramePlacements(model, data)
        p = data.oMf[robot.ee_frame].translation
        assert abs(np.hypot(p[0], p[1]) - RADII_TILT[1:][j]) < TOOL_TOL, (i, j, p)
        assert abs(p[2] - chart.height[i]) < TOOL_TOL


@pytest.mark.parametrize("angle", [0.0, 0.3, np.pi / 2])
def test_the_slew_axis_tilt_against_the_angle_given(angle):
    """slew_axis_tilt: the first joint about (sin a, 0, cos a) under gravity -z is a from the
    vertical; gravity itself tilted by b about y (a vertical axis) gives b (hand values)."""
    robot = _tilt_rotator(first_axis=(np.sin(angle), 0.0, np.cos(angle)))
    assert slew_axis_tilt(robot) == pytest.approx(angle, abs=1e-9)
    upright = _tilt_rotator()
    g = upright.model.gravity
    g.linear = 9.81 * np.array([np.sin(angle), 0.0, -np.cos(angle)])
    upright.model.gravity = g
    assert slew_axis_tilt(upright) == pytest.approx(angle, abs=1e-9)
