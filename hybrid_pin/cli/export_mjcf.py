"""``hybrid-pin export-mjcf ROBOT -o OUT.xml [--force]``: the robot as a MuJoCo model (MJCF).

The model is :func:`hybrid_pin.mjcf.build_mjcf` of the robot, with its keyframe at the reference
configuration of ``hybrid-pin check`` (mid-range u, assembled). When MuJoCo is installed (the
``[mujoco]`` extra) the text is compiled and run through ``mj_forward`` at the keyframe before
it is written, and any MuJoCo warning refuses it; without MuJoCo the file is written unchecked
(said on the log).
"""

from __future__ import annotations

import argparse
import logging
from pathlib import Path
from typing import Any

from hybrid_pin import robot as robot_api
from hybrid_pin._files import check_targets, write_text
from hybrid_pin.cli.check import add_assembly_mode_argument, reference_configuration
from hybrid_pin.exceptions import HybridPinError, MissingDependencyError
from hybrid_pin.mjcf import build_mjcf, compile_mjcf, visuals_from_spec, visuals_from_urdf
from hybrid_pin.spec import load_spec

__all__ = ["HELP", "add_arguments", "mjcf_for", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "write the robot as a MuJoCo model (MJCF) with its loops as site-based equalities"
LOGGER = logging.getLogger(__name__)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``export-mjcf``."""
    parser.add_argument("robot", help="arm description (.yaml) or generated URDF (.urdf)")
    parser.add_argument("-o", "--output", type=Path,
                        help="output MJCF file (default: ROBOT with .xml)")
    parser.add_argument("--force", action="store_true",
                        help="overwrite an existing file that hybrid_pin did not write "
                             "(never an input)")
    parser.add_argument("--no-check", action="store_true",
                        help="do not compile the model in MuJoCo before writing it")
    add_assembly_mode_argument(parser)


def mjcf_for(robot_path: str | Path, assembly_modes: dict[str, int] | None = None
             ) -> tuple[Any, str]:
    """Load a robot and export it: ``(robot, MJCF text)``.

    Visual shapes come from the description (``.yaml``) or from the URDF's ``<visual>``
    elements (``.urdf``, the text the loader read bounded: the file is read once).
    ``assembly_modes`` (``{loop: ±1}``) as for :func:`hybrid_pin.load`.

    Raises:
        HybridPinError: the robot cannot be loaded, or no reference configuration closes its
            loops (the keyframe must be assembled).
    """

    path = Path(robot_path)
    if path.suffix in (".yaml", ".yml") and not assembly_modes:
        spec = load_spec(path)
        robot = robot_api.build_robot(spec)
        visuals = visuals_from_spec(spec)
    elif path.suffix in (".yaml", ".yml"):
        robot = robot_api.load(path, assembly_modes)
        assert robot.spec is not None  # (built from the description)
        visuals = visuals_from_spec(robot.spec)
    else:
        robot = robot_api.load(path) if not assembly_modes else \
            robot_api.load(path, assembly_modes)
        visuals = visuals_from_urdf(robot.urdf_text or "")
    s, assembled = reference_configuration(robot)
    if not assembled:
        raise HybridPinError(f"{path}: no reference configuration closes every loop, so the "
                             "MJCF keyframe cannot be assembled (hybrid-pin check explains)")
    return robot, build_mjcf(robot, s, visuals=visuals, source_name=path.name)


def run(args: argparse.Namespace) -> int:
    """Export, check in MuJoCo when installed, write atomically; returns 0."""

    out = args.output or Path(args.robot).with_suffix(".xml")
    check_targets([out], inputs=[args.robot], force=args.force)
    _, text = mjcf_for(args.robot, robot_api.parse_assembly_mode_options(
        getattr(args, "assembly_mode", None)))
    if not args.no_check:
        try:
            model, _, warnings = compile_mjcf(text)
        except MissingDependencyError as exc:
            LOGGER.warning("not compiled in MuJoCo: %s", exc)
        else:
            if warnings:
                raise HybridPinError("MuJoCo compiled the model with warnings: "
                                     + "; ".join(warnings))
            LOGGER.info("compiled in MuJoCo: nq=%d, %d equalities, no warnings", model.nq,
                        model.neq)
    write_text(out, text, inputs=[args.robot], force=args.force)
    print(f"wrote {out}")
    return 0
