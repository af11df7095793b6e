"""Tests of ``hybrid-pin workspace`` (hybrid_pin.cli.workspace) end to end."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from _arms import requires
from _cli import assert_refused

from hybrid_pin import workspace
from hybrid_pin.cli import main


# grids: workspace and statics, bounded by the number of points before anything is built
@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("command", "arm", "grid"), [
    ("workspace", "arm", "100000"),          # the issue's: 1e15 points
    ("workspace", "arm", "200"),             # 8e6 points, 47.7 GiB asked
    ("workspace", "mixed", "40"),            # 1e8 points (the 1 GB, 24 s on 4 joints)
    ("workspace", "mixed", "11"),            # 161,051: just past the bound
    ("workspace", "mixed", str(10**4000)),   # a 4,001-digit grid: no huge int is built
    ("statics", "arm", "200"),
    ("statics", "mixed", "12"),
])
def test_grids_are_bounded(command, arm, grid, arm_files, tmp_path, capsys):
    assert_refused([command, str(arm_files[arm]), "--grid", grid, "--out", str(tmp_path / "out"),
                    "-q"], capsys, "--grid", f"{workspace.MAX_GRID_POINTS:,}")
    assert not (tmp_path / "out").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("fix", "words"), [
    ("q1=1e300", ("--fix q1",)),
    ("q1=3.2", ("--fix q1", "limits")),   # q1's limits are [-3.1, 3.1] rad
    ("q1=180", ("--fix q1", "UnitError", "degrees? 180 deg = 3.1416 rad")),  # beyond a turn
    ("qk2=-0.5", ("--fix qk2", "limits")),  # the stroke is [0, 0.25] m
    ("q1=0 --fix q1=1", ("--fix", "q1", "once")),
])
def test_fixed_values_are_bounded(fix, words, arm_files, tmp_path, capsys):
    fixes = [arg for f in fix.split(" --fix ") for arg in ("--fix", f)]
    assert_refused(["workspace", str(arm_files["arm"]), "--grid", "2", *fixes, "--out",
                    str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_an_angle_written_in_degrees_beyond_the_limits_gets_no_degrees_hint(arm_files, tmp_path,
                                                                              capsys):
    """--fix q1=400deg: the degrees guard read its 6.98 rad as a bare number and asked
    "degrees? 6.98132 deg = 0.12185 rad"; a value written with its unit is refused by the
    joint's limits (400 deg = 6.98 rad, by hand, beyond q1's [-3.1, 3.1] rad)."""
    err = assert_refused(["workspace", str(arm_files["arm"]), "--grid", "2", "--fix", "q1=400deg",
                          "--out", str(tmp_path / "out"), "-q"], capsys, "--fix q1", "limits")
    assert "degrees?" not in err and str(math.radians(400)) in err


#: the tool point of a grid row against a fresh assembly: both close to ~1e-12 [m]
POINT_TOL = 1e-9
#: transmission angle against the law of cosines [deg]
ANGLE_TOL = 1e-7
GRID = 4


def _rows(path):
    with path.open(newline="") as fh:
        return list(csv.reader(fh))


@requires("matplotlib")
def test_fix_with_units(cylinder_arm_yaml, tmp_path, capsys):
    """--fix q1=30deg holds q1 at π/6 rad (by hand); a length unit on an angle is refused."""
    out = tmp_path / "ws"
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--fix", "q1=30deg",
                 "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    table = np.array(_rows(out / "workspace.csv")[1:], dtype=float)
    assert np.all(np.abs(table[:, 0] - math.pi / 6) < 1e-15)
    assert_refused(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--fix", "q1=300mm",
                    "--out", str(tmp_path / "o"), "-q"], capsys, "--fix q1", "revolute")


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
    # a re-run into the folder it wrote works, beside the user's own files (never touched);
    # a user's file under an output's name is refused, even when it quotes our marker
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 0
    (out / "notes.txt").write_text("mine")
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 0
    assert (out / "notes.txt").read_text() == "mine"
    (out / "workspace.csv").write_text("# my copy, generated by hybrid_pin last week\n")
    assert main(["workspace", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 2
    assert (out / "workspace.csv").read_text().startswith("# my copy")


def test_bad_fix_is_a_one_line_error(cylinder_arm_yaml, tmp_path, capsys):
    pytest.importorskip("matplotlib")
    assert main(["workspace", str(cylinder_arm_yaml), "--fix", "nope=1", "--out",
                 str(tmp_path / "o")]) == 2
    assert "nope" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["workspace", str(cylinder_arm_yaml), "--fix", "q1", "--out", str(tmp_path / "o")])
