"""The command line: progress reporting (found by a newcomer walk-through of the README)."""

from __future__ import annotations

import re
import sys
from pathlib import Path

import pytest
from _arms import run_without

from hybrid_pin import cli
from hybrid_pin._progress import ProgressBar
from hybrid_pin.paper import run_dynamics

ROOT = Path(__file__).resolve().parent.parent
#: a CLI run in a fresh interpreter (pinocchio import, one command) [s]; generous on 2 cores
SUBPROCESS_TIMEOUT = 60.0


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


def test_registry_modules_have_the_command_interface():
    """Every command of the registry: HELP, add_arguments(parser), run(args) -> int."""
    parser = cli.build_parser()
    assert set(cli.COMMANDS) == {"generate", "check", "forging", "view", "symbolic", "bench",
                                 "export-mjcf", "workspace", "statics", "dynamics", "simulate",
                                 "study"}
    for name, module in cli.COMMANDS.items():
        assert module.__name__ == f"hybrid_pin.cli.{name.replace('-', '_')}"
        assert isinstance(module.HELP, str) and "\n" not in module.HELP
        assert callable(module.add_arguments) and callable(module.run)
    assert "bench" in parser.format_help()


@pytest.mark.parametrize("argv", [["bench", "--quick"],
                                  ["symbolic", str(ROOT / "robots" / "forging" / "forging.yaml")]])
def test_commands_without_sympy_name_the_extra(argv, tmp_path):
    """No sympy (the [symbolic] extra): ``bench`` and ``symbolic`` fail with one typed line
    naming the pip command (a fresh interpreter, so nothing of sympy is imported yet)."""
    proc = run_without(["sympy"], f"from hybrid_pin.cli import main\nsys.exit(main({argv!r}))",
                       cwd=tmp_path, timeout=SUBPROCESS_TIMEOUT)
    assert proc.returncode == cli.EXIT_BAD_INPUT, proc.stderr
    err = proc.stderr.strip()
    assert err.count("\n") == 0 and "Traceback" not in err, err
    assert "MissingDependencyError" in err and "pip install 'hybrid_pin[symbolic]'" in err
    assert not (tmp_path / "out").exists()
