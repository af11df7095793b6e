"""Tests of ``hybrid-pin forging`` (hybrid_pin.cli.forging): progress, extras, outputs."""

from __future__ import annotations

import sys

import pytest
from _cli import assert_one_line_error, run_cli, snapshot

from hybrid_pin import cli
from hybrid_pin._files import MANIFEST


def test_cli_prints_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path, capsys):
    code = cli.main(["forging", "dynamics", "--out", str(tmp_path), "--samples", "40"])
    assert code == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "%" not in err
    assert (tmp_path / "dynamics.csv").is_file()


def test_forging_without_matplotlib_names_the_extra(tmp_path, capsys, monkeypatch):
    """No matplotlib (the [plots] extra): one typed line with the pip command, exit 2, before
    any computing or writing."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    out = tmp_path / "out"
    code = cli.main(["forging", "all", "--out", str(out), "--samples", "3"])
    assert code == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "Traceback" not in err
    assert "MissingDependencyError" in err and "pip install 'hybrid_pin[plots]'" in err
    assert not out.exists()


#: samples of the forging experiments in these tests (the smallest the CLI accepts is 2)
FEW_SAMPLES = "3"


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_forging_out_an_existing_file_is_a_typed_error(tmp_path, capsys):
    target = tmp_path / "notes.txt"
    target.write_text("not a folder\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run_cli(["forging", "all", "--out", str(target), "--samples", FEW_SAMPLES],
                           capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "not a directory")
    assert snapshot(tmp_path) == before


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_forging_refuses_to_overwrite_a_foreign_file_unless_forced(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "dynamics.csv").write_text("my own measurements\n", encoding="utf-8")
    (out / "notes.txt").write_text("keep\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run_cli(["forging", "dynamics", "--out", str(out), "--samples", FEW_SAMPLES,
                            "-q"], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "dynamics.csv", "not written by hybrid_pin",
                          "--force")
    assert snapshot(tmp_path) == before
    code, _, _ = run_cli(["forging", "dynamics", "--out", str(out), "--samples", FEW_SAMPLES,
                          "-q", "--force"], capsys)
    assert code == 0
    assert (out / "notes.txt").read_text(encoding="utf-8") == "keep\n"
    assert (out / "dynamics.csv").read_text(encoding="utf-8").startswith("t,q1,")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.no_cpu_budget  # three runs of `forging all`: ~10 s of CPU whatever the folder holds
def test_forging_reruns_into_the_folder_it_wrote(tmp_path, capsys):
    out = tmp_path / "out" / "forging"
    argv = ["forging", "all", "--out", str(out), "--samples", FEW_SAMPLES, "-q"]
    assert run_cli(argv, capsys)[0] == 0
    names = {p.name for p in out.iterdir()}
    assert names == {"kinematics.csv", "inverse_kinematics.csv", "fig8.png", "fig9.png",
                     "dynamics.csv", "fig10.png", MANIFEST}
    first = {n: (out / n).read_bytes() for n in names if n.endswith(".csv")}
    assert run_cli(argv, capsys)[0] == 0  # the manifest lists every file: no --force needed
    assert {n: (out / n).read_bytes() for n in first} == first
    # a user edit of one output makes it foreign again
    (out / "dynamics.csv").write_text("edited\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run_cli(argv, capsys)
    assert code == 2 and "dynamics.csv" in err
    assert snapshot(tmp_path) == before


# items 8 and 9: typed one-line errors, exit statuses, argument checks
@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("value", ["-1", "0", "1", "many"])
def test_forging_samples_below_two_is_an_argument_error(tmp_path, capsys, value):
    code, _, err = run_cli(["forging", "dynamics", "--out", str(tmp_path / "o"), "--samples", value],
                           capsys)
    assert code == 2
    assert "--samples" in err and "Traceback" not in err
    assert not (tmp_path / "o").exists()
