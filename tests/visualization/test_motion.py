"""Tests of hybrid_pin.visualization.motion: a pose, a trajectory CSV, a sweep."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import fig8_input

from hybrid_pin import visualization as vis_mod
from hybrid_pin.exceptions import HybridPinError


def test_trajectory_csv_picks_actuated_columns_by_name(forging_robot, tmp_path):
    t = np.linspace(0.0, 1.0, 4)
    U = fig8_input(t)
    path = tmp_path / "kinematics.csv"
    lines = ["t,q2,q1,q12,q22,q4"] + [
        f"{float(ti) + 5.0!r},9.0," + ",".join(repr(float(x)) for x in u) for ti, u in zip(t, U)]
    path.write_text("\n".join(lines) + "\n")
    t_read, U_read = vis_mod.load_trajectory_csv(path, forging_robot)
    np.testing.assert_allclose(t_read, t)  # shifted to start at 0
    np.testing.assert_array_equal(U_read, U)


def test_trajectory_csv_missing_column_is_named(forging_robot, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,q1,q12,q4\n0,0,0.1,0\n")
    with pytest.raises(HybridPinError, match=r"'q22'"):
        vis_mod.load_trajectory_csv(path, forging_robot)


def test_pose_with_wrong_count_names_the_actuated_joints(forging_robot):
    with pytest.raises(HybridPinError, match=r"expected 4 for \['q1', 'q12', 'q22', 'q4'\]"):
        vis_mod.parse_pose("0.1,0.2", forging_robot)


def test_sweep_of_a_cylinder_stays_inside_its_closable_stroke(forging_robot):
    from hybrid_pin.assembly import closable_stroke_range

    u0 = vis_mod.compute_default_u(forging_robot)
    U, S = vis_mod.compute_sweep(forging_robot, "q22", u0, samples=41)
    s0 = forging_robot.assemble(u0)
    _, lo, hi = closable_stroke_range(forging_robot, forging_robot.loop("theta2"), s0)
    stroke = U[:, 2]
    assert stroke.min() >= max(lo, 0.0) and stroke.max() <= min(hi, 0.35)
    assert stroke.max() > 0.25  # it got near the dead centre at 0.3 m
    np.testing.assert_array_equal(U[:, [0, 1, 3]], np.tile(u0[[0, 1, 3]], (len(U), 1)))
    for s in S:
        assert np.max(np.abs(forging_robot.residual(s))) < 1e-10


def test_sweep_of_a_revolute_joint_spans_its_limits(forging_robot):
    U, _ = vis_mod.compute_sweep(forging_robot, "q1", vis_mod.compute_default_u(forging_robot), samples=9)
    assert U[:, 0].min() == pytest.approx(-3.2) and U[:, 0].max() == pytest.approx(3.2)
    assert U[0, 0] == U[-1, 0]  # there and back


def test_sweep_of_a_passive_joint_is_refused_with_the_actuated_list(forging_robot):
    with pytest.raises(HybridPinError, match=r"'q2'.*\['q1', 'q12', 'q22', 'q4'\]"):
        vis_mod.compute_sweep(forging_robot, "q2", vis_mod.compute_default_u(forging_robot))


def test_a_sweep_reaches_a_closable_end_inside_the_limits():
    """The excavator with its boom stroke declared [0.5, 1.5] m closes it only up to ~0.809 m
    (the closed form of the cylinder's triangle, a dead centre): the view's sweep goes to just
    short of that end. Before, its last grid point sat on the dead centre, failed, and the
    sweep stopped a whole grid step short."""
    from _descriptions import excavator_with_boom_stroke

    import hybrid_pin
    from hybrid_pin.assembly import closable_stroke_range

    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(excavator_with_boom_stroke(0.5, 1.5)))
    held = np.array([0.0, 0.75, 0.225, 0.0])
    _, _, end = closable_stroke_range(robot, robot.loop("boom_cyl"), robot.assemble(held))
    U, _ = vis_mod.compute_sweep(robot, "boom_stroke", held, samples=21)
    assert end - 1e-5 < U[:, 1].max() < end and U[:, 1].min() == 0.5
