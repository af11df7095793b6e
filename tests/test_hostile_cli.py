"""Hostile and careless use of the command line (issue 11, items 5, 8 and 9 on the CLI side).

Writes: a failing write, an output that is an input, a symlink, a directory, a folder of
someone else's files; every pre-existing file is checked byte-identical afterwards. Errors:
one typed line and exit 2 for bad input, exit 3 with "this is a bug" for an internal error.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
import yaml
from _budget import budget  # noqa: F401 - autouse fixture: 5 s and 500 MB per test

from hybrid_pin import cli
from hybrid_pin._files import MANIFEST, check_output_dir, write_text
from hybrid_pin.examples import single_loop_arm
from hybrid_pin.exceptions import OutputFileError

REPO = Path(__file__).resolve().parent.parent
FORGING_YAML = REPO / "robots" / "forging" / "forging.yaml"
FORGING_URDF = REPO / "robots" / "forging" / "forging.urdf"
#: a CLI run in a subprocess (interpreter start, pinocchio import, one command) [s]; generous
#: because the test machine's two cores are shared
SUBPROCESS_TIMEOUT = 60.0
#: samples of the forging experiments in these tests (the smallest the CLI accepts is 2)
FEW_SAMPLES = "3"


def snapshot(folder: Path) -> dict[str, bytes]:
    """Every entry under ``folder``: file bytes, or the target of a symlink, or a dir mark."""
    out: dict[str, bytes] = {}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            path = Path(root) / name
            rel = str(path.relative_to(folder))
            if path.is_symlink():
                out[rel] = b"-> " + os.readlink(path).encode()
            elif path.is_dir():
                out[rel] = b"<dir>"
            else:
                out[rel] = path.read_bytes()
    return out


def run(argv: list[str], capsys) -> tuple[int, str, str]:
    """``hybrid-pin ARGV`` in this process: (exit status, stdout, stderr)."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # argparse errors
        code = int(exc.code or 0)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def assert_one_line_error(err: str, *words: str) -> None:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err
    for w in words:
        assert w in err, (w, err)


@pytest.fixture()
def spec_copy(tmp_path) -> Path:
    path = tmp_path / "arm.yaml"
    shutil.copyfile(FORGING_YAML, path)
    return path


# ---------------------------------------------------------------------------------------------
# item 5: safe writes
# ---------------------------------------------------------------------------------------------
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


def test_a_failing_write_in_process_changes_nothing(tmp_path, spec_copy, capsys, monkeypatch):
    out = tmp_path / "good.urdf"
    assert cli.main(["generate", str(spec_copy), "-o", str(out)]) == 0
    capsys.readouterr()
    before = snapshot(tmp_path)

    def disk_full(fd):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr("hybrid_pin._files.os.fsync", disk_full)
    code, _, err = run(["generate", str(spec_copy), "-o", str(out)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "No space left on device")
    assert snapshot(tmp_path) == before


def test_generate_never_overwrites_a_description_named_like_its_output(tmp_path, capsys):
    """A YAML named ``in.urdf``: ``generate in.urdf`` (default output in.urdf) is refused."""
    spec = tmp_path / "in.urdf"
    shutil.copyfile(FORGING_YAML, spec)
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is an input")
    assert snapshot(tmp_path) == before  # not even in.urdf.xacro


def test_generate_never_overwrites_a_description_named_like_its_instance(tmp_path, capsys):
    spec = tmp_path / "arm.urdf.xacro"
    shutil.copyfile(FORGING_YAML, spec)
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec), "-o", str(tmp_path / "arm.urdf")], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "arm.urdf.xacro", "it is an input")
    assert snapshot(tmp_path) == before  # no arm.urdf either: all or nothing


def test_generate_refuses_an_input_reached_through_a_hard_link(tmp_path, capsys):
    spec = tmp_path / "arm.yaml"
    shutil.copyfile(FORGING_YAML, spec)
    os.link(spec, tmp_path / "x.urdf")
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec), "-o", str(tmp_path / "x.urdf"), "--force"],
                       capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before


def test_generate_does_not_follow_a_symlink_at_the_target(tmp_path, spec_copy, capsys):
    precious = tmp_path / "precious.txt"
    precious.write_text("keep me\n", encoding="utf-8")
    (tmp_path / "link.urdf").symlink_to(precious)
    before = snapshot(tmp_path)
    for extra in ([], ["--force"]):
        code, _, err = run(["generate", str(spec_copy), "-o", str(tmp_path / "link.urdf"),
                            *extra], capsys)
        assert code == 2
        assert_one_line_error(err, "OutputFileError", "symbolic link")
        assert snapshot(tmp_path) == before


def test_generate_into_a_directory_is_a_one_line_error_and_leaves_nothing(tmp_path, spec_copy,
                                                                          capsys):
    (tmp_path / "DIR.urdf").mkdir()
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec_copy), "-o", str(tmp_path / "DIR.urdf")], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is a directory")
    assert snapshot(tmp_path) == before
    assert not (tmp_path / "DIR.urdf.xacro").exists()


def test_generate_into_an_unwritable_folder(tmp_path, spec_copy, capsys):
    if os.geteuid() == 0:
        # root writes anywhere: make the folder a file instead
        (tmp_path / "ro").write_text("a file, not a folder\n", encoding="utf-8")
    else:
        (tmp_path / "ro").mkdir()
        (tmp_path / "ro").chmod(0o500)
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec_copy), "-o", str(tmp_path / "ro" / "x.urdf")],
                       capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError")
    assert snapshot(tmp_path) == before


def test_generate_refuses_a_foreign_file_unless_forced_and_reruns_over_its_own(
        tmp_path, spec_copy, capsys):
    mine = tmp_path / "mine.urdf"
    mine.write_text("<robot name='hand-written'/>\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run(["generate", str(spec_copy), "-o", str(mine)], capsys)
    assert code == 2
    assert_one_line_error(err, "was not written by hybrid_pin", "--force")
    assert snapshot(tmp_path) == before
    # a generated pair is ours: re-running over it works, byte-identically
    out = tmp_path / "gen.urdf"
    assert run(["generate", str(spec_copy), "-o", str(out)], capsys)[0] == 0
    first = snapshot(tmp_path)
    assert run(["generate", str(spec_copy), "-o", str(out)], capsys)[0] == 0
    assert snapshot(tmp_path) == first
    # --force replaces the foreign file
    code, out_text, _ = run(["generate", str(spec_copy), "-o", str(mine), "--force"], capsys)
    assert code == 0 and "wrote" in out_text
    assert b"Generated by hybrid_pin" in mine.read_bytes()
    assert spec_copy.read_bytes() == FORGING_YAML.read_bytes()


def test_view_html_into_an_existing_directory_is_a_typed_error(tmp_path, capsys):
    (tmp_path / "scene").mkdir()
    before = snapshot(tmp_path)
    code, _, err = run(["view", str(FORGING_URDF), "--html", str(tmp_path / "scene"),
                        "--no-browser"], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "it is a directory")
    assert snapshot(tmp_path) == before


def test_view_html_never_overwrites_the_robot_it_shows(tmp_path, capsys):
    urdf = tmp_path / "f.urdf"
    shutil.copyfile(FORGING_URDF, urdf)  # a generated file: the marker alone would allow it
    before = snapshot(tmp_path)
    code, _, err = run(["view", str(urdf), "--html", str(urdf), "--force"], capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before


def test_forging_out_an_existing_file_is_a_typed_error(tmp_path, capsys):
    target = tmp_path / "notes.txt"
    target.write_text("not a folder\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run(["forging", "all", "--out", str(target), "--samples", FEW_SAMPLES],
                       capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "not a directory")
    assert snapshot(tmp_path) == before


def test_forging_refuses_to_overwrite_a_foreign_file_unless_forced(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "dynamics.csv").write_text("my own measurements\n", encoding="utf-8")
    (out / "notes.txt").write_text("keep\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run(["forging", "dynamics", "--out", str(out), "--samples", FEW_SAMPLES,
                        "-q"], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "dynamics.csv", "not written by hybrid_pin",
                          "--force")
    assert snapshot(tmp_path) == before
    code, _, _ = run(["forging", "dynamics", "--out", str(out), "--samples", FEW_SAMPLES,
                      "-q", "--force"], capsys)
    assert code == 0
    assert (out / "notes.txt").read_text(encoding="utf-8") == "keep\n"
    assert (out / "dynamics.csv").read_text(encoding="utf-8").startswith("t,q1,")


@pytest.mark.no_cpu_budget  # three runs of `forging all`: ~10 s of CPU whatever the folder holds
def test_forging_reruns_into_the_folder_it_wrote(tmp_path, capsys):
    out = tmp_path / "out" / "forging"
    argv = ["forging", "all", "--out", str(out), "--samples", FEW_SAMPLES, "-q"]
    assert run(argv, capsys)[0] == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"kinematics.csv", "inverse_kinematics.csv", "fig8.png", "fig9.png",
                     "dynamics.csv", "fig10.png", MANIFEST}
    first = {n: (out / n).read_bytes() for n in names if n.endswith(".csv")}
    assert run(argv, capsys)[0] == 0  # the manifest lists every file: no --force needed
    assert {n: (out / n).read_bytes() for n in first} == first
    # a user edit of one output makes it foreign again
    (out / "dynamics.csv").write_text("edited\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run(argv, capsys)
    assert code == 2 and "dynamics.csv" in err
    assert snapshot(tmp_path) == before


def test_symbolic_refuses_foreign_and_input_targets_before_building(tmp_path, spec_copy,
                                                                    capsys):
    foreign = tmp_path / "model.tex"
    foreign.write_text("\\documentclass{article}\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run(["symbolic", str(spec_copy), "--latex", str(foreign)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "was not written by hybrid_pin")
    code, _, err = run(["symbolic", str(spec_copy), "--python", str(spec_copy), "--force"],
                       capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before


def test_output_dir_rule_and_manifest(tmp_path):
    """The library rule behind ``--out DIR``, and a file listed with another hash is foreign."""
    folder = tmp_path / "d"
    write_text(folder / "a.csv", "t\n0\n", manifest=True)
    assert check_output_dir(folder) == folder
    (folder / "a.csv").write_text("t\n1\n", encoding="utf-8")
    assert check_output_dir(folder) == folder  # the folder may hold foreign files ...
    with pytest.raises(OutputFileError, match="not written by hybrid_pin"):
        write_text(folder / "a.csv", "t\n2\n")  # ... but none is overwritten
    assert (folder / "a.csv").read_text(encoding="utf-8") == "t\n1\n"
    write_text(folder / "a.csv", "t\n2\n", force=True)
    assert not [p for p in folder.iterdir() if p.name.endswith(".tmp")]


# ---------------------------------------------------------------------------------------------
# items 8 and 9: typed one-line errors, exit statuses, argument checks
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize("value", ["-1", "0", "1", "many"])
def test_forging_samples_below_two_is_an_argument_error(tmp_path, capsys, value):
    code, _, err = run(["forging", "dynamics", "--out", str(tmp_path / "o"), "--samples", value],
                       capsys)
    assert code == 2
    assert "--samples" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()


def test_view_pose_nan_names_the_option(tmp_path, capsys):
    code, _, err = run(["view", str(FORGING_URDF), "--pose", "nan,0.1,0.15,0", "--html",
                        str(tmp_path / "s.html")], capsys)
    assert code == 2
    assert_one_line_error(err, "--pose", "q1", "not finite")
    assert not (tmp_path / "s.html").exists()


def test_view_port_zero_reports_the_port_it_binds():
    from hybrid_pin.visualization import LoopbackMeshcatServer

    with LoopbackMeshcatServer(port=0) as server:
        port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        assert port != 0
        import socket

        with socket.create_connection(("127.0.0.1", port), timeout=5.0):
            pass


def test_view_port_out_of_range_is_an_argument_error(capsys):
    code, _, err = run(["view", str(FORGING_URDF), "--port", "70000"], capsys)
    assert code == 2 and "--port" in err


def test_check_exits_1_when_no_reference_configuration_closes(tmp_path, capsys):
    """Arm B's parallelogram with its input limited to the dead centre q2 = 0."""
    arm = single_loop_arm("B")
    arm["main_links"][1]["joint"]["limits"] = {"lower": -1e-13, "upper": 1e-13}
    path = tmp_path / "dead_centre.yaml"
    path.write_text(yaml.safe_dump(arm), encoding="utf-8")
    code, _, err = run(["check", str(path)], capsys)
    assert code == 1
    assert "WARNING: no reference u in the joint limits closed every loop" in err


def test_check_of_the_forging_robot_still_exits_0(capsys):
    """The forging description is clean: mobility 4, every stroke limit inside its closable
    range (q22's limit was 0.35 m, beyond theta2's dead centre at 0.30 m, until issue 14's
    check reported it), no warning."""
    code, out, err = run(["check", str(FORGING_URDF)], capsys)
    assert code == 0 and "mobility = nq - rank(J) = 12 - 8 = 4" in out
    assert err.strip() == ""


def test_unreadable_inputs_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(FORGING_YAML.read_bytes().replace(b"name: forging", b"name: forg\xe9", 1))
    cases = [["check", str(tmp_path / "missing.yaml")], ["check", str(tmp_path)],
             ["check", str(bad)], ["generate", str(bad), "-o", str(tmp_path / "x.urdf")]]
    for argv in cases:
        code, _, err = run(argv, capsys)
        assert code == 2, (argv, err)
        assert_one_line_error(err, "hybrid-pin")
    assert not (tmp_path / "x.urdf").exists()


def test_a_non_utf8_trajectory_csv_is_a_typed_error(tmp_path, capsys):
    csv_path = tmp_path / "traj.csv"
    csv_path.write_bytes(b"t,q1,q12,q22,q4\n0,0.1,0.1,0.15,0\n1,\xff\xfe,0.1,0.15,0\n")
    code, _, err = run(["view", str(FORGING_URDF), "--trajectory", str(csv_path), "--html",
                        str(tmp_path / "s.html")], capsys)
    assert code == 2
    assert_one_line_error(err, "traj.csv", "not UTF-8")
    assert not (tmp_path / "s.html").exists()


def test_an_internal_error_says_it_is_a_bug_and_exits_3(capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise TypeError("unhashable type: 'list'")

    monkeypatch.setattr("hybrid_pin.robot.load", broken)
    code, _, err = run(["check", str(FORGING_URDF)], capsys)
    assert code == 3
    assert_one_line_error(err, "internal error", "TypeError", "this is a bug", "report it")
    code, _, err = run(["check", str(FORGING_URDF), "--debug"], capsys)
    assert code == 3
    assert "Traceback" in err and "this is a bug" in err


def test_a_multi_line_message_is_printed_on_one_line(capsys, monkeypatch):
    from hybrid_pin.exceptions import HybridPinError

    def failing(*args, **kwargs):
        raise HybridPinError("first line\nsecond line\n\n")

    monkeypatch.setattr("hybrid_pin.robot.load", failing)
    code, _, err = run(["check", str(FORGING_URDF)], capsys)
    assert code == 2
    assert_one_line_error(err, "first line | second line")


def test_an_output_name_too_long_is_a_typed_error(tmp_path, spec_copy, capsys):
    before = snapshot(tmp_path)
    for name in ("x" * 300 + ".urdf", "d/" * 3000 + "y.urdf"):
        code, _, err = run(["generate", str(spec_copy), "-o", str(tmp_path / name)], capsys)
        assert code == 2
        assert_one_line_error(err, "OutputFileError")
        assert len(err) < 1000  # the name is quoted cut short
    assert snapshot(tmp_path) == before


@pytest.mark.parametrize("command", ["dynamics", "statics"])
def test_csv_inputs_from_a_device_or_a_pipe_are_refused_within_budget(tmp_path, capsys, command):
    """A CSV read refuses a device (/dev/zero, which has no size) and a pipe without reading
    from either or waiting for a writer."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    option = "--trajectory" if command == "dynamics" else "--poses"
    for source, word in (("/dev/zero", "a device"), (str(fifo), "a pipe")):
        code = cli.main([command, str(FORGING_YAML), option, source, "--out",
                         str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert code == 2 and word in err and err.count("\n") == 1
