"""Tests of ``hybrid-pin view`` (hybrid_pin.cli.view): its options and outputs."""

from __future__ import annotations

import shutil

import numpy as np
import pytest
from _arms import FORGING_URDF, FORGING_YAML, requires
from _cli import assert_one_line_error, assert_refused, run_cli, snapshot

from hybrid_pin import visualization as vis_mod


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_view_html_into_an_existing_directory_is_a_typed_error(tmp_path, capsys):
    (tmp_path / "scene").mkdir()
    before = snapshot(tmp_path)
    code, _, err = run_cli(["view", str(FORGING_URDF), "--html", str(tmp_path / "scene"),
                            "--no-browser"], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is a directory")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_view_html_never_overwrites_the_robot_it_shows(tmp_path, capsys):
    urdf = tmp_path / "f.urdf"
    shutil.copyfile(FORGING_URDF, urdf)  # a generated file: the marker alone would allow it
    before = snapshot(tmp_path)
    code, _, err = run_cli(["view", str(urdf), "--html", str(urdf), "--force"], capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_view_pose_nan_names_the_option(tmp_path, capsys):
    code, _, err = run_cli(["view", str(FORGING_URDF), "--pose", "nan,0.1,0.15,0", "--html",
                            str(tmp_path / "s.html")], capsys)
    assert code == 2
    assert_one_line_error(err, "--pose", "q1", "not finite")
    assert not (tmp_path / "s.html").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_view_port_out_of_range_is_an_argument_error(capsys):
    code, _, err = run_cli(["view", str(FORGING_URDF), "--port", "70000"], capsys)
    assert code == 2 and "--port" in err


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_a_non_utf8_trajectory_csv_is_a_typed_error(tmp_path, capsys):
    csv_path = tmp_path / "traj.csv"
    csv_path.write_bytes(b"t,q1,q12,q22,q4\n0,0.1,0.1,0.15,0\n1,\xff\xfe,0.1,0.15,0\n")
    code, _, err = run_cli(["view", str(FORGING_URDF), "--trajectory", str(csv_path), "--html",
                            str(tmp_path / "s.html")], capsys)
    assert code == 2
    assert_one_line_error(err, "traj.csv", "not UTF-8")
    assert not (tmp_path / "s.html").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("option", "value"), [("--pose", "1e300,0.1,0"),
                                               ("--camera", "0,-1e10,1")])
def test_view_numbers_are_bounded(option, value, arm_files, tmp_path, capsys):
    html = tmp_path / "scene.html"
    assert_refused(["view", str(arm_files["arm"]), f"{option}={value}", "--html", str(html)], capsys,
                   option)
    assert not html.exists()


def test_camera_option_overrides_the_fit(forging_robot, tmp_path, capsys):
    from hybrid_pin.cli import main as cli_main

    out = tmp_path / "scene.html"
    assert cli_main(["view", str(FORGING_YAML), "--camera=-1.5,-4,2.5", "--html", str(out)]) == 0
    cmds = vis_mod.read_commands(out.read_text(encoding="utf-8"))
    cam = [c for c in cmds if c["type"] == "set_property"
           and c["path"] == "/Cameras/default/rotated/<object>" and c["property"] == "position"]
    assert [c["value"] for c in cam] == [[-1.5, 2.5, 4.0]]  # (x, z, -y) in meshcat's frame
    scene = vis_mod.build_scene(forging_robot, np.array([0.5, 0.1, 0.15, 0.0]), camera=(-1.5, -4, 2.5))
    np.testing.assert_array_equal(scene.camera, [-1.5, -4.0, 2.5])


@pytest.mark.parametrize("text", ["nan,0,1", "1,2", "1,inf,2", "a,b,c", "0,0,0"])
def test_bad_camera_is_a_one_line_error_naming_the_option(tmp_path, capsys, text):
    from hybrid_pin.cli import main as cli_main

    out = tmp_path / "scene.html"
    assert cli_main(["view", str(FORGING_YAML), f"--camera={text}", "--html", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "CameraError" in err and "--camera" in err, err
    assert not out.exists()
    with pytest.raises(vis_mod.CameraError, match="--camera") as info:
        vis_mod.parse_camera(text)
    assert info.value.option == "--camera"


def _transform(html, path_end: str) -> np.ndarray:
    """The 4x4 placement (world) of the first frame drawn at the meshcat path ending so."""
    cmds = vis_mod.read_commands(html.read_text(encoding="utf-8"))
    mat = next(c["matrix"] for c in cmds
               if c["type"] == "set_transform" and c["path"].endswith(path_end))
    return np.array(mat, dtype=float).reshape(4, 4).T  # (meshcat: column-major)


def test_view_pose_of_a_boom_angle_in_degrees(tmp_path, capsys):
    """--pose q2=120deg: the boom's x axis in the world is (cos q2, 0, sin q2) at q1 = 0 (its
    joint axis is -y, turning x toward z; the forging README)."""
    html = tmp_path / "scene.html"
    code, _, err = run_cli(["view", str(FORGING_YAML), "--pose", "q1=0,q2=120deg,q22=150mm,q4=0",
                            "--html", str(html)], capsys)
    assert code == 0, err
    x_axis = _transform(html, "visuals/l2_0")[:3, 0]
    q2 = np.radians(120.0)
    assert np.max(np.abs(x_axis - [np.cos(q2), 0.0, np.sin(q2)])) < 1e-12


def test_view_tool_target(tmp_path, capsys):
    """--tool X,Y,Z (one coordinate in mm): the end-effector frame is drawn at the target."""
    html = tmp_path / "scene.html"
    code, _, err = run_cli(["view", str(FORGING_YAML), "--tool", "0.5,0.2,1000mm", "--html",
                            str(html)], capsys)
    assert code == 0, err
    assert np.max(np.abs(_transform(html, "end_effector")[:3, 3] - [0.5, 0.2, 1.0])) < 1e-12


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("argv", "words"), [
    (["--pose", "q_main=45deg"], ("--pose joint", "'q_main'", "'q12'", "'q2'")),
    (["--pose", "q2=45 deg"], ("--pose q2", "no space")),
    (["--pose", "q12=10deg"], ("--pose[q12]", "prismatic")),
    (["--tool", "1,2"], ("--tool", "X,Y,Z")),
    (["--tool", "9,0,0"], ("UnreachableTargetError", "nearest reachable point")),
])
def test_view_bad_pose_or_tool_is_one_typed_line(tmp_path, capsys, argv, words):
    html = tmp_path / "s.html"
    code, _, err = run_cli(["view", str(FORGING_YAML), *argv, "--html", str(html)], capsys)
    assert code == 2
    assert_one_line_error(err, *words)
    assert not html.exists()
