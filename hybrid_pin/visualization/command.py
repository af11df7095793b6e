"""The ``hybrid-pin view`` command: its arguments and its run (HTML, screenshot or live viewer).

``hybrid-pin view ROBOT ...`` and ``python -m hybrid_pin.visualization ROBOT ...`` run
:func:`run_view` on the arguments of :func:`add_view_arguments`: with ``--html`` or
``--screenshot`` the scene is exported without a server; otherwise a
:class:`~hybrid_pin.visualization.server.LoopbackMeshcatServer` serves it until Ctrl-C or
SIGTERM.

Before drawing, it prints each loop's branch (assembly mode) at the first frame shown and where
its sign came from, in the words of ``hybrid-pin check``
(:func:`~hybrid_pin.branch_hint.describe_branches`). ``--branches`` (a still pose only) also
draws, per loop, the state with that loop's branch flipped at the same u as a translucent ghost
under ``/meshcat/ghost_<loop>``; a mirror that does not close there is printed, not drawn.
"""

from __future__ import annotations

import argparse
import signal
import sys
import tempfile
import threading
import time
import webbrowser
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin._files import check_targets
from hybrid_pin.branch_hint import describe_branches, solve_mirror_branches
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.poses import parse_point, parse_pose_text, tool_to_u
from hybrid_pin.robot import HybridRobot, load, parse_assembly_mode_options
from hybrid_pin.visualization.camera import parse_camera
from hybrid_pin.visualization.motion import (
    SWEEP_DURATION,
    compute_default_u,
    compute_sweep,
    load_trajectory_csv,
    parse_pose,
)
from hybrid_pin.visualization.scene import GHOST_PREFIX, build_scene, draw_robot
from hybrid_pin.visualization.screenshot import write_screenshot
from hybrid_pin.visualization.server import LoopbackMeshcatServer, close_client

__all__ = ["add_view_arguments", "run_view", "main"]


def add_view_arguments(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the arguments of ``hybrid-pin view`` to ``parser`` (and return it)."""
    parser.add_argument("robot", help="arm description (.yaml) or generated URDF (.urdf)")
    parser.add_argument("--assembly-mode", action="append", metavar="LOOP=±1", dest="assembly_mode",
                        help="the branch (+1 or -1) of a loop (repeatable; needed for a URDF+ "
                             "loop at a dead centre at the file's zero configuration)")
    motion = parser.add_mutually_exclusive_group()
    motion.add_argument("--trajectory", metavar="CSV",
                        help="play a trajectory: CSV with a column t [s] and one column per "
                             "actuated joint (e.g. kinematics.csv)")
    motion.add_argument("--sweep", metavar="JOINT",
                        help="animate one actuated joint across its closable range, the others "
                             "held at --pose")
    parser.add_argument("--pose", metavar="U1,U2,...",
                        help="actuated values [rad or m] in the robot's u order, or JOINT=VALUE,"
                             "... of any joints with units, e.g. q2=45deg,boom_stroke=620mm "
                             "(default: strokes mid-range, angles 0)")
    parser.add_argument("--tool", metavar="X,Y,Z",
                        help="put the end effector at this point [m, world] (inverse "
                             "kinematics; --pose JOINT=VALUE items are held)")
    parser.add_argument("--branches", action="store_true",
                        help="also draw, for each loop, the mirror branch (that loop's "
                             "assembly mode flipped, the others kept) at the same pose as a "
                             "translucent ghost; a still pose only")
    parser.add_argument("--html", metavar="OUT.html",
                        help="write a self-contained HTML scene (no server) instead of serving")
    parser.add_argument("--screenshot", metavar="OUT.png",
                        help="render the scene to PNG with headless Chromium (8 s of page time); "
                             "no server")
    parser.add_argument("--camera", metavar="X,Y,Z",
                        help="camera position in world coordinates [m], looking at the origin "
                             "(default: fitted so that the whole robot and its motion are in "
                             "view; write --camera=-1,2,3 when X is negative)")
    parser.add_argument("--port", type=_port, default=None,
                        help="port of the viewer's web page on 127.0.0.1, 1-65535 or 0 for any "
                             "free port (the URL printed has the real one; default: 7000 or the "
                             "next free one)")
    parser.add_argument("--no-browser", action="store_true",
                        help="do not open a browser on the viewer's page")
    parser.add_argument("--force", action="store_true",
                        help="let --html/--screenshot overwrite a file hybrid_pin did not write "
                             "(never an input)")
    return parser


def _port(text: str) -> int:
    """argparse type of ``--port``: an integer in [0, 65535]."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a port number, got {text!r}") from None
    if not 0 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a port is in [0, 65535], got {value}")
    return value


def _motion(args: argparse.Namespace,
            robot: HybridRobot) -> tuple[np.ndarray | None, np.ndarray]:
    """(times or None, configurations) that the arguments ask for."""
    tool = getattr(args, "tool", None)
    if args.trajectory and (args.pose or tool):
        raise HybridPinError(f"{'--tool' if tool else '--pose'} and --trajectory exclude each "
                             "other")
    if args.trajectory:
        t, U = load_trajectory_csv(args.trajectory, robot)
        return t, robot.assemble_trajectory(U)
    if tool:
        held = parse_pose_text(robot, args.pose) if args.pose else {}
        start = robot.assemble(compute_default_u(robot))
        u = tool_to_u(robot, parse_point(tool), guess=start, fix=held).u
    else:
        u = parse_pose(args.pose, robot) if args.pose else compute_default_u(robot)
    if args.sweep:
        U, S = compute_sweep(robot, args.sweep, u)
        return np.linspace(0.0, 2.0 * SWEEP_DURATION, S.shape[0]), S
    return None, robot.assemble(u)[None, :]


def _branches(args: argparse.Namespace, robot: HybridRobot,
              s: np.ndarray) -> dict[str, np.ndarray]:
    """Print each loop's shown branch; with ``--branches`` the mirror states that close."""
    for name, text in describe_branches(robot, s).items():
        print(f"loop {name}: shown {text}")
    if not getattr(args, "branches", False):
        return {}
    if args.trajectory or args.sweep:
        raise HybridPinError("--branches draws a still pose: it excludes --trajectory and "
                             "--sweep")
    ghosts: dict[str, np.ndarray] = {}
    for name, mirror in solve_mirror_branches(robot, s).items():
        if mirror.s is None:
            print(f"loop {name}: mirror branch {mirror.mode:+d} does not close at this pose "
                  f"(not drawn): {mirror.error}")
            continue
        ghosts[name] = mirror.s
        print(f"loop {name}: mirror branch {mirror.mode:+d} closes at this pose (residual "
              f"{mirror.residual:.2g}), drawn translucent as {GHOST_PREFIX}{name}")
    return ghosts


def run_view(args: argparse.Namespace) -> int:
    """Run ``hybrid-pin view``: export HTML (``--html``) or serve a live viewer until Ctrl-C."""
    force = bool(getattr(args, "force", False))
    inputs = [p for p in (args.robot, args.trajectory) if p]
    try:
        if args.html and args.screenshot and Path(args.html) == Path(args.screenshot):
            raise HybridPinError("--html and --screenshot name the same file")
        check_targets([args.html, args.screenshot], inputs=inputs, force=force)
        camera = parse_camera(args.camera) if getattr(args, "camera", None) else None
        modes = parse_assembly_mode_options(getattr(args, "assembly_mode", None))
        robot = load(args.robot) if modes is None else load(args.robot, modes)
        times, S = _motion(args, robot)
        ghosts = _branches(args, robot, S[0])
        if args.html or args.screenshot:
            scene = build_scene(robot, times=times, configurations=S, camera=camera,
                                ghosts=ghosts)
            frames = f"{S.shape[0]} frame{'s' if S.shape[0] > 1 else ''}"
            with tempfile.TemporaryDirectory(prefix="hybrid_pin_view_") as tmp:
                out = scene.write_html(args.html or Path(tmp) / "scene.html", inputs=inputs,
                                       force=force)
                if args.html:
                    print(f"wrote {out} ({frames})")
                if args.screenshot:
                    shot = write_screenshot(out, args.screenshot, inputs=inputs, force=force)
                    print(f"wrote {shot}")
            return 0
        server = LoopbackMeshcatServer(port=args.port)
    except (HybridPinError, OSError, UnicodeError) as exc:
        print(f"hybrid-pin view: error: {type(exc).__name__}: {' '.join(str(exc).split())}",
              file=sys.stderr)
        return 2
    vis = None
    restore = _stop_on_sigterm()
    try:
        vis = server.connect()
        draw_robot(vis, robot, S, times, camera, ghosts)
        print(f"meshcat viewer of {robot.name!r}: {server.web_url}  (Ctrl-C to stop)")
        if not args.no_browser:
            webbrowser.open(server.web_url, new=2)
        while server.running:
            time.sleep(0.2)
        return 1  # the server thread ended by itself
    except KeyboardInterrupt:
        print("stopping the viewer")
        return 0
    finally:
        restore()
        if vis is not None:
            close_client(vis)
        server.close()


def _stop_on_sigterm() -> Callable[[], Any]:
    """Make SIGTERM stop the viewer like Ctrl-C; returns a function restoring the handler."""
    if threading.current_thread() is not threading.main_thread():
        return lambda: None

    def interrupt(signum: int, frame: Any) -> None:
        raise KeyboardInterrupt

    previous = signal.signal(signal.SIGTERM, interrupt)
    return lambda: signal.signal(signal.SIGTERM, previous)


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m hybrid_pin.visualization ROBOT ...`` (same as ``hybrid-pin view``)."""
    parser = add_view_arguments(argparse.ArgumentParser(
        prog="hybrid-pin view", description="Look at a hybrid robot in meshcat."))
    return run_view(parser.parse_args(argv))
