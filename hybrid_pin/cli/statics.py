"""``hybrid-pin statics ROBOT [--grid N | --poses CSV] [--payload KG] [--tool-force FX,FY,FZ]
--out DIR``: holding forces, force envelope and joint/pin reactions of any arm.

Runs :func:`hybrid_pin.reports.compute_statics_report` over the workspace grid (the rule of
``hybrid-pin workspace``: N points per actuated joint over its limits ∩ closable range; points
that do not close are left out and counted) or over the poses of a CSV (one column per actuated
joint, by name), and writes ``statics.csv``, ``envelope.json`` (also printed), ``reactions.csv``
and ``statics.png`` into ``--out`` (and ``hydraulics.csv``, the holding pressure of every
described cylinder per pose, with the peaks in the printed JSON's ``hydraulics``). The tool
force [N] acts on the end-effector body at its frame's origin in world axes; the payload [kg]
is a point mass there. The output folder and matplotlib are checked before the computing; the
progress bar is on stderr where it is a terminal. The CSV's columns may also be any joints with
units in the header or a tool point, ``--tool X,Y,Z`` [m] gives one pose by the inverse
kinematics and ``--pose JOINT=VALUE,...`` one pose in joint values with units
(:mod:`hybrid_pin.poses`).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from hybrid_pin import hydraulics, reports, workspace
from hybrid_pin._extras import require_plots
from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin._progress import ProgressBar
from hybrid_pin.actuators import effort_bounds
from hybrid_pin.cli.check import add_assembly_mode_argument, load_robot
from hybrid_pin.cli.forging import samples_argument
from hybrid_pin.cli.options import add_output_dir_arguments, three_numbers
from hybrid_pin.cli.status import EXIT_OK
from hybrid_pin.exceptions import SpecError
from hybrid_pin.poses import PoseResult, parse_point, parse_pose_text, pose_to_u, tool_to_u
from hybrid_pin.spec.limits import check_number

__all__ = ["DEFAULT_GRID", "HELP", "HYDRAULICS_FILE", "add_arguments", "add_load_arguments",
           "check_load_arguments", "payload_argument", "run", "tool_force_argument"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "holding forces, force envelope and joint/pin reactions over a grid or a CSV of poses"
DEFAULT_GRID = 5  #: points per actuated joint
#: per pose and cylinder: chamber, holding pressure [bar], relief exceeded (robots with
#: described cylinders only, :mod:`hybrid_pin.hydraulics`)
HYDRAULICS_FILE = "hydraulics.csv"


def payload_argument(text: str) -> float:
    """argparse type of ``--payload``: a finite mass of at least 0 [kg] (its magnitude is
    checked by :func:`check_load_arguments`)."""
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not math.isfinite(value) or value < 0.0:
        raise argparse.ArgumentTypeError(f"expected a finite mass >= 0 [kg], got {text[:80]!r}")
    return value


def tool_force_argument(text: str) -> tuple[float, float, float]:
    """argparse type of ``--tool-force``: ``FX,FY,FZ`` [N], finite, world axes (magnitudes:
    :func:`check_load_arguments`)."""
    return three_numbers(text, "FX,FY,FZ", "N")


def add_load_arguments(parser: argparse.ArgumentParser) -> None:
    """``--payload`` and ``--tool-force`` (shared with ``dynamics``)."""
    parser.add_argument("--payload", type=payload_argument, default=None, metavar="KG",
                        help="point mass at the end-effector frame origin [kg]")
    parser.add_argument("--tool-force", type=tool_force_argument, default=None,
                        metavar="FX,FY,FZ",
                        help="force on the end effector at its frame origin, world axes [N]")


def check_load_arguments(args: argparse.Namespace) -> None:
    """``--payload`` [kg] and each ``--tool-force`` component [N] at most MAX_MAGNITUDE (the
    bound of every number of a description), before any work; InputLimitError naming them."""
    if args.payload is not None:
        check_number(args.payload, "--payload")
    for axis, value in zip("xyz", args.tool_force or ()):
        check_number(value, f"--tool-force f{axis}")


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``statics``."""
    parser.add_argument("robot", help="description: SPEC.yaml or a generated URDF")
    add_assembly_mode_argument(parser)
    poses = parser.add_mutually_exclusive_group()
    poses.add_argument("--grid", type=samples_argument, default=None,
                       help=f"points per actuated joint, at least 2 (default {DEFAULT_GRID})")
    poses.add_argument("--poses", metavar="CSV",
                       help="poses: a CSV with one column per actuated joint [rad or m], or "
                            "of any joints with units in the header (q2[deg]), or tool_x,"
                            "tool_y,tool_z [m] (the joint columns then held)")
    poses.add_argument("--tool", metavar="X,Y,Z",
                       help="one pose: the end effector at this point [m, world] (inverse "
                            "kinematics from strokes mid-range, angles 0; --pose items held)")
    parser.add_argument("--pose", metavar="JOINT=VALUE,...",
                        help="one pose: any joints with units (q2=45deg,boom_stroke=620mm), "
                             "one per degree of freedom, or a value per actuated joint")
    add_load_arguments(parser)
    add_output_dir_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Compute the statics into ``args.out`` and print envelope.json (with a warning per actuator
    whose holding-force envelope exceeds its effort limit); returns 0."""
    require_plots("the statics plots")  # the figure: fail now, not after the computing
    out = check_output_dir(args.out, (*reports.STATICS_FILES, HYDRAULICS_FILE),
                           force=args.force)
    check_load_arguments(args)
    robot = load_robot(args)  # with --assembly-mode
    enabled = False if args.quiet else None
    inputs = [args.robot]
    if args.poses is not None:
        (U, S), skipped = reports.load_poses_csv(args.poses, robot), 0
        inputs.append(args.poses)
    elif args.tool is not None or args.pose is not None:
        pose = _one_pose(robot, args)
        U, S, skipped = pose.u[None, :], pose.s[None, :], 0
    else:
        grid = DEFAULT_GRID if args.grid is None else args.grid
        total = math.prod(map(len, workspace.compute_sweep_ranges(robot, grid).values()))
        bar = ProgressBar(total, "assembling the grid", enabled=enabled)
        U, S, skipped = reports.grid_poses(robot, grid, progress=bar)
        bar.close()
    bar = ProgressBar(len(U), "reactions", enabled=enabled)
    report = reports.compute_statics_report(robot, U, args.tool_force, args.payload,
                                           guesses=S, skipped=skipped, progress=bar)
    bar.close()
    over = mark_effort_limits(robot, report.envelope)
    states = hydraulics.compute_hydraulics(robot, report.holding.tau)
    poses = np.arange(len(U), dtype=float)
    hyd = hydraulics.hydraulics_peaks(states, poses, with_flow=False)
    reports.write_statics(robot, report, out, inputs=inputs, force=args.force)
    if states:
        write_files({out / HYDRAULICS_FILE: hydraulics.hydraulics_csv(
            states, "pose [-]", poses, with_flow=False)}, inputs=inputs, force=args.force,
            manifest=True)
    print(json.dumps({"poses": len(U), "unreachable_grid_points": skipped,
                      "envelope": report.envelope, "hydraulics": hyd}, indent=2))
    for name in over:
        e = report.envelope[name]
        at = e["pose_at_max"] if abs(e["max"]) >= abs(e["min"]) else e["pose_at_min"]
        print(f"WARNING: actuator {name}: holding force envelope [{e['min']:.6g}, {e['max']:.6g}] "
              f"{e['unit']} exceeds {_limit_text(e)} "
              f"(largest at pose {at})", file=sys.stderr)
    for name, peak in hyd.items():
        if peak["exceeds_relief"]:
            print(f"WARNING: cylinder {name}: holding pressure {peak['max_pressure_bar']:.6g} bar "
                  f"({peak['chamber_at_max']} side, pose {peak['at']:.0f}) exceeds its relief "
                  f"{peak['relief_bar']:.6g} bar", file=sys.stderr)
    return EXIT_OK  # a report: exceeding an effort limit is a finding, not a failed run


def _one_pose(robot, args: argparse.Namespace) -> PoseResult:
    """The pose of ``--tool`` (``--pose`` items held) or of ``--pose`` alone (every degree of
    freedom given); SpecError if ``--pose`` comes with ``--grid`` or ``--poses``."""
    if args.pose is not None and (args.grid is not None or args.poses is not None):
        raise SpecError("--pose", args.pose, "one pose, without --grid or --poses")
    values = {} if args.pose is None else parse_pose_text(robot, args.pose)
    if args.tool is None:
        return pose_to_u(robot, values)
    return tool_to_u(robot, parse_point(args.tool), fix=values)


def mark_effort_limits(robot, envelope: dict) -> list[str]:
    """Add each actuator's effort bounds (:func:`hybrid_pin.actuators.effort_bounds`: ±the
    URDF's ``<limit effort>``, or −pull/+push of a cylinder) and whether the envelope leaves
    them to ``envelope``; the names that do. ``effort_limit`` is the larger magnitude (None,
    JSON null, for a joint without a limit: JSON has no infinity)."""
    over = []
    lower, upper = effort_bounds(robot)
    for k, name in enumerate(robot.u_names):
        e = envelope[name]
        limit = float(max(upper[k], -lower[k]))
        e["effort_limit"] = limit if np.isfinite(limit) else None
        e["effort_bounds"] = [b if np.isfinite(b) else None for b in map(float, (lower[k], upper[k]))]
        e["exceeds_effort_limit"] = bool(e["min"] < lower[k] or e["max"] > upper[k])
        if e["exceeds_effort_limit"]:
            over.append(name)
    return over


def _limit_text(e: dict) -> str:
    lo, up = e["effort_bounds"]
    if lo == -up:
        return f"its effort limit {up:.6g} {e['unit']}"
    return f"its effort bounds [{lo:.6g}, {up:.6g}] {e['unit']} (pull, push)"
