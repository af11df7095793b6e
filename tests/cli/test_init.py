"""Tests of the command line itself (hybrid_pin.cli): the registry and what every command shares."""

from __future__ import annotations

import pytest
from _arms import FORGING_YAML, ROOT, run_without
from _cli import run_cli_err

from hybrid_pin import cli

#: a CLI run in a fresh interpreter (pinocchio import, one command) [s]; generous on 2 cores
SUBPROCESS_TIMEOUT = 60.0


def test_registry_modules_have_the_command_interface():
    """Every command of the registry: HELP, add_arguments(parser), run(args) -> int."""
    parser = cli.build_parser()
    assert set(cli.COMMANDS) == {"generate", "check", "forging", "view", "symbolic", "bench",
                                 "export-mjcf", "workspace", "statics", "dynamics", "simulate",
                                 "study", "load-chart", "optimize"}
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


def test_cli_rejects_unknown_options_elsewhere(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["check", "robots/forging/forging.yaml", "--quick"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --quick" in capsys.readouterr().err


@pytest.mark.hostile
def test_an_odd_switch_value_stops_every_command(monkeypatch, capsys):
    """Found in review: ``HYBRID_PIN_COMPILED=maybe`` passed ``check`` (only commands that
    reached the compiled kernel refused it); now every command refuses it up front."""
    monkeypatch.setenv("HYBRID_PIN_COMPILED", "maybe")
    code, err = run_cli_err(["check", str(FORGING_YAML)], capsys)
    assert code == 2 and "HYBRID_PIN_COMPILED" in err and err.count("\n") == 1, err
