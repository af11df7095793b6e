"""Tests of hybrid_pin.cli.status: every exception becomes one line and an exit status."""

from __future__ import annotations

import pytest
from _arms import FORGING_URDF
from _cli import assert_one_line_error, run_cli


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_an_internal_error_says_it_is_a_bug_and_exits_3(capsys, monkeypatch):
    def broken(*args, **kwargs):
        raise TypeError("unhashable type: 'list'")

    monkeypatch.setattr("hybrid_pin.robot.load", broken)
    code, _, err = run_cli(["check", str(FORGING_URDF)], capsys)
    assert code == 3
    assert_one_line_error(err, "internal error", "TypeError", "this is a bug", "report it")
    code, _, err = run_cli(["check", str(FORGING_URDF), "--debug"], capsys)
    assert code == 3
    assert "Traceback" in err and "this is a bug" in err


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_a_multi_line_message_is_printed_on_one_line(capsys, monkeypatch):
    from hybrid_pin.exceptions import HybridPinError

    def failing(*args, **kwargs):
        raise HybridPinError("first line\nsecond line\n\n")

    monkeypatch.setattr("hybrid_pin.robot.load", failing)
    code, _, err = run_cli(["check", str(FORGING_URDF)], capsys)
    assert code == 2
    assert_one_line_error(err, "first line | second line")
