"""Tests of hybrid_pin.kinematics: frame positions, checked velocity and acceleration, IK.

Oracles: the paper's closed form of the forging robot's end effector (Eq. 37), the mini
excavator's planar chain, forward kinematics at assembled states (IK of redundant arms); the
input checks name the loop or the argument."""

from __future__ import annotations

import math
from pathlib import Path

import _closure_oracle as closure_oracle
import numpy as np
import pytest
from _arms import EXCAVATOR_POSES, joint_value, paper_equations, paper_order

import hybrid_pin
from hybrid_pin import UnreachableTargetError, kinematics, tolerances
from hybrid_pin.exceptions import (
    HybridPinError,
    IncompatibleVelocityError,
    NotAssembledError,
)

#: the issue's bound for the paper's equations on our assembled states [m]
PAPER_TOL = 1e-9


def test_end_effector_equals_paper_closed_form(fig8):
    """Eq. (37), and Eqs. (38)-(39) for q2, q3 from the strokes."""
    robot, _, u, S = fig8
    paper = paper_equations()
    for s, uk in zip(S, u):
        sp = paper_order(robot, s)
        assert np.linalg.norm(robot.frame_position(s) - paper.end_effector(sp)) < PAPER_TOL
        assert abs(np.cos(sp[4]) - paper.cos_q2_from_stroke(uk[1])) < PAPER_TOL
        assert abs(np.cos(sp[5]) - paper.cos_q3_from_stroke(uk[2])) < PAPER_TOL


def test_inverse_kinematics_recovers_u_and_rejects_unreachable(fig8):
    robot, _, u, S = fig8
    for k in (0, 40, 150):
        target = robot.frame_position(S[k])
        got = robot.inverse_kinematics(target, u[k] + np.array([0.1, 0.03, -0.03, 0.0]))
        assert np.max(np.abs(got[:3] - u[k, :3])) < 1e-8
    with pytest.raises(UnreachableTargetError, match="'E'"):
        robot.inverse_kinematics([5.0, 0.0, 0.0], u[0])


BOOM_FOOT = (0.30, 0.25)         # q2 in the turntable


def test_tool_point_by_planar_chain(excavator):
    u = np.array(EXCAVATOR_POSES[1])
    s = excavator.assemble(u)
    q2, q3, q4 = joint_value(excavator, s, "q2"), joint_value(excavator, s, "q3"), u[3]
    r = BOOM_FOOT[0] + 1.8 * math.cos(q2) + 1.0 * math.cos(q2 + q3) + 0.45 * math.cos(q2 + q3 + q4)
    h = 0.45 + BOOM_FOOT[1] + 1.8 * math.sin(q2) + 1.0 * math.sin(q2 + q3) \
        + 0.45 * math.sin(q2 + q3 + q4)
    expected = np.array([r * math.cos(u[0]), r * math.sin(u[0]), h])
    np.testing.assert_allclose(excavator.frame_position(s), expected, atol=1e-9)


def test_inverse_kinematics_holds_the_fixed_joints(excavator):
    """A redundant arm (the excavator's boom, stick and bucket for a point in its plane) with
    the swing and the bucket held: the strokes of a known pose come back, q1 and q4 stay put."""
    u = np.array(EXCAVATOR_POSES[1])
    target = excavator.frame_position(excavator.assemble(u))
    start = u + np.array([0.0, 0.05, -0.04, 0.0])
    res = kinematics.solve_inverse_kinematics(excavator, target, start, held=("q1", "q4"))
    assert res.u[0] == u[0] and res.u[3] == u[3]  # held exactly
    assert np.max(np.abs(res.u - u)) < 1e-8  # the planar pair (boom, stick) is then unique


@pytest.mark.hostile
def test_inverse_kinematics_names_an_unknown_fixed_joint(excavator):
    with pytest.raises(HybridPinError, match=r"held.*'q9'.*'boom_stroke'"):
        kinematics.solve_inverse_kinematics(excavator, [2.0, 0.0, 0.5],
                                            np.zeros(excavator.n_u), held=("q9",))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_inverse_kinematics_has_no_clock(loaded_forging) -> None:
    """Inverse kinematics is bounded by its iterations, not by a wall-clock budget (issue 24):
    an unreachable target ends in UnreachableTargetError naming the frame."""
    assert not hasattr(tolerances, "IK_TIME_BUDGET")
    with pytest.raises(UnreachableTargetError, match=r"'E'"):
        loaded_forging.inverse_kinematics([5.0, 0.0, 1.0], [0.0, 0.1, 0.1, 0.0])


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_acceleration_on_a_non_assembled_state_raises_like_velocity(loaded_forging,
                                                                     forging_state) -> None:
    s, ds = forging_state
    bad = s.copy()
    bad[loaded_forging.loop("theta2").own_z[0]] += 1e-3
    with pytest.raises(NotAssembledError, match="theta2"):
        loaded_forging.velocity(bad, np.ones(4))
    with pytest.raises(NotAssembledError, match="theta2"):
        loaded_forging.acceleration(bad, ds, np.zeros(4))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_acceleration_with_an_incompatible_velocity(loaded_forging, forging_state) -> None:
    s, ds = forging_state
    bad = ds.copy()
    bad[loaded_forging.loop("theta4").own_z[0]] += 0.5
    with pytest.raises(IncompatibleVelocityError, match="theta4"):
        loaded_forging.acceleration(s, bad, np.zeros(4))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_acceleration_valid_state_unchanged(loaded_forging, forging_state) -> None:
    """The checks add nothing on a valid state: J s̈ + γ = 0 still holds."""
    s, ds = forging_state
    dds = loaded_forging.acceleration(s, ds, np.array([0.1, -0.2, 0.3, 0.4]))
    jac = loaded_forging.constraint_jacobian(s)
    assert np.max(np.abs(jac @ dds + closure_oracle.drift(loaded_forging, s, ds))) < 1e-9


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_frame_position_unknown_frame_is_named(loaded_forging, forging_state) -> None:
    s, _ = forging_state
    with pytest.raises(HybridPinError, match="no frame 'nope'"):
        loaded_forging.frame_position(s, "nope")
    with pytest.raises(HybridPinError, match="no frame 3"):
        kinematics.compute_frame_position(loaded_forging, s, frame=3)  # not a str


#: arms written for the QA of unseen descriptions (tests/data/arms/)
ARMS_DATA = Path(__file__).resolve().parent / "data" / "arms"
#: the IK's own default tolerance on the tool distance [m] (``solve_inverse_kinematics(tol=)``)
IK_TOL = 1e-12


@pytest.mark.parametrize(("arm", "u", "u0"), [
    # a DH knuckle crane with 4 u for a 3-d target: its frame Jacobian times R has a null
    # space; the start has lift_stroke at its lower limit. Raised numpy's LinAlgError
    # ("Singular matrix") from the normal equations once the damping had fallen to 1e-15.
    ("knuckle", [-0.96, 0.012, 0.0084, 0.0044], [-1.04444823, 0.0, 0.00316449, 0.00458183]),
    # a planar arm on a rail (3 u for a point in its plane) whose cylinder stroke reaches its
    # lower limit on the way: the clipped steps crawled (6 % per iteration) and gave up at
    # 2.5e-7 m after 200 iterations (UnreachableTargetError for a target it had just reached).
    ("rail_cyl", [-0.768, 0.004, -1.92], [-0.76397663, 0.00347158, -1.86876619]),
])
def test_inverse_kinematics_of_a_redundant_arm_reaches_its_own_tool_point(arm, u, u0) -> None:
    """IK against forward kinematics: the target is the tool point of an assembled state
    (Pinocchio's frame placement there), so it is reachable; IK must return a u inside the
    limits whose assembled tool point is that target."""
    robot = hybrid_pin.load(ARMS_DATA / f"{arm}.yaml")
    target = robot.frame_position(robot.assemble(np.array(u)))
    got = robot.inverse_kinematics(target, np.array(u0))
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    assert np.all(got >= lo) and np.all(got <= hi)
    assert np.linalg.norm(robot.frame_position(robot.assemble(got)) - target) < IK_TOL
