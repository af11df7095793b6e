"""``hybrid_pin.workspace`` and ``hybrid-pin workspace``: the grid, the serpentine order, the
CSV columns, and one row's tool point and transmission angle recomputed independently
(``robot.assemble`` + ``robot.frame_position``; the angle at the cut pin from the law of
cosines on the cylinder triangle)."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest

import hybrid_pin
from hybrid_pin import examples, workspace
from hybrid_pin.cli import main
from hybrid_pin.exceptions import MissingReferenceError, SpecError

#: the tool point of a grid row against a fresh assembly: both close to ~1e-12 [m]
POINT_TOL = 1e-9
#: transmission angle against the law of cosines [deg]
ANGLE_TOL = 1e-7
GRID = 4


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.reader(fh))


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


def test_command_end_to_end(cylinder_arm, cylinder_arm_yaml, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    out = tmp_path / "ws"
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", str(GRID), "--fix", "q1=0.4",
                 "--out", str(out), "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary == json.loads((out / "workspace.json").read_text())
    assert summary["points"] == GRID * GRID and summary["reachable_fraction"] == 1.0
    assert (out / "workspace.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    rows = _rows(out / "workspace.csv")
    assert rows[0] == ["q1 [rad]", "qk2 [m]", "q3 [rad]", "reachable [-]", "x [m]", "y [m]",
                       "z [m]", "sigma_min_Jz [-]", "transmission_cyl [deg]"]
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (GRID * GRID, 9) and (table[:, 0] == 0.4).all()
    # one row, recomputed: assemble its u from scratch, the tool point by frame_position
    row = table[5]
    s = cylinder_arm.assemble(row[:3])
    np.testing.assert_allclose(row[4:7], cylinder_arm.frame_position(s), atol=POINT_TOL)
    jz = cylinder_arm.split_jacobian(s)[1]
    assert row[7] == pytest.approx(np.linalg.svd(jz, compute_uv=False)[-1], rel=1e-8)
    # the transmission angle at the cut pin M of the triangle barrel pivot A (-0.4, H),
    # shoulder B (0, H), M 0.3 m out along l2: law of cosines with |AM| = 0.35 + qk2
    ab, bm, am = 0.4, 0.3, 0.35 + row[1]
    mu = math.degrees(math.acos((am ** 2 + bm ** 2 - ab ** 2) / (2 * am * bm)))
    assert row[8] == pytest.approx(mu, abs=ANGLE_TOL)
    # a re-run into the folder it wrote works; a foreign file there is refused
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 0
    (out / "notes.txt").write_text("mine")
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 2


def test_bad_fix_is_a_one_line_error(cylinder_arm_yaml, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["workspace", str(cylinder_arm_yaml), "--fix", "nope=1", "--out",
                 str(tmp_path / "o")]) == 2
    assert "nope" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["workspace", str(cylinder_arm_yaml), "--fix", "q1", "--out", str(tmp_path / "o")])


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
