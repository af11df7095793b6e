"""Fixtures of the symbolic-model tests."""

from __future__ import annotations

import pytest

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.symbolic import build_symbolic_model


@pytest.fixture(scope="module")
def arm_a():
    spec = hp.spec_from_dict(examples.single_loop_arm("A"))
    robot = hp.build_robot(spec)
    sm = build_symbolic_model(spec, list(robot.model.names[1:]), list(robot.z_names))
    return spec, robot, sm
