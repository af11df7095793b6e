"""Options several ``hybrid-pin`` commands share, declared once."""

from __future__ import annotations

import argparse

__all__ = ["add_output_dir_arguments"]


def add_output_dir_arguments(parser: argparse.ArgumentParser) -> None:
    """``--out DIR`` (required), ``--force`` and ``-q/--quiet`` of a command that writes a folder."""
    parser.add_argument("--out", required=True, help="output directory (refused if it holds "
                                                     "files hybrid_pin did not write)")
    parser.add_argument("--force", action="store_true",
                        help="write into a folder that holds other files")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")
