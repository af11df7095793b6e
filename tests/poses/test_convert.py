"""Tests of hybrid_pin.poses.convert: poses by any tree joints and tool targets -> u.

Acceptance (issue 26, item 4): a stroke pose u is assembled (``robot.assemble``), its boom
angle (or another dependent joint) and its tool point are read from the state and given back;
u and s must come out again to 1e-12, on the forging robot and the mini excavator, for both
branches of every loop (``robot.with_assembly_modes``). Independent oracles besides: the paper's
closed form cos q2(q12) (Eq. 38) of the forging robot and a hand triangle of the excavator's
boom cylinder.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _arms import EXAMPLE_NAMES, joint_value, paper_equations

from hybrid_pin import (
    AssemblyModeError,
    JointLimitError,
    MissingReferenceError,
    SpecError,
    UnreachableTargetError,
    pose_to_u,
    tool_to_u,
)

#: the issue's bound for a converted pose against the stroke pose it converts to [m, rad]
ACCEPT_TOL = 1e-12
#: the paper's closed form against our assembled states (as tests/test_kinematics.py) [-]
PAPER_TOL = 1e-9
#: a hand triangle of the boom cylinder: a few operations on 1 m lengths [m]
HAND_TOL = 1e-12
#: fractions of each actuated joint's limits at which the stroke poses are taken (both close
#: every loop in both branches of every loop of both robots)
FRACTIONS = (0.4, 0.6)
#: dependent joints given instead of an actuated one: the boom and stick angles, and for the
#: forging robot the parallelogram links' angles (each replaces a different stroke)
GIVEN = {"forging": ("q2", "q3", "q31", "q41"), "mini_excavator": ("q2", "q3")}


def _u_at(robot, fraction: float) -> np.ndarray:
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    return lo + fraction * (hi - lo)


def _branches(robot):
    """The robot and, per loop, the robot with that loop's branch flipped."""
    yield "as described", robot
    for lp in robot.loops:
        yield f"{lp.name} flipped", robot.with_assembly_modes({lp.name: -lp.assembly_mode})


@pytest.fixture(scope="module", params=["forging", "mini_excavator"])
def any_robot(request, forging_robot, excavator):
    return forging_robot if request.param == "forging" else excavator


def test_dependent_joint_poses_give_back_the_stroke_pose(any_robot):
    """Each given dependent joint replaces one stroke; u and s to 1e-12, both branches."""
    checked = 0
    for label, robot in _branches(any_robot):
        for fraction in FRACTIONS:
            u = _u_at(robot, fraction)
            s = robot.assemble(u)
            for z in GIVEN[robot.name]:
                res = pose_to_u(robot, _complete(robot, s, z))
                assert res.solved == (robot.u_names[REPLACES[z]],)
                assert np.max(np.abs(res.u - u)) < ACCEPT_TOL, (label, z)
                assert np.max(np.abs(res.s - s)) < ACCEPT_TOL, (label, z)
                assert res.residual < ACCEPT_TOL
                checked += 1
    assert checked == (1 + len(any_robot.loops)) * len(FRACTIONS) * len(GIVEN[any_robot.name])


#: the stroke (u index) a given dependent joint replaces: the one on its chain of loops
REPLACES = {"q2": 1, "q3": 2, "q31": 1, "q41": 2}


def _complete(robot, s, z):
    """{z: its value} and the actuated values of s except the one z replaces."""
    values = {n: float(s[i]) for n, i in zip(robot.u_names, robot.u_idx)
              if n != robot.u_names[REPLACES[z]]}
    return {z: joint_value(robot, s, z), **values}


def test_tool_targets_give_back_the_stroke_pose(any_robot):
    """The tool point of a stroke pose, the last joint (a wrist or bucket) held; 1e-12. (A
    target may have several solutions: an anti-parallelogram folds the arm's map; the start
    is a nearby state of the same branch, as the previous pose of a motion is.)"""
    for label, robot in _branches(any_robot):
        for fraction in FRACTIONS:
            u = _u_at(robot, fraction)
            s = robot.assemble(u)
            start = robot.assemble(_u_at(robot, fraction + 0.01))  # nearby, this branch
            last = robot.u_names[-1]
            res = tool_to_u(robot, robot.frame_position(s), guess=start,
                            fix={last: float(u[-1])})
            assert np.max(np.abs(res.u - u)) < ACCEPT_TOL, label
            assert np.max(np.abs(res.s - s)) < ACCEPT_TOL, label
            assert res.residual < ACCEPT_TOL and last not in res.solved


def test_boom_angle_in_degrees_matches_the_paper_closed_form(forging_robot):
    """q2 = 120 deg (the boom spans 99-151 deg over its stroke): the stroke solved satisfies
    the paper's Eq. (38) cos q2(q12)."""
    paper = paper_equations()
    res = pose_to_u(forging_robot, {"q1": "10deg", "q2": "120deg", "q22": "150mm", "q4": 0.0})
    assert abs(paper.cos_q2_from_stroke(res.u[1]) - math.cos(math.radians(120))) < PAPER_TOL
    assert joint_value(forging_robot, res.s, "q2") == pytest.approx(2 * math.pi / 3, abs=1e-15)
    assert res.u[0] == pytest.approx(math.pi / 18, abs=1e-15) and res.u[2] == 0.15
    assert res.solved == ("q12",)


def _boom_stroke_by_hand(q2: float) -> float:
    """The excavator's boom stroke for a boom angle q2 [rad]: pin-to-pin length minus the
    0.80 m retracted length (README geometry: barrel pin [0.50, -0.30], boom foot
    [0.30, 0.25] in the turntable's x-z; lug [1.0, -0.22] in the boom; axis -y turns x to z)."""
    c, s = math.cos(q2), math.sin(q2)
    lug = (0.30 + 1.0 * c + 0.22 * s, 0.25 + 1.0 * s - 0.22 * c)
    return math.hypot(lug[0] - 0.50, lug[1] + 0.30) - 0.80


def test_boom_angle_matches_a_hand_triangle(excavator):
    for deg in (0.0, 10.0, 25.0, 45.0):  # (the boom spans -6.4 to 60.7 deg over its stroke)
        res = pose_to_u(excavator, {"q1": 0.0, "q2": f"{deg}deg", "stick_stroke": "200mm",
                                    "q4": "-30deg"})
        assert abs(res.u[1] - _boom_stroke_by_hand(math.radians(deg))) < HAND_TOL, deg


def test_fewer_values_keep_the_start(excavator):
    start = excavator.assemble(np.array([0.3, 0.2, 0.1, -0.4]))
    res = pose_to_u(excavator, {"q2": "20deg"}, guess=start)
    assert res.u[[0, 2, 3]] == pytest.approx([0.3, 0.1, -0.4], abs=1e-15)
    assert abs(res.u[1] - _boom_stroke_by_hand(math.radians(20))) < HAND_TOL


@pytest.mark.hostile
def test_too_few_values_without_a_start_are_refused(excavator):
    with pytest.raises(SpecError, match=r"values.*1 given, 4 needed; also give \['q1', "
                                        r"'stick_stroke', 'q4'\]"):
        pose_to_u(excavator, {"q2": "20deg"})


@pytest.mark.hostile
def test_dependent_joint_that_over_determines_its_loop_names_it(excavator):
    with pytest.raises(SpecError, match=r"values\[q2\].*over-determine loop 'boom_cyl'"):
        pose_to_u(excavator, {"q1": 0, "q2": "20deg", "boom_stroke": 0.3, "stick_stroke": 0.2,
                              "q4": 0})


@pytest.mark.hostile
def test_a_pose_of_the_mirror_branch_names_the_loop(excavator):
    """A boom angle read from the flipped robot's state fixes the mirror triangle."""
    flipped = excavator.with_assembly_modes({"boom_cyl": +1})
    u = _u_at(flipped, 0.4)
    s = flipped.assemble(u)
    with pytest.raises(AssemblyModeError, match=r"loop 'boom_cyl'.*asks for -1"):
        pose_to_u(excavator, {"q1": u[0], "q2": joint_value(flipped, s, "q2"),
                              "stick_stroke": u[2], "q4": u[3]})


@pytest.mark.hostile
def test_limits_of_given_and_solved_strokes(excavator):
    assert _boom_stroke_by_hand(math.radians(75)) > 0.60  # beyond the stroke's 0.60 m limit
    with pytest.raises(JointLimitError, match=r"'boom_stroke'.*limits \[0, 0.6\]"):
        pose_to_u(excavator, {"q1": 0, "q2": "75deg", "stick_stroke": 0.2, "q4": 0})
    with pytest.raises(JointLimitError, match=r"'stick_stroke'.*above its upper"):
        pose_to_u(excavator, {"q1": 0, "boom_stroke": 0.3, "stick_stroke": "700mm", "q4": 0})


@pytest.mark.hostile
def test_unreachable_target_names_the_nearest_point(excavator):
    target = np.array([9.0, 0.0, 0.5])  # the arm reaches ~3.8 m (README)
    with pytest.raises(UnreachableTargetError, match=r"out of reach of frame 'bucket_tip'.*"
                                                     r"nearest reachable point \[") as info:
        tool_to_u(excavator, target, fix={"q4": 0.0})
    near = np.array(info.value.nearest)
    assert info.value.error == pytest.approx(np.linalg.norm(near - target), abs=1e-12)
    back = tool_to_u(excavator, near, fix={"q4": 0.0})  # the nearest point is reachable
    assert np.linalg.norm(excavator.frame_position(back.s) - near) < ACCEPT_TOL


@pytest.mark.hostile
def test_fix_of_a_dependent_joint_lists_the_actuated_ones(excavator):
    with pytest.raises(MissingReferenceError, match=r"fix joint.*'q2'.*'q1', 'boom_stroke'"):
        tool_to_u(excavator, [2.0, 0.0, 0.5], fix={"q2": "10deg"})


@pytest.mark.parametrize("name", EXAMPLE_NAMES)
def test_every_dependent_joint_of_every_loop_type_round_trips(example_robots, name):
    """Loop types A-D (and the mixed arm): every dependent joint, both branches of each loop,
    from a start near the pose (a four-bar's output angle is reached by two crank angles of one
    branch: the start picks one); u and s to 1e-12."""
    base = example_robots[name]
    q_of = {n: int(i) for n, i in zip((*base.u_names, *base.z_names),
                                      (*base.u_idx, *base.z_idx), strict=True)}
    checked = 0
    for label, robot in _branches(base):
        lo = robot.model.lowerPositionLimit[robot.u_idx]
        hi = robot.model.upperPositionLimit[robot.u_idx]
        u = lo + 0.4 * (hi - lo)
        s = robot.assemble(u)
        start = robot.assemble(lo + 0.41 * (hi - lo))
        for z in robot.z_names:
            res = pose_to_u(robot, {z: float(s[q_of[z]])}, guess=start)  # the others: start's
            kept = [k for k, n in enumerate(robot.u_names) if n not in res.solved]
            assert len(res.solved) == 1 and np.all(res.u[kept] == start[robot.u_idx][kept])
            again = pose_to_u(robot, {z: float(s[q_of[z]]),
                                      **{robot.u_names[k]: float(u[k]) for k in kept}},
                              guess=start)
            assert np.max(np.abs(again.u - u)) < ACCEPT_TOL, (label, z)
            assert np.max(np.abs(again.s - s)) < ACCEPT_TOL, (label, z)
            checked += 1
    assert checked == (1 + len(base.loops)) * len(base.z_names)
