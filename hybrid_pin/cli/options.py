"""Options several ``hybrid-pin`` commands share, declared once."""

from __future__ import annotations

import argparse
import math

__all__ = ["add_output_dir_arguments", "three_numbers"]


def three_numbers(text: str, names: str, unit: str) -> tuple[float, float, float]:
    """An argparse value of three finite comma-separated numbers (``names``, e.g. ``"FX,FY,FZ"``,
    in ``unit``, e.g. ``"N"``, for the message), else :class:`argparse.ArgumentTypeError`."""
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError:
        values = ()
    if len(values) != 3 or not all(math.isfinite(v) for v in values):
        raise argparse.ArgumentTypeError(f"expected {names}: three finite numbers [{unit}], got "
                                         f"{text[:80]!r}")
    return values[0], values[1], values[2]


def add_output_dir_arguments(parser: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required), ``--force`` and ``-q/--quiet`` of a command that writes a folder."""
    parser.add_argument("--out", required=True, help="output directory (refused if it holds "
                                                     "files hybrid_pin did not write)")
    parser.add_argument("--force", action="store_true",
                        help="write into a folder that holds other files")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
