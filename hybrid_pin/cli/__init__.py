"""The ``hybrid-pin`` command line.

Sub-commands::

    hybrid-pin generate SPEC.yaml -o OUT.urdf     write OUT.urdf.xacro and OUT.urdf
    hybrid-pin check URDF|SPEC                    links, joints, u, z, loops and mobility
    hybrid-pin forging kinematics --out DIR       the paper's Figs. 8-9
    hybrid-pin forging dynamics --out DIR         the paper's Fig. 10
    hybrid-pin forging all --out DIR              both
    hybrid-pin view ROBOT [...]                   meshcat viewer (loopback only)
    hybrid-pin symbolic SPEC --latex F --python F export the symbolic minimal form
    hybrid-pin bench [--quick]                    benchmarks (hybrid_pin.benchmarks)
    hybrid-pin export-mjcf ROBOT -o OUT.xml       MuJoCo model, one site-based connect per loop
    hybrid-pin study STUDY.yaml --out DIR         a design study (Dask), Parquet results
    hybrid-pin load-chart ROBOT --out DIR         rated capacity over outreach x height
    hybrid-pin optimize PROBLEM.yaml --out DIR    optimal motion on crocoddyl (needs [ocp])

Exit status: 0 success; 1 the command ran but found a problem (``check``: a mobility that
differs from the description, no reference configuration that closes every loop); 2 bad input
or a refused output (one line ``hybrid-pin: error: <type>: <message>`` on stderr, never a
traceback); 3 an internal error (a bug: the message says where to report it; ``--debug``
shows the traceback). Outputs are written atomically and never over an input, a symlink or
(unless ``--force``) a file hybrid_pin did not write (see :mod:`hybrid_pin._files`).

One module per command in this package, each with ``HELP`` (one line), ``add_arguments(parser)``
and ``run(args) -> int``; :data:`COMMANDS` is the registry. Command modules import what they
need at their top like every other module (optional third-party packages — sympy, meshcat,
matplotlib, mujoco — are imported only when a command uses them, so ``hybrid-pin --help``
builds no model and needs no extra). A new command is one module here and one line in
:data:`COMMANDS`.
"""

from __future__ import annotations

import argparse
import logging
from collections.abc import Callable
from types import ModuleType

from hybrid_pin.cli import (
    bench,
    check,
    dynamics,
    export_mjcf,
    forging,
    generate,
    load_chart,
    optimize,
    simulate,
    statics,
    study,
    symbolic,
    view,
    workspace,
)
from hybrid_pin.cli.check import reference_configuration
from hybrid_pin.cli.status import (
    EXIT_BAD_INPUT,
    EXIT_INTERNAL,
    EXIT_OK,
    EXIT_PROBLEM,
    MAX_MESSAGE,
    run_guarded,
)

__all__ = ["COMMANDS", "EXIT_BAD_INPUT", "EXIT_INTERNAL", "EXIT_OK", "EXIT_PROBLEM",
           "MAX_MESSAGE", "build_parser", "main", "reference_configuration", "run_guarded"]

#: the sub-commands in the order of ``hybrid-pin --help``: name -> module (HELP,
#: add_arguments, run; ``PASS_THROUGH = True``: the arguments go unparsed to ``run`` as
#: ``args.passed_args``)
COMMANDS: dict[str, ModuleType] = {
    "generate": generate,
    "check": check,
    "forging": forging,
    "view": view,
    "symbolic": symbolic,
    "bench": bench,
    "export-mjcf": export_mjcf,
    "workspace": workspace,
    "statics": statics,
    "dynamics": dynamics,
    "simulate": simulate,
    "study": study,
    "load-chart": load_chart,
    "optimize": optimize,
}


def _passes_through(command: str) -> bool:
    return bool(getattr(COMMANDS[command], "PASS_THROUGH", False))


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of ``hybrid-pin``."""
    p = argparse.ArgumentParser(prog="hybrid-pin", description=__doc__.split("\n")[0],
                                epilog="exit status: 0 ok, 1 check found a problem, 2 bad input "
                                       "or refused output, 3 internal error (a bug)")
    p.add_argument("-v", "--verbose", action="store_true", help="log at INFO level")
    p.add_argument("--debug", action="store_true",
                   help="show the traceback of any error (and log at INFO level)")
    # the same options after the sub-command; SUPPRESS keeps a value given before it
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("-v", "--verbose", action="store_true", default=argparse.SUPPRESS,
                        help="log at INFO level")
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                        help="show the traceback of any error")
    sub = p.add_subparsers(dest="command", required=True)
    for name, module in COMMANDS.items():
        if _passes_through(name):  # its options, --help included, are the command's own
            sp = sub.add_parser(name, help=module.HELP, add_help=False)
        else:
            sp = sub.add_parser(name, help=module.HELP, parents=[common])
        module.add_arguments(sp)
        sp.set_defaults(func=module.run)
    return p


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``hybrid-pin``; returns the exit status."""
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if _passes_through(args.command):
        args.passed_args = extra[1:] if extra[:1] == ["--"] else extra
    elif extra:
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    debug = bool(getattr(args, "debug", False))
    verbose = bool(getattr(args, "verbose", False)) or debug
    logging.basicConfig(level=logging.INFO if verbose else logging.WARNING,
                        format="%(levelname)s %(name)s: %(message)s")
    return run_guarded(_checked_environment(args.func), args, debug=debug)


def _checked_environment(func: Callable[[argparse.Namespace], int]
                         ) -> Callable[[argparse.Namespace], int]:
    """``func`` after the environment switch ``HYBRID_PIN_COMPILED`` is read (a typo is a
    one-line error for every command, not only for those that reach the compiled kernel);
    the cache notice of a read-only install is repeated at INFO (``-v``); the notice of the
    engine's first compile is shown without ``-v``."""
    def run(args: argparse.Namespace) -> int:
        from hybrid_pin.kernels import compiled_cache, compiled_math

        compiled_cache.check_switch()
        logging.getLogger("hybrid_pin.compile").setLevel(logging.INFO)  # (a minute, once)
        if compiled_math.cache_off_reason():
            logging.getLogger("hybrid_pin").info("numba compiles without a cache: %s",
                                                 compiled_math.cache_off_reason())
        return func(args)

    return run
