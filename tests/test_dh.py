"""Tests of hybrid_pin.dh: the paper's DH rows as placements.

Oracle: the paper's standard DH matrices Rot_z(θ + q) Trans_z(d) Trans_x(a) Rot_x(α)
multiplied out in the test."""

from __future__ import annotations

import math

import numpy as np
from _descriptions import DH_ROWS, DH_TOOL, dh_arm_description

import hybrid_pin

#: forward kinematics of a 3-link arm at the 1 m scale, two matrix products apart [m]
DH_POSITION_TOL = 1e-12
SEED = 20200407


def _rot_z(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1.0]])


def _rot_x(t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([[1.0, 0, 0, 0], [0, c, -s, 0], [0, s, c, 0], [0, 0, 0, 1]])


def _trans(x: float = 0.0, z: float = 0.0) -> np.ndarray:
    out = np.eye(4)
    out[0, 3], out[2, 3] = x, z
    return out


def _dh_forward(q: np.ndarray) -> np.ndarray:
    """Tool position [m] in the world: product of the paper's H_(i-1)i(q_i), Eq. (1)."""
    tf = np.eye(4)
    for (theta, d, a, alpha, kind), qi in zip(DH_ROWS, q, strict=True):
        if kind == "revolute":
            theta = theta + qi
        else:
            d = d + qi
        tf = tf @ _rot_z(theta) @ _trans(z=d) @ _trans(x=a) @ _rot_x(alpha)
    return (tf @ np.array([*DH_TOOL, 1.0]))[:3]


def test_dh_main_links_match_standard_dh_product():
    """A DH-row arm puts its end effector where the standard DH product says."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(dh_arm_description()))
    assert robot.nq == 3 and robot.u_names == ("q1", "q2", "q3") and robot.z_names == ()
    rng = np.random.default_rng(SEED)
    for q in [np.zeros(3), *rng.uniform(-0.9, 0.9, size=(4, 3))]:
        s = robot.s_from(q, np.zeros(0))
        np.testing.assert_allclose(robot.frame_position(s), _dh_forward(q),
                                   rtol=0.0, atol=DH_POSITION_TOL)
