"""An optimal control problem as a file (``hybrid-pin optimize PROBLEM.yaml``), validated into
an :class:`OcpSpec` before any solving.

A problem file (YAML, read bounded like a description: :func:`hybrid_pin.spec.io.read_yaml_file`)::

    robot: ../forging.yaml          # description or URDF, relative to this file
    horizon: 2.0                    # [s]
    dt: 0.02                        # [s] between knots (horizon / dt knots, an integer)
    integrator: rk4                 # rk4 | euler (crocoddyl's IntegratedActionModelRK / Euler)
    frame: E                        # the frame of the goal, the waypoints and the report
    start: {u: [0.0, 0.15, 0.12, 0.0]}            # or {u: {q1: 0deg, q12: 150mm, ...}}
                                                  # or {tool: [x, y, z], fix: {q4: 0}}
    goal: {position: [0.6, 0.2, 1.0]}             # [m], world; or {u: [...]} / {u: {...}}
    waypoints:                                    # optional: the frame at knot times
      - {time: 1.0, position: [0.55, 0.1, 1.1]}   # [s] (a multiple of dt), [m]
    weights: {effort: 1.0, velocity: 1.0e-3, goal: 1.0e6, terminal_velocity: 1.0e3,
              waypoints: 1.0e5, limits: 1.0e6}
    limits: {margin: 0.005, forces: true}         # stroke/angle barrier margin [m, rad];
                                                  # forces: effort bounds on τ_u (BoxFDDP)
    solver: {max_iterations: 200, stop: 1.0e-9}
    payload: 20.0                                 # optional: [kg] at the end-effector frame
    tool_force: [0.0, 0.0, -100.0]                # optional: [N] there, world axes

Costs (:func:`hybrid_pin.ocp.problem.build_problem`): effort Σ |τ_u / τ_max|² dt (τ_max the
larger force limit of each actuator, 1 where unlimited), velocity Σ |u̇|² dt, the goal (frame
position or u) and u̇ = 0 at the end, the waypoints at their knots, the limits' barrier at
every knot. Every bad field is a :class:`~hybrid_pin.exceptions.SpecError` naming it, before
any solving: a start or goal u outside the actuated joints' limits or whose loops do not close,
and a goal or waypoint position the frame reaches from none of the inverse kinematics' starts
(:data:`REACH_TOL`, :data:`REACH_SEEDS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin.exceptions import (
    AssemblyModeError,
    HybridPinError,
    LoopClosureError,
    SingularConfigurationError,
    SpecError,
    UnreachableTargetError,
    vector_text,
)
from hybrid_pin.kinematics import solve_inverse_kinematics
from hybrid_pin.poses import pose_to_u, tool_to_u
from hybrid_pin.reports import build_tool_loads
from hybrid_pin.robot import HybridRobot, load
from hybrid_pin.spec.io import read_yaml_file
from hybrid_pin.spec.limits import MAX_MAGNITUDE, check_number

__all__ = ["INTEGRATORS", "MAX_KNOTS", "OcpSpec", "Waypoint", "Weights", "load_problem",
           "problem_from_dict"]

#: the integrators of a problem file's ``integrator`` (crocoddyl's RK4 and Euler knots)
INTEGRATORS = ("rk4", "euler")
#: most knots of a problem: 10 s at 1 kHz; each knot holds a crocoddyl data object
MAX_KNOTS = 10_000
#: most waypoints of a problem
MAX_WAYPOINTS = 1_000
#: a goal or waypoint is refused as out of reach when the inverse kinematics leaves the frame
#: farther from it than this [m]: a target written to the millimetre beside a reachable one
#: (a tip on a circle, rounded) is a cost the solver pulls toward, its miss in the report
REACH_TOL = 1e-3
#: seeded starts of the reach check after the start u (a damped Newton from one start can stop
#: at a local minimum); a target that none of them reaches is refused
REACH_SEEDS = 6
_KEYS = {"robot", "horizon", "dt", "integrator", "frame", "start", "goal", "waypoints",
         "weights", "limits", "solver", "payload", "tool_force"}


@dataclass(frozen=True)
class Weights:
    """Cost weights [-] (see the module docstring)."""

    effort: float = 1.0
    velocity: float = 1e-3
    goal: float = 1e6
    terminal_velocity: float = 1e3
    waypoints: float = 1e5
    limits: float = 1e6


@dataclass(frozen=True)
class Waypoint:
    """The frame at ``position`` [m, world] at ``time`` [s], a running knot's time (a
    multiple of dt in [dt, horizon − dt])."""

    time: float
    position: np.ndarray


@dataclass(frozen=True)
class OcpSpec:
    """A validated problem (the fields of the module docstring; SI units).

    Attributes:
        robot: the robot; ``source``: the problem file, ``robot_path``: the robot's file
            (None when given in Python).
        u0: (n,) the start u; ``goal_position`` (3,) or ``goal_u`` (n,): one of them.
        payload: [kg] at the end-effector frame; tool_force: (3,) [N] there, world axes (the
            loads of ``hybrid-pin statics``, :func:`hybrid_pin.reports.build_tool_loads`).
    """

    def loads(self) -> list | None:
        """The tool force as an ``ExternalLoad`` list, or None."""
        return build_tool_loads(self.robot, None if self.tool_force is None
                                else self.tool_force.tolist())

    robot: HybridRobot
    horizon: float
    dt: float
    u0: np.ndarray
    frame: str
    integrator: str = "rk4"
    goal_position: np.ndarray | None = None
    goal_u: np.ndarray | None = None
    waypoints: tuple[Waypoint, ...] = ()
    weights: Weights = field(default_factory=Weights)
    limit_margin: float = 0.005
    force_bounds: bool = True
    max_iterations: int = 200
    stop: float = 1e-9
    source: str | None = None
    robot_path: str | None = None
    payload: float | None = None
    tool_force: np.ndarray | None = None

    @property
    def knots(self) -> int:
        """The number of intervals N = horizon / dt."""
        return int(round(self.horizon / self.dt))

    def waypoint_knots(self) -> list[int]:
        """The running knot of each waypoint (time / dt)."""
        return [int(round(wp.time / self.dt)) for wp in self.waypoints]


def _err(fld: str, value: Any, expected: str, source: str | None) -> SpecError:
    return SpecError(fld, value, expected, source)


def _number(raw: Any, fld: str, source: str | None, *, low: float = -MAX_MAGNITUDE,
            high: float = MAX_MAGNITUDE, what: str = "a number") -> float:
    """A finite number in [low, high] (text such as YAML's ``1.0e6`` read as a number:
    :func:`hybrid_pin.spec.limits.check_number`)."""
    value = check_number(raw, fld, source)
    if not low <= value <= high:
        raise _err(fld, raw, f"{what} in [{low:g}, {high:g}]", source)
    return value


def _vector(raw: Any, size: int, fld: str, source: str | None, what: str) -> np.ndarray:
    if not isinstance(raw, list) or len(raw) != size:
        raise _err(fld, raw, f"a list of {size} numbers {what}", source)
    return np.array([_number(v, f"{fld}[{k}]", source) for k, v in enumerate(raw)])


def _mapping(raw: Any, fld: str, source: str | None, keys: set[str]) -> Mapping[str, Any]:
    if not isinstance(raw, Mapping):
        raise _err(fld, raw, f"a mapping of {sorted(keys)}", source)
    bad = [k for k in raw if k not in keys]
    if bad:
        raise _err(f"{fld}.{bad[0]}" if isinstance(bad[0], str) else fld, bad[0],
                   f"one of {sorted(keys)}", source)
    return raw


def _u_limits(robot: HybridRobot) -> tuple[np.ndarray, np.ndarray]:
    """The actuated joints' position limits [rad, m] (order of ``robot.u_names``)."""
    return (robot.model.lowerPositionLimit[robot.u_idx],
            robot.model.upperPositionLimit[robot.u_idx])


def _closed_u(robot: HybridRobot, u: np.ndarray, fld: str, source: str | None) -> np.ndarray:
    """``u`` if it lies within the actuated joints' limits and its loops close, else a
    SpecError naming ``fld`` (its entry, or the loop that does not close)."""
    lo, hi = _u_limits(robot)
    for k, name in enumerate(robot.u_names):
        if not lo[k] <= u[k] <= hi[k]:
            raise _err(f"{fld}[{k}]", float(u[k]), f"a value of {name} within its limits "
                       f"[{lo[k]:g}, {hi[k]:g}] [rad or m]", source)
    try:
        robot.assemble(u)
    except (LoopClosureError, AssemblyModeError, SingularConfigurationError) as exc:
        raise _err(fld, u.tolist(), f"a pose whose loops close on the description's branches "
                   f"({type(exc).__name__}: {exc})", source) from exc
    return u


def _check_reach(robot: HybridRobot, frame: str, target: np.ndarray, u0: np.ndarray,
                 fld: str, source: str | None) -> None:
    """Refuse a target position [m, world] that the frame reaches from none of the starts
    (u0, then :data:`REACH_SEEDS` seeded u within the limits), naming ``fld``."""
    lo, hi = _u_limits(robot)
    lo, hi = np.clip(lo, -np.pi, None), np.clip(hi, None, np.pi)  # (seeds: within a turn)
    rng = np.random.default_rng(0)
    best: UnreachableTargetError | None = None
    for seed in [u0] + [rng.uniform(lo, hi) for _ in range(REACH_SEEDS)]:
        try:
            solve_inverse_kinematics(robot, target, seed, frame=frame, tol=REACH_TOL)
            return
        except UnreachableTargetError as exc:
            if best is None or exc.error < best.error:
                best = exc
    near = "" if best is None or best.nearest is None else (
        f"; the nearest point found is {vector_text(best.nearest)} m, {best.error:.3g} m away")
    raise _err(fld, target.tolist(), f"a point that frame {frame!r} reaches within the "
               f"actuated joints' limits{near}", source) from best


def _u_of(robot: HybridRobot, raw: Any, fld: str, source: str | None) -> np.ndarray:
    """u from a list (order of ``robot.u_names``) or a ``{joint: value}`` pose (units),
    within the limits and closed (:func:`_closed_u`)."""
    if isinstance(raw, list):
        return _closed_u(robot, _vector(raw, robot.n_u, fld, source,
                                        f"for {list(robot.u_names)} [rad, m]"), fld, source)
    if isinstance(raw, Mapping):
        try:
            u = pose_to_u(robot, dict(raw)).u
        except SpecError:
            raise
        except HybridPinError as exc:  # beyond a limit, not closing, in the other branch
            raise _err(fld, dict(raw), f"a pose within the limits whose loops close on the "
                       f"description's branches ({type(exc).__name__}: {exc})", source) from exc
        return _closed_u(robot, u, fld, source)
    raise _err(fld, raw, f"a list of {robot.n_u} values for {list(robot.u_names)} or a "
               "mapping {joint: value}", source)


def problem_from_dict(raw: Any, source: str | None = None, here: str | Path = ".",
                      robot: HybridRobot | None = None) -> OcpSpec:
    """Validate a parsed problem file; ``here``: the folder a relative ``robot`` starts from;
    ``robot``: use this robot instead of loading the file's (then ``robot`` may be absent).

    Raises:
        SpecError: a bad field (naming it); the robot's own errors when it is loaded.
    """
    raw = _mapping(raw, "<root>", source, _KEYS)
    robot_path = None
    if robot is None:
        name = raw.get("robot")
        if not isinstance(name, str) or not name:
            raise _err("robot", name, "the robot's description or URDF file name", source)
        path = Path(name) if Path(name).is_absolute() else Path(here) / name
        if not path.is_file():
            raise _err("robot", name, f"an existing file (looked for {path})", source)
        robot, robot_path = load(path), str(path)
    horizon = _number(raw.get("horizon"), "horizon", source, low=1e-6, high=1e6,
                      what="a duration [s]")
    dt = _number(raw.get("dt"), "dt", source, low=1e-6, high=horizon, what="a knot step [s]")
    knots = horizon / dt
    if abs(knots - round(knots)) > 1e-9 * knots or round(knots) > MAX_KNOTS:
        raise _err("dt", dt, f"a divisor of horizon {horizon:g} s into at most {MAX_KNOTS} "
                   "knots", source)
    integrator = raw.get("integrator", "rk4")
    if integrator not in INTEGRATORS:
        raise _err("integrator", integrator, f"one of {list(INTEGRATORS)}", source)
    frames = [f.name for f in robot.model.frames]
    frame = raw.get("frame", frames[robot.ee_frame])
    if frame not in frames:
        raise _err("frame", frame, f"a frame of {robot.name}: one of {frames}", source)
    start = _mapping(raw.get("start"), "start", source, {"u", "tool", "fix"})
    if "u" in start and "tool" not in start and "fix" not in start:
        u0 = _u_of(robot, start["u"], "start.u", source)
    elif "tool" in start and "u" not in start:
        fix = start.get("fix") or {}
        if not isinstance(fix, Mapping):
            raise _err("start.fix", fix, "a mapping {actuated joint: value}", source)
        tool = _vector(start["tool"], 3, "start.tool", source, "[m]")
        try:
            u0 = tool_to_u(robot, tool, fix=dict(fix)).u
        except UnreachableTargetError as exc:
            raise _err("start.tool", tool.tolist(), f"a point the end effector reaches with "
                       f"{dict(fix) or 'no joint'} held ({exc})", source) from exc
    else:
        raise _err("start", dict(start), "either {u: ...} or {tool: [x, y, z], fix: ...}",
                   source)
    goal = _mapping(raw.get("goal"), "goal", source, {"position", "u"})
    if len(goal) != 1:
        raise _err("goal", dict(goal), "either {position: [x, y, z]} or {u: ...}", source)
    goal_position = _vector(goal["position"], 3, "goal.position", source, "[m]") \
        if "position" in goal else None
    goal_u = _u_of(robot, goal["u"], "goal.u", source) if "u" in goal else None
    wp_raw = raw.get("waypoints") or []
    if not isinstance(wp_raw, list) or len(wp_raw) > MAX_WAYPOINTS:
        raise _err("waypoints", wp_raw, f"a list of at most {MAX_WAYPOINTS} waypoints", source)
    if wp_raw and round(knots) < 2:
        raise _err("waypoints", wp_raw, f"none: horizon {horizon:g} s / dt {dt:g} s is one knot "
                   "and a waypoint needs a running knot after the start (at least 2 knots)",
                   source)
    waypoints: list[Waypoint] = []
    for k, w in enumerate(wp_raw):
        w = _mapping(w, f"waypoints[{k}]", source, {"time", "position"})
        time = _number(w.get("time"), f"waypoints[{k}].time", source, low=dt,
                       high=horizon - dt, what="a time [s] of a running knot")
        if abs(time / dt - round(time / dt)) > 1e-9 * max(1.0, time / dt):
            raise _err(f"waypoints[{k}].time", time, f"a multiple of dt = {dt:g} s (a knot's "
                       "time)", source)
        same = [i for i, wp in enumerate(waypoints) if round(wp.time / dt) == round(time / dt)]
        if same:  # (a knot holds one waypoint cost: the later would replace the earlier)
            raise _err(f"waypoints[{k}].time", time, f"a knot no other waypoint is at "
                       f"(waypoints[{same[0]}] is at {waypoints[same[0]].time:g} s)", source)
        waypoints.append(Waypoint(time, _vector(w.get("position"), 3,
                                                f"waypoints[{k}].position", source, "[m]")))
    wr = _mapping(raw.get("weights", {}), "weights", source, set(Weights.__dataclass_fields__))
    weights = Weights(**{k: _number(v, f"weights.{k}", source, low=0.0, what="a weight")
                         for k, v in wr.items()})
    lim = _mapping(raw.get("limits", {}), "limits", source, {"margin", "forces"})
    margin = _number(lim.get("margin", 0.005), "limits.margin", source, low=0.0, high=1.0,
                     what="a margin [m or rad]")
    forces = lim.get("forces", True)
    if not isinstance(forces, bool):
        raise _err("limits.forces", forces, "true or false", source)
    sv = _mapping(raw.get("solver", {}), "solver", source, {"max_iterations", "stop"})
    iters = sv.get("max_iterations", 200)
    if isinstance(iters, bool) or not isinstance(iters, int) or not 1 <= iters <= 10_000:
        raise _err("solver.max_iterations", iters, "an integer in [1, 10000]", source)
    stop = _number(sv.get("stop", 1e-9), "solver.stop", source, low=0.0, high=1e6,
                   what="crocoddyl's stopping threshold")
    payload = None if raw.get("payload") is None else _number(
        raw["payload"], "payload", source, low=0.0, high=1e6, what="a mass [kg]")
    tool_force = None if raw.get("tool_force") is None else _vector(
        raw["tool_force"], 3, "tool_force", source, "[N], world axes")
    # the targets last, once every field is read: each costs an inverse kinematics
    if goal_position is not None:
        _check_reach(robot, frame, goal_position, u0, "goal.position", source)
    for k, wp in enumerate(waypoints):
        _check_reach(robot, frame, wp.position, u0, f"waypoints[{k}].position", source)
    return OcpSpec(robot=robot, horizon=horizon, dt=dt, u0=u0, frame=frame,
                   integrator=integrator, goal_position=goal_position, goal_u=goal_u,
                   waypoints=tuple(waypoints), weights=weights, limit_margin=margin,
                   force_bounds=forces, max_iterations=iters, stop=stop, source=source,
                   robot_path=robot_path, payload=payload, tool_force=tool_force)


def load_problem(path: str | Path) -> OcpSpec:
    """Read and validate a problem file (:func:`problem_from_dict`; the robot path relative to
    the file's folder)."""
    path = Path(path)
    return problem_from_dict(read_yaml_file(path), source=str(path),
                             here=path.resolve().parent)
