"""What the viewer shows: a pose, a trajectory read from CSV, or a sweep of one joint.

Each function turns user input into actuated values u (and, for a sweep, the assembled
configurations s along it); :mod:`hybrid_pin.visualization.scene` draws them. Inputs from the
command line are checked and refused with errors that name the option and the joints.
"""

from __future__ import annotations

import logging
import math
from pathlib import Path

import numpy as np

from hybrid_pin._tables import MAX_CSV_BYTES, read_columns
from hybrid_pin.assembly import closable_stroke_range, swept_stroke_range
from hybrid_pin.exceptions import HybridPinError, MissingReferenceError, SpecError
from hybrid_pin.poses import default_u, parse_pose_text, pose_to_u
from hybrid_pin.robot import HybridRobot

__all__ = [
    "SWEEP_SAMPLES",
    "SWEEP_DURATION",
    "MAX_TRAJECTORY_BYTES",
    "MAX_TRAJECTORY_ROWS",
    "load_trajectory_csv",
    "parse_pose",
    "compute_default_u",
    "compute_sweep",
]

log = logging.getLogger(__name__)

#: samples of a sweep from one end of the range to the other, and its duration [s]
SWEEP_SAMPLES = 81
#: duration of a sweep's animation [s]
SWEEP_DURATION = 4.0
#: largest trajectory CSV read by ``--trajectory`` [bytes] (a 15 s run at 1 kHz is ~2 MB)
MAX_TRAJECTORY_BYTES = MAX_CSV_BYTES
#: most samples of a trajectory shown (each is assembled and sent to the browser): 100 s at
#: 1 kHz
MAX_TRAJECTORY_ROWS = 100_000


def load_trajectory_csv(path: str | Path, robot: HybridRobot) -> tuple[np.ndarray, np.ndarray]:
    """Read a trajectory of u from a CSV with a column ``t`` [s] and one per actuated joint.

    Other columns (z, end-effector position, ...) are ignored; the actuated columns are named
    like ``robot.u_names`` (the ``kinematics.csv`` of ``hybrid-pin forging kinematics``). The
    file is read by the shared bounded CSV reader (:func:`hybrid_pin._tables.read_columns`: a
    regular file of at most :data:`MAX_TRAJECTORY_BYTES`, at most :data:`MAX_TRAJECTORY_ROWS`
    samples, every value a finite number).

    Returns:
        (t (N,) [s], U (N, n_u) [rad or m]).

    Raises:
        SpecError, InputLimitError: naming ``--trajectory``.
        MissingReferenceError: a column of ``t`` and ``robot.u_names`` is missing.
    """
    need = ["t", *robot.u_names]
    cols = read_columns(path, "--trajectory", need, max_rows=MAX_TRAJECTORY_ROWS,
                        ignore_others=True)
    missing = [c for c in need if c not in cols]
    if missing:
        raise MissingReferenceError("--trajectory column", missing[0], need, source=str(path))
    t = cols["t"]
    if np.any(np.diff(t) <= 0.0):
        raise SpecError("--trajectory column t", str(path), "strictly increasing times")
    return t - t[0], np.column_stack([cols[c] for c in robot.u_names])


def parse_pose(text: str, robot: HybridRobot) -> np.ndarray:
    """The actuated values u [rad or m] of ``--pose``: one value per actuated joint in
    ``robot.u_names`` order, or ``JOINT=VALUE,...`` of any tree joints (``q2=45deg``, the
    joints not given from :func:`compute_default_u`), units allowed
    (:func:`hybrid_pin.poses.parse_pose_text`, converted by :func:`hybrid_pin.poses.pose_to_u`).

    Raises:
        SpecError: a bad value or joint, the wrong count (naming the option and the joints);
            the errors of :func:`hybrid_pin.poses.pose_to_u`.
    """
    values = parse_pose_text(robot, text, "--pose")
    if set(values) == set(robot.u_names):
        return np.array([values[n] for n in robot.u_names])
    return pose_to_u(robot, values, guess=robot.assemble(compute_default_u(robot))).u


def compute_default_u(robot: HybridRobot) -> np.ndarray:
    """A pose to show when none is given: prismatic joints mid-stroke, revolute joints at 0.

    Both clipped to the joint limits [rad or m] (:func:`hybrid_pin.poses.default_u`).
    """
    return default_u(robot)


def compute_sweep(robot: HybridRobot, joint: str, u_held: np.ndarray,
                  samples: int = SWEEP_SAMPLES) -> tuple[np.ndarray, np.ndarray]:
    """Move one actuated joint across the range where the loops close, the others held.

    The range is the joint's limits, intersected for a cylinder stroke with
    :func:`hybrid_pin.assembly.closable_stroke_range` at the held pose
    (:func:`~hybrid_pin.assembly.swept_stroke_range`: an end of it just short, a dead centre);
    from the held value the sweep walks to either end on a grid of ``samples`` points and stops
    where assembly fails
    (dead centre, mirror branch, no closure). The result goes from the low end to the high end
    and back.

    Returns:
        (U (N, n_u) [rad or m], S (N, nq) assembled configurations).

    Raises:
        HybridPinError: ``joint`` is not actuated (listing the actuated joints).
        LoopClosureError, AssemblyModeError: the held pose itself cannot be assembled.
    """
    if joint not in robot.u_names:
        raise HybridPinError(f"--sweep {joint!r}: not an actuated joint; actuated joints: "
                             f"{list(robot.u_names)}")
    k = robot.u_names.index(joint)
    iq = int(robot.u_idx[k])
    u_held = np.asarray(u_held, dtype=float)
    s_held = robot.assemble(u_held)
    lo = float(robot.model.lowerPositionLimit[iq])
    hi = float(robot.model.upperPositionLimit[iq])
    if not (np.isfinite(lo) and np.isfinite(hi)):
        lo, hi = u_held[k] - math.pi, u_held[k] + math.pi
    for lp in robot.loops:
        if lp.prismatic_pred == iq:
            rng = closable_stroke_range(robot, lp, s_held)
            if rng is not None:
                lo, hi = swept_stroke_range(lo, hi, (rng[1], rng[2]))
    grid = np.linspace(lo, hi, samples)
    start = int(np.clip(np.searchsorted(grid, u_held[k]), 0, samples - 1))
    found: dict[int, np.ndarray] = {}
    for direction in (+1, -1):
        prev = s_held
        i = start if direction > 0 else start - 1
        while 0 <= i < samples:
            u = u_held.copy()
            u[k] = grid[i]
            try:
                prev = robot.assemble(u, prev)
            except HybridPinError as exc:
                log.info("sweep of %s stops at %.6g: %s", joint, grid[i], exc)
                break
            found[i] = prev
            i += direction
    if len(found) < 2:
        raise HybridPinError(f"--sweep {joint!r}: the loops close nowhere in [{lo:.6g}, "
                             f"{hi:.6g}] near the held pose u={u_held.tolist()}")
    idx = sorted(found)
    order = idx + idx[-2::-1]
    U = np.tile(u_held, (len(order), 1))
    U[:, k] = grid[order]
    S = np.array([found[i] for i in order])
    return U, S
