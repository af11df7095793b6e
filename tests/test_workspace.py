"""Tests of hybrid_pin.workspace: workspace maps over the actuated coordinates."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import requires
from _descriptions import COUPLER, CRANK, slider_crank_arm

import hybrid_pin
from hybrid_pin import examples, workspace
from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError


def test_serpentine_neighbours_differ_by_one_step():
    order = workspace.serpentine_order((3, 4, 2))
    assert len({tuple(r) for r in order}) == 24
    assert (np.abs(np.diff(order, axis=0)).sum(axis=1) == 1).all()


def test_ranges_fix_and_errors(cylinder_arm):
    values = workspace.compute_sweep_ranges(cylinder_arm, 5, {"q1": 0.3})
    assert values["q1"].tolist() == [0.3]
    assert values["qk2"][0] == 0.0 and values["qk2"][-1] == pytest.approx(0.25)  # limits inside
    with pytest.raises(MissingReferenceError, match="qk1"):
        workspace.compute_sweep_ranges(cylinder_arm, 5, {"qk1": 0.0})  # passive, not actuated
    with pytest.raises(SpecError, match="grid"):
        workspace.compute_sweep_ranges(cylinder_arm, 1)


def test_unreachable_points_are_recorded():
    """A non-Grashof four-bar (crank 0.1, coupler 0.15, rocker 0.3, ground 0.4 m): the crank
    cannot turn all the way round; the grid points it cannot reach are recorded, not raised."""
    arm = examples.single_loop_arm("A")
    arm["loops"][0]["closure"]["predecessor"]["xyz"] = [0.15, 0, 0]
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    result = workspace.compute_workspace(robot, 13, {"q1": 0.0, "q3": 0.0})
    assert 0 < result.reachable.sum() < result.reachable.size
    assert np.isnan(result.tool[~result.reachable]).all()
    assert result.summary()["reachable_fraction"] < 1.0


def test_excavator_workspace(tmp_path):
    from _arms import ROOT

    exc = hybrid_pin.load(ROOT / "robots" / "examples" / "mini_excavator" / "mini_excavator.yaml")
    result = workspace.compute_workspace(exc, 5, {"q1": 0.0})
    assert result.reachable.all()
    # the boom-cylinder transmission angle stays away from its dead centres over the strokes
    assert 10 < np.nanmin(result.transmission) and np.nanmax(result.transmission) < 170
    assert np.allclose(result.tool[:, 1], 0.0, atol=1e-12)  # swing 0: the arm plane is x-z


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_grid_bound_in_the_library(arm_files):
    """The bound counts the swept joints only: a fixed joint takes its axis out."""
    robot = hybrid_pin.load(arm_files["mixed"])
    with pytest.raises(InputLimitError, match="grid"):
        workspace.compute_sweep_ranges(robot, 11)
    assert len(workspace.compute_sweep_ranges(robot, 10)) == 5  # 10 ** 5: exactly the bound
    axes = workspace.compute_sweep_ranges(robot, 316, {"q1": 0.0, "q3": -1.0, "qd1": 0.0})
    assert sorted(len(v) for v in axes.values()) == [1, 1, 1, 316, 316]  # 99,856 points


#: transmission angle vs its closed form: round-off of the placements at 1e-12 closure
TRANSMISSION_TOL_DEG = 1e-7


def test_slider_crank_transmission_angle_is_the_coupler_against_the_slide_normal():
    """An in-line slider-crank driven at the crank (a pivot-and-slide loop): μ is the angle of
    the coupler M→R against the slider's normal, cos μ = r sin q / L (the closed form of its
    geometry), 90° with the crank along the slider (before: the angle at M between the ground
    pivot and the crank pin, 0° there, reported as a dead centre)."""
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(slider_crank_arm(-1)))
    q = np.linspace(-3.0, 3.0, 13)
    mu = [workspace.compute_transmission_angles(rob, rob.assemble([v]))[0] for v in q]
    expected = np.degrees(np.arccos(CRANK * np.sin(q) / COUPLER))
    np.testing.assert_allclose(np.minimum(mu, 180.0 - np.asarray(mu)),
                               np.minimum(expected, 180.0 - expected), atol=TRANSMISSION_TOL_DEG)


def test_a_sweep_clipped_by_the_closable_range_keeps_its_extreme_poses():
    """The excavator with its boom stroke declared [0.5, 1.5] m closes it only up to ~0.809 m
    (the closed form of the cylinder's triangle): the sweep stops there, just short of that end
    (a dead centre, where no pose assembles), so its extreme grid point is a reachable pose.
    Before, the point sat on the dead centre and was always unreachable."""
    from _descriptions import excavator_with_boom_stroke

    from hybrid_pin.assembly import closable_stroke_range

    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(excavator_with_boom_stroke(0.5, 1.5)))
    fix = {"q1": 0.0, "stick_stroke": 0.225, "q4": 0.0}
    axes = workspace.compute_sweep_ranges(robot, 5, fix)
    _, c_lo, c_hi = closable_stroke_range(robot, robot.loop("boom_cyl"),
                                          robot.assemble([0.0, 0.75, 0.225, 0.0]))
    top = axes["boom_stroke"][-1]
    assert axes["boom_stroke"][0] == 0.5 and c_hi - 1e-5 < top < c_hi  # (the limit, the end)
    robot.assemble([0.0, top, 0.225, 0.0])  # (closes: not a dead centre)
    result = workspace.compute_workspace(robot, grid=5, fix=fix)
    assert bool(np.asarray(result.reachable).reshape(-1)[-1])
