"""Benchmark section "derivatives" (issue 25): the analytic derivatives of the minimal form
against Pinocchio's KKT route and against central differences through our own fast path.

Along the robot's benchmark motion (the Fig. 10 input for the forging robot), each method over
all states of a pass in a row, as an optimiser calls calcDiff over its knots (the order of the
methods rotates from pass to pass; the garbage collector is off while a call runs), on fresh
objects per pass. (Until 2026-12-24 the methods took turns at every state: each derivative call
then followed 48 central-difference calls, which evicted a Python-level call's caches far more
than the KKT route's single C++ call: 117 μs in a loop of its own, ~200 μs there.)

* ``pin.constraintDynamics`` and the KKT route: ``constraintDynamics`` +
  ``computeConstraintDynamicsDerivatives`` (full coordinates, the reference of the targets);
* ``ReducedDynamics.inverse_dynamics_derivatives`` and ``forward_dynamics_derivatives``
  (warm along the motion, as a controller or an optimiser calls them);
* central differences of ``tracker.inverse_dynamics`` / ``tracker.forward_dynamics`` in u, u̇
  and ü (or τ_u): 6 n warm calls each, what a user without derivatives does.

Every figure is a median over the states of a pass; ratios are of medians in the same pass and
the table gives the median and range over the passes. Targets (issue 25): each derivative call
≤ 0.5× the KKT route (moonshot ≤ 0.25×) and ≥ 10× faster than its central differences. The
analytic and the differenced matrices are compared at every timed state (largest relative
difference, norm-wise per matrix).
"""

from __future__ import annotations

import gc
import logging
import time
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.benchmarks.cases import motion_of
from hybrid_pin.benchmarks.report import target_lines
from hybrid_pin.reduction import ReducedDynamics

__all__ = ["FULL_DERIVATIVE_CALLS", "QUICK_DERIVATIVE_CALLS", "bench_derivatives",
           "format_derivatives"]

log = logging.getLogger(__name__)

#: states per pass and passes of a full run
FULL_DERIVATIVE_CALLS, FULL_DERIVATIVE_PASSES = 400, 5
#: states per pass and passes of a quick run (``--quick``)
QUICK_DERIVATIVE_CALLS, QUICK_DERIVATIVE_PASSES = 40, 1
#: the step of the central differences (relative to max(1, |x|)) and the KKT settings
FD_STEP = 1e-6
PROX = (1e-14, 1e-12, 50)
TARGETS = (("inverse_dynamics_derivatives", "kkt_route", 0.5, "≤ 0.5× KKT route"),
           ("forward_dynamics_derivatives", "kkt_route", 0.5, "≤ 0.5× KKT route"),
           ("inverse_dynamics_derivatives", "kkt_route", 0.25, "moonshot ≤ 0.25× KKT route"),
           ("forward_dynamics_derivatives", "kkt_route", 0.25, "moonshot ≤ 0.25× KKT route"))
SPEEDUP = (("inverse_dynamics_derivatives", "central_differences_inverse", 10.0),
           ("forward_dynamics_derivatives", "central_differences_forward", 10.0))


def _differences(fun, x: np.ndarray) -> np.ndarray:
    cols = []
    for k in range(x.size):
        h = FD_STEP * max(1.0, abs(float(x[k])))
        e = np.zeros(x.size)
        e[k] = h
        cols.append((fun(x + e) - fun(x - e)) / (2.0 * h))
    return np.column_stack(cols)


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / max(float(np.linalg.norm(b)), 1e-12))


def _one_pass(robot, U, dU, ddU, TAU, shift: int = 0
              ) -> tuple[dict[str, float], dict[str, float]]:
    """Median μs per call of every method over the states (each method over all states in a
    row, the methods in the order rotated by ``shift``), and the largest differences."""
    cms = robot.constraint_models
    data = robot.model.createData()
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(robot.model, data, cms, cds)
    prox = pin.ProximalSettings(*PROX)
    d_inv, d_fwd, d_ref = ReducedDynamics(robot), ReducedDynamics(robot), ReducedDynamics(robot)
    tr_i, tr_f = d_ref.tracker(U[0]), ReducedDynamics(robot).tracker(U[0])
    S, dS = [], []
    for k in range(len(U)):
        st = d_ref.inverse_dynamics(U[k], dU[k], ddU[k])
        S.append(st.s)
        dS.append(st.ds)
    tau_full = np.zeros(robot.nq)

    def kkt(k: int, derivatives: bool) -> None:
        tau_full[robot.u_idx] = TAU[k]
        pin.constraintDynamics(robot.model, data, S[k], dS[k], tau_full, cms, cds, prox)
        if derivatives:
            pin.computeConstraintDynamicsDerivatives(robot.model, data, cms, cds, prox)

    def cd_inverse(k: int):
        u, du, ddu = U[k], dU[k], ddU[k]
        return (_differences(lambda x: tr_i.inverse_dynamics(x, du, ddu).tau_u, u),
                _differences(lambda x: tr_i.inverse_dynamics(u, x, ddu).tau_u, du),
                _differences(lambda x: tr_i.inverse_dynamics(u, du, x).tau_u, ddu))

    def cd_forward(k: int):
        u, du, tau = U[k], dU[k], TAU[k]
        return (_differences(lambda x: tr_f.forward_dynamics(x, du, tau), u),
                _differences(lambda x: tr_f.forward_dynamics(u, x, tau), du),
                _differences(lambda x: tr_f.forward_dynamics(u, du, x), tau))

    methods = {
        "constraintDynamics": lambda k: kkt(k, False),
        "kkt_route": lambda k: kkt(k, True),
        "inverse_dynamics_derivatives":
            lambda k: d_inv.inverse_dynamics_derivatives(U[k], dU[k], ddU[k]),
        "forward_dynamics_derivatives":
            lambda k: d_fwd.forward_dynamics_derivatives(U[k], dU[k], TAU[k]),
        "central_differences_inverse": cd_inverse,
        "central_differences_forward": cd_forward,
    }
    names = list(methods)
    times: dict[str, list[float]] = {m: [] for m in names}
    kept: dict[str, list[Any]] = {m: [] for m in names}  # every call's result, by state
    for m in names[shift % len(names):] + names[:shift % len(names)]:
        fn = methods[m]
        for k in range(len(U)):  # (one method over consecutive states: calcDiff over knots)
            gc.disable()
            t0 = time.perf_counter_ns()
            res = fn(k)
            t1 = time.perf_counter_ns()
            gc.enable()
            times[m].append((t1 - t0) * 1e-3)
            kept[m].append(res)
    worst = {"inverse_vs_differences": 0.0, "forward_vs_differences": 0.0}
    compared = ("inverse_dynamics_derivatives", "forward_dynamics_derivatives",
                "central_differences_inverse", "central_differences_forward")
    for i, f, ci, cf in zip(*(kept[m] for m in compared), strict=True):
        worst["inverse_vs_differences"] = max(
            worst["inverse_vs_differences"],
            *(_rel(a, b) for a, b in zip((i.dtau_du, i.dtau_ddu, i.dtau_dddu), ci)))
        worst["forward_vs_differences"] = max(
            worst["forward_vs_differences"],
            *(_rel(a, b) for a, b in zip((f.dddu_du, f.dddu_ddu, f.dddu_dtau), cf)))
    return {m: float(np.median(v)) for m, v in times.items()}, worst


def bench_derivatives(robot_name: str, robot, calls: int, passes: int) -> dict[str, Any]:
    """The derivatives section: ``passes`` passes over ``calls`` states of the motion."""
    _, U, dU, ddU = motion_of(robot_name, robot, calls)
    ref = ReducedDynamics(robot)
    TAU = np.array([ref.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u for k in range(len(U))])
    ReducedDynamics(robot).inverse_dynamics_derivatives(U[0], dU[0], ddU[0])  # (compile, warm)
    ReducedDynamics(robot).forward_dynamics_derivatives(U[0], dU[0], TAU[0])
    medians, worst = [], {"inverse_vs_differences": 0.0, "forward_vs_differences": 0.0}
    for p in range(passes):
        log.info("[bench] derivatives: pass %d/%d over %d states ...", p + 1, passes, len(U))
        med, w = _one_pass(robot, U, dU, ddU, TAU, p)
        medians.append(med)
        worst = {k: max(worst[k], w[k]) for k in worst}
    methods: dict[str, dict[str, Any]] = {}
    for m in medians[0]:
        us = [md[m] for md in medians]
        ratio = [md[m] / md["kkt_route"] for md in medians]
        methods[m] = {"us_median": float(np.median(us)), "us_per_pass": us,
                      "ratio_to_kkt_route": float(np.median(ratio)),
                      "ratio_to_kkt_route_per_pass": ratio}
    targets = []
    for m, _ref, bound, label in TARGETS:
        r = float(methods[m]["ratio_to_kkt_route"])
        targets.append({"name": f"{m} {label}", "value": r, "bound": bound,
                        "pass": bool(r <= bound), "target": f"{m} {label}", "measured": r,
                        "unit": "x KKT route"})
    for m, ref_m, factor in SPEEDUP:
        speedup = float(np.median([md[ref_m] / md[m] for md in medians]))
        name = f"{m} ≥ {factor:g}× faster than {ref_m}"
        targets.append({"name": name, "value": speedup, "bound": factor,
                        "pass": bool(speedup >= factor), "target": name, "measured": speedup,
                        "unit": "x faster"})
    return {"robot": robot_name, "n": robot.n_u, "nq": robot.nq, "states": len(U),
            "passes": passes, "methods": methods, "max_rel_diff": worst, "targets": targets,
            "all_targets_pass": bool(all(t["pass"] for t in targets[:2] + targets[4:]))}


def format_derivatives(sec: dict[str, Any]) -> str:
    """The printed table of the section."""
    out = [f"8. derivatives, {sec['robot']} (n {sec['n']}, nq {sec['nq']}), {sec['states']} "
           f"states x {sec['passes']} passes [us per call, median over states]",
           f"   {'call':<32}{'median':>9} {'x KKT route':>12}  per pass"]
    for m, e in sec["methods"].items():
        per = " ".join(f"{r:.2f}" for r in e["ratio_to_kkt_route_per_pass"])
        out.append(f"   {m:<32}{e['us_median']:9.1f} {e['ratio_to_kkt_route']:12.2f}  {per}")
    for k, v in sec["max_rel_diff"].items():
        out.append(f"   max rel diff {k}: {v:.2e}")
    out.extend(target_lines(sec["targets"]))
    return "\n".join(out)
