"""``hybrid-pin workspace ROBOT [--grid N] [--fix JOINT=VALUE ...] --out DIR``: a workspace map.

Runs :func:`hybrid_pin.workspace.compute_workspace` on any description (YAML or generated
URDF) and writes ``workspace.csv`` (u, tool point, σ_min(J_z), transmission angle per loop),
``workspace.json`` (the summary, also printed) and ``workspace.png`` into ``--out``. The
output folder and matplotlib are checked before the computing; the progress bar is on stderr
where stderr is a terminal. ``--grid`` is bounded by the points it asks for
(:data:`hybrid_pin.workspace.MAX_GRID_POINTS`) and each ``--fix`` value by its joint's limits
(a revolute value beyond a turn first, with a degrees hint: :func:`hybrid_pin.spec.units.check_angle`),
before any grid point is built; a joint fixed twice is refused.
"""

from __future__ import annotations

import argparse
import json
import math

from hybrid_pin import workspace
from hybrid_pin._files import check_output_dir
from hybrid_pin._progress import ProgressBar
from hybrid_pin.cli.check import add_assembly_mode_argument, load_robot
from hybrid_pin.cli.forging import samples_argument
from hybrid_pin.cli.options import add_output_dir_arguments
from hybrid_pin.exceptions import SpecError
from hybrid_pin.poses import parse_assignment, parse_value
from hybrid_pin.spec.units import check_angle

__all__ = ["DEFAULT_GRID", "HELP", "add_arguments", "check_fix_units", "fix_argument", "run",
           "unique_fix"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "map the workspace: tool points, dead-centre margin and transmission angles over a grid"
DEFAULT_GRID = 11  #: points per swept actuated joint


def fix_argument(text: str) -> tuple[str, float]:
    """argparse type of ``--fix``: ``JOINT=VALUE`` with VALUE in rad or m, or with a unit
    (``q1=30deg``, ``boom_stroke=300mm``; :func:`hybrid_pin.poses.parse_assignment`): the
    value is a :class:`~hybrid_pin.poses.Quantity` in SI that keeps the unit written."""
    try:
        return parse_assignment(text, "--fix", limit=math.inf)  # (bounded by the limits)
    except SpecError as exc:
        raise argparse.ArgumentTypeError(f"expected JOINT=VALUE with a finite number and an "
                                         f"optional unit: {exc}") from None


def unique_fix(items: list[tuple[str, float]]) -> dict[str, float]:
    """The ``--fix`` items as ``{joint: value}``; a joint fixed twice is refused (SpecError):
    ``--fix q1=0 --fix q1=1``, which one was meant?"""
    fix = dict(items)
    if len(fix) != len(items):
        names = [name for name, _ in items]
        raise SpecError("--fix", sorted({n for n in names if names.count(n) > 1}),
                        "each joint fixed once")
    return fix


def check_fix_units(robot, fix: dict[str, float]) -> None:
    """Each ``--fix`` value's unit fits its joint (620mm is no angle), and a bare revolute value
    beyond a turn is refused with a degrees hint (before its limits are checked; a value
    written with its unit is left to the limits)."""
    for name, value in fix.items():
        if name in robot.joint_types:
            parse_value(value, joint_type=robot.joint_types[name], field=f"--fix {name}")
        if robot.joint_types.get(name) == "revolute" and getattr(value, "unit", None) is None:
            check_angle(value, f"--fix {name}")  # (400deg is no typo for rad: its limits say)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``workspace``."""
    parser.add_argument("robot", help="description: SPEC.yaml or a generated URDF")
    add_assembly_mode_argument(parser)
    parser.add_argument("--grid", type=samples_argument, default=DEFAULT_GRID,
                        help=f"points per swept actuated joint, at least 2 (default "
                             f"{DEFAULT_GRID})")
    parser.add_argument("--fix", type=fix_argument, action="append", default=[],
                        metavar="JOINT=VALUE",
                        help="hold an actuated joint at VALUE [rad or m, or with a unit: "
                             "30deg, 300mm] (repeatable)")
    add_output_dir_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Map the workspace into ``args.out`` and print the summary as JSON; returns 0."""
    workspace.require_matplotlib()  # the figure: fail now, not after the computing
    out = check_output_dir(args.out, workspace.OUTPUT_FILES, force=args.force)
    robot = load_robot(args)  # with --assembly-mode
    fix = unique_fix(args.fix)
    check_fix_units(robot, fix)
    values = workspace.compute_sweep_ranges(robot, args.grid, fix)  # bad --fix: fail now
    total = 1
    for v in values.values():
        total *= len(v)
    bar = ProgressBar(total, "assembling the grid", enabled=False if args.quiet else None)
    result = workspace.compute_workspace(robot, args.grid, fix, progress=bar)
    bar.close()
    workspace.write_workspace(result, out, name=robot.name, inputs=(args.robot,),
                              force=args.force)
    print(json.dumps(result.summary(), indent=2))
    return 0
