"""Section 6 of the benchmark: the per-state calls of a controller and a simulator (issue 13).

Along the Fig. 10 motion sampled at the controller's rate (1 kHz), every state is visited once
and, in the same pass (order rotating by state, garbage collector off), every per-state call is
timed call by call:

* ``constraint_dynamics``: ``pin.constraintDynamics`` (the peer; proximal settings as
  section 2) at the assembled state with τ = [τ_u on u, 0 on z];
* ``rnea``: one ``pin.rnea`` at the assembled (s, ṡ, s̈);
* ``inverse_dynamics_warm``: ``ReducedDynamics.inverse_dynamics(u, u̇, ü)`` (its own warm
  start, the state of its last call);
* ``inverse_dynamics_guess``, ``inverse_dynamics_loads``, ``inverse_dynamics_payload``: the
  same with ``guess=s_prev`` (a controller passing its measured state), with one tool wrench
  (:data:`TOOL_FORCE` at the end effector) and with a :data:`PAYLOAD` [kg] (each its own
  ``ReducedDynamics``; every option takes the one per-state path, issue 24);
* ``inverse_dynamics_tracker``: ``dyn.tracker(u0).inverse_dynamics(u, u̇, ü)``;
* ``assemble_warm``: ``robot.assemble(u, guess=s_prev)``;
* ``compute_terms``: ``ReducedDynamics.compute_terms(s, ṡ)``;
* ``forward_dynamics``: ``ReducedDynamics.forward_dynamics(s, ṡ, τ_u)``.

Then ``assemble_cold``: ``robot.assemble(u)`` without a guess (the robust solver from the
neutral configuration) at :data:`COLD_STATES` states of the motion, each on a robot whose
kernels are built already (the first call's build is not part of it).

Then ``simulate_step``: ``ReducedDynamics.simulate`` with dt = 1 ms, τ_u held at the Fig. 10
inverse dynamics of each tick, in chunks of :data:`SIM_CHUNK` steps each started from the
Fig. 10 state (the open-loop motion would drift away over seconds); one step is timed from one
RK4 stage-1 force request to the next, so the cold assembly of a chunk's first state is not
part of any step. Every call's result is checked against ``constraintDynamics`` (or the
reference pass) to :data:`~hybrid_pin.benchmarks.settings.TOL_SAME`.
"""

from __future__ import annotations

import gc
import logging
import time
from collections.abc import Callable
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.benchmarks.settings import (
    PROX_ACCURACY,
    PROX_MAX_ITER,
    PROX_MU,
    TOL_SAME,
)
from hybrid_pin.benchmarks.timing import rel_diff
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.robot import HybridRobot

__all__ = ["PER_STATE_CALLS", "PER_STATE_TARGETS", "SIM_CHUNK", "TICK", "bench_per_state",
           "evaluate_per_state_targets"]

log = logging.getLogger(__name__)

#: the controller's and the simulator's period [s] (1 kHz)
TICK = 1e-3
#: simulate steps per chunk (each chunk starts from the Fig. 10 state at its first tick)
SIM_CHUNK = 500
#: the timed calls (in this order in the JSON and the table)
PER_STATE_CALLS = ("constraint_dynamics", "rnea", "inverse_dynamics_warm",
                   "inverse_dynamics_guess", "inverse_dynamics_loads", "inverse_dynamics_payload",
                   "inverse_dynamics_tracker", "assemble_warm", "compute_terms",
                   "forward_dynamics", "assemble_cold", "simulate_step")
#: the tool wrench of ``inverse_dynamics_loads`` [N] (world axes, at the end effector) and the
#: payload of ``inverse_dynamics_payload`` [kg]
TOOL_FORCE, PAYLOAD = (0.0, 0.0, -500.0), 50.0
#: states of the motion timed for ``assemble_cold``
COLD_STATES = 40
#: (call, statistic, bound): the call's statistic at most bound x constraintDynamics' median;
#: statistic "p99_over_median" bounds the call's own p99 by bound x its own median
PER_STATE_TARGETS = (("inverse_dynamics_warm", "median", 0.6),
                     ("inverse_dynamics_guess", "median", 0.6),
                     ("inverse_dynamics_loads", "median", 0.6),
                     ("inverse_dynamics_payload", "median", 0.6),
                     ("inverse_dynamics_tracker", "median", 0.6),
                     ("inverse_dynamics_warm", "p99_over_median", 2.0),
                     ("forward_dynamics", "median", 0.75),
                     ("compute_terms", "median", 0.75),
                     ("assemble_warm", "median", 0.4),
                     ("simulate_step", "median", 4.0))
#: cold ``robot.assemble(u)``: median at most this [ms] (issue 24)
COLD_ASSEMBLY_TARGET_MS = 3.0


def _stats(us: np.ndarray) -> dict[str, float]:
    p1, med, p99 = np.percentile(us, [1, 50, 99])  # (us: μs per call)
    return {"median": float(med), "p99": float(p99), "p1": float(p1), "min": float(us.min()),
            "max": float(us.max()), "mean": float(us.mean()), "calls": int(us.size)}


def _reference(robot: HybridRobot, U: np.ndarray, dU: np.ndarray, ddU: np.ndarray
               ) -> dict[str, np.ndarray]:
    """The states and forces of the motion (untimed): s, ṡ, s̈ and τ_u per tick."""
    ref = ReducedDynamics(robot.copy())
    out: dict[str, list[np.ndarray]] = {"S": [], "dS": [], "ddS": [], "tau": []}
    for k in range(U.shape[0]):
        r = ref.inverse_dynamics(U[k], dU[k], ddU[k])
        for key, v in zip(("S", "dS", "ddS", "tau"), (r.s, r.ds, r.dds, r.tau_u), strict=True):
            out[key].append(v)
    return {k: np.array(v) for k, v in out.items()}


def _time_simulate(rd: ReducedDynamics, U: np.ndarray, dU: np.ndarray, tau: np.ndarray
                   ) -> tuple[np.ndarray, float]:
    """(μs per RK4 step, worst closure residual) of simulate in chunks along the motion."""
    steps_us: list[np.ndarray] = []
    worst_res = 0.0
    n = U.shape[0]
    for k0 in range(0, n - 1, SIM_CHUNK):
        steps = min(SIM_CHUNK, n - 1 - k0)
        stamps: list[float] = []

        def tau_of_t(t: float, k0: int = k0, stamps: list[float] = stamps) -> np.ndarray:
            stamps.append(time.perf_counter())
            return tau[min(k0 + int(t / TICK + 0.5), n - 1)]

        gc_was = gc.isenabled()
        gc.disable()
        try:
            res = rd.simulate(U[k0], dU[k0], tau_of_t, steps * TICK, TICK)
        finally:
            if gc_was:
                gc.enable()
        marks = np.asarray(stamps)[::4]  # 4 stages per step: stage 1 of every step, then last
        steps_us.append(np.diff(marks[:steps + 1]) * 1e6)
        worst_res = max(worst_res, float(np.max(res.residual)))
    return np.concatenate(steps_us), worst_res


def _calls(robot: HybridRobot, U, dU, ddU, S, dS, ddS, TAU
           ) -> tuple[dict[str, Callable[[int], Any]], Callable[[], dict[str, int]]]:
    """The timed calls on fresh objects (their own warm starts), and their fallback counts."""
    model = robot.model
    u_idx = robot.u_idx
    cdata = model.createData()
    rdata = model.createData()
    cms, cds = robot.constraint_models, robot.constraint_datas
    pin.initConstraintDynamics(model, cdata, cms, cds)
    prox = pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)
    rd_id, rd_terms = ReducedDynamics(robot), ReducedDynamics(robot)
    rd_guess, rd_loads, rd_payload = (ReducedDynamics(robot) for _ in range(3))
    tool = [ExternalLoad(model.frames[robot.ee_frame].name, force=TOOL_FORCE)]
    tracker = ReducedDynamics(robot).tracker(U[0])
    tau_full = np.zeros(robot.nq)
    s_prev = [S[0].copy()]

    def cd(k: int) -> np.ndarray:
        tau_full[u_idx] = TAU[k]
        return pin.constraintDynamics(model, cdata, S[k], dS[k], tau_full, cms, cds,
                                      prox)[u_idx]

    def assemble(k: int) -> np.ndarray:
        s = robot.assemble(U[k], guess=s_prev[0])
        s_prev[0] = s
        return s

    calls: dict[str, Callable[[int], Any]] = {
        "constraint_dynamics": cd,
        "rnea": lambda k: pin.rnea(model, rdata, S[k], dS[k], ddS[k]),
        "inverse_dynamics_warm": lambda k: rd_id.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u,
        "inverse_dynamics_guess": lambda k: rd_guess.inverse_dynamics(
            U[k], dU[k], ddU[k], guess=S[k - 1] if k else S[0]).tau_u,
        "inverse_dynamics_loads": lambda k: rd_loads.inverse_dynamics(U[k], dU[k], ddU[k],
                                                                     loads=tool).tau_u,
        "inverse_dynamics_payload": lambda k: rd_payload.inverse_dynamics(
            U[k], dU[k], ddU[k], payload=PAYLOAD).tau_u,
        "inverse_dynamics_tracker": lambda k: tracker.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u,
        "assemble_warm": assemble,
        "compute_terms": lambda k: rd_terms.compute_terms(S[k], dS[k]),
        "forward_dynamics": lambda k: rd_terms.forward_dynamics(S[k], dS[k], TAU[k]),
    }
    return calls, lambda: {"inverse_dynamics_warm": rd_id.engine.stepper.fallbacks,
                           "inverse_dynamics_guess": rd_guess.engine.stepper.fallbacks,
                           "inverse_dynamics_loads": rd_loads.engine.stepper.fallbacks,
                           "inverse_dynamics_payload": rd_payload.engine.stepper.fallbacks,
                           "inverse_dynamics_tracker": tracker.fallbacks}


def _time_cold(robot: HybridRobot, U: np.ndarray, S: np.ndarray) -> tuple[np.ndarray, float]:
    """(μs per cold ``robot.assemble(u)``, max |s - reference|) at COLD_STATES states."""
    cold = robot.copy()
    cold.assemble(U[0])  # (builds its kernels: not timed)
    picks = np.linspace(0, U.shape[0] - 1, min(COLD_STATES, U.shape[0])).astype(int)
    us, worst = np.empty(picks.size), 0.0
    for i, k in enumerate(picks):
        t0 = time.perf_counter()
        s = cold.assemble(U[k])
        us[i] = time.perf_counter() - t0
        wrapped = np.mod(s - S[k] + np.pi, 2.0 * np.pi) - np.pi  # (revolute z wrap by 2π)
        worst = max(worst, float(np.max(np.abs(wrapped))))
    return us * 1e6, worst


def _interleaved_pass(calls: dict[str, Callable[[int], Any]], n_calls: int, keep: bool
                      ) -> tuple[dict[str, np.ndarray], dict[str, list[Any]]]:
    """One walk along the motion, every call timed at every state (order rotating by state,
    garbage collector off): (μs per call by name, results by name when ``keep``)."""
    names = list(calls)
    for name in names:  # untimed warm-up at the first state
        calls[name](0)
    times = {name: np.empty(n_calls) for name in names}
    out: dict[str, list[Any]] = {name: [] for name in names}
    perf = time.perf_counter
    gc_was = gc.isenabled()
    gc.disable()
    try:
        for k in range(n_calls):
            r = k % len(names)
            for name in names[r:] + names[:r]:
                fn = calls[name]
                t0 = perf()
                res = fn(k)
                times[name][k] = perf() - t0
                if keep:
                    out[name].append(res.copy() if isinstance(res, np.ndarray) else res)
    finally:
        if gc_was:
            gc.enable()
    return {name: t * 1e6 for name, t in times.items()}, out


def _over_passes(per_pass: list[np.ndarray]) -> dict[str, Any]:
    """The statistics of every pass, and their median over the passes (a noisy machine's slow
    spell then moves one pass, not the figure); ``p99_over_median`` is the median of the
    passes' own p99/median."""
    stats = [_stats(us) for us in per_pass]
    out: dict[str, Any] = {key: float(np.median([st[key] for st in stats]))
                           for key in ("median", "p99", "p1", "min", "mean")}
    out["max"] = float(max(st["max"] for st in stats))
    out["calls"] = int(sum(st["calls"] for st in stats))
    out["p99_over_median"] = float(np.median([st["p99"] / st["median"] for st in stats]))
    out["passes"] = [{"median": st["median"], "p99": st["p99"]} for st in stats]
    return out


def bench_per_state(robot_name: str, robot: HybridRobot, n_calls: int,
                    passes: int = 1) -> dict[str, Any]:
    """Section 6: per-call μs (median, p99) of the per-state calls, ratios to constraintDynamics.

    Args:
        robot_name, robot: the robot (the forging robot: the issue's targets; the Fig. 10
            input drives its two actuated joints).
        n_calls: states visited (Fig. 10 at 1 kHz from t = 0), one call of each method each.
        passes: walks along the motion, each on fresh objects; every figure is the median over
            the passes of that pass's statistic (each pass's own in ``passes``).
    """
    t = np.arange(n_calls) * TICK
    U, dU, ddU = (np.ascontiguousarray(a) for a in paper_input(t))
    ref = _reference(robot, U, dU, ddU)
    S, dS, ddS, TAU = ref["S"], ref["dS"], ref["ddS"], ref["tau"]
    per_pass: dict[str, list[np.ndarray]] = {name: [] for name in PER_STATE_CALLS}
    out: dict[str, list[Any]] = {}
    fallbacks: dict[str, int] = {}
    sim_res = 0.0
    for p in range(max(1, passes)):
        calls, count = _calls(robot, U, dU, ddU, S, dS, ddS, TAU)
        log.info(f"[bench] per-state pass {p + 1}/{passes}: {n_calls} states at 1 kHz, "
                 f"{len(calls)} calls each, then simulate ...")
        times, kept = _interleaved_pass(calls, n_calls, keep=p == 0)
        if p == 0:
            out, fallbacks = kept, count()
        for name, us in times.items():
            per_pass[name].append(us)
        cold_us, cold_diff = _time_cold(robot, U, S)
        per_pass["assemble_cold"].append(cold_us)
        sim_us, res = _time_simulate(ReducedDynamics(robot), U, dU, TAU)
        per_pass["simulate_step"].append(sim_us)
        sim_res = max(sim_res, res)
    stats = {name: _over_passes(v) for name, v in per_pass.items()}
    cd_med = stats["constraint_dynamics"]["median"]
    for entry in stats.values():
        entry["ratio_to_constraint_dynamics"] = entry["median"] / cd_med
        entry["p99_ratio_to_constraint_dynamics"] = entry["p99"] / cd_med
    ddu_cd = np.array(out["constraint_dynamics"])
    terms = out["compute_terms"]
    tau_terms = np.array([m.M_bar @ ddU[k] + m.C_bar_du + m.G_bar for k, m in enumerate(terms)])
    tau_rnea = np.array([S_R.R.T @ f for S_R, f in zip(terms, out["rnea"], strict=True)])
    diffs = {
        "constraint_dynamics_vs_input_ddu": rel_diff(ddu_cd, ddU),
        "forward_dynamics_vs_constraint_dynamics": rel_diff(np.array(out["forward_dynamics"]),
                                                            ddu_cd),
        "inverse_dynamics_warm_vs_reference": rel_diff(np.array(out["inverse_dynamics_warm"]),
                                                       TAU),
        "inverse_dynamics_guess_vs_reference": rel_diff(
            np.array(out["inverse_dynamics_guess"]), TAU),
        "inverse_dynamics_tracker_vs_reference": rel_diff(
            np.array(out["inverse_dynamics_tracker"]), TAU),
        "compute_terms_vs_reference_tau": rel_diff(tau_terms, TAU),
        "rnea_projected_vs_reference_tau": rel_diff(tau_rnea, TAU),
        "assemble_warm_vs_reference_s": rel_diff(np.array(out["assemble_warm"]), S),
        "assemble_cold_vs_reference_s": cold_diff,
    }
    return {"robot": robot_name,
            "n_calls": n_calls, "passes": max(1, passes), "tick_s": TICK,
            "t_range_s": [0.0, float(t[-1])],
            "motion": "Fig. 10 input at 1 kHz, paper_input",
            "prox_settings": [PROX_ACCURACY, PROX_MU, PROX_MAX_ITER],
            "simulate_chunk_steps": SIM_CHUNK, "simulate_max_residual": sim_res,
            "calls": stats, "max_rel_diff": diffs, "fallbacks": fallbacks,
            "same": bool(max(diffs.values()) < TOL_SAME), "tol": TOL_SAME}


def evaluate_per_state_targets(per_state: dict[str, Any]) -> list[dict[str, Any]]:
    """PASS/MISS of the per-state targets of issue 13 (ratios in this run)."""
    calls = per_state["calls"]
    out = []
    for name, stat, bound in PER_STATE_TARGETS:
        if stat == "p99_over_median":
            measured = calls[name]["p99_over_median"]
            text = f"{name} p99 <= {bound:g}x its median"
            cd = calls["constraint_dynamics"]
            # the machine's own tail in this run, for reading the figure (not part of the target)
            each = ", ".join(f"{e['p99'] / e['median']:.2f}" for e in calls[name]["passes"])
            unit = (f"x its median (median of the passes {each}; constraintDynamics' own: "
                    f"{cd['p99_over_median']:.3g}x)")
        else:
            measured = calls[name]["ratio_to_constraint_dynamics"]
            text = f"{name} median <= {bound:g}x constraintDynamics"
            unit = "x constraintDynamics"
        out.append({"target": text, "measured": float(measured), "unit": unit,
                    "pass": bool(measured <= bound)})
    cold_ms = calls["assemble_cold"]["median"] / 1e3
    out.append({"target": f"assemble_cold median <= {COLD_ASSEMBLY_TARGET_MS:g} ms",
                "measured": cold_ms, "unit": "ms", "pass": bool(cold_ms <= COLD_ASSEMBLY_TARGET_MS)})
    return out
