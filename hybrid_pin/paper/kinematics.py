"""The paper's kinematic experiment on the forging robot (Chu et al. 2020, Section 4, Figs. 8-9).

Step 1 assembles the loops along the input u(t) (:func:`hybrid_pin.paper.robot.kinematic_input`)
and records the end effector E(t) in the world frame (Fig. 8). Step 2 runs inverse kinematics
back from E(t) to the actuated joints q1, q12, q22 (Fig. 9), warm-started along the path.

Files written by :func:`run_kinematics` (atomically, together, recorded in the folder's
manifest, see :mod:`hybrid_pin._files`):

* ``kinematics.csv``: ``t`` [s], the twelve joint coordinates of :data:`KINEMATICS_HEADER`
  [rad, m] and ``xE, yE, zE`` [m];
* ``inverse_kinematics.csv``: ``t``, the recovered ``q1, q12, q22`` and their errors;
* ``fig8.png``, ``fig9.png`` (:mod:`hybrid_pin.paper.plots`).
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin._tables import csv_text
from hybrid_pin.assembly import compute_assembly_modes, solve_assembly_trajectory
from hybrid_pin.kinematics import solve_inverse_kinematics
from hybrid_pin.paper.plots import figure_fig8, figure_fig9, require_matplotlib
from hybrid_pin.paper.robot import T_END, kinematic_input, load_forging

__all__ = ["IK_START_OFFSET", "KINEMATICS_FILES", "KINEMATICS_HEADER", "csv_text",
           "run_kinematics"]

#: the files :func:`run_kinematics` writes into its folder (checked before the computing)
KINEMATICS_FILES = ("kinematics.csv", "inverse_kinematics.csv", "fig8.png", "fig9.png")

log = logging.getLogger(__name__)

#: columns of ``kinematics.csv``: t [s], u, then z and the end effector [m]
KINEMATICS_HEADER = ["t", "q1", "q12", "q22", "q4", "q2", "q3", "q11", "q21", "q31", "q32",
                     "q41", "q42", "xE", "yE", "zE"]
#: the inverse kinematics starts this far from the answer [rad, m, m, rad]
IK_START_OFFSET = (0.05, 0.02, -0.02, 0.0)

#: a progress factory: ``progress(label, total) -> callback(k)`` (the CLI's progress bar)
ProgressFactory = Callable[[str, int], Callable[[int], None]]


def _close(callback: Any) -> None:
    if callback is not None and hasattr(callback, "close"):
        callback.close()


def run_kinematics(out_dir: str | Path, n_samples: int = 151,
                   progress: ProgressFactory | None = None, force: bool = False) -> dict:
    """Reproduce Figs. 8-9: write kinematics.csv, inverse_kinematics.csv, fig8.png, fig9.png.

    The four files are written together at the end, atomically, and recorded in the folder's
    manifest (:mod:`hybrid_pin._files`), so a re-run into the same folder replaces them.

    Args:
        out_dir: output directory (created).
        n_samples: number of samples over [0, 15] s (at least 2).
        progress: optional factory ``progress(label, total) -> callback(k)`` (CLI progress bar).
        force: write into a folder that holds files hybrid_pin did not write (and replace
            them if their names collide).

    Returns:
        A summary: file paths, max IK error per joint, the assembly modes seen.

    Raises:
        OutputFileError: ``out_dir`` is a file, not writable, or holds foreign files.
        MissingDependencyError: matplotlib is not installed (the ``[plots]`` extra).
    """
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 2:
        raise ValueError(f"n_samples={n_samples!r}; need an integer of at least 2")
    require_matplotlib()
    out = check_output_dir(out_dir, KINEMATICS_FILES, force=force)
    robot = load_forging()
    t = np.linspace(0.0, T_END, n_samples)
    u, _, _ = kinematic_input(t)
    cb = progress("assembling", n_samples) if progress else None
    S = solve_assembly_trajectory(robot, u, progress=cb)
    _close(cb)
    modes: dict[str, set[int]] = {lp.name: set() for lp in robot.loops}
    E = np.empty((n_samples, 3))  # [m] end effector in the world frame
    for k, s in enumerate(S):
        E[k] = robot.frame_position(s)
        for name, m in compute_assembly_modes(robot, s).items():
            modes[name].add(m)
    names = list(robot.model.names[1:])
    col = {n: robot.model.joints[robot.model.getJointId(n)].idx_q for n in names}
    q_cols = np.stack([S[:, col[n]] for n in KINEMATICS_HEADER[1:13]], axis=1)
    kinematics_csv = csv_text(KINEMATICS_HEADER, np.column_stack([t, q_cols, E]))

    # step 2: inverse kinematics back from E(t), warm-started along the path
    cb = progress("inverse kinematics", n_samples) if progress else None
    rec = np.empty((n_samples, 4))
    u_guess = u[0] + np.array(IK_START_OFFSET)
    s_guess = None
    for k in range(n_samples):
        res = solve_inverse_kinematics(robot, E[k], u_guess, guess=s_guess)
        rec[k] = res.u
        u_guess, s_guess = res.u, res.s
        if cb is not None:
            cb(k)
    _close(cb)
    err = rec[:, :3] - u[:, :3]
    ik_csv = csv_text(["t", "q1", "q12", "q22", "err_q1", "err_q12", "err_q22"],
                      np.column_stack([t, rec[:, :3], err]))
    contents: tuple[bytes | str, ...] = (kinematics_csv, ik_csv, figure_fig8(t, E), figure_fig9(t, u, rec))
    write_files({out / n: c for n, c in zip(KINEMATICS_FILES, contents)}, force=force,
                manifest=True)
    summary = {
        "kinematics_csv": str(out / "kinematics.csv"),
        "inverse_kinematics_csv": str(out / "inverse_kinematics.csv"),
        "fig8": str(out / "fig8.png"),
        "fig9": str(out / "fig9.png"),
        "max_abs_ik_error": {n: float(np.max(np.abs(err[:, i])))
                             for i, n in enumerate(["q1", "q12", "q22"])},
        "assembly_modes": {k: sorted(v) for k, v in modes.items()},
        "E_range": {"min": E.min(axis=0).tolist(), "max": E.max(axis=0).tolist()},
    }
    log.info("forging kinematics: %s", summary)
    return summary
