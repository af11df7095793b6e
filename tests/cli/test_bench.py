"""Tests of ``hybrid-pin bench`` (hybrid_pin.cli.bench): the package's benchmark, its options."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from _arms import requires
from _bench import N_SAMPLES
from _cli import assert_refused

from hybrid_pin import cli


def test_cli_bench_runs_the_package(tmp_path: Path, capsys) -> None:
    """``hybrid-pin bench ...`` runs hybrid_pin.benchmarks (no script, works from a wheel)."""
    path = tmp_path / "b.json"
    code = cli.main(["bench", "--samples", str(N_SAMPLES), "--repeats", "1", "--robot", "A",
                     "--json", str(path), "--quick"])
    assert code == 0
    assert json.loads(path.read_text(encoding="utf-8"))["agree"] is True
    assert "5. targets" in capsys.readouterr().out


def test_cli_bench_passes_options_through(capsys) -> None:
    """``hybrid-pin bench --help`` reaches the script's own parser (its --quick, --json)."""
    for argv in (["bench", "--help"], ["bench", "--", "--help"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 0
        printed = capsys.readouterr().out
        assert "--quick" in printed and "--json" in printed and "--samples" in printed
        assert printed.startswith("usage: hybrid-pin bench")


# forging, bench, view
@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("argv", "words"), [
    (["forging", "all", "--samples", "1000000000"], ("--samples",)),
    (["bench", "--samples", "1000000000"], ("--samples",)),
    (["bench", "--repeats", "0"], ("--repeats",)),
    (["bench", "--per-state-calls", "-3"], ("--per-state-calls",)),
])
def test_counts_are_bounded(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [*argv, "--out", str(out)] if argv[0] == "forging" else [*argv, "--json", str(out)]
    assert_refused(argv, capsys, *words)
    assert not out.exists()
