"""Workspace maps of any arm: the actuated coordinates swept over a grid (issue 14, item 1).

:func:`compute_workspace` sweeps every actuated coordinate u_i over its limits intersected with
its loop's closable stroke range (a revolute joint without finite limits over [-π, π]; a
joint given in ``fix`` stays at its value), assembles every grid point and records, per point:

* whether it closes (a point where the solver raises a typed error is recorded unreachable);
* the tool point p = the end effector's origin in the world frame [m];
* the singularity margin σ_min(J_z) [-] (J_z: the dependent columns of the closure Jacobian,
  Eq. 8; it vanishes at a dead centre);
* per loop, the transmission angle μ [deg]: at the cut pin M the angle between the two members
  that meet there, the vectors M→A and M→B to the nearest revolute pivots A (predecessor side,
  e.g. a cylinder's barrel pivot) and B (successor side, e.g. the boom foot). μ = 90° transmits
  best; μ = 0° or 180° is a dead centre (A, M, B aligned). A loop solving a pivot R and a
  slide of axis d (a telescope cylinder, a passive strut, a slider-crank: ``hybrid_pin.mode_point``)
  takes the angle between M→R and the slide's normal n × d (0° or 180° where M→R ⟂ d, its dead
  centre).

The grid is walked in serpentine (boustrophedon) order so that neighbouring points follow one
another and the batch route :meth:`HybridRobot.assemble_trajectory` warm-starts each from the
last; where it stops on an unreachable point, the rest is assembled point by point from the
last closed one. The grid is bounded before anything is built: at most
:data:`MAX_GRID_POINTS` points (``grid`` ** the swept joints), and a ``fix`` value lies within
its joint's limits (and |value| <= MAX_MAGNITUDE). :func:`write_workspace` writes
``workspace.csv``, ``workspace.json`` and ``workspace.png`` (matplotlib, the ``[plots]``
extra) through :mod:`hybrid_pin._files`.

Symbols: u (n_u,) actuated coordinates [rad or m]; s (nq,) configuration; J_z (m, n_z).
"""

from __future__ import annotations

import io
import json
import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin import _extras
from hybrid_pin._extras import require_plots
from hybrid_pin._files import write_files
from hybrid_pin._tables import csv_text
from hybrid_pin.assembly import pose_free_stroke_range, swept_stroke_range
from hybrid_pin.closures import compute_loop_mode_points
from hybrid_pin.exceptions import (
    AssemblyModeError,
    InputLimitError,
    LoopClosureError,
    MissingReferenceError,
    SingularConfigurationError,
    SolverBudgetError,
    SpecError,
)
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import check_number

__all__ = ["DEAD_CENTRE_DEG", "MAX_GRID_POINTS", "OUTPUT_FILES", "PLOTS_INSTALL",
           "WorkspaceResult", "compute_sweep_ranges", "compute_transmission_angles",
           "compute_workspace", "require_matplotlib", "serpentine_order", "workspace_csv", "write_workspace"]

#: the files :func:`write_workspace` writes into its folder (checked before the computing)
OUTPUT_FILES = ("workspace.csv", "workspace.json", "workspace.png")

logger = logging.getLogger(__name__)

#: a grid point is marked as near a dead centre when a loop's μ is within this of 0° or 180°
DEAD_CENTRE_DEG = 10.0
#: the pip command that installs matplotlib for ``workspace.png``
PLOTS_INSTALL = _extras.PLOTS_INSTALL
#: the typed errors that make a grid point unreachable (anything else is a bug and propagates)
UNREACHABLE_ERRORS = (LoopClosureError, AssemblyModeError, SingularConfigurationError,
                      SolverBudgetError)
#: grid points assembled one by one after the batch route stopped, before it is tried again
POINTWISE_BLOCK = 32
#: most grid points of one map (``grid`` ** swept joints): the default 11 on a 4-actuator arm
#: is 14,641 and 17 is 83,521; each point costs an assembly (0.3-20 ms: seconds to minutes)
#: and ~200 bytes (a study bounds each candidate's grid to 10,000, its MAX_WORKSPACE_POINTS)
MAX_GRID_POINTS = 100_000


@dataclass(frozen=True)
class WorkspaceResult:
    """The swept grid and what was found at each of its N points (rows in serpentine order).

    Attributes:
        u_names: actuated joint names, the columns of ``U``.
        u_units: "rad" or "m" per actuated joint.
        ranges: joint -> (lower, upper, points) swept (a fixed joint: (v, v, 1)).
        U: (N, n_u) grid points [rad or m].
        reachable: (N,) bool, whether the loops closed there.
        tool: (N, 3) tool point in the world frame [m] (NaN where unreachable).
        sigma_min: (N,) σ_min(J_z) [-] (NaN where unreachable).
        loop_names: the loops, the columns of ``transmission``.
        transmission: (N, n_loops) transmission angle μ [deg] (NaN where unreachable).
        S: (N, nq) configurations (NaN rows where unreachable).
    """

    u_names: tuple[str, ...]
    u_units: tuple[str, ...]
    ranges: dict[str, tuple[float, float, int]]
    U: np.ndarray
    reachable: np.ndarray
    tool: np.ndarray
    sigma_min: np.ndarray
    loop_names: tuple[str, ...]
    transmission: np.ndarray
    S: np.ndarray = field(repr=False)

    @property
    def dead_centre(self) -> np.ndarray:
        """(N,) bool: reachable points where some loop's μ is within DEAD_CENTRE_DEG of 0/180°."""
        mu = np.nan_to_num(self.transmission, nan=90.0)
        near = np.minimum(mu, 180.0 - mu) < DEAD_CENTRE_DEG
        return self.reachable & (near.any(axis=1) if near.size else False)

    def summary(self) -> dict[str, Any]:
        """JSON-ready summary: counts, reachable fraction, the smallest margin and where."""
        n = int(self.reachable.size)
        out: dict[str, Any] = {
            "points": n, "reachable": int(self.reachable.sum()),
            "reachable_fraction": float(self.reachable.mean()) if n else 0.0,
            "ranges": {k: list(v) for k, v in self.ranges.items()},
            "dead_centre_points": int(self.dead_centre.sum()),
            "dead_centre_threshold_deg": DEAD_CENTRE_DEG,
        }
        if self.reachable.any():
            k = int(np.nanargmin(np.where(self.reachable, self.sigma_min, np.inf)))
            out["min_sigma_min_Jz"] = float(self.sigma_min[k])
            out["min_sigma_min_at"] = {"u": dict(zip(self.u_names, map(float, self.U[k]),
                                                     strict=True)),
                                       "tool_m": [float(v) for v in self.tool[k]]}
            mu = self.transmission[self.reachable]
            out["transmission_deg"] = {
                name: {"min": float(np.min(mu[:, j])), "max": float(np.max(mu[:, j]))}
                for j, name in enumerate(self.loop_names)}
        return out


def require_matplotlib() -> None:
    """Raise MissingDependencyError (with the pip command) unless matplotlib imports."""
    require_plots("the workspace plot (workspace.png)")


def compute_sweep_ranges(robot: HybridRobot, grid: int,
                         fix: Mapping[str, float] | None = None) -> dict[str, np.ndarray]:
    """The values swept per actuated joint: ``grid`` points over limits ∩ closable range
    (:func:`~hybrid_pin.assembly.swept_stroke_range`: an end of it just short, a dead centre).

    Args:
        robot: the arm.
        grid: points per swept joint (at least 2).
        fix: joint -> value [rad or m] for actuated joints held fixed.

    Raises:
        MissingReferenceError: ``fix`` names a joint that is not actuated.
        InputLimitError: more than :data:`MAX_GRID_POINTS` grid points (before any is built).
        SpecError: ``grid`` < 2, a ``fix`` value outside its joint's limits, or a prismatic
            joint without finite limits or closable range.
    """
    if isinstance(grid, bool) or not isinstance(grid, (int, np.integer)) or int(grid) < 2:
        raise SpecError("--grid", grid, "an integer of at least 2")
    fix = dict(fix or {})
    model = robot.model
    for name in fix:
        if name not in robot.u_names:
            raise MissingReferenceError("--fix", name, robot.u_names)
        value = fix[name] = check_number(fix[name], f"--fix {name}")
        iq = robot.u_idx[robot.u_names.index(name)]
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if not lo <= value <= hi:
            raise SpecError(f"--fix {name}", value, f"a value within the joint's limits "
                            f"[{lo:.6g}, {hi:.6g}]")
    swept = [n for n in robot.u_names if n not in fix]
    huge = len(swept) * math.log10(int(grid)) > 16  # never a huge int: 10**4000 ** 100
    if huge or int(grid) ** len(swept) > MAX_GRID_POINTS:
        points = "more than 1e16" if huge else f"{int(grid) ** len(swept):,}"
        raise InputLimitError("--grid", f"{int(grid)} ** {len(swept)} swept joints {swept} = "
                              f"{points} points", f"{MAX_GRID_POINTS:,}", "grid points (lower "
                              "--grid or hold joints with --fix)")
    closable: dict[str, tuple[float, float]] = {}
    s0 = pin.neutral(model)
    for lp in robot.loops:
        rng = pose_free_stroke_range(robot, lp, s0)
        if rng is not None:
            closable[rng[0]] = (rng[1], rng[2])
    out: dict[str, np.ndarray] = {}
    for name, iq in zip(robot.u_names, robot.u_idx, strict=True):
        if name in fix:
            out[name] = np.array([float(fix[name])])
            continue
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if name in closable:
            lo, hi = swept_stroke_range(lo, hi, closable[name])
        if not (np.isfinite(lo) and np.isfinite(hi)):
            if robot.joint_types[name] != "revolute":
                raise SpecError(f"limits of {name}", [lo, hi], "finite limits for a swept "
                                "prismatic joint (or --fix it)")
            lo, hi = -np.pi, np.pi
        if hi < lo:
            raise SpecError(f"limits of {name}", [lo, hi], "limits that overlap its closable "
                            f"range {closable.get(name)}")
        out[name] = np.linspace(lo, hi, int(grid))
    return out


def serpentine_order(shape: tuple[int, ...]) -> np.ndarray:
    """(prod(shape), len(shape)) grid indices in boustrophedon order: consecutive rows differ
    by one step in one index (the reflected mixed-radix order)."""
    total = int(np.prod(shape)) if shape else 1
    rows = np.zeros((total, len(shape)), dtype=int)
    for k in range(total):
        rest, digits = k, []
        for n in reversed(shape):
            digits.append(rest % n)
            rest //= n
        digits.reverse()
        parity = 0
        for i, (d, n) in enumerate(zip(digits, shape, strict=True)):
            rows[k, i] = n - 1 - d if parity % 2 else d
            parity += rows[k, i]
    return rows


def compute_transmission_angles(robot: HybridRobot, s: np.ndarray) -> np.ndarray:
    """(n_loops,) transmission angle μ [deg] of each loop at an assembled s (module docstring)."""
    pin.framesForwardKinematics(robot.model, robot.data, s)
    out = np.empty(len(robot.loops))
    for k, lp in enumerate(robot.loops):
        m = robot.data.oMf[lp.pred_frame].translation
        _, a_pt, b_pt, _ = compute_loop_mode_points(robot.data, lp)
        a = a_pt - m
        # a pivot R and a slide (hybrid_pin.mode_point): M→R against the slide's normal n × d
        b = b_pt - m if lp.mode_b is None else b_pt - a_pt
        c = float(np.dot(a, b) / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300))
        out[k] = np.degrees(np.arccos(np.clip(c, -1.0, 1.0)))
    return out


def _assemble_all(robot: HybridRobot, U: np.ndarray,
                  progress: Callable[[int], None] | None) -> np.ndarray:
    """(N, nq) configurations along U (NaN rows where a typed error says unreachable)."""
    S = np.full((len(U), robot.nq), np.nan)
    start, guess = 0, None
    while start < len(U):
        try:  # the batch route over the rest, warm-started from the last closed point
            S[start:] = robot.assemble_trajectory(U[start:], guess)
            if progress is not None:
                progress(len(U) - 1)
            return S
        except UNREACHABLE_ERRORS as exc:
            logger.info("batch assembly from grid point %d stopped: %s", start, exc)
        stop = min(start + POINTWISE_BLOCK, len(U))
        for k in range(start, stop):  # point by point over a block, then the batch again
            try:
                S[k] = robot.assemble(U[k], guess)
                guess = S[k]
            except UNREACHABLE_ERRORS as exc:
                logger.info("grid point %d u=%s unreachable: %s", k, U[k].tolist(), exc)
            if progress is not None:
                progress(k)
        start = stop
    return S


def compute_workspace(robot: HybridRobot, grid: int = 11, fix: Mapping[str, float] | None = None,
                      progress: Callable[[int], None] | None = None) -> WorkspaceResult:
    """Sweep the actuated coordinates and assemble every grid point (module docstring).

    Args:
        robot: the arm.
        grid: points per swept joint (at least 2).
        fix: joint -> value [rad or m] for actuated joints held fixed.
        progress: called with the index of the last grid point done (e.g. a ProgressBar).
    """
    values = compute_sweep_ranges(robot, grid, fix)
    axes = [values[n] for n in robot.u_names]
    idx = serpentine_order(tuple(len(a) for a in axes))
    U = np.column_stack([a[idx[:, i]] for i, a in enumerate(axes)])
    S = _assemble_all(robot, U, progress)
    reachable = ~np.isnan(S).any(axis=1)
    n = len(U)
    tool = np.full((n, 3), np.nan)
    sigma = np.full(n, np.nan)
    mu = np.full((n, len(robot.loops)), np.nan)
    for k in np.flatnonzero(reachable):
        tool[k] = robot.frame_position(S[k])
        jz = robot.split_jacobian(S[k])[1]
        sigma[k] = np.linalg.svd(jz, compute_uv=False)[-1] if jz.size else np.inf
        mu[k] = compute_transmission_angles(robot, S[k])
    logger.info("workspace of %s: %d of %d grid points reachable", robot.name,
                int(reachable.sum()), n)
    units = tuple("m" if robot.joint_types[u] == "prismatic" else "rad" for u in robot.u_names)
    ranges = {k: (float(v[0]), float(v[-1]), int(len(v))) for k, v in values.items()}
    return WorkspaceResult(tuple(robot.u_names), units, ranges, U, reachable, tool, sigma,
                           tuple(lp.name for lp in robot.loops), mu, S)


def workspace_csv(result: WorkspaceResult) -> str:
    """CSV text: u (units in the headers), reachable, tool x/y/z [m], σ_min(J_z), μ per loop."""
    header = [f"{n} [{u}]" for n, u in zip(result.u_names, result.u_units, strict=True)]
    header += ["reachable [-]", "x [m]", "y [m]", "z [m]", "sigma_min_Jz [-]"]
    header += [f"transmission_{n} [deg]" for n in result.loop_names]
    table = np.column_stack([result.U, result.reachable.astype(float), result.tool,
                             result.sigma_min, result.transmission])
    return csv_text(header, table)


def _figure(result: WorkspaceResult, title: str) -> bytes:
    require_matplotlib()
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(7, 5.5))
    FigureCanvasAgg(fig)
    ax = fig.add_subplot(1, 1, 1)
    ok = result.reachable
    radial = np.hypot(result.tool[:, 0], result.tool[:, 1])
    sc = ax.scatter(radial[ok], result.tool[ok, 2], c=result.sigma_min[ok], s=12, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="dead-centre margin σ_min(J_z) [-]")
    dead = result.dead_centre
    if dead.any():
        ax.scatter(radial[dead], result.tool[dead, 2], marker="x", color="red", s=30,
                   label=f"near a dead centre (μ within {DEAD_CENTRE_DEG:g}° of 0/180°)")
        ax.legend(loc="best", fontsize=8)
    ax.set_xlabel("radial distance of the tool point from the z axis [m]")
    ax.set_ylabel("tool point z [m]")
    ax.set_title(title)
    ax.set_aspect("equal", adjustable="datalim")
    ax.grid(True, alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def write_workspace(result: WorkspaceResult, out: str | Path, *, name: str = "",
                    inputs: tuple[str | Path, ...] = (), force: bool = False) -> list[Path]:
    """Write workspace.csv, workspace.json and workspace.png into ``out`` (all or none)."""
    out = Path(out)
    summary = result.summary()
    png = _figure(result, f"workspace of {name or 'the arm'}: {summary['reachable']} of "
                          f"{summary['points']} grid points reachable")
    contents: tuple[bytes | str, ...] = (workspace_csv(result), json.dumps(summary, indent=2) + "\n", png)
    files: dict[str | Path, bytes | str] = {out / n: c for n, c in zip(OUTPUT_FILES, contents)}
    return write_files(files, inputs=inputs, force=force, manifest=True)
