"""The command line: progress reporting (found by a newcomer walk-through of the README)."""

from __future__ import annotations

import re

from hybrid_pin import cli
from hybrid_pin._progress import ProgressBar
from hybrid_pin.forging_dynamics import run_dynamics


def test_progress_bar_reaches_exactly_its_total(capsys):
    bar = ProgressBar(10, "work", enabled=True)
    for k in range(10):
        bar(k)
    bar.close()
    err = capsys.readouterr().err
    assert "10/10 100.0%" in err and "work: 10 done in" in err
    assert all(float(p) <= 100.0 for p in re.findall(r"([\d.]+)%", err))


def test_run_dynamics_reports_two_passes(tmp_path):
    """run_dynamics calls progress with k in [0, 2 n): the CLI's bar is sized for that."""
    seen: list[int] = []
    run_dynamics(tmp_path, n_samples=40, progress=seen.append)
    assert max(seen) == 2 * 40 - 1 and min(seen) >= 0


def test_cli_prints_no_progress_bar_when_stderr_is_not_a_terminal(tmp_path, capsys):
    code = cli.main(["forging", "dynamics", "--out", str(tmp_path), "--samples", "40"])
    assert code == 0
    err = capsys.readouterr().err
    assert "\r" not in err and "%" not in err
    assert (tmp_path / "dynamics.csv").is_file()
