"""Tests of ``hybrid-pin generate`` (hybrid_pin.cli.generate): safe writes, derived signs.

A failing write, an output that is an input, a symlink, a directory, a folder of someone
else's files: every pre-existing file is checked byte-identical afterwards."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import sys
import textwrap

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import EXAMPLE_BUILDERS, FORGING_YAML, joint_value
from _cli import assert_one_line_error, run_cli, snapshot
from _descriptions import excavator_description, mode_of, with_hint

import hybrid_pin
from hybrid_pin import cli
from hybrid_pin.branch_hint import drawn_u
from hybrid_pin.cli import main as cli_main
from hybrid_pin.robot import build_robot
from hybrid_pin.spec import spec_from_dict

#: a CLI run in a subprocess (interpreter start, pinocchio import, one command) [s]; generous
#: because the test machine's two cores are shared
SUBPROCESS_TIMEOUT = 60.0


# item 5: safe writes
@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_a_write_that_fails_midway_leaves_the_existing_urdf_intact(tmp_path):
    """``ulimit -f``: the kernel refuses to grow a file past a limit while generate writes."""
    spec = tmp_path / "arm.yaml"
    shutil.copyfile(FORGING_YAML, spec)
    assert cli.main(["generate", str(spec), "-o", str(tmp_path / "good.urdf")]) == 0
    before = snapshot(tmp_path)
    # big enough for the instance, too small for the URDF: the second file fails mid-write
    limit = (len(before["good.urdf.xacro"]) + len(before["good.urdf"])) // 2
    assert len(before["good.urdf.xacro"]) < limit < len(before["good.urdf"])
    script = textwrap.dedent(f"""
        import resource, sys
        resource.setrlimit(resource.RLIMIT_FSIZE, ({limit}, {limit}))
        from hybrid_pin.cli import main
        sys.exit(main(["generate", {str(spec)!r}, "-o", {str(tmp_path / "good.urdf")!r}]))
    """)
    proc = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=SUBPROCESS_TIMEOUT, cwd=tmp_path, check=False)
    assert proc.returncode == 2, proc.stderr
    assert_one_line_error(proc.stderr, "OutputFileError", "good.urdf", "File too large",
                          "unchanged")
    assert snapshot(tmp_path) == before  # no truncated file, no temporary file left


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_a_failing_write_in_process_changes_nothing(tmp_path, spec_copy, capsys, monkeypatch):
    out = tmp_path / "good.urdf"
    assert cli.main(["generate", str(spec_copy), "-o", str(out)]) == 0
    capsys.readouterr()
    before = snapshot(tmp_path)

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("hybrid_pin._files.os.fsync", disk_full)
    code, _, err = run_cli(["generate", str(spec_copy), "-o", str(out)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "No space left on device")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_never_overwrites_a_description_named_like_its_output(tmp_path, capsys):
    """A YAML named ``in.urdf``: ``generate in.urdf`` (default output in.urdf) is refused."""
    spec = tmp_path / "in.urdf"
    shutil.copyfile(FORGING_YAML, spec)
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is an input")
    assert snapshot(tmp_path) == before  # not even in.urdf.xacro


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_never_overwrites_a_description_named_like_its_instance(tmp_path, capsys):
    spec = tmp_path / "arm.urdf.xacro"
    shutil.copyfile(FORGING_YAML, spec)
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec), "-o", str(tmp_path / "arm.urdf")], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "arm.urdf.xacro", "it is an input")
    assert snapshot(tmp_path) == before  # no arm.urdf either: all or nothing


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_refuses_an_input_reached_through_a_hard_link(tmp_path, capsys):
    spec = tmp_path / "arm.yaml"
    shutil.copyfile(FORGING_YAML, spec)
    os.link(spec, tmp_path / "x.urdf")
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec), "-o", str(tmp_path / "x.urdf"), "--force"],
                           capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_does_not_follow_a_symlink_at_the_target(tmp_path, spec_copy, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n", encoding="utf-8")
    (tmp_path / "link.urdf").symlink_to(precious)
    before = snapshot(tmp_path)
    for extra in ([], ["--force"]):
        code, _, err = run_cli(["generate", str(spec_copy), "-o", str(tmp_path / "link.urdf"),
                                *extra], capsys)
        assert code == 2
        assert_one_line_error(err, "OutputFileError", "symbolic link")
        assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_into_a_directory_is_a_one_line_error_and_leaves_nothing(tmp_path, spec_copy,
                                                                          capsys):
    (tmp_path / "DIR.urdf").mkdir()
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec_copy), "-o", str(tmp_path / "DIR.urdf")], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is a directory")
    assert snapshot(tmp_path) == before
    assert not (tmp_path / "DIR.urdf.xacro").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_into_an_unwritable_folder(tmp_path, spec_copy, capsys):
    if os.geteuid() == 0:
        # root writes anywhere: make the folder a file instead
        (tmp_path / "ro").write_text("a file, not a folder\n", encoding="utf-8")
    else:
        (tmp_path / "ro").mkdir()
        (tmp_path / "ro").chmod(0o500)
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec_copy), "-o", str(tmp_path / "ro" / "x.urdf")],
                           capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_generate_refuses_a_foreign_file_unless_forced_and_reruns_over_its_own(
        tmp_path, spec_copy, capsys):
    mine = tmp_path / "mine.urdf"
    mine.write_text("<robot name='hand-written'/>\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run_cli(["generate", str(spec_copy), "-o", str(mine)], capsys)
    assert code == 2
    assert_one_line_error(err, "was not written by hybrid_pin", "--force")
    assert snapshot(tmp_path) == before
    # a generated pair is ours: re-running over it works, byte-identically
    out = tmp_path / "gen.urdf"
    assert run_cli(["generate", str(spec_copy), "-o", str(out)], capsys)[0] == 0
    first = snapshot(tmp_path)
    assert run_cli(["generate", str(spec_copy), "-o", str(out)], capsys)[0] == 0
    assert snapshot(tmp_path) == first
    # --force replaces the foreign file
    code, out_text, _ = run_cli(["generate", str(spec_copy), "-o", str(mine), "--force"], capsys)
    assert code == 0 and "wrote" in out_text
    assert b"Generated by hybrid_pin" in mine.read_bytes()
    assert spec_copy.read_bytes() == FORGING_YAML.read_bytes()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_an_output_name_too_long_is_a_typed_error(tmp_path, spec_copy, capsys):
    before = snapshot(tmp_path)
    for name in ("x" * 300 + ".urdf", "d/" * 3000 + "y.urdf"):
        code, _, err = run_cli(["generate", str(spec_copy), "-o", str(tmp_path / name)], capsys)
        assert code == 2
        assert_one_line_error(err, "OutputFileError")
        assert len(err) < 1000  # the name is quoted cut short
    assert snapshot(tmp_path) == before


def test_generate_writes_the_derived_sign(tmp_path, capsys):
    """`hybrid-pin generate` on a hinted description writes the sign the hint selects (the
    signed description's own sign) to hp:assembly_mode; the URDF holds no hint and loads."""
    data = excavator_description()
    signed = build_robot(spec_from_dict(data))
    u = drawn_u(signed, signed.spec.loops[0])
    q = joint_value(signed, signed.assemble(u), "q2")
    path = tmp_path / "hinted.yaml"
    path.write_text(yaml.safe_dump(with_hint(data, "boom_cyl", {"joint": "q2", "value": q})))
    assert cli.main(["generate", str(path), "-o", str(tmp_path / "hinted.urdf")]) == 0
    text = (tmp_path / "hinted.urdf").read_text()
    loop = next(e.group(0) for e in re.finditer(r"<loop\b[^>]*>", text, flags=re.S)
                if '"boom_cyl"' in e.group(0))
    want = mode_of(data, "boom_cyl")
    assert int(re.search(r'hp:assembly_mode="(-?1)"', loop).group(1)) == want
    assert "assembly_hint" not in text
    assert hybrid_pin.load(tmp_path / "hinted.urdf").loop("boom_cyl").assembly_mode == want


def test_generate_cli_writes_cut_frames(tmp_path):
    """The --cut-frames option of ``hybrid-pin generate``."""
    spec = tmp_path / "a.yaml"
    spec.write_text(yaml.safe_dump(EXAMPLE_BUILDERS["A"]()), encoding="utf-8")
    assert cli_main(["generate", str(spec), "-o", str(tmp_path / "a.urdf"), "--cut-frames"]) == 0
    text = (tmp_path / "a.urdf").read_text(encoding="utf-8")
    assert text.count('hp:role="closing"') == 2
    assert re.search(r'hp:planar="(true|false)"', text)


#: the rod eye beside the lug along the pin axis (y) [m], as in tests/test_topology.py
AXIAL = 0.15
#: two fixed frames of one rigid assembly, placed from repr-exact URDF numbers: round-off
CUT_FRAME_TOL = 1e-12


def _plain_q(plain: pin.Model, robot, s: np.ndarray) -> np.ndarray:
    """The robot's state s as a configuration of Pinocchio's own model of the URDF (by name)."""
    q = pin.neutral(plain)
    for j in range(1, plain.njoints):
        q[plain.joints[j].idx_q] = s[robot.model.joints[robot.model.getJointId(
            plain.names[j])].idx_q]
    return q


def _cut_gap(urdf, robot, s: np.ndarray, loop: str) -> np.ndarray:
    """closing_<loop>_1 minus closing_<loop>_2 [m, world], from Pinocchio's own URDF model."""
    plain = pin.buildModelFromUrdf(str(urdf))
    data = plain.createData()
    pin.forwardKinematics(plain, data, _plain_q(plain, robot, s))
    pin.updateFramePlacements(plain, data)
    f1, f2 = (plain.getFrameId(f"closing_{loop}_{k}") for k in (1, 2))
    return data.oMf[f1].translation - data.oMf[f2].translation


@pytest.mark.parametrize("kind", ["point", "6d"])
def test_cut_frames_of_points_apart_along_the_pin_coincide(kind, tmp_path, capsys):
    """A planar loop whose successor point lies 0.15 m along the pin: the model closes it at
    the point moved onto the predecessor's plane, and ``generate --cut-frames`` writes
    closing_<loop>_2 there. Oracle: Pinocchio's own model of the written URDF
    (buildModelFromUrdf, frame placements) at states assembled by the robot; the
    description's point (write_urdf without the model's points) leaves the axial gap."""
    arm = EXAMPLE_BUILDERS["A_cylinder"]()
    if kind == "6d":
        arm = hybrid_pin.examples.set_closure_kind(arm, "6d")
    arm["loops"][0]["closure"]["successor"]["xyz"][1] += AXIAL
    loop = arm["loops"][0]["name"]
    desc = tmp_path / "apart.yaml"
    desc.write_text(yaml.safe_dump(arm), encoding="utf-8")
    urdf = tmp_path / "apart.urdf"
    assert cli_main(["generate", str(desc), "-o", str(urdf), "--cut-frames"]) == 0
    out = capsys.readouterr().out
    assert f"loop {loop}: closing_{loop}_2 is written where the model closes the loop, " \
           f"{AXIAL:g} m along the pin" in out
    robot = hybrid_pin.load(urdf)
    assert abs(abs(robot.loop(loop).pin_offset) - AXIAL) < CUT_FRAME_TOL
    naive, _ = hybrid_pin.write_urdf(spec_from_dict(arm), tmp_path / "naive.urdf",
                                     cut_frames=True)
    lo, hi = robot.model.lowerPositionLimit[robot.u_idx], robot.model.upperPositionLimit[robot.u_idx]
    for t in (0.3, 0.5, 0.7):
        s = robot.assemble(lo + t * (hi - lo))
        assert np.linalg.norm(_cut_gap(urdf, robot, s, loop)) < CUT_FRAME_TOL, t
        assert abs(np.linalg.norm(_cut_gap(naive, robot, s, loop)) - AXIAL) < CUT_FRAME_TOL


def test_cut_frames_of_points_in_one_plane_are_unmoved(tmp_path, capsys):
    desc = tmp_path / "a.yaml"
    desc.write_text(yaml.safe_dump(EXAMPLE_BUILDERS["A_cylinder"]()), encoding="utf-8")
    assert cli_main(["generate", str(desc), "-o", str(tmp_path / "a.urdf"), "--cut-frames"]) == 0
    assert "along the pin" not in capsys.readouterr().out
    text = (tmp_path / "a.urdf").read_text(encoding="utf-8")
    naive, _ = hybrid_pin.write_urdf(spec_from_dict(EXAMPLE_BUILDERS["A_cylinder"]()),
                                     tmp_path / "b.urdf", cut_frames=True)
    assert text.split("<robot", 1)[1] == naive.read_text(encoding="utf-8").split("<robot", 1)[1]


def test_an_output_named_like_the_instance_writes_the_instance_under_that_name(tmp_path, capsys):
    """``-o arm.urdf.xacro`` (the instance's own name) writes arm.urdf.xacro and arm.urdf, not
    arm.urdf.urdf.xacro and arm.urdf.urdf; the URDF loads as the description (oracle: the same
    joints and loops as the YAML's robot)."""
    code, out, _ = run_cli(["generate", str(FORGING_YAML), "-o", str(tmp_path / "arm.urdf.xacro")],
                           capsys)
    assert code == 0
    assert sorted(p.name for p in tmp_path.iterdir()) == ["arm.urdf", "arm.urdf.xacro"]
    ours, theirs = hybrid_pin.load(tmp_path / "arm.urdf"), hybrid_pin.load(FORGING_YAML)
    assert list(ours.model.names) == list(theirs.model.names)
    assert [lp.name for lp in ours.loops] == [lp.name for lp in theirs.loops]
