"""Where the chart's targets lie (hybrid_pin.load_chart.targets), against hand geometry.

Oracle: every target is checked by its horizontal distance from the axis and its height,
written here (numpy.hypot), and by lying on the plane (a dot product with the normal).
"""

from __future__ import annotations

import numpy as np
import pytest

from hybrid_pin.load_chart.targets import build_chart_plane, lateral_offset_reason

#: round-off of a square root and a few products on metre-sized numbers
GEOMETRY_TOL = 1e-14
AXIS = np.array([0.5, -0.2, 0.8])  # [m], a point of the slew axis
#: a planar arm moving in the plane y = -0.2 + 0.35 (normal along y), 0.35 m beside the axis
PLANAR_JAC = np.array([[1.0, 0.3], [0.0, 0.0], [0.2, 1.0]])


def _check(plane, target, radius, height):
    assert target is not None
    assert abs(np.hypot(*(target - AXIS)[:2]) - radius) < GEOMETRY_TOL
    assert target[2] == height
    if plane.normal is not None:
        assert abs(plane.normal @ (target - plane.origin)) < GEOMETRY_TOL


@pytest.mark.parametrize("side", [1.0, -1.0])
def test_a_planar_arm_beside_the_axis(side):
    tool = AXIS + np.array([side * 2.0, 0.35, 0.4])
    plane = build_chart_plane(AXIS, tool, PLANAR_JAC)
    # positive to the left looking out along the direction (+y is left of +x, right of -x)
    assert plane.lateral_offset(0.0) == pytest.approx(side * 0.35, abs=GEOMETRY_TOL)
    for r, h in ((0.35, 0.0), (1.0, 1.5), (3.0, -0.7)):
        t = plane.target(r, h)
        _check(plane, t, r, h)
        assert np.sign(t[0] - AXIS[0]) == side or r == 0.35  # on the tool's side of the axis
    assert plane.target(0.34, 0.0) is None  # inside the offset


def test_the_tool_on_the_axis():
    plane = build_chart_plane(AXIS, AXIS + np.array([0.0, 0.0, 1.0]), PLANAR_JAC)
    assert plane.lateral_offset(0.3) == 0.0
    np.testing.assert_allclose(plane.direction, [1.0, 0.0, 0.0], atol=GEOMETRY_TOL)
    _check(plane, plane.target(1.2, 0.3), 1.2, 0.3)


def test_a_tilted_plane_offsets_with_height():
    # the plane x + z = const through the tool: its trace moves by dz per metre of height
    jac = np.array([[0.0, 1.0], [1.0, 0.0], [0.0, -1.0]])
    tool = AXIS + np.array([0.4, 2.0, 0.0])
    plane = build_chart_plane(AXIS, tool, jac)
    n = np.array([1.0, 0.0, 1.0]) / np.sqrt(2.0)
    np.testing.assert_allclose(np.abs(plane.normal), np.abs(n), atol=GEOMETRY_TOL)
    for h in (AXIS[2], AXIS[2] + 0.3):
        assert abs(plane.lateral_offset(h)) == pytest.approx(0.4 - (h - AXIS[2]),
                                                             abs=GEOMETRY_TOL)
        _check(plane, plane.target(2.5, h), 2.5, h)


def test_three_free_joints_keep_the_vertical_plane_through_the_tool():
    tool = AXIS + np.array([3.0, 4.0, 0.0])
    plane = build_chart_plane(AXIS, tool, np.eye(3))
    assert plane.normal is None and plane.lateral_offset(0.0) == 0.0
    np.testing.assert_allclose(plane.target(5.0, 1.0), [AXIS[0] + 3.0, AXIS[1] + 4.0, 1.0],
                               atol=GEOMETRY_TOL)


def test_the_reason_names_the_offset_and_the_held_joints():
    text = lateral_offset_reason(-0.35, "free: a, b; held: tilt = 0.2 rad")
    assert "lateral offset of 0.35 m" in text and "outreach below 0.35 m is unreachable" in text
    assert "tilt = 0.2 rad" in text
