"""One candidate of a study: its description, its model, its metrics, as one result row.

For each candidate the base description is copied, the parameter values set at their paths,
the copy validated and built (one model per candidate), then

* ``evaluation.workspace``: the actuated coordinates not fixed are swept on a grid over their
  limits ∩ closable ranges (:func:`hybrid_pin.workspace.compute_workspace`, batch assembly),
  and the holding forces τ_u (u̇ = ü = 0, gravity, payload, tool force) are computed at every
  grid point that closes (:func:`hybrid_pin.statics.compute_holding_forces`, the batch route;
  point by point from the workspace's own states if the batch route stops);
* ``evaluation.trajectory``: the inverse dynamics of the motion (batch route, with the same
  loads).

Metrics (:data:`hybrid_pin.study.spec.METRICS`) are taken over both: the peak forces over
every pose and sample; ``workspace_area`` is the area of the surface the end effector sweeps
over the two swept coordinates, the sum over grid cells whose four corners close of the two
triangles' areas (exact for a one-to-one map of a planar arm's two coordinates to its plane;
an overestimate where the map folds over itself); ``min_transmission_deg`` is
min(μ, 180° − μ) of :func:`hybrid_pin.workspace.compute_transmission_angles`. The per-item
metrics (``min_transmission_deg:<loop>``, ``peak_effort_ratio:<actuator>`` against
:func:`hybrid_pin.actuators.effort_bounds`) take the same poses and samples one loop or
actuator at a time; ``rated_capacity:<radius>`` comes from the candidate's load chart
(:mod:`hybrid_pin.study.capacity`).

A candidate never ends the study: a typed error (a description the values made invalid, a
loop that cannot close, a dead centre on the trajectory) is a row with status ``error``, its
type and message; a violated constraint is a row with status ``infeasible`` and the
violations; otherwise status ``ok``.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.assembly import pose_free_stroke_range
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.hydraulics import PA_PER_BAR, peak_pressures
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.reports import build_tool_loads
from hybrid_pin.robot import HybridRobot, build_robot
from hybrid_pin.spec import spec_from_dict
from hybrid_pin.statics import compute_holding_forces
from hybrid_pin.study.capacity import compute_candidate_chart
from hybrid_pin.study.metrics import UPPER_BOUNDED, Constraints, radius_key
from hybrid_pin.study.paths import plain_copy, set_path
from hybrid_pin.study.spec import Candidate, Study
from hybrid_pin.workspace import UNREACHABLE_ERRORS, compute_transmission_angles, compute_workspace

__all__ = ["evaluate_candidate", "evaluate_chunk", "build_candidate", "workspace_area",
           "STROKE_TOL", "MAX_MESSAGE_CHARS"]

log = logging.getLogger(__name__)

#: a declared stroke limit may exceed the closable range by this much [m] (as ``check``)
STROKE_TOL = 1e-9
#: error messages in the results are cut to this many characters
MAX_MESSAGE_CHARS = 500


def build_candidate(study: Study, cand: Candidate) -> HybridRobot:
    """The candidate's robot: the base description with its values set, validated, built."""
    data = plain_copy(study.base)
    for p, v in zip(study.parameters + study.derived, cand.values, strict=True):
        set_path(data, p.steps, float(v), p.path, f"parameters[{p.name}].path")
    return build_robot(spec_from_dict(data, source=f"{study.name} candidate {cand.index}"))


def workspace_area(tool: np.ndarray, U: np.ndarray, reachable: np.ndarray,
                   axes: Sequence[np.ndarray]) -> float:
    """Area [m²] of the surface the tool point sweeps over a two-coordinate grid.

    Args:
        tool: (N, 3) tool points (NaN where unreachable); U: (N, 2) the grid points (any order);
        reachable: (N,) bool; axes: the two grids' values (each sorted, as swept).
    """
    a0, a1 = (np.asarray(a, dtype=float) for a in axes)
    i = np.abs(U[:, 0:1] - a0[None, :]).argmin(axis=1)
    j = np.abs(U[:, 1:2] - a1[None, :]).argmin(axis=1)
    P = np.full((a0.size, a1.size, 3), np.nan)
    ok = np.zeros((a0.size, a1.size), dtype=bool)
    P[i, j] = tool
    ok[i, j] = reachable
    cell = ok[:-1, :-1] & ok[1:, :-1] & ok[:-1, 1:] & ok[1:, 1:]
    if not cell.any():
        return 0.0
    p00, p10, p01, p11 = P[:-1, :-1][cell], P[1:, :-1][cell], P[:-1, 1:][cell], P[1:, 1:][cell]
    t1 = np.linalg.norm(np.cross(p10 - p00, p01 - p00), axis=1)
    t2 = np.linalg.norm(np.cross(p10 - p11, p01 - p11), axis=1)
    return float(0.5 * (t1 + t2).sum())


def _holding(robot: HybridRobot, dyn: ReducedDynamics, U: np.ndarray, S: np.ndarray,
             loads, payload) -> np.ndarray:
    """(N, n) holding forces at poses U (batch route; per pose from S if it stops)."""
    try:
        return compute_holding_forces(robot, U, loads, payload, dyn).tau
    except UNREACHABLE_ERRORS as exc:
        log.info("batch holding forces stopped (%s); per pose", exc)
    zero = np.zeros(len(robot.u_names))
    return np.array([dyn.inverse_dynamics(u, zero, zero, guess=s, loads=loads,
                                          payload=payload).tau_u for u, s in zip(U, S)])


def _min_sigma(robot: HybridRobot, S: np.ndarray) -> float:
    """Smallest σ_min(J_z) over states S."""
    sig = np.inf
    for s in S:
        jz = robot.split_jacobian(s)[1]
        if jz.size:
            sig = min(sig, float(np.linalg.svd(jz, compute_uv=False)[-1]))
    return sig


def _transmission_margins(robot: HybridRobot, S: np.ndarray) -> np.ndarray:
    """(m,) each loop's smallest transmission margin min(μ, 180 − μ) [deg] over states S (the
    one evaluation behind ``min_transmission_deg`` and its per-loop form)."""
    mu = np.array([compute_transmission_angles(robot, s) for s in S]).reshape(len(S), -1)
    return np.minimum(mu, 180.0 - mu).min(axis=0, initial=np.inf)


def _stroke_violations(robot: HybridRobot) -> list[str]:
    model, out = robot.model, []
    s0 = pin.neutral(model)
    for lp in robot.loops:
        rng = pose_free_stroke_range(robot, lp, s0)
        if rng is None:
            continue
        joint, lo_c, hi_c = rng
        iq = model.joints[model.getJointId(joint)].idx_q
        lo, hi = float(model.lowerPositionLimit[iq]), float(model.upperPositionLimit[iq])
        if lo < lo_c - STROKE_TOL or hi > hi_c + STROKE_TOL:
            out.append(f"{joint} limits [{lo:.6g}, {hi:.6g}] m outside its closable range "
                       f"[{lo_c:.6g}, {hi_c:.6g}] m (loop {lp.name})")
    return out


def _effort_ratios(robot: HybridRobot, tau: np.ndarray) -> np.ndarray:
    """(n,) each actuator's largest push / upper bound or pull / |lower bound| over the rows
    of ``tau`` (N, n) [-] (:func:`hybrid_pin.actuators.effort_bounds`)."""
    lower, upper = effort_bounds(robot)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.maximum(np.maximum(tau.max(axis=0), 0.0) / upper,
                          np.maximum(-tau.min(axis=0), 0.0) / -lower)


def _itemised(study: Study, robot: HybridRobot, taus: list[np.ndarray],
              margin: np.ndarray | None) -> dict[str, float]:
    """The per-item metrics (:mod:`hybrid_pin.study.metrics`): per loop (``margin``: the
    loops' transmission margins, when computed), per actuator, per load-chart radius."""
    out: dict[str, float] = {}
    wanted = [m for m in study.metrics if ":" in m]
    if any(m.startswith("min_transmission_deg:") for m in wanted) and margin is not None:
        for k, lp in enumerate(robot.loops):
            out[f"min_transmission_deg:{lp.name}"] = float(margin[k])
    if any(m.startswith("peak_effort_ratio:") for m in wanted) and taus:
        ratio = _effort_ratios(robot, np.vstack(taus))
        out.update({f"peak_effort_ratio:{u}": float(np.nan_to_num(ratio[k], nan=0.0))
                    for k, u in enumerate(robot.u_names)})
    if any(m.startswith("peak_pressure:") for m in wanted) and taus:  # [Pa] -> [bar]
        out.update({f"peak_pressure:{c}": p / PA_PER_BAR
                    for c, p in peak_pressures(robot, np.vstack(taus)).items()})
    if study.evaluation.load_chart is not None:
        chart = compute_candidate_chart(study.evaluation.load_chart, robot)
        for r in study.evaluation.load_chart.radius:
            out[f"rated_capacity:{radius_key(r)}"] = chart.capacity_at(r)
    return out


def _item_violations(c: Constraints, out: dict[str, float]) -> list[str]:
    """The per-item bounds and the global effort ratio bound that ``out`` violates."""
    bad = []
    if c.max_effort_ratio is not None and not out.get("peak_effort_ratio", np.inf) \
            <= c.max_effort_ratio:
        bad.append(f"peak_effort_ratio {out.get('peak_effort_ratio', float('nan')):.6g} > "
                   f"{c.max_effort_ratio:.6g}")
    for col, bound in c.by_item.items():
        value = out.get(col, float("nan"))
        if col.partition(":")[0] in UPPER_BOUNDED:
            if not value <= bound:
                bad.append(f"{col} {value:.6g} > {bound:.6g}")
        elif not value >= bound:
            bad.append(f"{col} {value:.6g} < {bound:.6g}")
    return bad


def _metrics(study: Study, robot: HybridRobot) -> tuple[dict[str, float], list[str]]:
    ev, out = study.evaluation, {}
    loads = build_tool_loads(robot, ev.tool_force)
    dyn = ReducedDynamics(robot)
    taus, states, violations = [], [], []
    if ev.grid is not None:
        ws = compute_workspace(robot, ev.grid, ev.fix)
        reach = ws.reachable
        out["reachable_fraction"] = float(reach.mean()) if reach.size else 0.0
        if reach.any():
            taus.append(_holding(robot, dyn, ws.U[reach], ws.S[reach], loads, ev.payload))
            states.append(ws.S[reach])
        else:
            violations.append("no workspace grid point closes")
        if "workspace_area" in study.metrics:
            cols = [robot.u_names.index(u) for u in ev.swept]
            axes = [np.linspace(*ws.ranges[u][:2], ws.ranges[u][2]) for u in ev.swept]
            out["workspace_area"] = workspace_area(ws.tool, ws.U[:, cols], reach, axes)
    if ev.trajectory is not None:
        U, dU, ddU = ev.trajectory
        tau, S = dyn.inverse_dynamics_trajectory(U, dU, ddU, loads=loads, payload=ev.payload)
        taus.append(tau)
        states.append(S)
    if "peak_force" in study.metrics and taus:
        tau = np.vstack(taus)
        push = np.maximum(tau.max(axis=0), 0.0)
        pull = np.maximum(-tau.min(axis=0), 0.0)
        lower, upper = effort_bounds(robot)  # a cylinder pulls less than it pushes
        for k, u in enumerate(robot.u_names):
            out[f"push:{u}"], out[f"pull:{u}"] = float(push[k]), float(pull[k])
        out["peak_effort_ratio"] = float(np.max(_effort_ratios(robot, tau)))
        if study.constraints.force_limits:
            violations += [f"{u} needs push {push[k]:.6g} / pull {pull[k]:.6g} beyond its "
                           f"effort bounds [{lower[k]:.6g}, {upper[k]:.6g}]"
                           for k, u in enumerate(robot.u_names)
                           if push[k] > upper[k] or pull[k] > -lower[k]]
    whole = "min_sigma_jz" in study.metrics or "min_transmission_deg" in study.metrics
    margin = None
    if states and (whole or any(m.startswith("min_transmission_deg:") for m in study.metrics)):
        margin = _transmission_margins(robot, np.vstack(states))
    if margin is not None and whole:
        out["min_sigma_jz"] = _min_sigma(robot, np.vstack(states))
        out["min_transmission_deg"] = float(margin.min(initial=np.inf))
    out.update(_itemised(study, robot, taus, margin))
    c = study.constraints
    violations += _item_violations(c, out)
    if c.strokes_closable:
        violations += _stroke_violations(robot)
    for name, metric in (("min_sigma_jz", "min_sigma_jz"),
                         ("min_transmission_deg", "min_transmission_deg"),
                         ("min_workspace_area", "workspace_area"),
                         ("min_reachable_fraction", "reachable_fraction")):
        bound = getattr(c, name)
        if bound is not None and not out.get(metric, -np.inf) >= bound:
            violations.append(f"{metric} {out.get(metric, float('nan')):.6g} < {bound:.6g}")
    return out, violations


def evaluate_candidate(study: Study, cand: Candidate) -> dict[str, Any]:
    """The result row of one candidate (columns :meth:`Study.columns`; never raises for a
    failing candidate: the error is in the row)."""
    t0 = time.perf_counter()
    row: dict[str, Any] = {"index": cand.index, "key": cand.key}
    row.update(zip(study.param_names, cand.values, strict=True))
    row.update({c: np.nan for c in study.metric_columns()})
    row.update(status="ok", violations="", error_type="", error_message="")
    try:
        robot = build_candidate(study, cand)
        metrics, violations = _metrics(study, robot)
        row.update({k: v for k, v in metrics.items() if k in row})
        if violations:
            row.update(status="infeasible", violations="; ".join(violations))
    except Exception as exc:  # every failure is a row: the study goes on
        if not isinstance(exc, HybridPinError):
            log.warning("candidate %d (%s): unexpected %s: %s", cand.index, cand.key,
                        type(exc).__name__, exc)
        row.update(status="error", error_type=type(exc).__name__,
                   error_message=str(exc)[:MAX_MESSAGE_CHARS])
    row["seconds"] = time.perf_counter() - t0
    return row


def evaluate_chunk(study: Study, chunk: Sequence[Candidate]) -> list[dict[str, Any]]:
    """Rows of a chunk of candidates (one Dask task; in candidate order)."""
    return [evaluate_candidate(study, c) for c in chunk]
