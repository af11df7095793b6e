"""``hybrid-pin dynamics ROBOT --trajectory CSV [--payload KG] [--tool-force FX,FY,FZ] --out DIR``:
inverse dynamics of any arm along a CSV trajectory of u.

The CSV has a column ``t`` [s] (strictly increasing) and one per actuated joint, by name
[rad or m]; columns ``d_<joint>`` and ``dd_<joint>`` (all of them, or none) give u̇ and ü.
Without them u̇ and ü come from local least-squares cubic fits over the 5 nearest samples
(:func:`hybrid_pin.reports.differentiate_samples`; exact for motions cubic in t). Writes
``dynamics.csv`` (t, u, u̇, ü, τ_u, the reactions of every tree joint and cut pin, units in the
headers) and ``dynamics.png`` (τ_u per actuator over t, as the paper's Fig. 10) into ``--out``
and prints the largest |τ_u| per actuator; for a robot with described cylinders also
``hydraulics.csv`` (per sample and cylinder: chamber, pressure [bar], filling chamber, flow
[L/min], power [kW], relief exceeded; :mod:`hybrid_pin.hydraulics`) and the peaks in the
printed JSON's ``hydraulics``. The time column and the values are checked before
any work (:func:`hybrid_pin.reports.check_time_column`: |t| <= 1e9 s, steps of at least 1 ns
and 1e-9 of the span; |values| <= 1e9).
"""

from __future__ import annotations

import argparse
import json

import numpy as np

from hybrid_pin import hydraulics, reports
from hybrid_pin._extras import require_plots
from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin._progress import ProgressBar
from hybrid_pin.cli.check import add_assembly_mode_argument, load_robot
from hybrid_pin.cli.options import add_output_dir_arguments
from hybrid_pin.cli.statics import HYDRAULICS_FILE, add_load_arguments, check_load_arguments

__all__ = ["HELP", "add_arguments", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "inverse dynamics (τ_u, joint and pin reactions) along a CSV trajectory of u"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``dynamics``."""
    parser.add_argument("robot", help="description: SPEC.yaml or a generated URDF")
    add_assembly_mode_argument(parser)
    parser.add_argument("--trajectory", required=True, metavar="CSV",
                        help="columns t [s] and the actuated joints by name; optional "
                             "d_<joint>, dd_<joint> (else differentiated by local cubic fits "
                             "over 5 samples)")
    add_load_arguments(parser)
    add_output_dir_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Compute the inverse dynamics into ``args.out``; print the peaks as JSON; returns 0."""
    require_plots("the dynamics plots")  # the figure: fail now, not after the computing
    out = check_output_dir(args.out, (*reports.DYNAMICS_FILES, HYDRAULICS_FILE),
                           force=args.force)
    check_load_arguments(args)
    robot = load_robot(args)  # with --assembly-mode
    t, U, dU, ddU = reports.load_trajectory_table(args.trajectory, robot)
    bar = ProgressBar(len(t), "reactions", enabled=False if args.quiet else None)
    report = reports.compute_dynamics_report(robot, t, U, dU, ddU, args.tool_force, args.payload,
                                            progress=bar)
    bar.close()
    reports.write_dynamics(robot, report, out, inputs=(args.robot, args.trajectory),
                            force=args.force)
    states = hydraulics.compute_hydraulics(robot, report.tau, report.dU)
    if states:
        write_files({out / HYDRAULICS_FILE: hydraulics.hydraulics_csv(states, "t [s]", t)},
                    inputs=(args.robot, args.trajectory), force=args.force, manifest=True)
    peaks = {n: float(np.max(np.abs(report.tau[:, k]))) for k, n in enumerate(robot.u_names)}
    print(json.dumps({"samples": len(t), "differentiated": report.differentiated,
                      "max_abs_tau": peaks,
                      "hydraulics": hydraulics.hydraulics_peaks(states, t)}, indent=2))
    return 0
