"""``hybrid-pin generate SPEC.yaml -o OUT.urdf``: write OUT.urdf.xacro and OUT.urdf."""

from __future__ import annotations

import argparse
from pathlib import Path

from hybrid_pin import robot as robot_api
from hybrid_pin.description.xacro_gen import write_urdf
from hybrid_pin.spec import load_spec

__all__ = ["HELP", "add_arguments", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "write the xacro instance and the URDF of a description"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``generate``."""
    parser.add_argument("spec", help="arm description (.yaml)")
    parser.add_argument("-o", "--output", type=Path,
                        help="output URDF (default: SPEC with .urdf)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite existing files that hybrid_pin did not write "
                             "(never an input)")
    parser.add_argument("--cut-frames", action="store_true",
                        help="add fixed links closing_<loop>_1/_2 at the two closure points of "
                             "each loop (the frames placo and loop-aware IK tools close; "
                             "hybrid_pin's reader ignores them)")


def run(args: argparse.Namespace) -> int:
    """Write the instance and the URDF (atomically, never over an input); returns 0.

    With ``--cut-frames`` the robot is built first: a planar loop whose successor point lies
    along the pin from the predecessor's is closed by the model at the point moved onto the
    predecessor's plane (``check`` prints it), and ``closing_<loop>_2`` is written there
    (:func:`hybrid_pin.robot.successor_cut_points`), so that the two cut frames coincide.
    """
    spec = load_spec(args.spec)
    robot = None
    if args.cut_frames or any(lp.assembly_hint is not None for lp in spec.loops):
        robot = robot_api.build_robot(spec)
        derived = robot.spec  # the hinted signs, derived on the model
        assert derived is not None  # a robot built from a description keeps it
        spec = derived
    moved = robot_api.successor_cut_points(
        robot, {lp.name: lp.successor for lp in spec.loops}) if args.cut_frames and robot else {}
    out = args.output or Path(args.spec).with_suffix(".urdf")
    if out.name.endswith(".urdf.xacro"):  # -o the instance: write it and the URDF beside it
        out = out.with_suffix("")
    urdf, inst = write_urdf(spec, out, source_name=Path(args.spec).name, inputs=[args.spec],
                            force=args.force, cut_frames=args.cut_frames,
                            successor_points=moved)
    print(f"wrote {inst}\nwrote {urdf}")
    for name in moved:
        offset = robot.loop(name).pin_offset if robot is not None else 0.0
        print(f"loop {name}: closing_{name}_2 is written where the model closes the loop, "
              f"{abs(offset):.6g} m along the pin from the description's successor point "
              "(onto closing_1's plane: the same pin)")
    return 0
