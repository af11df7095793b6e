"""``hybrid-pin view ROBOT [...]``: the meshcat viewer (server on 127.0.0.1 only).

The options and the command are :func:`hybrid_pin.visualization.add_view_arguments` and
:func:`hybrid_pin.visualization.run_view`; meshcat is the ``[viz]`` extra. The magnitudes of
``--pose`` and ``--camera`` are checked first (:func:`check_magnitudes`: at most
``spec.limits.MAX_MAGNITUDE``, 1e9 rad, m); their syntax is the viewer's to check. ``--pose``
also takes ``JOINT=VALUE`` items of any joints with units and ``--tool X,Y,Z`` a tool-point
target (:mod:`hybrid_pin.poses`, which checks their values).
"""

from __future__ import annotations

import argparse
import math

from hybrid_pin.spec.limits import MAX_MAGNITUDE, check_number
from hybrid_pin.visualization import add_view_arguments, run_view

__all__ = ["HELP", "add_arguments", "check_magnitudes", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "show a robot in meshcat (server on 127.0.0.1 only)"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``view`` (meshcat itself is imported only when the viewer runs)."""
    add_view_arguments(parser)


def check_magnitudes(args: argparse.Namespace) -> None:
    """InputLimitError naming ``--pose``/``--camera`` and the entry for a number beyond
    MAX_MAGNITUDE (text that is not a finite number is left to the viewer's own message)."""
    for option in ("pose", "camera"):
        text = getattr(args, option, None)
        for k, part in enumerate(str(text).split(",") if text else ()):
            try:
                value = float(part)
            except ValueError:
                continue
            if math.isfinite(value) and abs(value) > MAX_MAGNITUDE:
                check_number(value, f"--{option} entry {k + 1}")  # raises InputLimitError


def run(args: argparse.Namespace) -> int:
    """Show, record or screenshot the robot (see :func:`hybrid_pin.visualization.run_view`)."""
    check_magnitudes(args)
    return int(run_view(args))
