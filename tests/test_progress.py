"""Tests of hybrid_pin._progress: the progress bar of the CLI."""

from __future__ import annotations

import re

from hybrid_pin._progress import ProgressBar


def test_progress_bar_reaches_exactly_its_total(capsys):
    bar = ProgressBar(10, "work", enabled=True)
    for k in range(10):
        bar(k)
    bar.close()
    err = capsys.readouterr().err
    assert "10/10 100.0%" in err and "work: 10 done in" in err
    assert all(float(p) <= 100.0 for p in re.findall(r"([\d.]+)%", err))
