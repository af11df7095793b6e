"""Tests of hybrid_pin.actuators: the force limits of the actuated joints.

Oracles: the description's symmetric ``limits.effort``; a described cylinder's push and pull
written out here (relief · π bore²/4 and relief · π (bore² − rod²)/4); a hand-written loop of the
same cylinder (no hydraulic record) keeps the symmetric limit."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _cylinder_arm import described, hand_written

from hybrid_pin import build_robot, spec_from_dict
from hybrid_pin.actuators import effort_bounds

#: a product of doubles, a few ulp (relative)
HAND_RTOL = 1e-12


def test_cylinder_bounds_are_minus_pull_plus_push():
    robot = build_robot(spec_from_dict(described()))
    lower, upper = effort_bounds(robot)
    assert robot.u_names == ("q1", "lift_stroke", "fold_stroke")
    assert (lower[0], upper[0]) == (-5e4, 5e4)
    for k, (bore, rod) in ((1, (0.11, 0.07)), (2, (0.10, 0.06))):
        assert upper[k] == pytest.approx(250e5 * math.pi * bore**2 / 4, rel=HAND_RTOL)
        assert lower[k] == pytest.approx(-250e5 * math.pi * (bore**2 - rod**2) / 4,
                                         rel=HAND_RTOL)


def test_a_hand_written_loop_keeps_the_symmetric_limit():
    robot = build_robot(spec_from_dict(hand_written()))
    lower, upper = effort_bounds(robot)
    assert np.array_equal(lower, -upper)
    assert upper[1] == pytest.approx(250e5 * math.pi * 0.11**2 / 4, rel=HAND_RTOL)  # its effort


def test_a_urdf_joint_without_limit_is_unlimited(tmp_path) -> None:
    """A continuous joint without ``<limit>`` (URDF makes it optional) loads with effort 0;
    ``statics`` then warned that 1e-16 N m exceeds its "limit 0". Oracle: the file states
    no limit, so the bounds are ±inf."""
    import re

    from _descriptions import urdfplus_path

    import hybrid_pin
    from hybrid_pin.actuators import effort_bounds

    text = urdfplus_path("four_bar").read_text()
    text, n = re.subn(r'<limit effort="20.0" velocity="5.0"/>', "", text)
    assert n == 1
    path = tmp_path / "no_limit.urdf"
    path.write_text(text)
    lower, upper = effort_bounds(hybrid_pin.load(path))
    assert lower.tolist() == [-np.inf] and upper.tolist() == [np.inf]
