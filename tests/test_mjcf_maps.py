"""Tests of hybrid_pin.mjcf_maps: Pinocchio coordinates in the MuJoCo model of our export."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.mjcf import build_mjcf, compile_mjcf
from hybrid_pin.mjcf_maps import joint_addresses

mujoco = pytest.importorskip("mujoco")

#: MuJoCo and Pinocchio place the same bodies from the same numbers (double precision)
PLACEMENT_TOL = 1e-9


def test_a_state_written_through_the_maps_places_every_body_as_pinocchio_does(forging_robot):
    """s written into qpos through the maps: after mj_forward each MuJoCo body (named after its
    Pinocchio body) sits where Pinocchio's forward kinematics puts it, at a state other than
    the export's keyframe."""
    robot = forging_robot
    s0 = robot.assemble(np.array([0.3, 0.1, 0.15, 0.2]))
    s = robot.assemble(np.array([-0.2, 0.05, 0.12, -0.4]))
    mj_model, data, _ = compile_mjcf(build_mjcf(robot, s0))
    qadr, dofadr = joint_addresses(robot.model, mj_model)
    assert sorted(qadr) == list(range(robot.model.nq)) and len(set(dofadr)) == robot.model.nv
    data.qpos[qadr] = s
    mujoco.mj_forward(mj_model, data)
    pdata = robot.model.createData()
    pin.framesForwardKinematics(robot.model, pdata, s)
    checked = 0
    for f, frame in enumerate(robot.model.frames):
        if frame.type != pin.FrameType.BODY:
            continue
        bid = mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_BODY, frame.name)
        if bid < 0:
            continue
        np.testing.assert_allclose(data.xpos[bid], pdata.oMf[f].translation, atol=PLACEMENT_TOL)
        checked += 1
    assert checked >= robot.model.njoints - 1


@pytest.mark.hostile
def test_a_model_without_the_robots_joint_is_refused_by_name(forging_robot):
    robot = forging_robot
    mj_model = mujoco.MjModel.from_xml_string(
        "<mujoco><worldbody><body name='b'><joint name='other'/><geom size='0.1'/></body>"
        "</worldbody></mujoco>")
    with pytest.raises(HybridPinError, match=repr(robot.model.names[1])):
        joint_addresses(robot.model, mj_model)
