"""The paper's dynamic experiment on the forging robot (Chu et al. 2020, Section 4, Fig. 10).

Input: :func:`hybrid_pin.paper.robot.paper_input` (q1 = q4 = π t / 15 [rad],
q12 = 0.1 + 0.01 t [m], q22 = 0.15 + 0.005 t [m], t ∈ [0, 15] s; q4 is a low-confidence
reading, robots/forging/README.md, "Trajectory readings").

The actuator forces τ_u = [τ1, F12, F22, τ4] come from the minimal-form inverse dynamics
(:class:`hybrid_pin.reduction.ReducedDynamics`, paper Eq. 17), the pin forces of the four loops
from the multipliers of Eq. (10) (:meth:`~hybrid_pin.reduction.ReducedDynamics.reaction_forces`).

Files written by :func:`run_dynamics`:

* ``dynamics.csv``: header ``t,q1,q12,q22,q4,dq1,dq12,dq22,dq4,ddq1,ddq12,ddq22,ddq4,tau1,F12,
  F22,tau4`` then, per loop, ``lambda_<loop>_x,lambda_<loop>_y`` (and ``lambda_<loop>_mz`` for a
  ``6d`` closure). SI units: t [s]; q1, q4 [rad], q12, q22 [m] and their rates; τ1, τ4 [N·m];
  F12, F22 [N]; λ [N] ([N·m] for ``_mz``). The λ columns are the force of the cut pin on the
  loop's **successor** side, in the closure frame C (predecessor side), along the loop's
  in-plane axes: ``_x`` along e1, ``_y`` along e2, where (e1, e2, n) is right-handed and n is
  the pin axis (``loop.rows``). For the forging robot n = -y_C, e1 = +z_C, e2 = -x_C, with C
  the frame of the rod tip (θ1: on l12, θ2: on l22; x along the rod, pointing out of the
  barrel) and of the link tips of l31 (θ3) and l41 (θ4). The successors are l2, l3, l32, l42.
* ``fig10.png``: (a) F12, F22 [N] and (b) τ1, τ4 [N·m] over t [s].
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from pathlib import Path

import numpy as np

from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin.paper.kinematics import csv_text
from hybrid_pin.paper.plots import figure_fig10, require_matplotlib
from hybrid_pin.paper.robot import FORGING_U_NAMES, T_END, load_forging, paper_input
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.robot import HybridRobot

__all__ = ["DYNAMICS_FILES", "DYNAMICS_HEADER", "reaction_columns", "run_dynamics"]

#: the files :func:`run_dynamics` writes into its folder (checked before the computing)
DYNAMICS_FILES = ("dynamics.csv", "fig10.png")

log = logging.getLogger(__name__)

#: the u/τ_u part of the CSV header (the reaction-force columns follow)
DYNAMICS_HEADER = ("t", "q1", "q12", "q22", "q4", "dq1", "dq12", "dq22", "dq4",
                   "ddq1", "ddq12", "ddq22", "ddq4", "tau1", "F12", "F22", "tau4")


def reaction_columns(robot: HybridRobot) -> list[str]:
    """CSV column names of the reaction forces, loop by loop (see the module docstring)."""
    cols = []
    for lp in robot.loops:
        if lp.rank == 2:
            suffixes = ["x", "y"]
        elif lp.rank == 3 and lp.kind == "6d":
            suffixes = ["x", "y", "mz"]
        elif lp.rank == 3:
            suffixes = ["x", "y", "z"]
        else:
            suffixes = ["x", "y", "z", "mx", "my", "mz"]
        cols += [f"lambda_{lp.name}_{sfx}" for sfx in suffixes]
    return cols


def run_dynamics(out_dir: Path, t_end: float = T_END, n_samples: int = 1501,
                 progress: Callable[[int], None] | None = None,
                 robot: HybridRobot | None = None, force: bool = False) -> dict:
    """Compute Fig. 10 (actuator forces along the paper's input) and write CSV and PNG.

    Args:
        out_dir: directory for ``dynamics.csv`` and ``fig10.png`` (created if missing).
        t_end: duration [s].
        n_samples: number of samples on [0, t_end] (1501: every 10 ms).
        progress: called with k in [0, 2 n_samples) after each inverse-dynamics sample and
            then each reaction-force sample.
        robot: the forging robot (the shipped description, :func:`load_forging`, if None).
        force: write into a folder that holds files hybrid_pin did not write (see
            :func:`hybrid_pin.paper.kinematics.run_kinematics`; both files are written
            atomically at the end and recorded in the folder's manifest).

    Returns:
        Summary: ``max_abs`` (max |·| of tau1, F12, F22, tau4 and of every λ column), ``csv``
        and ``png`` paths, ``n_samples``, ``t_end``.

    Raises:
        MissingDependencyError: matplotlib is not installed (the ``[plots]`` extra).
    """
    if isinstance(n_samples, bool) or int(n_samples) != n_samples or n_samples < 2:
        raise ValueError(f"n_samples={n_samples!r}; need an integer of at least 2")
    require_matplotlib()
    out_dir = check_output_dir(out_dir, DYNAMICS_FILES, force=force)
    robot = load_forging() if robot is None else robot
    if tuple(robot.u_names) != FORGING_U_NAMES:
        raise ValueError(f"run_dynamics needs the forging robot with u = {list(FORGING_U_NAMES)}; "
                         f"got {list(robot.u_names)}")
    t = np.linspace(0.0, t_end, n_samples)
    U, dU, ddU = paper_input(t)
    rd = ReducedDynamics(robot)
    tau, S = rd.inverse_dynamics_trajectory(U, dU, ddU, progress=progress)
    lam_cols = reaction_columns(robot)
    lam = np.empty((n_samples, len(lam_cols)))
    for k in range(n_samples):
        ds = robot.velocity(S[k], dU[k])
        forces = rd.reaction_forces(S[k], ds, ddU[k])
        lam[k] = np.concatenate([forces[lp.name] for lp in robot.loops])
        if progress is not None:
            progress(n_samples + k)
    table = np.column_stack([t, U, dU, ddU, tau, lam])
    header = list(DYNAMICS_HEADER) + lam_cols
    csv_path, png_path = (out_dir / n for n in DYNAMICS_FILES)
    write_files({csv_path: csv_text(header, table), png_path: figure_fig10(t, tau)},
                force=force, manifest=True)
    max_abs = {name: float(np.max(np.abs(col)))
               for name, col in zip(header[13:], table[:, 13:].T, strict=True)}
    log.info("Fig. 10: max |tau1| %.1f N·m, |F12| %.1f N, |F22| %.1f N, |tau4| %.2f N·m",
             max_abs["tau1"], max_abs["F12"], max_abs["F22"], max_abs["tau4"])
    return {"max_abs": max_abs, "csv": csv_path, "png": png_path, "n_samples": n_samples,
            "t_end": float(t_end)}
