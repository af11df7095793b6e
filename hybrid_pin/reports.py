"""Statics and dynamics reports from files: holding forces over poses, τ_u along a trajectory.

The library side of ``hybrid-pin statics`` and ``hybrid-pin dynamics`` (issue 14, items 2-3):
the pose and trajectory CSVs, the tool force as an :class:`~hybrid_pin.reduction.ExternalLoad`,
the differentiation of a sampled u, the reaction table and the CSV/JSON/PNG writers (numerics:
:mod:`hybrid_pin.statics`, :class:`~hybrid_pin.reduction.ReducedDynamics`).

Frames (the README's *Pin-force convention* and *Statics*):

* the tool force F [N] acts on the end-effector body at the end-effector frame's origin, in
  world axes (``reference="world"``); a payload is a point mass [kg] there;
* ``joint <name>`` columns: the wrench that tree joint passes from its parent body to its child
  body, in the joint's own frame, about the joint origin (``data.f`` of Pinocchio);
* ``pin <loop>`` columns: the wrench the cut pin exerts on its successor body, in the closure
  frame C of the predecessor side, about the cut point (its in-plane components are
  ``ReducedDynamics.reaction_forces``; the axial force is not determined and is written as 0).

Differentiation of u (when ``d_<joint>``/``dd_<joint>`` columns are not given): at every sample
a cubic polynomial in t is fitted by least squares to the :data:`DIFF_WINDOW` nearest samples
(fewer at the ends, the window shifted inwards) and differentiated there; exact for motions
that are cubic in t, O(h²) in ü otherwise. numpy only. Numbers are checked before any work
(:func:`check_time_column`, :func:`check_magnitudes`); a pose CSV holds at most
:data:`~hybrid_pin.workspace.MAX_GRID_POINTS` poses. A plotted force zero to round-off (1e-9 of
the largest) is drawn as 0 and labelled so. u (n_u,) [rad, m]; τ_u (n_u,) forces [N·m, N].
"""

from __future__ import annotations

import io
import json
import logging
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin._files import write_files
from hybrid_pin._tables import MAX_CSV_ROWS, csv_text
from hybrid_pin.exceptions import InputLimitError, SpecError
from hybrid_pin.poses import convert_pose_rows, read_pose_columns
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import MAX_MAGNITUDE
from hybrid_pin.statics import HoldingForces, compute_holding_forces, compute_joint_reactions, force_envelope
from hybrid_pin.workspace import (
    MAX_GRID_POINTS,
    UNREACHABLE_ERRORS,
    compute_workspace,
    require_matplotlib,
)

__all__ = ["DIFF_WINDOW", "DYNAMICS_FILES", "MAX_TIME", "STATICS_FILES", "MIN_RELATIVE_STEP",
           "MIN_TIME_STEP", "DynamicsReport", "StaticsReport", "build_tool_loads", "check_magnitudes",
           "check_time_column",
           "compute_dynamics_report", "compute_statics_report", "differentiate_samples",
           "grid_poses", "load_poses_csv", "load_trajectory_table", "reaction_header",
           "write_dynamics", "write_statics"]

logger = logging.getLogger(__name__)

#: the files :func:`write_statics` and :func:`write_dynamics` write (checked before computing)
STATICS_FILES = ("statics.csv", "envelope.json", "reactions.csv", "statics.png")
DYNAMICS_FILES = ("dynamics.csv", "dynamics.png")  #: the files of :func:`write_dynamics`

#: samples in each local cubic fit of the differentiation (module docstring)
DIFF_WINDOW = 5
#: largest |t| [s] (31 years), every number's bound (MAX_MAGNITUDE): t ~ 1.7e308 overflows
MAX_TIME = MAX_MAGNITUDE
#: smallest time step of a CSV or a simulation [s]: a cubic fit divides u by the step squared
#: (5e-324 s gives ü = inf); no arm's dynamics need a step below a nanosecond
MIN_TIME_STEP = 1e-9
#: smallest step per span of the column: below it a sample is a duplicate, not a sample rate
MIN_RELATIVE_STEP = 1e-9
FRAMES = {
    "tool_force": "world axes, at the end-effector frame origin, on the end-effector body",
    "joint": "wrench the joint passes from its parent body to its child body, joint frame, "
             "about the joint origin",
    "pin": "wrench of the cut pin on its successor body, closure frame C (predecessor side), "
           "about the cut point; axial force undetermined (0)",
}


def _unit(robot: HybridRobot, name: str) -> tuple[str, str]:
    """(unit of u, unit of τ) of an actuated joint."""
    return ("m", "N") if robot.joint_types[name] == "prismatic" else ("rad", "N*m")


def build_tool_loads(robot: HybridRobot, tool_force: Sequence[float] | None
                     ) -> list[ExternalLoad] | None:
    """The tool force (3,) [N] as an ExternalLoad at the end-effector frame, world axes."""
    if tool_force is None:
        return None
    fx, fy, fz = (float(f) for f in tool_force)
    return [ExternalLoad(frame=robot.ee_name, force=(fx, fy, fz), reference="world")]


def check_time_column(t: np.ndarray, field: str, source: str | None = None) -> np.ndarray:
    """``t`` (N,) [s], or a SpecError (InputLimitError for |t| > :data:`MAX_TIME`) naming
    ``field`` and the row: finite, strictly increasing, each step at least
    :data:`MIN_TIME_STEP` s and :data:`MIN_RELATIVE_STEP` of the span."""
    t = np.asarray(t, dtype=float).reshape(-1)
    check_magnitudes({"": t}, field, source, MAX_TIME, "s in magnitude (a finite time)")
    steps = np.diff(t)
    span = float(t[-1] - t[0]) if len(t) else 0.0
    smallest = max(MIN_TIME_STEP, MIN_RELATIVE_STEP * span)
    bad = np.flatnonzero(~(steps >= smallest))
    if bad.size:
        k = int(bad[0])
        raise SpecError(f"{field} row {k + 2}", float(t[k + 1]), f"strictly increasing times "
                        f"[s], each step at least {smallest:.3g} s ({MIN_TIME_STEP:g} s and "
                        f"{MIN_RELATIVE_STEP:g} of the span {span:.6g} s; the row before has "
                        f"{float(t[k]):.17g})", source=source)
    return t


def check_magnitudes(columns: dict[str, np.ndarray], field: str, source: str | None = None,
                     limit: float = MAX_MAGNITUDE, unit: str = "in magnitude") -> None:
    """InputLimitError naming ``field``, the row and the column (SpecError if not finite) of
    the first value of ``columns`` beyond ``limit`` in magnitude."""
    for name, values in columns.items():
        bad = np.flatnonzero(~(np.abs(values) <= limit))
        if bad.size:
            where = f"{field} row {int(bad[0]) + 1}" + (f" column {name}" if name else "")
            value = float(values[bad[0]])
            if not np.isfinite(value):
                raise SpecError(where, value, "a finite number", source=source)
            raise InputLimitError(where, value, f"{limit:g}", unit, source=source)


def load_poses_csv(path: str | Path, robot: HybridRobot
                   ) -> tuple[np.ndarray, np.ndarray | None]:
    """(U (N, n_u) [rad, m], their states (N, nq) or None) from a CSV of poses: a column per
    actuated joint, or any tree joints with units and the tool point
    (:mod:`hybrid_pin.poses.tables`); at most :data:`~hybrid_pin.workspace.MAX_GRID_POINTS`
    poses, |values| <= MAX_MAGNITUDE."""
    _, cols = read_pose_columns(path, robot, "--poses", max_rows=MAX_GRID_POINTS)
    check_magnitudes(cols, "--poses", str(path))
    return convert_pose_rows(robot, cols, "--poses", str(path))


def load_trajectory_table(path: str | Path, robot: HybridRobot, field: str = "--trajectory",
                          max_rows: int = MAX_CSV_ROWS
                          ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """(t, U, dU or None, ddU or None) from a CSV of ``t`` [s], the actuated joints by name (or
    any tree joints with units, or the tool point: :mod:`hybrid_pin.poses.tables`) and
    optionally all ``d_<joint>``, ``dd_<joint>`` (≤ ``max_rows`` samples; errors name ``field``)."""
    names = list(robot.u_names)
    cols, poses = read_pose_columns(path, robot, field, max_rows=max_rows, extra=[
        "t", *(f"d_{n}" for n in names), *(f"dd_{n}" for n in names)])
    if "t" not in cols or (len(cols) > 1 and set(poses) != set(names)):  # (u̇, ü need u)
        raise SpecError(f"{field} columns", sorted([*cols, *poses]), f"t and every actuated "
                        f"joint {names}, or t and no d_/dd_ columns", source=str(path))
    t = check_time_column(cols["t"], f"{field} column t", str(path))
    check_magnitudes({**{k: v for k, v in cols.items() if k != "t"}, **poses}, field, str(path))
    out: list[np.ndarray | None] = []
    for prefix in ("d_", "dd_"):
        given = [n for n in names if prefix + n in cols]
        if given and len(given) != len(names):
            raise SpecError(f"{field} {prefix}<joint> columns", given,
                            f"all of {[prefix + n for n in names]} or none", source=str(path))
        out.append(np.column_stack([cols[prefix + n] for n in names]) if given else None)
    return t, convert_pose_rows(robot, poses, field, str(path))[0], out[0], out[1]


def differentiate_samples(t: np.ndarray, U: np.ndarray, window: int = DIFF_WINDOW
                          ) -> tuple[np.ndarray, np.ndarray]:
    """(dU, ddU) of samples U (N, n) at times t (N,) by local cubic fits (module docstring).

    Raises:
        SpecError: fewer than 4 samples, or times that :func:`check_time_column` refuses.
    """
    t = check_time_column(t, "--trajectory column t")
    U = np.asarray(U, dtype=float).reshape(len(t), -1)
    n = len(t)
    if n < 4:
        raise SpecError("--trajectory", f"{n} samples", "at least 4 samples to differentiate "
                        "(or give d_<joint> and dd_<joint> columns)")
    w = min(window, n)
    dU, ddU = np.empty_like(U), np.empty_like(U)
    for k in range(n):
        lo = min(max(k - w // 2, 0), n - w)
        tk = t[lo:lo + w] - t[k]
        scale = float(np.max(np.abs(tk)))
        V = np.vander(tk / scale, 4, increasing=True)
        c = np.linalg.lstsq(V, U[lo:lo + w], rcond=None)[0]
        dU[k] = c[1] / scale
        ddU[k] = 2.0 * c[2] / scale ** 2
    return dU, ddU


def reaction_header(robot: HybridRobot) -> list[str]:
    """CSV columns of the reactions: per tree joint, then per cut pin, force then moment."""
    out = []
    names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
    parts = [("joint", n) for n in names] + [("pin", lp.name) for lp in robot.loops]
    for kind, name in parts:
        out += [f"{kind} {name} f{a} [N]" for a in "xyz"]
        out += [f"{kind} {name} m{a} [N*m]" for a in "xyz"]
    return out


def _reactions(robot: HybridRobot, dyn: ReducedDynamics, S: np.ndarray, dU: np.ndarray,
               ddU: np.ndarray, loads, payload, progress) -> np.ndarray:
    names = [robot.model.names[j] for j in range(1, robot.model.njoints)]
    out = np.empty((len(S), 6 * (len(names) + len(robot.loops))))
    for k in range(len(S)):
        ds = robot.velocity(S[k], dU[k])
        jr = compute_joint_reactions(robot, S[k], ds, ddU[k], loads=loads, payload=payload,
                                     dyn=dyn)
        ws = [jr.joints[n] for n in names] + [jr.pins[lp.name] for lp in robot.loops]
        out[k] = np.concatenate([np.concatenate([w.force, w.moment]) for w in ws])
        if progress is not None:
            progress(k)
    return out


@dataclass
class StaticsReport:
    """Holding forces, envelope and reactions over poses (``hybrid-pin statics``).

    Attributes:
        holding: τ_u [N·m, N] over the N poses (u̇ = ü = 0).
        envelope: per actuator min/max, where, push/pull (:func:`statics.force_envelope`).
        reactions: (N, 6 (joints + pins)) as :func:`reaction_header`.
        tool: (N, 3) tool point in the world frame [m].
        skipped: grid points that did not close (not in the poses).
        loads: a description of the tool force and payload, for the JSON.
    """

    holding: HoldingForces
    envelope: dict[str, Any]
    reactions: np.ndarray
    tool: np.ndarray
    skipped: int
    loads: dict[str, Any]


def grid_poses(robot: HybridRobot, grid: int, progress: Callable[[int], None] | None = None
               ) -> tuple[np.ndarray, np.ndarray, int]:
    """(poses (N, n_u), their configurations (N, nq), unreachable count) of the workspace
    grid: ``grid`` points per actuated joint over its limits ∩ closable range
    (:func:`workspace.compute_sweep_ranges`); grid points that do not close are left out."""
    ws = compute_workspace(robot, grid, progress=progress)
    return ws.U[ws.reachable], ws.S[ws.reachable], int((~ws.reachable).sum())


def _holding_per_pose(robot: HybridRobot, dyn: ReducedDynamics, U: np.ndarray,
                      guesses: np.ndarray | None, loads, payload) -> HoldingForces:
    zero = np.zeros(robot.n_u)
    res = [dyn.inverse_dynamics(u, zero, zero, None if guesses is None else guesses[k],
                                loads=loads, payload=payload) for k, u in enumerate(U)]
    units = tuple(_unit(robot, n)[1] for n in robot.u_names)
    return HoldingForces(tuple(robot.u_names), units, U.copy(), np.array([r.s for r in res]),
                         np.array([r.tau_u for r in res]))


def compute_statics_report(robot: HybridRobot, U: np.ndarray, tool_force=None, payload=None,
                          guesses: np.ndarray | None = None, skipped: int = 0,
                          progress: Callable[[int], None] | None = None) -> StaticsReport:
    """Holding forces, envelope and reactions at the poses U (N, n_u) [rad, m].

    Poses that are far apart (a grid, a CSV of unrelated poses) may defeat the warm start of
    the batch route across a dead centre: then (and whenever ``guesses``, (N, nq) assembled
    configurations, are given) each pose is solved on its own, branch checked."""
    if len(U) == 0:
        raise SpecError("poses", "none", "at least one pose that closes every loop")
    loads = build_tool_loads(robot, tool_force)
    dyn = ReducedDynamics(robot)
    holding = None
    if guesses is None:
        try:
            holding = compute_holding_forces(robot, U, loads=loads, payload=payload, dyn=dyn)
        except UNREACHABLE_ERRORS as exc:
            logger.info("batch route over the poses stopped (%s); pose by pose", exc)
    if holding is None:
        holding = _holding_per_pose(robot, dyn, np.asarray(U, dtype=float), guesses, loads,
                                    payload)
    zero = np.zeros_like(holding.U)
    reactions = _reactions(robot, dyn, holding.S, zero, zero, loads, payload, progress)
    tool = np.array([robot.frame_position(s) for s in holding.S])
    env = {name: {"unit": e.unit, "min": e.min, "max": e.max, "push": e.push, "pull": e.pull,
                  "u_at_min": dict(zip(robot.u_names, map(float, e.u_at_min), strict=True)),
                  "u_at_max": dict(zip(robot.u_names, map(float, e.u_at_max), strict=True)),
                  "pose_at_min": e.index_min, "pose_at_max": e.index_max}
           for name, e in force_envelope(holding).items()}
    desc = {"tool_force_N": None if tool_force is None else [float(f) for f in tool_force],
            "payload_kg": payload, "end_effector": robot.ee_name}
    return StaticsReport(holding, env, reactions, tool, skipped, desc)


def _force_figure(robot: HybridRobot, x: np.ndarray, tau: np.ndarray, xlabel: str,
                  title: str) -> bytes:
    """τ_u over x: (a) cylinder forces [N], (b) joint torques [N·m] (as the paper's Fig. 10)."""
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    groups = [(lbl, [k for k, n in enumerate(robot.u_names) if _unit(robot, n)[1] == unit])
              for lbl, unit in (("force [N]", "N"), ("torque [N·m]", "N*m"))]
    groups = [g for g in groups if g[1]]
    fig = Figure(figsize=(5.5 * len(groups), 4.2))
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(groups), squeeze=False)[0]
    floor = 1e-9 * max(1.0, float(np.abs(tau).max(initial=0.0)))  # round-off of the largest
    for ax, (label, cols) in zip(axes, groups, strict=True):
        for k in cols:
            flat = float(np.abs(tau[:, k]).max(initial=0.0)) <= floor  # (drawn as 0, not noise)
            ax.plot(x, 0.0 * tau[:, k] if flat else tau[:, k], marker="." if len(x) < 60 else None,
                    label=f"τ {robot.u_names[k]}" + (" (0 to round-off)" if flat else ""))
        ax.set(xlabel=xlabel, ylabel=label)
        ax.legend()
        ax.grid(True, alpha=0.3)
    fig.suptitle(title)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def _u_tau_header(robot: HybridRobot) -> tuple[list[str], list[str]]:
    u = [f"{n} [{_unit(robot, n)[0]}]" for n in robot.u_names]
    tau = [f"tau_{n} [{_unit(robot, n)[1]}]" for n in robot.u_names]
    return u, tau


def write_statics(robot: HybridRobot, report: StaticsReport, out: str | Path, *,
                  inputs: Sequence[str | Path] = (), force: bool = False) -> list[Path]:
    """Write statics.csv, envelope.json, reactions.csv and statics.png into ``out``."""
    out = Path(out)
    h = report.holding
    u_h, tau_h = _u_tau_header(robot)
    n = len(h.U)
    idx = np.arange(n, dtype=float)[:, None]
    statics = csv_text(["pose [-]", *u_h, "x [m]", "y [m]", "z [m]", *tau_h],
                   np.column_stack([idx, h.U, report.tool, h.tau]))
    reactions = csv_text(["pose [-]", *u_h, *reaction_header(robot)],
                     np.column_stack([idx, h.U, report.reactions]))
    summary = {"robot": robot.name, "poses": n, "unreachable_grid_points": report.skipped,
               "loads": report.loads, "frames": FRAMES, "envelope": report.envelope}
    png = _force_figure(robot, idx[:, 0], h.tau, "pose index (statics.csv row)",
                        f"holding forces of {robot.name} over {n} poses")
    contents: tuple[bytes | str, ...] = (statics, json.dumps(summary, indent=2) + "\n", reactions, png)
    files: dict[str | Path, bytes | str] = {out / n: c for n, c in zip(STATICS_FILES, contents)}
    return write_files(files, inputs=inputs, force=force, manifest=True)


@dataclass
class DynamicsReport:
    """τ_u and reactions along a trajectory (``hybrid-pin dynamics``).

    Attributes:
        t: (N,) [s]; U, dU, ddU: (N, n_u) [rad, m, /s, /s²]; tau: (N, n_u) [N·m, N];
        reactions: (N, 6 (joints + pins)) as :func:`reaction_header`;
        differentiated: whether dU/ddU came from :func:`differentiate_samples`.
    """

    t: np.ndarray
    U: np.ndarray
    dU: np.ndarray
    ddU: np.ndarray
    tau: np.ndarray
    reactions: np.ndarray
    differentiated: bool


def compute_dynamics_report(robot: HybridRobot, t, U, dU=None, ddU=None, tool_force=None,
                           payload=None, progress: Callable[[int], None] | None = None
                           ) -> DynamicsReport:
    """Inverse dynamics and reactions along samples of u (u̇, ü differentiated if None)."""
    t, U = np.asarray(t, dtype=float), np.asarray(U, dtype=float)
    diff = dU is None or ddU is None
    if diff:
        dU_f, ddU_f = differentiate_samples(t, U)
        dU = dU_f if dU is None else dU
        ddU = ddU_f if ddU is None else ddU
    loads = build_tool_loads(robot, tool_force)
    dyn = ReducedDynamics(robot)
    tau, S = dyn.inverse_dynamics_trajectory(U, dU, ddU, loads=loads, payload=payload)
    reactions = _reactions(robot, dyn, S, dU, ddU, loads, payload, progress)
    return DynamicsReport(t, U, np.asarray(dU), np.asarray(ddU), tau, reactions, diff)


def write_dynamics(robot: HybridRobot, report: DynamicsReport, out: str | Path, *,
                   inputs: Sequence[str | Path] = (), force: bool = False) -> list[Path]:
    """Write dynamics.csv (t, u, u̇, ü, τ_u, reactions) and dynamics.png into ``out``."""
    out = Path(out)
    u_h, tau_h = _u_tau_header(robot)
    du_h = [f"d_{n} [{_unit(robot, n)[0]}/s]" for n in robot.u_names]
    ddu_h = [f"dd_{n} [{_unit(robot, n)[0]}/s^2]" for n in robot.u_names]
    text = csv_text(["t [s]", *u_h, *du_h, *ddu_h, *tau_h, *reaction_header(robot)],
                np.column_stack([report.t, report.U, report.dU, report.ddU, report.tau,
                                 report.reactions]))
    png = _force_figure(robot, report.t, report.tau, "t [s]",
                        f"inverse dynamics of {robot.name} along the trajectory")
    contents: tuple[bytes | str, ...] = (text, png)
    return write_files({out / n: c for n, c in zip(DYNAMICS_FILES, contents)}, inputs=inputs,
                       force=force, manifest=True)
