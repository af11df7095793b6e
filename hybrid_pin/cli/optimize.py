"""``hybrid-pin optimize PROBLEM.yaml --out DIR [--mujoco] [--force]``: an optimal motion of a
hybrid arm (crocoddyl in minimal coordinates, :mod:`hybrid_pin.ocp`; needs the ``[ocp]`` extra).

Reads the problem file (:mod:`hybrid_pin.ocp.problem_file`: robot, horizon, dt, start, goal,
waypoints, weights, limits, solver), solves it from gravity compensation with crocoddyl's
BoxFDDP (FDDP without force bounds), replays the optimal τ_u(t) on the package's simulator
(and with ``--mujoco`` on MuJoCo through the MJCF export) and writes into ``--out``:

* ``optimization.csv``: per knot t [s], u, u̇, τ_u (held over [t_k, t_k+1); the last row
  repeats the last interval's), the frame's position [m] and the closure residual;
* ``optimization.json``: the summary (cost, iterations, converged, solve time, largest
  closure residual, goal error, position and force margins, the replays' errors), also
  printed;
* ``optimization.png``: u(t), τ_u(t) / τ_max and the frame's path.

Exit 0 when the solver converged, no limit is violated and the replays ran; 1 when it ran
but did not converge, a limit is violated or a replay failed (an open-loop replay that leaves a
loop's closable range: its error is in the summary's ``replay``); the files are written
either way; 2 on bad input.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path

import numpy as np

from hybrid_pin._extras import require_module, require_plots
from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin._tables import csv_text
from hybrid_pin.cli.options import add_output_dir_arguments
from hybrid_pin.cli.status import EXIT_OK, EXIT_PROBLEM
from hybrid_pin.exceptions import HybridPinError, SpecError

__all__ = ["HELP", "OUTPUT_FILES", "add_arguments", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "optimal motion (crocoddyl in minimal coordinates): CSV, JSON and plot (needs [ocp])"
#: the files the command writes into ``--out`` (ours to overwrite on a rerun)
OUTPUT_FILES = ("optimization.csv", "optimization.json", "optimization.png")
OCP_INSTALL = "pip install 'hybrid_pin[ocp]'"


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``optimize``."""
    parser.add_argument("problem", help="problem file (YAML: robot, horizon, dt, start, goal, ...)")
    parser.add_argument("--mujoco", action="store_true",
                        help="also replay the optimal forces on MuJoCo (needs [mujoco])")
    add_output_dir_arguments(parser)


def _units(robot) -> tuple[list[str], list[str]]:
    """Per actuated joint: its unit and its force's unit."""
    model = robot.model
    rev = [model.joints[model.getJointId(n)].shortname().startswith("JointModelR")
           for n in robot.u_names]
    return ["rad" if r else "m" for r in rev], ["N*m" if r else "N" for r in rev]


def _csv(sol) -> str:
    robot = sol.spec.robot
    u_units, f_units = _units(robot)
    names = robot.u_names
    header = (["t [s]"] + [f"{n} [{u}]" for n, u in zip(names, u_units)]
              + [f"d_{n} [{u}/s]" for n, u in zip(names, u_units)]
              + [f"tau_{n} [{f}]" for n, f in zip(names, f_units)]
              + [f"{sol.spec.frame}_{c} [m]" for c in "xyz"] + ["closure_residual"])
    tau = np.vstack([sol.tau, sol.tau[-1:]])
    rows = np.column_stack([sol.t, sol.U, sol.dU, tau, sol.tip, sol.residual])
    return csv_text(header, rows)


def _figure(sol, scale: np.ndarray) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    robot = sol.spec.robot
    u_units, _ = _units(robot)
    fig = Figure(figsize=(7, 8))
    FigureCanvasAgg(fig)
    ax1, ax2, ax3 = (fig.add_subplot(3, 1, k) for k in (1, 2, 3))
    for j, n in enumerate(robot.u_names):
        ax1.plot(sol.t, sol.U[:, j], label=f"{n} [{u_units[j]}]")
        ax2.step(sol.t[:-1], sol.tau[:, j] / scale[j], where="post", label=f"tau_{n}")
    for j, c in enumerate("xyz"):
        ax3.plot(sol.t, sol.tip[:, j], label=f"{sol.spec.frame} {c} [m]")
    ax1.set_title(f"optimal motion of {robot.name} ({sol.iterations} iterations, "
                  f"{'converged' if sol.converged else 'NOT converged'})")
    ax1.set_ylabel("u")
    ax2.set_ylabel("tau_u / tau_max")
    ax3.set_ylabel("frame position")
    ax3.set_xlabel("t [s]")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
        ax.legend(loc="best", fontsize=7)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    """Solve, replay, write; print the summary. Returns 0, or 1 (not converged, a limit
    violated)."""
    require_module("crocoddyl", f"hybrid-pin optimize needs crocoddyl: {OCP_INSTALL}")
    require_plots("the optimize plots")  # the figure: fail now, not after the solve
    if args.mujoco:
        require_module("mujoco", "--mujoco needs mujoco: pip install 'hybrid_pin[mujoco]'")
    out = check_output_dir(args.out, OUTPUT_FILES, force=args.force)
    from hybrid_pin.ocp import effort_scale, load_problem, solve_problem
    from hybrid_pin.ocp.replay import replay_on_mujoco, replay_on_simulator

    spec = load_problem(args.problem)
    if args.mujoco and (spec.payload is not None or spec.tool_force is not None):
        raise SpecError("--mujoco", True, "a problem without payload and tool_force (the MJCF "
                        "export carries neither)", str(args.problem))
    sol = solve_problem(spec)
    summary = sol.summary()
    summary["problem"] = str(args.problem)
    summary["replay"], replayed = {}, True
    for name, replay in (("hybrid_pin simulate (RK4)", replay_on_simulator),
                         ("MuJoCo", replay_on_mujoco))[:2 if args.mujoco else 1]:
        try:
            r = replay(sol)
        except HybridPinError as exc:  # the open-loop motion left the closable range, ...
            summary["replay"][name] = {"error": f"{type(exc).__name__}: {exc}"}
            replayed = False
            continue
        summary["replay"][name] = {"max_u_error [rad or m]": r.u_error,
                                   "max_tip_error [m]": r.tip_error}
    files: dict[str | Path, bytes | str] = {
        out / OUTPUT_FILES[0]: _csv(sol),
        out / OUTPUT_FILES[1]: json.dumps(summary, indent=2) + "\n",
        out / OUTPUT_FILES[2]: _figure(sol, effort_scale(spec)),
    }
    inputs = tuple(p for p in (args.problem, spec.robot_path) if p and Path(p).exists())
    write_files(files, inputs=inputs, force=args.force, manifest=True)
    print(json.dumps(summary, indent=2))
    ok = sol.converged and summary["limits_respected"] and replayed
    return EXIT_OK if ok else EXIT_PROBLEM
