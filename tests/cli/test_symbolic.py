"""Tests of ``hybrid-pin symbolic`` (hybrid_pin.cli.symbolic): its outputs."""

from __future__ import annotations

import pytest
from _cli import assert_one_line_error, run_cli, snapshot


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_symbolic_refuses_foreign_and_input_targets_before_building(tmp_path, spec_copy,
                                                                    capsys):
    foreign = tmp_path / "model.tex"
    foreign.write_text("\\documentclass{article}\n", encoding="utf-8")
    before = snapshot(tmp_path)
    code, _, err = run_cli(["symbolic", str(spec_copy), "--latex", str(foreign)], capsys)
    assert code == 2
    assert_one_line_error(err, "OutputFileError", "was not written by hybrid_pin")
    code, _, err = run_cli(["symbolic", str(spec_copy), "--python", str(spec_copy), "--force"],
                           capsys)
    assert code == 2
    assert_one_line_error(err, "it is an input")
    assert snapshot(tmp_path) == before
