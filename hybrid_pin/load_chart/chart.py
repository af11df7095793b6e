"""The load chart: the rated capacity [kg] at the tool point over outreach × height (issue 26).

A crane's load chart gives, for each position of the hook, the largest payload the machine may
hold there. :func:`compute_load_chart` builds it on a grid of outreach r (the horizontal
distance of the tool point, the end-effector frame's origin, from the slew axis) and height h
(the tool point's world z), with the slew joint held (at 0 unless ``fix`` gives it):

1. the tool point is placed at (r, h) by the package's inverse kinematics
   (:func:`hybrid_pin.kinematics.solve_inverse_kinematics`) with the held joints fixed
   (``fix``; the slew joint at 0), on the plane the free joints move it in
   (:mod:`hybrid_pin.load_chart.targets`: a held wrist tilt or a tool beside the boom keeps
   it at a lateral offset c from the slew axis, and the point of outreach r lies at the
   in-plane reach √(r² − c²)). A point the IK cannot reach (from its grid neighbour, then
   from the start pose), or an outreach below |c|, is marked unreachable with the reason in
   a sentence (:attr:`LoadChart.reason`), not an error;
2. the holding forces are linear in the payload mass m (a point mass at the tool point adds
   m·g to the gravity load): τ_u(m) = τ0 + m·τ1, from two statics evaluations of
   :class:`~hybrid_pin.reduction.ReducedDynamics` (no payload and :data:`PROBE_MASS`);
3. each actuator k bounds m by its force limits (:func:`hybrid_pin.actuators.effort_bounds`,
   the one owner: push and pull of a cylinder): m ≤ (upper_k − τ0_k)/τ1_k where τ1_k > 0
   ("push"), m ≤ (lower_k − τ0_k)/τ1_k where τ1_k < 0 ("pull");
4. with a :class:`Footprint` (support polygon and carrier), each footprint edge e bounds m by
   tipping. The rule (ISO 4305 / EN 12999 style: the tipping load is ``safety`` × the rated
   load): about the edge's line, with d(p) the horizontal distance of a point p outside the
   edge (positive outside, negative inside the footprint),

       Σ_bodies m_i·g·d(c_i) + m_c·g·d(c_c) + safety·m·g·d(p_tool) ≤ 0,

   i.e. the stabilising moment of the dead weights (arm bodies at their centres of mass c_i,
   carrier m_c at c_c) is at least the overturning moment of ``safety`` × the payload.

The capacity is the smallest bound (never below 0); the one that gives it *governs*
(``"boom_stroke:push"``, ``"q4:negative"`` for a revolute joint's torque, or
``"tipping:c1-c2"`` for the edge from corner 1 to corner 2). Where the arm exceeds a limit
unladen, the capacity is 0 and that limit governs; where nothing bounds m it is ``inf`` and
``"none"`` governs. The grid is bounded (:data:`MAX_CHART_POINTS`) before any work.

Symbols: u (n,) actuated coordinates [rad, m]; s (nq,) configuration; τ0 (n,) holding forces
unladen [N, N·m]; τ1 (n,) their change per kg of payload [N/kg, N·m/kg]; g gravity [m/s²].
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.closures import LWA
from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError
from hybrid_pin.exceptions import UnreachableTargetError as _Unreachable
from hybrid_pin.kernels.at_state import state_velocity_maps
from hybrid_pin.kinematics import solve_inverse_kinematics
from hybrid_pin.load_chart.start import start_pose
from hybrid_pin.load_chart.targets import build_chart_plane, lateral_offset_reason
from hybrid_pin.load_chart.tipping import Footprint, compute_body_masses, compute_tipping_bounds
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import check_number
from hybrid_pin.workspace import UNREACHABLE_ERRORS, serpentine_order

__all__ = ["DEFAULT_SAFETY", "MAX_CHART_POINTS", "PROBE_MASS", "SLEW_AXIS_TOL", "LoadChart",
           "compute_capacity", "compute_load_chart", "slew_axis", "slew_axis_tilt"]

log = logging.getLogger(__name__)

#: most grid points of one chart: each costs an inverse kinematics (a few assemblies, ~ms) and
#: two statics evaluations; 10,000 is a 100 × 100 chart, minutes on one core
MAX_CHART_POINTS = 10_000
#: the payload [kg] of the second statics evaluation: of the order of a crane's rated loads, so
#: τ(M) − τ0 = M·τ1 is as large as the arm's own forces and the difference loses no digits
PROBE_MASS = 1000.0
#: the tipping safety factor by default [-]: EN 12999's static stability test loads a loader
#: crane with 1.25 x its rated load (ISO 4305 asks 1/0.75 = 1.33 of mobile cranes)
DEFAULT_SAFETY = 1.25
#: the first joint is the slew joint when its axis is within this of the vertical [-]
#: (|axis · g/|g|| ≥ 1 − SLEW_AXIS_TOL)
SLEW_AXIS_TOL = 1e-9
#: singular values of the tool point's Jacobian below this × the largest count as zero when
#: the redundancy of the free joints is checked [-]
RANK_TOL = 1e-9
#: the errors that make a grid point unreachable (anything else propagates)
_UNREACHABLE = (*UNREACHABLE_ERRORS, _Unreachable)


@dataclass(frozen=True)
class LoadChart:
    """The rated capacity over an outreach × height grid (rows: heights, columns: radii).

    Attributes:
        radius: (nr,) outreach values [m]; height: (nh,) tool heights, world z [m].
        u_names: actuated joints, the last axis of ``U``, ``tau0``, ``tau1``.
        fixed: joint -> held value [rad, m] (the slew joint at 0 included).
        axis_point: (3,) a point of the slew axis [m]; direction: (3,) the horizontal unit
            vector of the arm's plane, toward the tool (:class:`~.targets.ChartPlane`).
        reachable: (nh, nr) bool; capacity: (nh, nr) [kg] (NaN unreachable, inf unbounded).
        governing: (nh, nr) the governing limit per point ("" where unreachable).
        U: (nh, nr, n) [rad, m]; S: (nh, nr, nq); tau0: (nh, nr, n) [N, N·m];
        tau1: (nh, nr, n) [N/kg, N·m/kg] (NaN where unreachable).
        lower, upper: (n,) the actuators' force limits used [N, N·m].
        safety: the tipping safety factor [-]; footprint: the support polygon, or None.
        reason: (nh, nr) why a point is unreachable, a sentence ("" where reachable).
        normal: (3,) unit normal of the plane the free joints move the tool point in, or
            None (they move it in space); lateral: (nh,) its lateral offset from the slew
            axis per height [m] (0: the plane holds the axis); axis_tilt: slew_axis_tilt [rad].
    """

    radius: np.ndarray
    height: np.ndarray
    u_names: tuple[str, ...]
    fixed: dict[str, float]
    axis_point: np.ndarray
    direction: np.ndarray
    reachable: np.ndarray
    capacity: np.ndarray
    governing: np.ndarray
    U: np.ndarray
    tau0: np.ndarray
    tau1: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    safety: float
    footprint: Footprint | None
    S: np.ndarray = field(repr=False)
    reason: np.ndarray | None = field(default=None, repr=False)
    normal: np.ndarray | None = None
    lateral: np.ndarray | None = None
    axis_tilt: float | None = None

    def capacity_at(self, radius: float, height: float | None = None) -> float:
        """Capacity [kg] at the grid point nearest (radius, height) (with no height: the
        smallest over the column of heights at that radius among the reachable points)."""
        j = int(np.abs(self.radius - radius).argmin())
        if height is not None:
            return float(self.capacity[int(np.abs(self.height - height).argmin()), j])
        col = self.capacity[:, j][self.reachable[:, j]]
        return float(col.min()) if col.size else float("nan")

    def summary(self) -> dict[str, Any]:
        """JSON-ready: the grid, the rule, counts, the governing limits and their share."""
        ok = self.reachable
        counts: dict[str, int] = {}
        for g in self.governing[ok]:
            counts[str(g)] = counts.get(str(g), 0) + 1
        cap = self.capacity[ok]
        finite = cap[np.isfinite(cap)]
        return {
            "units": {"radius": "m", "height": "m", "capacity": "kg", "tau": "N or N*m",
                      "carrier_mass": "kg", "footprint": "m"},
            "radius_m": self.radius.tolist(), "height_m": self.height.tolist(),
            "points": int(ok.size), "reachable": int(ok.sum()),
            "fixed": dict(self.fixed), "axis_point_m": self.axis_point.tolist(),
            "slew_axis_tilt_deg": None if self.axis_tilt is None else
            float(np.degrees(self.axis_tilt)),
            "plane_direction": self.direction.tolist(),
            "plane_normal": None if self.normal is None else self.normal.tolist(),
            "lateral_offset_m": None if self.lateral is None else self.lateral.tolist(),
            "unreachable": self.unreachable_reasons(),
            "effort_lower": dict(zip(self.u_names, self.lower.tolist(), strict=True)),
            "effort_upper": dict(zip(self.u_names, self.upper.tolist(), strict=True)),
            "tipping_rule": "sum of dead-weight moments + safety * payload moment <= 0 about "
                            "each footprint edge (the tipping load is safety x the rated load)",
            "safety": self.safety,
            "footprint": None if self.footprint is None else {
                "corners_m": self.footprint.corners.tolist(),
                "carrier_mass_kg": self.footprint.carrier_mass,
                "carrier_com_m": self.footprint.carrier_com.tolist(),
                "edges": list(self.footprint.edge_names)},
            "governing_counts": counts,
            # reachable points where the arm exceeds a limit (or tips) unladen: rated 0 kg
            "zero_capacity_points": int((cap == 0.0).sum()),
            "min_capacity_kg": float(finite.min()) if finite.size else None,
            "max_capacity_kg": float(finite.max()) if finite.size else None,
        }

    def unreachable_reasons(self) -> list[dict[str, Any]]:
        """The distinct reasons of the unreachable points, each with its point count."""
        if self.reason is None:
            return []
        counts: dict[str, int] = {}
        for text in self.reason[~self.reachable]:
            counts[str(text)] = counts.get(str(text), 0) + 1
        return [{"points": k, "reason": text} for text, k in counts.items()]


def compute_capacity(tau0: np.ndarray, tau1: np.ndarray, lower: np.ndarray,
                     upper: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Per actuator, the largest payload its limits allow, and the side that bounds it.

    Args:
        tau0: (n,) holding forces unladen [N, N·m]; tau1: (n,) per kg [N/kg, N·m/kg].
        lower, upper: (n,) force limits (:func:`~hybrid_pin.actuators.effort_bounds`).

    Returns:
        (bound, side): (n,) m_max [kg] (0 where τ0 is already outside the limits, inf where
        τ1 = 0), and +1 where the upper limit binds, −1 the lower, 0 none.
    """
    bound = np.full(tau0.shape, np.inf)
    side = np.zeros(tau0.shape, dtype=int)
    with np.errstate(divide="ignore", invalid="ignore"):
        up, down = tau1 > 0.0, tau1 < 0.0
        bound[up] = (upper[up] - tau0[up]) / tau1[up]
        bound[down] = (lower[down] - tau0[down]) / tau1[down]
    side[up], side[down] = 1, -1
    over, under = tau0 > upper, tau0 < lower  # unladen beyond a limit: nothing is allowed
    bound[over | under] = 0.0
    side[over], side[under] = 1, -1
    return np.maximum(bound, 0.0), side


def slew_axis(robot: HybridRobot) -> tuple[np.ndarray, str | None]:
    """A point of the slew axis [m] and the slew joint's name (None: the first joint is not an
    actuated revolute about the vertical: the radius is then taken from the vertical through
    the first joint's origin)."""
    point, axis, g = _first_axis(robot)
    name = robot.model.names[1]
    vertical = np.linalg.norm(g) > 0 and abs(axis @ g) >= (1.0 - SLEW_AXIS_TOL) * np.linalg.norm(g)
    return point, (name if vertical and name in robot.u_names else None)


def slew_axis_tilt(robot: HybridRobot) -> float | None:
    """The angle [rad] of the first joint's (revolute) axis from gravity's vertical, in
    [0, π/2] (None: the first joint is no revolute, or gravity is zero)."""
    _, axis, g = _first_axis(robot)
    na, ng = np.linalg.norm(axis), np.linalg.norm(g)
    return float(np.arccos(min(abs(axis @ g) / (na * ng), 1.0))) if na > 0 and ng > 0 else None


def _first_axis(robot: HybridRobot) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The first joint's origin [m] and axis (world; zero if it is no revolute) at the neutral
    configuration, and gravity [m/s²]."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, pin.neutral(model))
    point = data.oMi[1].translation.copy()
    g = np.asarray(model.gravity.linear, dtype=float)
    joint = model.joints[1]
    axis = np.array({"RX": (1, 0, 0), "RY": (0, 1, 0), "RZ": (0, 0, 1)}.get(
        joint.shortname().replace("JointModel", ""), (0, 0, 0)), dtype=float)
    if hasattr(joint, "extract") and "RevoluteUnaligned" in joint.shortname():
        axis = np.asarray(joint.extract().axis, dtype=float)
    return point, data.oMi[1].rotation @ axis, g


def _check_fix(robot: HybridRobot, fix: Mapping[str, float] | None) -> dict[str, float]:
    out = {}
    model = robot.model
    for name, value in dict(fix or {}).items():
        if name not in robot.u_names:
            raise MissingReferenceError("--fix", name, robot.u_names)
        value = check_number(value, f"--fix {name}")
        iq = robot.u_idx[robot.u_names.index(name)]
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if not lo <= value <= hi:
            raise SpecError(f"--fix {name}", value, f"a value within the joint's limits "
                            f"[{lo:.6g}, {hi:.6g}]")
        out[name] = value
    return out


def _check_redundancy(robot: HybridRobot, s: np.ndarray, free: list[str]) -> np.ndarray:
    """SpecError unless the free joints move the tool point independently at s; returns
    their (3, len(free)) tool Jacobian [m/s per unit rate]."""
    pin.computeJointJacobians(robot.model, robot.data, s)
    pin.updateFramePlacements(robot.model, robot.data)
    jac = pin.getFrameJacobian(robot.model, robot.data, robot.ee_frame, LWA)[:3] @ \
        state_velocity_maps(robot, s)[0]
    jac = jac[:, [robot.u_names.index(n) for n in free]]
    sv = np.linalg.svd(jac, compute_uv=False) if jac.size else np.zeros(0)
    rank = int((sv > RANK_TOL * sv.max()).sum()) if sv.size and sv.max() > 0 else 0
    if rank < len(free):
        raise SpecError("--fix", sorted(set(robot.u_names) - set(free)),
                        f"{len(free) - rank} more of the free joints {free} held (the tool "
                        f"point has {rank} independent directions: a redundant arm)")
    return np.asarray(jac)


def _grid(name: str, values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=float).ravel()
    if v.size < 1 or not np.isfinite(v).all() or (np.diff(v) <= 0).any():
        raise SpecError(name, values, "increasing finite values [m]")
    for x in v:
        check_number(float(x), name)
    return v


def compute_load_chart(robot: HybridRobot, radius, height, *,
                       fix: Mapping[str, float] | None = None,
                       footprint: Footprint | None = None, safety: float = DEFAULT_SAFETY,
                       progress: Callable[[int], None] | None = None) -> LoadChart:
    """The rated capacity at the tool point over radius × height (module docstring).

    Args:
        robot: the arm; radius: (nr,) outreach values [m], increasing; height: (nh,) tool
            heights [m], world z, increasing.
        fix: joint -> value [rad, m] of actuated joints held (the slew joint is held at 0
            unless given here).
        footprint: support polygon and carrier for the tipping check (None: no tipping).
        safety: the factor on the payload's overturning moment [-], at least 1.
        progress: called with the index of the last grid point done.

    Raises:
        InputLimitError: more than :data:`MAX_CHART_POINTS` points (before any work).
        SpecError: a bad grid, ``fix`` or ``safety`` (naming it); free joints that are
            redundant for a tool point (naming them); tipping with gravity not along −z.
        MissingReferenceError: ``fix`` names a joint that is not actuated.
    """
    radius, height = _grid("--radius", radius), _grid("--height", height)
    if radius.size * height.size > MAX_CHART_POINTS:
        raise InputLimitError("--radius/--height", f"{radius.size} x {height.size} = "
                              f"{radius.size * height.size:,} points", f"{MAX_CHART_POINTS:,}",
                              "grid points")
    safety = check_number(safety, "--safety")
    if not safety >= 1.0:
        raise SpecError("--safety", safety, "a factor of at least 1 [-]")
    fixed = _check_fix(robot, fix)
    g = np.asarray(robot.model.gravity.linear, dtype=float)
    if footprint is not None and not (g[2] < 0.0 and np.allclose(g[:2], 0.0, atol=0.0)):
        raise SpecError("gravity", g.tolist(), "gravity along -z for a tipping check "
                        "(the footprint lies in the world x-y plane)")
    axis_point, slew = slew_axis(robot)
    if slew is not None and slew not in fixed:
        fixed[slew] = 0.0
    free = [n for n in robot.u_names if n not in fixed]
    u_start, s_start = start_pose(robot, fixed)
    plane = build_chart_plane(axis_point, robot.frame_position(s_start),
                              _check_redundancy(robot, s_start, free))
    lower, upper = effort_bounds(robot)
    dyn = ReducedDynamics(robot)
    n, nq, nh, nr = robot.n_u, robot.nq, height.size, radius.size
    U, S = np.full((nh, nr, n), np.nan), np.full((nh, nr, nq), np.nan)
    tau0, tau1 = np.full((nh, nr, n), np.nan), np.full((nh, nr, n), np.nan)
    capacity = np.full((nh, nr), np.nan)
    governing = np.full((nh, nr), "", dtype=object)
    reason = np.full((nh, nr), "", dtype=object)
    held_text = _held_text(robot, fixed, free)
    edges = footprint.edge_names if footprint is not None else ()
    zero = np.zeros(n)
    u_prev, s_prev = u_start, s_start
    held = tuple(fixed)
    for k, (i, j) in enumerate(serpentine_order((nh, nr))):
        goal = plane.target(radius[j], height[i])
        res = None
        if goal is None:
            reason[i, j] = lateral_offset_reason(plane.lateral_offset(height[i]), held_text)
        attempts = [] if goal is None else [(goal, u_prev, s_prev), (goal, u_start, s_start)]
        for target, u0, guess in attempts:
            try:
                res = solve_inverse_kinematics(robot, target, u0, guess=guess, held=held)
                break
            except _UNREACHABLE as exc:
                log.info("load chart: r=%g h=%g from u=%s: %s", radius[j], height[i],
                         u0.tolist(), exc)
                reason[i, j] = ("out of reach: no pose of the free joints within their "
                                f"limits (and with every loop closed) was found ({held_text})")
        if res is not None:
            reason[i, j] = ""
            u_prev, s_prev = res.u, res.s
            t0 = dyn.inverse_dynamics(res.u, zero, zero, guess=res.s).tau_u
            tm = dyn.inverse_dynamics(res.u, zero, zero, guess=res.s, payload=PROBE_MASS).tau_u
            U[i, j], S[i, j], tau0[i, j] = res.u, res.s, t0
            tau1[i, j] = (tm - t0) / PROBE_MASS
            bound, side = compute_capacity(t0, tau1[i, j], lower, upper)
            limits = [_side_name(robot, a, int(side[a])) for a in range(n)]
            if footprint is not None:
                masses, coms = compute_body_masses(robot, res.s)
                tip = compute_tipping_bounds(footprint, masses, coms,
                                             robot.frame_position(res.s), safety)
                bound = np.concatenate([bound, tip])
                limits += [f"tipping:{e}" for e in edges]
            best = int(np.argmin(bound)) if bound.size else -1
            capacity[i, j] = float(bound[best]) if best >= 0 else math.inf
            governing[i, j] = limits[best] if best >= 0 and np.isfinite(bound[best]) else "none"
        if progress is not None:
            progress(k)
    reachable = np.asarray(np.isfinite(U).all(axis=2))
    log.info("load chart of %s: %d of %d points reachable", robot.name, int(reachable.sum()),
             reachable.size)
    lateral = np.array([plane.lateral_offset(h) for h in height])
    return LoadChart(radius, height, tuple(robot.u_names), fixed, axis_point, plane.direction,
                     reachable, capacity, governing, U, tau0, tau1, lower, upper, safety,
                     footprint, S, reason, plane.normal, lateral, slew_axis_tilt(robot))


def _held_text(robot: HybridRobot, fixed: Mapping[str, float], free: list[str]) -> str:
    """``"free: lift, knuckle; held: tilt_stroke = 0.02 m, slew = 0 rad"``."""
    unit = {u: "m" if robot.joint_types[u] == "prismatic" else "rad" for u in robot.u_names}
    return (f"free: {', '.join(free)}; held: "
            + ", ".join(f"{k} = {v:.4g} {unit[k]}" for k, v in fixed.items()))


def _side_name(robot: HybridRobot, k: int, side: int) -> str:
    """``"boom_stroke:push"`` / ``":pull"`` (prismatic), ``"q4:positive"`` / ``":negative"``."""
    u = robot.u_names[k]
    words = ("push", "pull") if robot.joint_types[u] == "prismatic" else ("positive", "negative")
    return f"{u}:{words[0] if side >= 0 else words[1]}"
