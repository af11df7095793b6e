"""Tipping against a hand moment balance about the front edge of a rectangular footprint."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybrid_pin.exceptions import SpecError
from hybrid_pin.load_chart import Footprint, compute_load_chart, compute_tipping_bounds

#: a moment balance of a few terms against the chart's sums: round-off only
BALANCE_RTOL = 1e-12
FRONT_X = 1.2  # [m] the front edge (corner 2 -> corner 3) of the footprint
RECT = np.array([[-1.0, -0.8], [FRONT_X, -0.8], [FRONT_X, 0.8], [-1.0, 0.8]])
CARRIER = (300.0, np.array([-0.4, 0.0, 0.3]))  # [kg], [m]
SAFETY = 1.25


def test_tipping_capacity_is_the_hand_moment_balance(excavator):
    footprint = Footprint(RECT, *CARRIER)
    chart = compute_load_chart(excavator, [2.6], [0.5], fix={"q4": 0.0}, footprint=footprint,
                               safety=SAFETY)
    assert chart.governing[0, 0] == "tipping:c2-c3"
    s = chart.S[0, 0]
    model, data = excavator.model, excavator.model.createData()
    com = pin.centerOfMass(model, data, s)  # the arm's centre of mass, Pinocchio's own sum
    arm_mass = data.mass[0]
    tool_x = excavator.frame_position(s)[0]
    m_c, c_c = CARRIER
    # about the front edge x = FRONT_X (g cancels): arm + carrier + SAFETY * payload = 0
    hand = -(arm_mass * (com[0] - FRONT_X) + m_c * (c_c[0] - FRONT_X)) \
        / (SAFETY * (tool_x - FRONT_X))
    assert chart.capacity[0, 0] == pytest.approx(hand, rel=BALANCE_RTOL)
    # the same arm without a footprint is governed by an actuator, at a larger load
    free = compute_load_chart(excavator, [2.6], [0.5], fix={"q4": 0.0})
    assert free.capacity[0, 0] > hand and not free.governing[0, 0].startswith("tipping")


def test_the_corner_order_does_not_change_the_capacity(excavator):
    a = compute_load_chart(excavator, [2.6], [0.5], fix={"q4": 0.0},
                           footprint=Footprint(RECT, *CARRIER))
    b = compute_load_chart(excavator, [2.6], [0.5], fix={"q4": 0.0},
                           footprint=Footprint(RECT[::-1], *CARRIER))
    assert b.capacity[0, 0] == pytest.approx(a.capacity[0, 0], rel=BALANCE_RTOL)
    # the front edge of the reversed list runs from its corner 2 (1.2, 0.8) to 3 (1.2, -0.8)
    assert b.governing[0, 0] == "tipping:c2-c3"


def test_a_carrier_that_tips_unladen_rates_zero():
    fp = Footprint(RECT, 100.0, np.array([5.0, 0.0, 0.0]))  # its weight outside the front edge
    bounds = compute_tipping_bounds(fp, np.array([10.0]), np.zeros((1, 3)),
                                    np.array([3.0, 0.0, 0.0]), 1.0)
    assert bounds[1] == 0.0  # edge c2-c3
    # a payload inside the footprint never overturns: no bound from any edge but the tipped one
    inside = compute_tipping_bounds(Footprint(RECT, 100.0, np.zeros(3)), np.array([10.0]),
                                    np.zeros((1, 3)), np.array([0.1, 0.0, 0.0]), 1.0)
    assert np.all(np.isinf(inside))


@pytest.mark.hostile
@pytest.mark.parametrize(("corners", "mass", "com", "match"), [
    ([[0, 0], [1, 0]], 1.0, [0, 0, 0], "--footprint.*at least 3"),
    ([[0, 0], [2, 0], [1, 0.2], [2, 2], [0, 2]], 1.0, [0, 0, 0], "--footprint.*convex"),
    ([[0, 0], [0, 0], [1, 1]], 1.0, [0, 0, 0], "--footprint.*distinct"),
    ([[0, 0], [1, 0], [0, 1]], -3.0, [0, 0, 0], "--carrier-mass.*>= 0"),
    ([[0, 0], [1, 0], [0, 1]], 1.0, [0, 0], "--carrier-com.*X,Y,Z"),
    ([[0, 0], [1, 0], [0, 1e12]], 1.0, [0, 0, 0], "--footprint.*at most"),
])
def test_bad_footprints_are_named(corners, mass, com, match):
    with pytest.raises(SpecError, match=match):
        Footprint(np.array(corners, dtype=float), mass, np.array(com, dtype=float))
