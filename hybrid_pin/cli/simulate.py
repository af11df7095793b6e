"""``hybrid-pin simulate ROBOT --tau CSV|CONSTANT --t-end T [--dt DT] [--u0 ...] [--payload KG]
[--tool-force FX,FY,FZ] [--hold JOINT[=K] ...] --out DIR``: forward simulation of any arm
(Eq. 17, RK4 in minimal coordinates).

Loads as in ``statics`` and ``dynamics`` (the same options): ``--payload`` a point mass [kg] at
the end-effector frame origin, ``--tool-force`` a force [N] there in world axes. ``--hold
JOINT`` shuts an actuator's valve (its stroke held, u̇ = 0; its holding force solved for at
every stage and written in its ``tau_`` column, the other actuators following their input
forces); ``--hold JOINT=K`` puts an oil column of stiffness K [N/m or N·m/rad] on it
(-K (u - u0) added to its input force), ``--hold JOINT=oil[:BETA]`` the described cylinder's
own trapped oil (K = β Σ A²/V at u0, :func:`hybrid_pin.hydraulics.oil_column_stiffness`).

Runs :meth:`hybrid_pin.reduction.ReducedDynamics.simulate` from u0 (default: the reference
pose of ``check``, at mid-range u) and u̇0 (default 0) under τ_u(t): either a CSV of ``t`` [s]
and one column per actuated joint by name [N·m or N] (a ``[unit]`` suffix in a header is
ignored), or an output of ``dynamics``, ``simulate`` or ``optimize`` (its ``t`` and
``tau_<joint>`` columns are read, the others skipped), linearly interpolated and covering
[0, T] (no extrapolation), or a constant ``v1,v2,...`` in the order of the actuated joints.
``--u0`` is written as ``--pose`` is (:func:`hybrid_pin.poses.parse_pose_text`, units
allowed): one value per actuated joint (``0,300mm,0.2,1.5``) or ``JOINT=VALUE`` items of any
tree joints (``q_main=30deg``), the others at the reference pose (``poses.pose_to_u``).

End stops: the actuated joints' position limits are *event stops*
(:mod:`hybrid_pin.simulation`): the run stops at the first RK4 step whose state is outside a
limit, the files hold what was simulated up to the step before, and the command exits 2 with
the one-line ``JointLimitError`` (joint, time, value, limits); a step whose loops cannot close
(a cylinder at its closable end) the same way, with its error (``stopped_by`` in the summary).
No impact or contact force is modelled; the run never goes silently past a limit.

Writes ``simulation.csv`` (t, u, u̇, τ_u, K, P, W, K + P − W, closure residual, σ_min(J_z),
units in the headers), ``simulation.json`` (the summary, also printed) and ``simulation.png``
(u over t and the energy balance) into ``--out``, and for described cylinders
``hydraulics.csv`` (per sample: chamber, pressure [bar], flow [L/min], power [kW], relief
exceeded; :mod:`hybrid_pin.hydraulics`) with the peaks in the summary's ``hydraulics``.
The output folder and matplotlib are checked first; the progress bar is on stderr (a terminal).

Numbers are checked before any work (issue 23): ``--t-end`` T in [1e-9, 1e9] s; ``--dt`` in
[:data:`~hybrid_pin.reports.MIN_TIME_STEP`, T] (default :data:`DEFAULT_DT`, or T when
shorter); at most :data:`MAX_STEPS` steps ceil(T / dt); ``--u0``, ``--du0`` and a constant
``--tau`` with one value per actuated joint, each of magnitude at most 1e9
(``spec.limits.MAX_MAGNITUDE``); a ``--tau`` CSV's time column as
:func:`hybrid_pin.reports.check_time_column`, its forces at most 1e9 [N, N·m].
"""

from __future__ import annotations

import argparse
import io
import json
import sys
from pathlib import Path

import numpy as np

from hybrid_pin import hydraulics
from hybrid_pin._extras import require_plots
from hybrid_pin._files import check_output_dir, write_files
from hybrid_pin._progress import ProgressBar
from hybrid_pin._tables import MAX_CSV_ROWS, csv_text, read_columns
from hybrid_pin.cli.check import add_assembly_mode_argument, load_robot, reference_configuration
from hybrid_pin.cli.options import add_output_dir_arguments
from hybrid_pin.cli.statics import HYDRAULICS_FILE, add_load_arguments, check_load_arguments
from hybrid_pin.exceptions import HybridPinError, InputLimitError, JointLimitError, SpecError
from hybrid_pin.poses import parse_pose_text, parse_rates_text, pose_to_u
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.reports import (
    MAX_TIME,
    MIN_TIME_STEP,
    build_tool_loads,
    check_magnitudes,
    check_time_column,
)
from hybrid_pin.simulation import SimulationResult, resolve_hold
from hybrid_pin.spec.limits import MAX_MAGNITUDE, check_number

__all__ = ["DEFAULT_DT", "HELP", "MAX_STEPS", "OUTPUT_FILES", "add_arguments", "check_steps", "check_vector",
           "hold_argument", "hold_of", "load_tau_table", "run", "simulation_csv"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "forward simulation under actuator forces (energy, closure residual, end stops)"
DEFAULT_DT = 1e-3  #: largest RK4 step [s]
OUTPUT_FILES = ("simulation.csv", "simulation.json", "simulation.png")  #: written (checked first)
#: most RK4 steps of one run: simulation.csv has steps + 1 rows, which the package's own CSV
#: reader reads back (MAX_CSV_ROWS); 1e6 steps are 17 min at 1 kHz, minutes of RK4, ~0.5 GB
MAX_STEPS = MAX_CSV_ROWS - 1


def _vector_argument(text: str) -> np.ndarray:
    """argparse type of a comma-separated vector of finite numbers."""
    try:
        v = np.array([float(x) for x in text.split(",")], dtype=float)
    except ValueError:
        v = np.array([np.nan])
    if not np.isfinite(v).all():
        raise argparse.ArgumentTypeError(f"expected v1,v2,... with finite numbers, got "
                                         f"{text[:80]!r}")
    return v


def _positive(text: str, what: str = "a positive number [s]") -> float:
    try:
        value = float(text)
    except ValueError:
        value = float("nan")
    if not (np.isfinite(value) and value > 0):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text[:80]!r}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``simulate``."""
    parser.add_argument("robot", help="description: SPEC.yaml or a generated URDF")
    add_assembly_mode_argument(parser)
    parser.add_argument("--tau", required=True, metavar="CSV|CONSTANT",
                        help="actuator forces [N*m or N]: a CSV of t and the actuated joints by "
                             "name, or an output of dynamics/simulate/optimize (its tau_ "
                             "columns; linearly interpolated), or v1,v2,... constant")
    parser.add_argument("--t-end", required=True, type=_positive, metavar="T",
                        help="duration [s]")
    parser.add_argument("--dt", type=_positive, default=None,
                        help=f"largest RK4 step [s], at most T (default {DEFAULT_DT:g} s, or T "
                             "when shorter)")
    parser.add_argument("--u0", metavar="U1,U2,...|JOINT=VALUE,...",
                        help="initial pose: one value per actuated joint [rad or m, or with "
                             "deg/mm], or JOINT=VALUE items of any joints (e.g. "
                             "q_main=30deg,fold_stroke=300mm; the others at the reference "
                             "pose) (default: the mid-range reference pose)")
    parser.add_argument("--du0", metavar="V1,V2,...|JOINT=RATE,...",
                        help="initial u̇: one rate per actuated joint [rad/s or m/s, or with "
                             "deg/s, mm/s], or JOINT=RATE items (e.g. q2=10deg/s; the others "
                             "at rest) (default 0)")
    add_load_arguments(parser)
    parser.add_argument("--hold", type=hold_argument, action="append", default=[],
                        metavar="JOINT[=K|=oil[:BETA]]",
                        help="hold an actuated joint: JOINT alone = a locked valve (its stroke "
                             "held, its holding force in the tau column), JOINT=K = an oil "
                             "column of stiffness K [N/m or N*m/rad] added to its input force, "
                             "JOINT=oil[:BETA] = a cylinder's own oil (K = beta*sum A^2/V at "
                             "u0, beta [Pa] default 1.4e9) (repeatable)")
    add_output_dir_arguments(parser)


def hold_argument(text: str) -> tuple[str, float | str | None]:
    """argparse type of ``--hold``: ``JOINT`` (a locked valve), ``JOINT=K``, K > 0 finite
    [N/m or N·m/rad] (an oil column), or ``JOINT=oil[:BETA]`` (a described cylinder's own oil
    columns, :func:`hybrid_pin.hydraulics.oil_column_stiffness` at u0, β [Pa] default
    :data:`~hybrid_pin.hydraulics.BULK_MODULUS`); the joint is checked once the robot is read."""
    name, sep, value = text.partition("=")
    if not name:
        raise argparse.ArgumentTypeError(f"expected JOINT or JOINT=K, got {text[:80]!r}")
    if not sep:
        return name, None
    word, _, beta = value.partition(":")
    what = "JOINT=K with a stiffness K > 0 [N/m or N*m/rad], or JOINT=oil[:BETA > 0 Pa]"
    if word == "oil":
        return name, repr(_positive(beta, what)) if beta else repr(hydraulics.BULK_MODULUS)
    return name, _positive(value, what)


def hold_of(args: argparse.Namespace) -> dict[str, float | None]:
    """``--hold`` as ``{joint: None | K}``; a joint held twice is refused (SpecError)."""
    hold = dict(args.hold)
    if len(hold) != len(args.hold):
        names = [name for name, _ in args.hold]
        raise SpecError("--hold", sorted({n for n in names if names.count(n) > 1}),
                        "each joint held once")
    for name, k in hold.items():
        if k is not None and not isinstance(k, str):  # (β of oil [Pa] passes 1e9: unbounded)
            check_number(k, f"--hold {name}")
    return hold


def _oil_columns(robot, hold: dict, u0: np.ndarray) -> tuple[dict, dict]:
    """``hold`` with each ``JOINT=oil`` (β as text) as the cylinder's stiffness at u0; the
    summary's words for every hold."""
    out, said = {}, {}
    for name, k in hold.items():
        if isinstance(k, str):
            q = float(u0[list(robot.u_names).index(name)])
            out[name] = hydraulics.oil_column_stiffness(robot, name, q, float(k))
            said[name] = f"oil column K = {out[name]:.6g} (beta = {float(k):.6g} Pa at {q:.6g} m)"
        else:
            out[name] = k
            said[name] = "locked valve" if k is None else f"oil column K = {k:.6g}"
    return out, said


def check_steps(t_end: float, dt: float) -> int:
    """The number of RK4 steps ceil(t_end / dt) of ``--t-end`` and ``--dt`` [s], or a typed
    error naming the option: t_end in (0, MAX_TIME], dt in [MIN_TIME_STEP, t_end], at most
    :data:`MAX_STEPS` steps."""
    t_end = check_number(t_end, "--t-end", limit=MAX_TIME)
    if not t_end >= MIN_TIME_STEP:
        raise SpecError("--t-end", t_end, f"a duration of at least {MIN_TIME_STEP:g} s")
    dt = check_number(dt, "--dt", limit=MAX_TIME)
    if not MIN_TIME_STEP <= dt <= t_end:
        raise SpecError("--dt", dt, f"a step in [{MIN_TIME_STEP:g}, --t-end = {t_end:.6g}] s")
    steps = int(np.ceil(t_end / dt - 1e-12))
    if steps > MAX_STEPS:
        raise InputLimitError("--t-end / --dt", f"{t_end:.6g} s / {dt:.6g} s = {steps} steps",
                              MAX_STEPS, "RK4 steps (one CSV row each: shorten --t-end or "
                              "raise --dt)")
    return steps


def _u0_values(robot, text: str) -> dict[str, float]:
    """``--u0`` as ``{joint: value}`` [rad or m] (:func:`hybrid_pin.poses.parse_pose_text`);
    a positional list must have one value per actuated joint (SpecError naming them)."""
    if "=" not in text and len(text.split(",")) != robot.n_u:
        raise SpecError("--u0", text, f"{robot.n_u} values, one per actuated joint "
                        f"{list(robot.u_names)} (units allowed: 30deg, 620mm), or "
                        "JOINT=VALUE items")
    return parse_pose_text(robot, text, "--u0")


def check_vector(option: str, value: np.ndarray, names: tuple[str, ...],
                 limit: float = MAX_MAGNITUDE) -> np.ndarray:
    """``value`` if it has one entry per actuated joint of magnitude at most ``limit``, else a
    SpecError (InputLimitError for the magnitude) naming ``option`` and the joints."""
    if value.shape != (len(names),):
        raise SpecError(option, value.tolist(), f"{len(names)} values, one per actuated joint "
                        f"{list(names)}")
    for name, v in zip(names, value.tolist()):
        check_number(v, f"{option} {name}", limit=limit)
    return value


def load_tau_table(path: str | Path, u_names: tuple[str, ...]) -> tuple[np.ndarray, np.ndarray]:
    """(t (N,), TAU (N, n)) from a CSV of ``t`` [s] and one column per actuated joint, or of
    ``t`` and every ``tau_<joint>`` among other columns (the package's own outputs).

    Raises:
        SpecError, MissingReferenceError, InputLimitError: an unreadable file, an unknown or
            missing column, a value that is not a finite number or beyond 1e9, times that
            :func:`hybrid_pin.reports.check_time_column` refuses.
    """
    field, tau_names = "--tau", [f"tau_{n}" for n in u_names]
    cols = read_columns(path, field, ["t", *tau_names], 2, True, ignore_others=True)
    if all(c in cols for c in tau_names):  # dynamics.csv, simulation.csv, optimization.csv
        cols = {k.removeprefix("tau_"): v for k, v in cols.items()}
    else:
        cols = read_columns(path, field, ["t", *u_names], min_rows=2, strip_units=True)
    if missing := [c for c in ["t", *u_names] if c not in cols]:
        raise SpecError(f"{field} columns", sorted(cols), f"each of {['t', *u_names]} once "
                        f"(missing {missing})", source=str(path))
    t = check_time_column(cols["t"], f"{field} column t", str(path))
    check_magnitudes({n: cols[n] for n in u_names}, field, str(path))
    return t, np.column_stack([cols[n] for n in u_names])


def _tau_function(text: str, u_names: tuple[str, ...], t_end: float):
    """τ_u(t): a constant (n,) array, or a callable interpolating the CSV linearly."""
    if not Path(text).exists():
        try:
            tau = _vector_argument(text)
        except argparse.ArgumentTypeError as exc:
            raise SpecError("--tau", text, "an existing CSV file or v1,v2,... (finite numbers "
                            f"[N*m or N] for {list(u_names)})") from exc
        return check_vector("--tau", tau, u_names), "constant"
    t, TAU = load_tau_table(text, u_names)
    if t[0] > 0.0 or t[-1] < t_end:
        raise SpecError("--tau column t", f"[{t[0]:.6g}, {t[-1]:.6g}] s", f"times covering "
                        f"[0, {t_end:.6g}] s (the forces are not extrapolated)", source=text)

    def tau_of_t(tk: float) -> np.ndarray:
        return np.array([np.interp(tk, t, TAU[:, j]) for j in range(TAU.shape[1])])

    return tau_of_t, f"CSV {text} ({len(t)} samples, linear interpolation)"


def _units(robot) -> tuple[list[str], list[str]]:
    prismatic = [robot.joint_types[n] == "prismatic" for n in robot.u_names]
    return ["m" if p else "rad" for p in prismatic], ["N" if p else "N*m" for p in prismatic]


def simulation_csv(robot, res: SimulationResult, tau: np.ndarray) -> str:
    """CSV text of a run: t, u, u̇, τ_u, energies, work, balance, residual, σ_min (units)."""
    u_units, tau_units = _units(robot)
    names = robot.u_names
    header = ["t [s]", *(f"{n} [{u}]" for n, u in zip(names, u_units, strict=True)),
              *(f"d_{n} [{u}/s]" for n, u in zip(names, u_units, strict=True)),
              *(f"tau_{n} [{u}]" for n, u in zip(names, tau_units, strict=True)),
              "kinetic [J]", "potential [J]", "work [J]", "energy_balance [J]",
              "closure_residual [m or rad]", "sigma_min_Jz [-]"]
    table = np.column_stack([res.t, res.U, res.dU, tau, res.kinetic, res.potential, res.work,
                             res.energy_balance, res.residual, res.sigma_min])
    return csv_text(header, table)


def _summary(robot, res: SimulationResult, args: argparse.Namespace, tau_source: str,
             stop: HybridPinError | None) -> dict:
    return {
        "robot": robot.name, "u_names": list(robot.u_names), "tau": tau_source,
        "t_end_requested [s]": args.t_end, "t_reached [s]": float(res.t[-1]) if len(res.t) else 0.0,
        "steps_recorded": len(res.t), "dt_max [s]": args.dt,
        "end_stop_model": "event stop: the run stops at the first RK4 step outside an actuated "
                          "joint's position limits (no impact or contact force)",
        "stopped_at_limit": None if not isinstance(stop, JointLimitError) else {
            "joint": stop.joint, "time [s]": stop.time, "step": stop.sample,
            "value": stop.value, "limits": list(stop.limits)},
        "stopped_by": None if stop is None or isinstance(stop, JointLimitError) else {
            "error": type(stop).__name__, "time [s]": getattr(stop, "time"),  # noqa: B009
            "loop": getattr(stop, "loop", None), "message": str(stop).splitlines()[0]},
        "energy_drift [J]": res.energy_drift if len(res.t) else 0.0,
        "max_closure_residual": float(res.residual.max()) if len(res.t) else 0.0,
        "min_sigma_min_Jz": float(res.sigma_min.min()) if len(res.t) else None,
        "u_final": res.U[-1].tolist() if len(res.t) else None,
    }


def _figure(robot, res: SimulationResult, title: str) -> bytes:
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    u_units, _ = _units(robot)
    fig = Figure(figsize=(7, 6))
    FigureCanvasAgg(fig)
    ax1, ax2 = fig.add_subplot(2, 1, 1), fig.add_subplot(2, 1, 2)
    for j, n in enumerate(robot.u_names):
        ax1.plot(res.t, res.U[:, j], label=f"{n} [{u_units[j]}]")
    ax1.set_ylabel("u")
    ax1.legend(loc="best", fontsize=8)
    ax1.set_title(title)
    ax2.plot(res.t, res.energy_balance - res.energy_balance[:1], label="K + P − W − (at t=0)")
    ax2.set_xlabel("t [s]")
    ax2.set_ylabel("energy balance drift [J]")
    ax2.legend(loc="best", fontsize=8)
    for ax in (ax1, ax2):
        ax.grid(True, alpha=0.3)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    return buf.getvalue()


def run(args: argparse.Namespace) -> int:
    """Simulate into ``args.out`` and print the summary as JSON; returns 0 (2 at an end stop,
    after writing the run up to it)."""
    require_plots("the simulate plots")  # the figure: fail now, not after the computing
    out = check_output_dir(args.out, (*OUTPUT_FILES, HYDRAULICS_FILE), force=args.force)
    if args.dt is None:  # the default step, or the whole run when it is shorter
        args.dt = min(DEFAULT_DT, args.t_end)
    steps = check_steps(args.t_end, args.dt)  # before the robot is even loaded
    check_load_arguments(args)
    hold = hold_of(args)
    robot = load_robot(args)  # with --assembly-mode
    resolve_hold(tuple(robot.u_names), {n: None if isinstance(k, str) else k
                                        for n, k in hold.items()})  # unknown: refused now
    u0_values = None if args.u0 is None else _u0_values(robot, args.u0)
    du0 = np.zeros(robot.n_u) if args.du0 is None else parse_rates_text(robot, args.du0)
    tau_fn, tau_source = _tau_function(args.tau, robot.u_names, args.t_end)
    if u0_values is not None and set(u0_values) == set(robot.u_names):
        u0 = np.array([u0_values[n] for n in robot.u_names])
    else:
        s0, ok = reference_configuration(robot)
        if not ok:
            raise SpecError("--u0", args.u0, "an initial u: no mid-range reference pose "
                            "closes every loop; give every actuated joint "
                            f"{list(robot.u_names)}")
        u0 = s0[robot.u_idx] if u0_values is None else \
            pose_to_u(robot, u0_values, guess=s0).u
    hold, held_as = _oil_columns(robot, hold, u0)
    dyn = ReducedDynamics(robot)
    bar = ProgressBar(steps, "simulating", enabled=False if args.quiet else None)
    stop: HybridPinError | None = None  # (an end stop, or a step whose loops cannot close)
    try:
        res = dyn.simulate(u0, du0, tau_fn, args.t_end, args.dt, stop_at_limits=True,
                           progress=bar, loads=build_tool_loads(robot, args.tool_force),
                           payload=args.payload, hold=hold)
    except HybridPinError as exc:
        if getattr(exc, "result", None) is None:  # (u0 outside the limits: nothing simulated)
            raise
        stop, res = exc, getattr(exc, "result")  # noqa: B009
    finally:
        bar.close()
    tau = res.tau  # the forces applied: the input, an oil column's, a locked valve's
    assert tau is not None  # simulate() records them
    summary = _summary(robot, res, args, tau_source, stop)
    states = hydraulics.compute_hydraulics(robot, tau, res.dU) if len(res.t) else ()
    summary["hydraulics"] = hydraulics.hydraulics_peaks(states, res.t)  # cylinders' peaks
    summary.update({"payload [kg]": args.payload,
                    "tool_force [N]": None if args.tool_force is None else list(args.tool_force),
                    "hold": held_as})
    title = f"simulation of {robot.name}" + ("" if stop is None else f" (stopped: {stop.joint} at "
                                             "its limit)" if isinstance(stop, JointLimitError)
                                             else f" (stopped: {type(stop).__name__})")
    contents: tuple[bytes | str, ...] = (simulation_csv(robot, res, tau),
                                         json.dumps(summary, indent=2) + "\n",
                                         _figure(robot, res, title))
    files: dict[str | Path, bytes | str] = {out / n: c for n, c in zip(OUTPUT_FILES, contents)}
    if states:
        files[out / HYDRAULICS_FILE] = hydraulics.hydraulics_csv(states, "t [s]", res.t)
    write_files(files,
                inputs=tuple(p for p in (args.robot, args.tau) if Path(p).exists()),
                force=args.force, manifest=True)
    print(json.dumps(summary, indent=2))
    if stop is not None:
        sys.stdout.flush()
        raise stop  # exit 2 with the one-line error (what was simulated is written)
    return 0
