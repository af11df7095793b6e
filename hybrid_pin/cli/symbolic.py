"""``hybrid-pin symbolic SPEC --latex F --python F``: export the symbolic minimal form.

The options and the command are :func:`hybrid_pin.symbolic.add_symbolic_arguments` and
:func:`hybrid_pin.symbolic.run_symbolic`; sympy is the ``[symbolic]`` extra (without it the
command fails with :class:`~hybrid_pin.exceptions.MissingDependencyError` naming the extra).
"""

from __future__ import annotations

import argparse

from hybrid_pin.symbolic import add_symbolic_arguments, run_symbolic

__all__ = ["HELP", "SYMBOLIC_INSTALL", "add_arguments", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "export the symbolic minimal-form model"
#: how to install what the command needs
SYMBOLIC_INSTALL = "pip install 'hybrid_pin[symbolic]'"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``symbolic`` (sympy itself is imported only when the model is built)."""
    add_symbolic_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Export the minimal form (see :func:`hybrid_pin.symbolic.run_symbolic`)."""
    return int(run_symbolic(args))  # a missing sympy: MissingDependencyError from the builder
