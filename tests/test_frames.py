"""Tests of hybrid_pin.frames: a frame through the loops as a function of u.

Oracles: central differences of the position (over u, each state assembled by the robust
solver) and of the Jacobian; Pinocchio's ``getFrameJacobian`` at the assembled state times the
closures' R; Pinocchio's placement at that state; symmetry of the Hessian. No timing.
"""

from __future__ import annotations

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _closure_oracle import r_map as compute_R
from _derivatives import central_differences, rel_norm, robot_of, state_u

from hybrid_pin.exceptions import MissingReferenceError
from hybrid_pin.frames import frame_kinematics

#: central differences (tests/_derivatives.STEP, extrapolated) of a smooth map: ~1e-10
FD_TOL = 1e-6
#: the same product J_f R formed by two callers (round-off)
EXACT_TOL = 1e-12
#: random states per arm and frame (the default run stays short: 13 arms x 2 frames)
STATES = 2
ARMS = ("forging", "excavator", "A", "B", "C", "D", "A_cylinder", "mixed", "mixed:6d",
        "bennett", "bipod", "chain2", "serial")


def frames_of(robot) -> list[str]:
    """The end effector and a frame on a loop body (the successor side of the first loop)."""
    names = [robot.model.frames[robot.ee_frame].name]
    if robot.loops:
        names.append(robot.model.frames[robot.loops[0].succ_frame].name)
    return names


@pytest.mark.property
@pytest.mark.parametrize("name", ARMS)
def test_jacobian_and_hessian_match_differences_and_pinocchio(name):
    robot = robot_of(name)
    rng = np.random.default_rng(4)
    for frame in frames_of(robot):
        for _ in range(STATES):
            u = state_u(name, rng)
            fk = frame_kinematics(robot, frame, u, hessian=True)
            assert np.abs(closure_oracle.residual(robot, fk.s)).max(initial=0.0) < 1e-10
            data = robot.model.createData()
            pin.computeJointJacobians(robot.model, data, fk.s)
            pin.updateFramePlacements(robot.model, data)
            fid = robot.model.getFrameId(frame)
            pin_jac = pin.getFrameJacobian(robot.model, data, fid,
                                           pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            assert rel_norm(fk.jacobian, pin_jac @ compute_R(robot, fk.s)) <= EXACT_TOL
            assert np.allclose(fk.placement.homogeneous, data.oMf[fid].homogeneous, atol=1e-14)
            fd_jac = central_differences(
                lambda x, frame=frame, fk=fk: frame_kinematics(robot, frame, x,
                                                               guess=fk.s).position, u)
            assert rel_norm(fk.position_jacobian, fd_jac) <= FD_TOL
            fd_hess = np.stack([central_differences(
                lambda x, i=i, frame=frame, fk=fk: frame_kinematics(
                    robot, frame, x, guess=fk.s).position_jacobian[i], u) for i in range(3)])
            assert rel_norm(fk.position_hessian, fd_hess) <= FD_TOL
            sym = fk.position_hessian - fk.position_hessian.transpose(0, 2, 1)
            assert np.abs(sym).max() <= EXACT_TOL * max(1.0, np.abs(fk.position_hessian).max())


def test_without_hessian_it_is_none_and_the_rest_equal():
    robot = robot_of("forging")
    u = np.array([0.3, 0.12, 0.17, -0.4])
    a = frame_kinematics(robot, "E" if robot.model.existFrame("E") else frames_of(robot)[0], u)
    b = frame_kinematics(robot, a.frame, u, hessian=True)
    assert a.position_hessian is None
    assert np.array_equal(a.jacobian, b.jacobian) and np.array_equal(a.position, b.position)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_bad_inputs():
    robot = robot_of("forging")
    u = np.array([0.3, 0.12, 0.17, -0.4])
    with pytest.raises(MissingReferenceError, match="frame.*'no_such_frame'.*one of"):
        frame_kinematics(robot, "no_such_frame", u)
    with pytest.raises(MissingReferenceError, match="frame"):
        frame_kinematics(robot, 3, u)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="u"):
        frame_kinematics(robot, frames_of(robot)[0], u[:3])
    with pytest.raises(ValueError, match="u"):
        frame_kinematics(robot, frames_of(robot)[0], np.array([0.3, np.nan, 0.17, -0.4]))
