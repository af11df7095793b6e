"""Tests of hybrid_pin.poses.tables: CSV poses and trajectories of any joints with units or a
tool point, end to end through ``statics --poses`` and ``dynamics --trajectory``.

Oracles: the forging robot's closed form cos q2(q12) (the paper's Eq. 38), a hand triangle of
the excavator's boom cylinder, and stroke poses whose tool points are the targets."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _arms import EXCAVATOR_YAML, FORGING_YAML, paper_equations, requires
from _cli import assert_refused, read_csv_rows, write_csv

from hybrid_pin.cli import main
from hybrid_pin.poses import split_header

#: the paper's closed form against our assembled states (as tests/test_kinematics.py) [-]
PAPER_TOL = 1e-9
#: a hand triangle of the boom cylinder: a few operations on 1 m lengths [m]
HAND_TOL = 1e-12
#: a converted pose against the stroke pose it came from, through a CSV of float reprs [m, rad]
ACCEPT_TOL = 1e-12


def _boom_stroke_by_hand(q2: float) -> float:
    """The excavator's boom stroke for a boom angle q2 [rad] (its README geometry: barrel pin
    [0.50, -0.30], boom foot [0.30, 0.25] in the turntable's x-z, lug [1.0, -0.22] in the boom,
    0.80 m retracted pin to pin; the axis -y turns x toward z)."""
    c, s = math.cos(q2), math.sin(q2)
    lug = (0.30 + c + 0.22 * s, 0.25 + s - 0.22 * c)
    return math.hypot(lug[0] - 0.50, lug[1] + 0.30) - 0.80


@pytest.mark.parametrize(("cell", "parts"), [
    ("q2[deg]", ("q2", "deg")), (" q2 [deg] ", ("q2", "deg")), ("q2", ("q2", None)),
    ("q2[deg", ("q2", "[deg")),
])
def test_split_header(cell, parts):
    assert split_header(cell) == parts


@requires("matplotlib")
def test_statics_poses_in_degrees_and_mm(tmp_path, capsys):
    """Boom angles in degrees: the strokes written satisfy the paper's cos q2(q12)."""
    paper = paper_equations()
    poses = write_csv(tmp_path / "poses.csv", "q1[deg],q2[deg],q22[mm],q4",
                      ["0,120,150,0", "10,110,100,0.5"])
    out = tmp_path / "st"
    assert main(["statics", str(FORGING_YAML), "--poses", str(poses), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    header, table = read_csv_rows(out / "statics.csv")
    assert header[1:5] == ["q1 [rad]", "q12 [m]", "q22 [m]", "q4 [rad]"]
    for row, (q1, q2, q22) in zip(table, [(0, 120, 0.15), (10, 110, 0.1)]):
        assert abs(paper.cos_q2_from_stroke(row[2]) - math.cos(math.radians(q2))) < PAPER_TOL
        assert row[1] == pytest.approx(math.radians(q1), abs=1e-15) and row[3] == q22


@requires("matplotlib")
def test_statics_poses_of_tool_points(excavator, tmp_path, capsys):
    """Tool points of two stroke poses, the bucket angle held in degrees: the strokes back."""
    U = np.array([[0.3, 0.25, 0.2, math.radians(-30)], [0.35, 0.3, 0.22, math.radians(-20)]])
    rows = []
    for u in U:
        p = excavator.frame_position(excavator.assemble(u))
        rows.append(",".join(repr(float(v)) for v in (*p, math.degrees(u[3]))))
    poses = write_csv(tmp_path / "tool.csv", "tool_x,tool_y,tool_z [m],q4 [deg]", rows)
    out = tmp_path / "st"
    assert main(["statics", str(EXCAVATOR_YAML), "--poses", str(poses), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    _, table = read_csv_rows(out / "statics.csv")
    assert np.max(np.abs(table[:, 1:5] - U)) < ACCEPT_TOL


@requires("matplotlib")
def test_dynamics_trajectory_of_boom_angles(tmp_path, capsys):
    """A trajectory of the boom angle [deg] and the stick stroke [mm]: the boom strokes written
    are the hand triangle's."""
    t = np.linspace(0.0, 1.0, 6)
    q2 = 10.0 + 20.0 * t ** 2  # [deg]
    rows = [f"{float(tk)!r},0.1,{float(a)!r},200,-0.5" for tk, a in zip(t, q2)]
    traj = write_csv(tmp_path / "traj.csv", "t,q1,q2[deg],stick_stroke[mm],q4", rows)
    out = tmp_path / "dyn"
    assert main(["dynamics", str(EXCAVATOR_YAML), "--trajectory", str(traj), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    header, table = read_csv_rows(out / "dynamics.csv")
    assert header[2] == "boom_stroke [m]"
    want = [_boom_stroke_by_hand(math.radians(a)) for a in q2]
    assert np.max(np.abs(table[:, 2] - want)) < HAND_TOL
    assert np.all(table[:, 3] == 0.2)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("header", "row", "words"), [
    ("q1,q2[deg],stick_stroke[deg],q4", "0,20,10,0", ("--poses column stick_stroke[deg]",
                                                       "'m', 'mm'")),
    ("q1,q2[furlong],stick_stroke,q4", "0,20,0.1,0", ("--poses column q2[furlong]", "'deg'")),
    ("q1,q_main[deg],stick_stroke,q4", "0,20,0.1,0", ("--poses column", "'q_main[deg]'",
                                                      "'boom_pivot'", "'tool_x'")),
    ("tool_x,tool_y,q4", "1,0,0", ("--poses columns", "all of ['tool_x', 'tool_y', 'tool_z']")),
    ("q1,q2[deg],q4", "0,20,0", ("--poses row 1", "also give ['stick_stroke']")),
    ("q1,q2[deg],boom_stroke,stick_stroke,q4", "0,20,0.3,0.1,0",
     ("--poses row 1", "over-determine loop 'boom_cyl'")),
    ("q1,q2[deg],stick_stroke,q4", "0,89,0.1,0", ("--poses row 1", "'boom_stroke'",
                                                  "above its upper")),
    ("tool_x,tool_y,tool_z,q4", "9,0,0.5,0", ("--poses row 1", "nearest reachable point")),
])
def test_bad_pose_tables_are_one_typed_line(tmp_path, capsys, header, row, words):
    poses = write_csv(tmp_path / "poses.csv", header, [row])
    assert_refused(["statics", str(EXCAVATOR_YAML), "--poses", str(poses), "--out",
                    str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_derivative_columns_need_the_actuated_columns(tmp_path, capsys):
    rows = [f"{k},0,{10 + k},0.1,0" + ",0" * 8 for k in range(5)]
    traj = write_csv(tmp_path / "traj.csv", "t,q1,q2[deg],stick_stroke,q4,d_q1,d_boom_stroke,"
                     "d_stick_stroke,d_q4,dd_q1,dd_boom_stroke,dd_stick_stroke,dd_q4", rows)
    assert_refused(["dynamics", str(EXCAVATOR_YAML), "--trajectory", str(traj), "--out",
                    str(tmp_path / "out"), "-q"], capsys, "--trajectory columns",
                   "no d_/dd_ columns")
