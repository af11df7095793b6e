"""``hybrid-pin load-chart ROBOT --out DIR [--radius R0:R1:N] [--height H0:H1:N] [--fix J=V ...]
[--footprint X1,Y1;X2,Y2;... --carrier-mass KG --carrier-com X,Y,Z] [--safety S]``: the rated
capacity [kg] at the tool point over outreach × height.

Runs :func:`hybrid_pin.load_chart.compute_load_chart` (inverse kinematics per grid point, the
holding forces linear in the payload, every actuator's push/pull limit from
:func:`hybrid_pin.actuators.effort_bounds` and, with a footprint, tipping with the safety
factor on the payload) and writes ``load_chart.csv``, ``load_chart.json`` (the summary is also
printed) and ``load_chart.png`` into ``--out``. Without ``--radius``/``--height`` the grid
spans the tool points of a coarse workspace sweep (:data:`DEFAULT_POINTS` per axis). The output
folder, matplotlib, the grid's size and the footprint are checked before the computing; the
progress bar is on stderr where it is a terminal. Exit 0: a chart is a report (unreachable
points are marked in it).
"""

from __future__ import annotations

import argparse
import json
import math
import sys

import numpy as np

from hybrid_pin import load_chart, workspace
from hybrid_pin._files import check_output_dir
from hybrid_pin._progress import ProgressBar
from hybrid_pin.cli.check import add_assembly_mode_argument, load_robot
from hybrid_pin.cli.options import add_output_dir_arguments, three_numbers
from hybrid_pin.cli.status import EXIT_OK
from hybrid_pin.cli.workspace import check_fix_units, fix_argument, unique_fix
from hybrid_pin.exceptions import SpecError
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import check_number

__all__ = ["DEFAULT_POINTS", "HELP", "add_arguments", "footprint_argument", "range_argument",
           "run", "triple_argument"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "load chart: rated capacity at the tool point over outreach x height (limits, tipping)"
#: a slew axis more than this [rad] from the vertical is named (1e-6 rad: a float-exact
#: vertical axis gives ~1e-8 from arccos of a cosine rounded at 1e-16)
TILT_NOTE = 1e-6
#: grid points per axis by default, and of the workspace sweep that sets the default ranges
DEFAULT_POINTS = 11


def range_argument(text: str) -> tuple[float, float, int]:
    """argparse type of ``--radius``/``--height``: ``START:STOP:N`` [m], START < STOP, N ≥ 2."""
    parts = text.split(":")
    try:
        a, b, n = float(parts[0]), float(parts[1]), int(parts[2])
        ok = len(parts) == 3 and math.isfinite(a) and math.isfinite(b) and a < b and n >= 2
    except (ValueError, IndexError):
        ok = False
    if not ok:
        raise argparse.ArgumentTypeError(f"expected START:STOP:N with START < STOP [m] and an "
                                         f"integer N >= 2, got {text[:80]!r}")
    return a, b, n


def triple_argument(text: str) -> tuple[float, float, float]:
    """argparse type of ``--carrier-com``: ``X,Y,Z`` [m], finite."""
    return three_numbers(text, "X,Y,Z", "m")


def footprint_argument(text: str) -> list[tuple[float, float]]:
    """argparse type of ``--footprint``: ``X1,Y1;X2,Y2;...`` corners [m], at least 3 (the
    polygon's shape is checked by :class:`~hybrid_pin.load_chart.Footprint`)."""
    corners = []
    for item in text.split(";"):
        try:
            x, y = (float(v) for v in item.split(","))
        except ValueError:
            raise argparse.ArgumentTypeError(f"expected X1,Y1;X2,Y2;X3,Y3... (corners [m]), "
                                             f"got {text[:80]!r}") from None
        if not (math.isfinite(x) and math.isfinite(y)):
            raise argparse.ArgumentTypeError(f"corner {item[:40]!r} of --footprint is not "
                                             "finite")
        corners.append((x, y))
    if len(corners) < 3:
        raise argparse.ArgumentTypeError(f"--footprint needs at least 3 corners, got "
                                         f"{len(corners)}")
    return corners


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``load-chart``."""
    parser.add_argument("robot", help="description: SPEC.yaml or a generated URDF")
    add_assembly_mode_argument(parser)
    parser.add_argument("--radius", type=range_argument, default=None, metavar="R0:R1:N",
                        help="outreach from the slew axis [m], N points (default: the "
                             "workspace's range)")
    parser.add_argument("--height", type=range_argument, default=None, metavar="H0:H1:N",
                        help="tool height, world z [m], N points (default: the workspace's)")
    parser.add_argument("--fix", type=fix_argument, action="append", default=[],
                        metavar="JOINT=VALUE", help="hold an actuated joint at VALUE [rad or "
                        "m] (repeatable; the slew joint is held at 0 unless given)")
    parser.add_argument("--footprint", type=footprint_argument, default=None,
                        metavar="X1,Y1;X2,Y2;...",
                        help="support polygon corners [m], world x-y, convex: check tipping "
                             "(write --footprint=-1,... when a corner starts with -)")
    parser.add_argument("--carrier-mass", type=float, default=None, metavar="KG",
                        help="mass of the carrier below the arm [kg] (with --footprint)")
    parser.add_argument("--carrier-com", type=triple_argument, default=None, metavar="X,Y,Z",
                        help="the carrier's centre of mass, world [m] (with --footprint)")
    parser.add_argument("--safety", type=float, default=load_chart.DEFAULT_SAFETY,
                        metavar="S", help="tipping: the tipping load is S x the rated load "
                        f"(default {load_chart.DEFAULT_SAFETY:g})")
    add_output_dir_arguments(parser)


def _footprint(args: argparse.Namespace) -> load_chart.Footprint | None:
    given = {"--footprint": args.footprint, "--carrier-mass": args.carrier_mass,
             "--carrier-com": args.carrier_com}
    if all(v is None for v in given.values()):
        return None
    missing = [k for k, v in given.items() if v is None]
    if missing:
        raise SpecError(missing[0], None, "--footprint, --carrier-mass and --carrier-com "
                        "together (the tipping check needs all three)")
    return load_chart.Footprint(np.array(args.footprint, dtype=float), args.carrier_mass,
                                np.array(args.carrier_com, dtype=float))


def default_ranges(robot: HybridRobot, fix: dict[str, float]
                   ) -> tuple[tuple[float, float], tuple[float, float]]:
    """(r0, r1), (h0, h1) [m]: the outreach and height of the tool points of a workspace
    sweep (``DEFAULT_POINTS`` per free joint, the slew joint at 0)."""
    axis_point, slew = load_chart.slew_axis(robot)
    held = dict(fix)
    if slew is not None:
        held.setdefault(slew, 0.0)
    ws = workspace.compute_workspace(robot, DEFAULT_POINTS, held)
    tool = ws.tool[ws.reachable]
    if not len(tool):
        raise SpecError("--radius/--height", None, "explicit ranges: no point of the "
                        "workspace sweep closes")
    r = np.hypot(tool[:, 0] - axis_point[0], tool[:, 1] - axis_point[1])
    return (float(r.min()), float(r.max())), (float(tool[:, 2].min()), float(tool[:, 2].max()))


def run(args: argparse.Namespace) -> int:
    """Compute the load chart into ``args.out`` and print its summary as JSON; returns 0."""
    load_chart.require_matplotlib()  # the figure: fail now, not after the computing
    out = check_output_dir(args.out, load_chart.OUTPUT_FILES, force=args.force)
    footprint = _footprint(args)
    fix = unique_fix(args.fix)
    if not check_number(args.safety, "--safety") >= 1.0:  # before the robot is built
        raise SpecError("--safety", args.safety, "a factor of at least 1 [-]")
    for name, given in (("--radius", args.radius), ("--height", args.height)):
        if given is not None and given[2] > load_chart.MAX_CHART_POINTS:
            raise SpecError(name, given[2], f"at most {load_chart.MAX_CHART_POINTS:,} points")
    n_r = DEFAULT_POINTS if args.radius is None else args.radius[2]
    n_h = DEFAULT_POINTS if args.height is None else args.height[2]
    if n_r * n_h > load_chart.MAX_CHART_POINTS:  # before the robot is built
        raise SpecError("--radius/--height", f"{n_r} x {n_h} points",
                        f"at most {load_chart.MAX_CHART_POINTS:,} grid points")
    robot = load_robot(args)
    check_fix_units(robot, fix)
    if args.radius is None or args.height is None:
        r_rng, h_rng = default_ranges(robot, fix)
    radius = np.linspace(*args.radius) if args.radius is not None else \
        np.linspace(r_rng[0], r_rng[1], n_r)
    height = np.linspace(*args.height) if args.height is not None else \
        np.linspace(h_rng[0], h_rng[1], n_h)
    bar = ProgressBar(radius.size * height.size, "load chart",
                      enabled=False if args.quiet else None)
    chart = load_chart.compute_load_chart(robot, radius, height, fix=fix, footprint=footprint,
                                          safety=args.safety, progress=bar)
    bar.close()
    units = {u: "m" if robot.joint_types[u] == "prismatic" else "rad" for u in robot.u_names}
    load_chart.write_load_chart(chart, out, units, name=robot.name, inputs=(args.robot,),
                                force=args.force)
    if chart.axis_tilt is not None and chart.axis_tilt > TILT_NOTE:
        print(f"note: the slew axis (joint {robot.model.names[1]!r}) is "
              f"{np.degrees(chart.axis_tilt):.3g} deg from the vertical: outreach is measured "
              "from the vertical through its point, height as world z", file=sys.stderr)
    print(json.dumps({"robot": robot.name, **chart.summary()}, indent=2))
    return EXIT_OK
