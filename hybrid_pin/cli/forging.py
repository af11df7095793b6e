"""``hybrid-pin forging kinematics|dynamics|all --out DIR``: the paper's Figs. 8-9 and 10.

Runs :func:`hybrid_pin.paper.run_kinematics` and :func:`hybrid_pin.paper.run_dynamics` on the
forging robot shipped with the package and prints their summaries as JSON. The output folder
is checked before minutes of computing (:func:`hybrid_pin._files.check_output_dir`), and so is
matplotlib (the ``[plots]`` extra). ``--samples`` is at most :data:`MAX_SAMPLES`, checked first
(an InputLimitError naming it).
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable

from hybrid_pin import paper
from hybrid_pin._files import check_output_dir
from hybrid_pin._progress import ProgressBar
from hybrid_pin.exceptions import InputLimitError

__all__ = ["DYNAMICS_SAMPLES", "HELP", "KINEMATICS_SAMPLES", "MAX_SAMPLES", "add_arguments",
           "progress_factory", "run", "samples_argument"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "reproduce the paper's forging-robot experiments"
KINEMATICS_SAMPLES = 151   #: default samples over [0, 15] s of Figs. 8-9 (every 0.1 s)
DYNAMICS_SAMPLES = 1501    #: default samples over [0, 15] s of Fig. 10 (every 10 ms)
#: most ``--samples``: every 150 µs over the 15 s (10x a 1 kHz controller); each sample costs
#: an inverse kinematics or an inverse dynamics with reactions (ms): minutes, not days
MAX_SAMPLES = 100_000


def samples_argument(text: str) -> int:
    """argparse type of ``--samples``: an integer of at least 2."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer of at least 2, got {text!r}"
                                         ) from None
    if value < 2:
        raise argparse.ArgumentTypeError(f"need at least 2 samples, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``forging``."""
    parser.add_argument("what", choices=["kinematics", "dynamics", "all"])
    parser.add_argument("--out", default="out/forging",
                        help="output directory (refused if it holds files hybrid_pin did not "
                             "write)")
    parser.add_argument("--samples", type=samples_argument, default=None,
                        help=f"samples over [0, 15] s, at least 2 (default: {KINEMATICS_SAMPLES} "
                             f"for the kinematics, {DYNAMICS_SAMPLES} for the dynamics)")
    parser.add_argument("--force", action="store_true",
                        help="write into a folder that holds other files (and replace colliding "
                             "ones)")
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress bar")


def progress_factory(enabled: bool) -> Callable[[str, int], ProgressBar]:
    """Progress bars on stderr, only where stderr is a terminal (a log file gets none)."""

    def make(label: str, total: int) -> ProgressBar:
        return ProgressBar(total, label, enabled=None if enabled else False)

    return make


def run(args: argparse.Namespace) -> int:
    """Run the chosen experiments into ``args.out`` and print their summaries; returns 0."""

    if args.samples is not None and args.samples > MAX_SAMPLES:
        raise InputLimitError("--samples", args.samples, MAX_SAMPLES, "samples over [0, 15] s")
    paper.require_matplotlib()  # the figures: fail now, not after the computing
    outputs = (paper.KINEMATICS_FILES if args.what in ("kinematics", "all") else ()) + (
        paper.DYNAMICS_FILES if args.what in ("dynamics", "all") else ())
    out = check_output_dir(args.out, outputs, force=args.force)  # before minutes of computing
    prog = progress_factory(not args.quiet)
    summary: dict = {}
    if args.what in ("kinematics", "all"):
        summary["kinematics"] = paper.run_kinematics(
            out, n_samples=args.samples or KINEMATICS_SAMPLES, progress=prog, force=args.force)
    if args.what in ("dynamics", "all"):
        n_dyn = args.samples or DYNAMICS_SAMPLES
        bar = prog("inverse dynamics and reaction forces", 2 * n_dyn)  # run_dynamics: 2 passes
        summary["dynamics"] = paper.run_dynamics(out, n_samples=n_dyn, progress=bar,
                                                 force=args.force)
        bar.close()
    print(json.dumps(summary, indent=2, default=str))
    return 0
