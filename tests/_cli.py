"""Running ``hybrid-pin`` in this process, and the files around it (shared by the tests).

The runners differ in what an argparse error becomes: :func:`run_cli` returns its status,
:func:`run_cli_typed` returns 100 + it (a typed error was wanted), :func:`run_cli_err` lets it
raise."""

from __future__ import annotations

import csv
import os
from pathlib import Path

import numpy as np

from hybrid_pin import cli
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics

TOOL = (12.0, -3.0, -25.0)
PAYLOAD = 1.5


def read_csv_rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def tau_per_state(robot, u, du, ddu):
    loads = [ExternalLoad(frame=robot.ee_name, force=TOOL, reference="world")]
    return ReducedDynamics(robot).inverse_dynamics(u, du, ddu, loads=loads,
                                                   payload=PAYLOAD).tau_u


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


def run_cli(argv: list[str], capsys) -> tuple[int, str, str]:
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


def run_cli_typed(argv: list[str], capsys) -> tuple[int, str]:
    """``hybrid-pin ARGV`` in this process: (exit status, stderr)."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # an argparse error: not what these tests want
        code = 100 + int(exc.code or 0)
    return code, capsys.readouterr().err


def assert_refused(argv: list[str], capsys, *words: str) -> str:
    """Exit 2 with one typed line naming ``words``."""
    code, err = run_cli_typed(argv, capsys)
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("hybrid-pin: error: "), err
    assert "Error:" in lines[0] and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


def write_csv(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


def run_cli_err(argv: list[str], capsys) -> tuple[int, str]:
    code = cli.main(argv)
    return code, capsys.readouterr().err
