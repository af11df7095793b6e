"""Benchmark the minimal-form dynamics against the symbolic model, the KKT route and RNEA.

Every method runs in the same process and is timed interleaved: after one warm-up call per
method on a short prefix, R rounds each call every method once (the order rotates by round, the
garbage collector is off while a method runs) and the μs per sample of each method is reported
as the median and spread (min, max, IQR) over the R rounds.

Sections:

1. Inverse dynamics along a trajectory (forging robot, Fig. 10 input over t in [0, 15] s),
   assembly included (warm-started):

   * ``hybrid_pin``: ``ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU)``;
   * ``symbolic``: the lambdified sympy model (the paper's route): per sample a Newton on its
     closure residual and J warm-started from the previous sample (first-order predictor, as
     hybrid_pin), R from J_u/J_z, s̈ = R ü + Ṙ u̇ (``compute_Rdot_du``), then
     τ_u = Rᵀ (M s̈ + C ṡ + g);
   * ``full_dae``: paper Eq. (10) as one linear system per sample: Pinocchio's crba and
     nonLinearEffects on the tree, J and γ = J̇ ṡ from :mod:`hybrid_pin.closures`, unknowns
     (z̈, τ_u, λ) of ``M s̈ + h + Jᵀ λ = [τ_u; 0]``, ``J s̈ + γ = 0`` (size nq + n_constraints),
     assembly by ``robot.assemble_trajectory`` (timed inside the method);
   * ``floor``: one ``pin.rnea`` plus one ``pin.computeJointJacobians`` per sample at the
     assembled states (no assembly, no closure algebra).

2. Forward dynamics: ü from τ_u by ``ReducedDynamics.forward_dynamics`` (state by state), by
   ``ReducedDynamics.forward_dynamics_trajectory`` (all states in one call) and by
   ``pin.constraintDynamics`` (proximal settings (1e-14, 1e-12, 50)) at the same states.
3. Assembly alone: warm-started ``robot.assemble_trajectory`` vs cold ``solve_assembly`` from
   the neutral configuration.
4. Scaling with the number of loops m on ``hybrid_pin.examples.chain_arm(m)``: hybrid_pin's
   and the floor's μs per sample and the least-squares exponent of log t vs log m.
5. Targets (PASS/MISS): hybrid_pin ≤ 10x floor, ≥ 20x faster than the symbolic route, faster
   than the full DAE, scaling exponent ≤ 1.2; on a miss a cProfile summary of hybrid_pin's batch.

Usage::

    python scripts/bench.py [--quick] [--samples N] [--repeats R] [--json OUT]
                            [--robot forging|A|B|C|D|A_cylinder|mixed]

Exit status 0 when all methods agree (τ_u and ü), 1 otherwise; missed speed targets are reported
but do not change the exit status.
"""

from __future__ import annotations

import argparse
import cProfile
import gc
import json
import os
import platform
import pstats
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.assembly import ASSEMBLY_TOL, solve_assembly
from hybrid_pin.closures import compute_drift, compute_jacobian
from hybrid_pin.forging_dynamics import T_END, paper_input
from hybrid_pin.reduction import ReducedDynamics

ROOT = Path(__file__).resolve().parent.parent
DEFAULT_JSON = ROOT / "out" / "bench.json"

FULL_SAMPLES, QUICK_SAMPLES = 10_000, 1_000
FULL_REPEATS, QUICK_REPEATS = 5, 3
FULL_M, QUICK_M = (1, 2, 4, 8, 16, 32), (1, 2, 4, 8)
#: samples of the warm-up call of every method (its result is discarded)
WARMUP_SAMPLES = 50
#: samples of the cProfile run of hybrid_pin's batch
PROFILE_SAMPLES = 300
PROFILE_TOP = 15
#: Newton iterations allowed to the symbolic route's warm-started assembly
SYMBOLIC_MAX_NEWTON = 20
#: proximal settings of pin.constraintDynamics: mu = 0 gives NaN on the redundant rows of
#: planar point closures, a tiny mu with many iterations converges to round-off
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-14, 1e-12, 50
#: methods must agree to this |a - b| / max(1, |b|_inf) per component (the convention of
#: scripts/compare_symbolic.py): all are exact models of the same tree at the same states
TOL_SAME = 1e-9

TARGET_FLOOR_RATIO = 10.0      # hybrid_pin ID with assembly at most this many floors
TARGET_SYMBOLIC_SPEEDUP = 20.0  # hybrid_pin at least this many times faster than symbolic
TARGET_EXPONENT = 1.2          # t(m) ~ m^p with p at most this

STROKE_MID, STROKE_AMP = 0.03, 0.02   # [m] chain_arm strokes 0.03 + 0.02 sin(t + φ)
JOINT_AMP, JOINT_RATE = 0.3, 0.4      # [rad], [rad/s] other joints 0.3 sin(0.4 t + φ)

_SYMBOLIC_CACHE: dict[str, Any] = {}


def log(msg: str) -> None:
    """Progress on stderr (the table goes to stdout)."""
    print(msg, file=sys.stderr, flush=True)


# ---------------------------------------------------------------------- machine
def machine_info() -> dict[str, Any]:
    """CPU model, core count, Python/numpy/pinocchio versions and BLAS threads."""
    cpu = platform.processor() or "unknown"
    try:
        for line in Path("/proc/cpuinfo").read_text(encoding="utf-8").splitlines():
            if line.startswith("model name"):
                cpu = line.split(":", 1)[1].strip()
                break
    except OSError:
        pass
    try:
        from threadpoolctl import threadpool_info

        blas: Any = [{k: p.get(k) for k in ("internal_api", "num_threads", "version")}
                     for p in threadpool_info()]
        blas_source = "threadpoolctl"
    except ImportError:
        blas = {k: os.environ.get(k) for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS",
                                               "MKL_NUM_THREADS")}
        blas_source = "environment (threadpoolctl not installed)"
    try:
        import sympy

        sympy_version = sympy.__version__
    except ImportError:  # pragma: no cover - sympy is a dependency of hybrid_pin.symbolic
        sympy_version = None
    cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
    return {"cpu": cpu, "cores_available": cores, "python": platform.python_version(),
            "numpy": np.__version__, "pinocchio": pin.__version__, "sympy": sympy_version,
            "hybrid_pin": hp.__version__, "platform": platform.platform(),
            "blas_threads": blas, "blas_threads_source": blas_source}


# ---------------------------------------------------------------------- timing
def _stats(us: list[float]) -> dict[str, float]:
    arr = np.asarray(us)
    q1, med, q3 = np.percentile(arr, [25, 50, 75])
    return {"median": float(med), "min": float(arr.min()), "max": float(arr.max()),
            "q1": float(q1), "q3": float(q3), "rounds": len(us)}


def time_interleaved(methods: dict[str, tuple[Callable[[int], Any], int]], repeats: int,
                     warmup: int = WARMUP_SAMPLES) -> tuple[dict[str, dict], dict[str, Any]]:
    """Time methods round-robin in one process.

    Args:
        methods: name -> (run, n): ``run(k)`` processes the first k samples; n samples are timed.
        repeats: rounds; each round calls every method once, the order rotating by round.
        warmup: samples of the untimed warm-up call of each method.

    Returns:
        ({name: μs-per-sample statistics and n_samples}, {name: result of its last timed run}).
    """
    names = list(methods)
    for name in names:
        run, n = methods[name]
        run(min(n, warmup))
    times: dict[str, list[float]] = {name: [] for name in names}
    results: dict[str, Any] = {}
    for r in range(repeats):
        for name in names[r % len(names):] + names[:r % len(names)]:
            run, n = methods[name]
            gc_was = gc.isenabled()
            gc.disable()
            try:
                t0 = time.perf_counter()
                results[name] = run(n)
                dt = time.perf_counter() - t0
            finally:
                if gc_was:
                    gc.enable()
            times[name].append(dt / n * 1e6)
    return ({name: {"us_per_sample": _stats(times[name]), "n_samples": methods[name][1]}
             for name in names}, results)


def rel_diff(a: np.ndarray, b: np.ndarray) -> float:
    """max over components of max_k |a - b| / max(1, max_k |b|) (relative, absolute below 1)."""
    a, b = np.atleast_2d(a), np.atleast_2d(b)
    scale = np.maximum(1.0, np.max(np.abs(b), axis=0))
    return float(np.max(np.max(np.abs(a - b), axis=0) / scale))


# ---------------------------------------------------------------------- robots and motions
def load_case(name: str) -> tuple[hp.ArmSpec, hp.HybridRobot]:
    """(spec, robot) of a --robot value (an example name or a description file)."""
    spec = examples.example_spec(name)
    return spec, hp.build_robot(spec)


def smooth_motion(robot: hp.HybridRobot, t: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(U, dU, ddU), (N, n): prismatic u around the middle of their limits, revolute u swing.

    Cylinder strokes named ``qr*`` (chain_arm) follow 0.03 + 0.02 sin(t + φ) [m]; other
    prismatic u the middle of their limits ± a fifth of the range; revolute u
    0.3 sin(0.4 t + φ) [rad] (plus the middle of finite limits). Derivatives are analytic.
    """
    n = robot.n_u
    U, dU, ddU = (np.empty((t.size, n)) for _ in range(3))
    lower = robot.model.lowerPositionLimit[robot.u_idx]
    upper = robot.model.upperPositionLimit[robot.u_idx]
    for j, name in enumerate(robot.u_names):
        phase = 0.7 * j
        if robot.joint_types[name] == "prismatic":
            if name.startswith("qr"):
                mid, amp, rate = STROKE_MID, STROKE_AMP, 1.0
            else:
                mid, amp, rate = 0.5 * (lower[j] + upper[j]), 0.2 * (upper[j] - lower[j]), 1.0
        else:
            finite = np.isfinite(lower[j]) and np.isfinite(upper[j]) and upper[j] - lower[j] < 10
            mid = 0.5 * (lower[j] + upper[j]) if finite else 0.0
            amp, rate = JOINT_AMP, JOINT_RATE
        arg = rate * t + phase
        U[:, j] = mid + amp * np.sin(arg)
        dU[:, j] = amp * rate * np.cos(arg)
        ddU[:, j] = -amp * rate * rate * np.sin(arg)
    return U, dU, ddU


def motion_of(robot_name: str, robot: hp.HybridRobot, n_samples: int
              ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(t, U, dU, ddU) over [0, 15] s: Fig. 10's input for the forging robot, else smooth."""
    t = np.linspace(0.0, T_END, n_samples)
    if robot_name == "forging":
        return (t, *paper_input(t))
    return (t, *smooth_motion(robot, t))


def lift_states(robot: hp.HybridRobot, S: np.ndarray, dU: np.ndarray, ddU: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray]:
    """(dS, ddS): ṡ = R u̇ and s̈ = R ü + Ṙ u̇ at assembled S (reference code, untimed)."""
    dS = np.empty_like(S)
    ddS = np.empty_like(S)
    for k in range(S.shape[0]):
        dS[k] = robot.velocity(S[k], dU[k])
        ddS[k] = robot.acceleration(S[k], dS[k], ddU[k])
    return dS, ddS


# ---------------------------------------------------------------------- the four routes
def symbolic_model(spec: hp.ArmSpec, robot: hp.HybridRobot):
    """The symbolic model of ``spec`` in the robot's coordinate order (cached in-process)."""
    from hybrid_pin.symbolic import build_symbolic_model

    key = f"{spec.name}:{','.join(robot.model.names[1:])}"
    if key not in _SYMBOLIC_CACHE:
        sm = build_symbolic_model(spec, list(robot.model.names[1:]), list(robot.z_names))
        if not (np.array_equal(sm.u_idx, robot.u_idx) and np.array_equal(sm.z_idx, robot.z_idx)):
            raise RuntimeError("the symbolic model orders u/z differently from the robot")
        _SYMBOLIC_CACHE[key] = sm
    return _SYMBOLIC_CACHE[key]


def symbolic_inverse_dynamics(sm, U: np.ndarray, dU: np.ndarray, ddU: np.ndarray,
                              s_start: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """τ_u along a trajectory with the symbolic model's numeric functions only.

    Per sample: Newton on f(s) = 0 over z with the symbolic residual and J, warm-started from
    the previous sample with the predictor z += (dz/du)(u - u_prev) (``s_start`` seeds sample
    0); R = [E; -J_z⁻¹ J_u]; Ṙ u̇ by ``compute_Rdot_du``; τ_u = Rᵀ (M s̈ + C ṡ + g).
    """
    residual, jacobian = sm.compute_residual, sm.compute_jacobian
    rdot_du, mass, coriolis, gravity = (sm.compute_Rdot_du, sm.compute_mass_matrix,
                                        sm.compute_coriolis, sm.compute_gravity)
    u_idx, z_idx = sm.u_idx, sm.z_idx
    n_samples = U.shape[0]
    tau = np.empty_like(U)
    S = np.empty((n_samples, sm.nq))
    ds = np.zeros(sm.nq)
    dds = np.zeros(sm.nq)
    prev, prev_u, dzdu = np.array(s_start, dtype=float), None, None
    for k in range(n_samples):
        u = U[k]
        s = prev.copy()
        if dzdu is not None:
            s[z_idx] += dzdu @ (u - prev_u)
        s[u_idx] = u
        for _ in range(SYMBOLIC_MAX_NEWTON):
            f = residual(s)
            jac = jacobian(s)
            if np.max(np.abs(f)) < ASSEMBLY_TOL:
                break
            s[z_idx] -= np.linalg.solve(jac[:, z_idx], f)
        else:
            raise RuntimeError(f"symbolic Newton did not converge at sample {k} (u = {u})")
        jz = jac[:, z_idx]
        dzdu = -np.linalg.solve(jz, jac[:, u_idx])
        ds[u_idx] = dU[k]
        ds[z_idx] = dzdu @ dU[k]
        dds[:] = rdot_du(s, ds)
        dds[u_idx] = ddU[k]
        dds[z_idx] += dzdu @ ddU[k]
        full = mass(s) @ dds + coriolis(s, ds) + gravity(s)
        tau[k] = full[u_idx] + dzdu.T @ full[z_idx]
        S[k] = s
        prev, prev_u = s, u
    return tau, S


class FullDAE:
    """Paper Eq. (10) solved per sample as one KKT-style system in (z̈, τ_u, λ).

    Rows: ``M[:, z] z̈ - E_u τ_u + Jᵀ λ = -h - M[:, u] ü`` (nq) and
    ``J_z z̈ = -γ - J_u ü`` (n_constraints), with h = C ṡ + g (pin.nonLinearEffects) and
    ż = -J_z⁻¹ J_u u̇. The matrix has size nq + n_constraints (n_z = n_constraints).
    """

    def __init__(self, robot: hp.HybridRobot) -> None:
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()
        nq, n, nc = robot.nq, robot.n_u, robot.n_constraints
        self.nq, self.n, self.nc, self.nz = nq, n, nc, len(robot.z_idx)
        self.A = np.zeros((nq + nc, self.nz + n + nc))
        self.A[robot.u_idx, self.nz + np.arange(n)] = -1.0  # -E_u τ_u (constant)
        self.b = np.zeros(nq + nc)

    def run(self, U: np.ndarray, dU: np.ndarray, ddU: np.ndarray
            ) -> tuple[np.ndarray, np.ndarray]:
        """(tau (N, n), S (N, nq)), assembly (warm-started) included."""
        robot, model, data = self.robot, self.model, self.data
        u_idx, z_idx = robot.u_idx, robot.z_idx
        nq, n, nz = self.nq, self.n, self.nz
        A, b = self.A, self.b
        S = robot.assemble_trajectory(U)
        tau = np.empty_like(U)
        ds = np.zeros(nq)
        for k in range(U.shape[0]):
            s = S[k]
            pin.crba(model, data, s)
            M = np.triu(data.M)
            M += np.triu(data.M, 1).T
            jac = compute_jacobian(robot, s)
            ju, jz = jac[:, u_idx], jac[:, z_idx]
            ds[u_idx] = dU[k]
            ds[z_idx] = -np.linalg.solve(jz, ju @ dU[k])
            h = pin.nonLinearEffects(model, data, s, ds)
            gamma = compute_drift(robot, s, ds)
            A[:nq, :nz] = M[:, z_idx]
            A[:nq, nz + n:] = jac.T
            A[nq:, :nz] = jz
            b[:nq] = -h - M[:, u_idx] @ ddU[k]
            b[nq:] = -gamma - ju @ ddU[k]
            tau[k] = np.linalg.solve(A, b)[nz:nz + n]
        return tau, S


def cold_first_sample_us(robot: hp.HybridRobot, u: np.ndarray) -> float:
    """Single-shot time [us] of the robust cold solve of one sample (what a batch's sample 0
    costs); informational, not a benchmark statistic."""
    t0 = time.perf_counter()
    solve_assembly(robot, u)
    return (time.perf_counter() - t0) * 1e6


def floor_pass(model: pin.Model, data: pin.Data, S: np.ndarray, dS: np.ndarray,
               ddS: np.ndarray, count: int) -> None:
    """One pin.rnea and one pin.computeJointJacobians per sample (the first ``count``)."""
    for k in range(count):
        pin.rnea(model, data, S[k], dS[k], ddS[k])
        pin.computeJointJacobians(model, data, S[k])


# ---------------------------------------------------------------------- sections
def bench_inverse_dynamics(robot_name: str, spec: hp.ArmSpec, robot: hp.HybridRobot,
                           n_samples: int, repeats: int) -> dict[str, Any]:
    """Section 1: τ_u along the trajectory by the four routes (see the module docstring)."""
    _, U, dU, ddU = motion_of(robot_name, robot, n_samples)
    t0 = time.perf_counter()
    sm = symbolic_model(spec, robot)
    build_in_process = time.perf_counter() - t0
    rd = ReducedDynamics(robot)
    dae = FullDAE(robot)
    S_ref = robot.assemble_trajectory(U)
    dS, ddS = lift_states(robot, S_ref, dU, ddU)
    s_start = S_ref[0].copy()
    fdata = robot.model.createData()
    methods = {
        "hybrid_pin": (lambda k: rd.inverse_dynamics_trajectory(U[:k], dU[:k], ddU[:k]),
                       n_samples),
        "symbolic": (lambda k: symbolic_inverse_dynamics(sm, U[:k], dU[:k], ddU[:k], s_start),
                     n_samples),
        "full_dae": (lambda k: dae.run(U[:k], dU[:k], ddU[:k]), n_samples),
        "floor": (lambda k: floor_pass(robot.model, fdata, S_ref, dS, ddS, k), n_samples),
    }
    log(f"[bench] inverse dynamics: {n_samples} samples x {repeats} rounds ...")
    timing, results = time_interleaved(methods, repeats)
    t_hp = timing["hybrid_pin"]["us_per_sample"]["median"]
    t_fl = timing["floor"]["us_per_sample"]["median"]
    for entry in timing.values():
        med = entry["us_per_sample"]["median"]
        entry["ratio_to_hybrid_pin"] = med / t_hp
        entry["ratio_to_floor"] = med / t_fl
    cold_us = cold_first_sample_us(robot, U[0])
    timing["hybrid_pin"]["note"] = (f"includes the cold assembly of sample 0 (single shot "
                                    f"{cold_us:.0f} us, {cold_us / n_samples:.2f} us/sample "
                                    "amortized)")
    timing["hybrid_pin"]["cold_first_sample_us"] = cold_us
    timing["symbolic"]["note"] = ("sample 0 seeded with the configuration assembled by "
                                  "hybrid_pin outside the timing; Newton warm-started after")
    timing["full_dae"]["note"] = "assembly by robot.assemble_trajectory, timed inside"
    timing["floor"]["note"] = "rnea + computeJointJacobians at the assembled states"
    tau_hp, S_hp = results["hybrid_pin"]
    diffs = {"symbolic_vs_hybrid_pin": rel_diff(results["symbolic"][0], tau_hp),
             "full_dae_vs_hybrid_pin": rel_diff(results["full_dae"][0], tau_hp),
             "symbolic_vs_full_dae": rel_diff(results["symbolic"][0], results["full_dae"][0])}
    state_diff = max(float(np.max(np.abs(results["symbolic"][1] - S_hp))),
                     float(np.max(np.abs(results["full_dae"][1] - S_hp))))
    return {"robot": robot_name, "nq": robot.nq, "n_u": robot.n_u,
            "n_constraints": robot.n_constraints, "n_samples": n_samples,
            "t_range_s": [0.0, T_END], "symbolic_subset": False,
            "symbolic_build_seconds": float(sm.build_seconds),
            "symbolic_build_in_process_seconds": build_in_process,
            "methods": timing, "max_rel_diff_tau": diffs,
            "max_abs_diff_s": state_diff,
            "same_tau": bool(max(diffs.values()) < TOL_SAME), "tol": TOL_SAME,
            "_tau": tau_hp, "_S": S_hp, "_dS": dS, "_U": U}


def bench_forward_dynamics(robot: hp.HybridRobot, S: np.ndarray, dS: np.ndarray,
                           tau_u: np.ndarray, ddU: np.ndarray, repeats: int) -> dict[str, Any]:
    """Section 2: ü from τ_u by the minimal form and by pin.constraintDynamics."""
    n_samples = S.shape[0]
    rd = ReducedDynamics(robot)
    model = robot.model
    cdata = model.createData()
    cms, cds = robot.constraint_models, robot.constraint_datas
    pin.initConstraintDynamics(model, cdata, cms, cds)
    prox = pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)
    u_idx = robot.u_idx

    def run_hp(k: int) -> np.ndarray:
        return np.array([rd.forward_dynamics(S[i], dS[i], tau_u[i]) for i in range(k)])

    def run_cd(k: int) -> np.ndarray:
        out = np.empty((k, robot.n_u))
        tau = np.zeros(robot.nq)
        for i in range(k):
            tau[u_idx] = tau_u[i]
            out[i] = pin.constraintDynamics(model, cdata, S[i], dS[i], tau, cms, cds,
                                            prox)[u_idx]
        return out

    def run_batch(k: int) -> np.ndarray:
        return rd.forward_dynamics_trajectory(S[:k], dS[:k], tau_u[:k])

    log(f"[bench] forward dynamics: {n_samples} samples x {repeats} rounds ...")
    timing, results = time_interleaved({"hybrid_pin": (run_hp, n_samples),
                                        "hybrid_pin_batch": (run_batch, n_samples),
                                        "constraint_dynamics": (run_cd, n_samples)}, repeats)
    t_hp = timing["hybrid_pin"]["us_per_sample"]["median"]
    for entry in timing.values():
        entry["ratio_to_hybrid_pin"] = entry["us_per_sample"]["median"] / t_hp
    diffs = {"hybrid_pin_vs_constraint_dynamics":
             rel_diff(results["hybrid_pin"], results["constraint_dynamics"]),
             "hybrid_pin_batch_vs_constraint_dynamics":
             rel_diff(results["hybrid_pin_batch"], results["constraint_dynamics"]),
             "hybrid_pin_vs_input_ddu": rel_diff(results["hybrid_pin"], ddU[:n_samples])}
    return {"n_samples": n_samples, "methods": timing,
            "prox_settings": [PROX_ACCURACY, PROX_MU, PROX_MAX_ITER],
            "max_rel_diff_ddu": diffs,
            "same_ddu": bool(max(diffs.values()) < TOL_SAME), "tol": TOL_SAME}


def bench_assembly(robot: hp.HybridRobot, U: np.ndarray, n_cold: int,
                   repeats: int) -> dict[str, Any]:
    """Section 3: z from u, warm-started trajectory vs cold solves from the neutral pose."""
    n_samples = U.shape[0]

    def cold(k: int) -> np.ndarray:
        return np.array([solve_assembly(robot, U[i]).s for i in range(k)])

    log(f"[bench] assembly: warm {n_samples}, cold {n_cold} samples x {repeats} rounds ...")
    timing, results = time_interleaved(
        {"warm_start": (lambda k: robot.assemble_trajectory(U[:k]), n_samples),
         "cold_start": (cold, n_cold)}, repeats, warmup=min(5, n_cold))
    t_w = timing["warm_start"]["us_per_sample"]["median"]
    for entry in timing.values():
        entry["ratio_to_warm_start"] = entry["us_per_sample"]["median"] / t_w
    timing["cold_start"]["note"] = (f"solve_assembly(robot, u) from pin.neutral on the first "
                                    f"{n_cold} samples")
    diff = float(np.max(np.abs(results["cold_start"] - results["warm_start"][:n_cold])))
    return {"methods": timing, "max_abs_diff_s": diff}


def chain_robot(m: int) -> hp.HybridRobot:
    """hybrid_pin.examples.chain_arm(m) as a HybridRobot."""
    return hp.build_robot(hp.spec_from_dict(examples.chain_arm(m)))


def fit_exponent(ms: list[int], times: list[float]) -> float:
    """Least-squares slope p of log t = p log m + c."""
    return float(np.polyfit(np.log(ms), np.log(times), 1)[0])


def bench_scaling(ms: tuple[int, ...], n_samples: int, repeats: int) -> dict[str, Any]:
    """Section 4: μs per sample of τ_u on chain_arm(m) vs m, hybrid_pin and the floor."""
    rows = []
    for m in ms:
        robot = chain_robot(m)
        t = np.linspace(0.0, T_END, n_samples)
        U, dU, ddU = smooth_motion(robot, t)
        rd = ReducedDynamics(robot)
        S = robot.assemble_trajectory(U)  # raises (naming the loop) if a stroke cannot close
        residual = max(float(np.max(np.abs(robot.residual(s)))) for s in S[::10])
        dS, ddS = lift_states(robot, S, dU, ddU)
        fdata = robot.model.createData()
        log(f"[bench] scaling m = {m}: nq {robot.nq}, {n_samples} samples x {repeats} rounds")
        timing, results = time_interleaved(
            {"hybrid_pin": (lambda k, rd=rd, U=U, dU=dU, ddU=ddU:
                            rd.inverse_dynamics_trajectory(U[:k], dU[:k], ddU[:k]), n_samples),
             "floor": (lambda k, r=robot, d=fdata, S=S, dS=dS, ddS=ddS:
                       floor_pass(r.model, d, S, dS, ddS, k), n_samples)}, repeats)
        tau_dae, _ = FullDAE(robot).run(U, dU, ddU)  # untimed cross-check
        rows.append({"m": m, "nq": robot.nq, "n_u": robot.n_u,
                     "n_constraints": robot.n_constraints,
                     "hybrid_pin_us": timing["hybrid_pin"]["us_per_sample"],
                     "floor_us": timing["floor"]["us_per_sample"],
                     "ratio_to_floor": (timing["hybrid_pin"]["us_per_sample"]["median"]
                                        / timing["floor"]["us_per_sample"]["median"]),
                     "max_residual": residual,
                     "cold_first_sample_us": cold_first_sample_us(robot, U[0]),
                     "max_rel_diff_tau_vs_full_dae": rel_diff(results["hybrid_pin"][0],
                                                              tau_dae)})
    mlist = [r["m"] for r in rows]
    hp_t = [r["hybrid_pin_us"]["median"] for r in rows]
    fl_t = [r["floor_us"]["median"] for r in rows]
    return {"n_samples": n_samples, "motion": (f"strokes {STROKE_MID} + {STROKE_AMP} sin(t + φ) "
                                               f"[m], other u {JOINT_AMP} sin({JOINT_RATE} t + φ)"
                                               " [rad], t in [0, 15] s"),
            "m": mlist, "hybrid_pin_us": hp_t, "floor_us": fl_t,
            "exponent": fit_exponent(mlist, hp_t) if len(mlist) > 1 else float("nan"),
            "floor_exponent": fit_exponent(mlist, fl_t) if len(mlist) > 1 else float("nan"),
            "rows": rows,
            "same_tau": bool(all(r["max_rel_diff_tau_vs_full_dae"] < TOL_SAME for r in rows))}


def evaluate_targets(idyn: dict[str, Any], scaling: dict[str, Any]) -> list[dict[str, Any]]:
    """PASS/MISS of the four targets of the issue, with the measured figures."""
    med = {k: v["us_per_sample"]["median"] for k, v in idyn["methods"].items()}
    floor_ratio = med["hybrid_pin"] / med["floor"]
    sym_speedup = med["symbolic"] / med["hybrid_pin"]
    dae_speedup = med["full_dae"] / med["hybrid_pin"]
    exp = scaling["exponent"]
    return [
        {"target": f"hybrid_pin ID with assembly <= {TARGET_FLOOR_RATIO:g}x floor",
         "measured": floor_ratio, "unit": "x floor", "pass": bool(floor_ratio <= TARGET_FLOOR_RATIO)},
        {"target": f"hybrid_pin >= {TARGET_SYMBOLIC_SPEEDUP:g}x faster than symbolic",
         "measured": sym_speedup, "unit": "x faster",
         "pass": bool(sym_speedup >= TARGET_SYMBOLIC_SPEEDUP)},
        {"target": "hybrid_pin faster than the full DAE (KKT) route",
         "measured": dae_speedup, "unit": "x faster", "pass": bool(dae_speedup > 1.0)},
        {"target": f"scaling exponent <= {TARGET_EXPONENT:g}", "measured": exp,
         "unit": "exponent", "pass": bool(np.isfinite(exp) and exp <= TARGET_EXPONENT)},
    ]


def profile_hybrid_pin(robot_name: str, robot: hp.HybridRobot, n_samples: int,
                       top: int = PROFILE_TOP) -> dict[str, Any]:
    """cProfile of ``inverse_dynamics_trajectory`` over n_samples: top functions by tottime."""
    _, U, dU, ddU = motion_of(robot_name, robot, n_samples)
    rd = ReducedDynamics(robot)
    rd.inverse_dynamics_trajectory(U[:WARMUP_SAMPLES], dU[:WARMUP_SAMPLES], ddU[:WARMUP_SAMPLES])
    prof = cProfile.Profile()
    prof.enable()
    rd.inverse_dynamics_trajectory(U, dU, ddU)
    prof.disable()
    stats = pstats.Stats(prof)
    total = stats.total_tt  # type: ignore[attr-defined]
    rows = []
    for (fname, line, func), (_, ncalls, tt, ct, _) in sorted(
            stats.stats.items(), key=lambda kv: -kv[1][2])[:top]:  # type: ignore[attr-defined]
        where = func if fname == "~" else f"{Path(fname).name}:{line}({func})"
        rows.append({"function": where, "ncalls_per_sample": ncalls / n_samples,
                     "tottime_us_per_sample": tt / n_samples * 1e6,
                     "cumtime_us_per_sample": ct / n_samples * 1e6,
                     "tottime_share": tt / total if total else 0.0})
    return {"robot": robot_name, "n_samples": n_samples,
            "total_us_per_sample": total / n_samples * 1e6, "top_by_tottime": rows,
            "note": "sample 0 is a cold solve_assembly (the assembly.py entries); the rest "
                    "is the warm-started steady state"}


# ---------------------------------------------------------------------- report
def _fmt_stats(st: dict[str, float]) -> str:
    return f"{st['median']:10.2f} {st['min']:10.2f} {st['max']:10.2f}"


def format_report(result: dict[str, Any]) -> str:
    """The printed tables."""
    out = []
    mi = result["machine"]
    out.append(f"machine: {mi['cpu']} ({mi['cores_available']} cores), python {mi['python']}, "
               f"numpy {mi['numpy']}, pinocchio {mi['pinocchio']}, BLAS {mi['blas_threads']}")
    idyn = result["inverse_dynamics"]
    out.append("")
    out.append(f"1. inverse dynamics, {idyn['robot']} (nq {idyn['nq']}, n {idyn['n_u']}, "
               f"{idyn['n_constraints']} closure rows), {idyn['n_samples']} samples, "
               f"{result['config']['repeats']} rounds [us/sample]")
    out.append(f"   symbolic model build: {idyn['symbolic_build_seconds']:.2f} s (not timed below)")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x hybrid':>9} "
               f"{'x floor':>9}")
    for name, e in idyn["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_hybrid_pin']:9.2f} {e['ratio_to_floor']:9.2f}")
    out.append(f"   hybrid_pin: {idyn['methods']['hybrid_pin']['note']}")
    for pair, v in idyn["max_rel_diff_tau"].items():
        out.append(f"   max rel diff tau_u {pair}: {v:.2e}")
    fd = result["forward_dynamics"]
    out.append("")
    out.append(f"2. forward dynamics, {fd['n_samples']} states [us/sample]")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x hybrid':>9}")
    for name, e in fd["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_hybrid_pin']:9.2f}")
    for pair, v in fd["max_rel_diff_ddu"].items():
        out.append(f"   max rel diff ddu {pair}: {v:.2e}")
    asm = result["assembly"]
    out.append("")
    out.append("3. assembly alone [us/sample]")
    out.append(f"   {'method':<22}{'median':>10} {'min':>10} {'max':>10} {'x warm':>9} "
               f"{'samples':>8}")
    for name, e in asm["methods"].items():
        out.append(f"   {name:<22}{_fmt_stats(e['us_per_sample'])} "
                   f"{e['ratio_to_warm_start']:9.2f} {e['n_samples']:8d}")
    out.append(f"   max |s_cold - s_warm|: {asm['max_abs_diff_s']:.2e}")
    sc = result["scaling"]
    out.append("")
    out.append(f"4. scaling, chain_arm(m), {sc['n_samples']} samples [us/sample, median]")
    out.append(f"   {'m':>4} {'nq':>4} {'hybrid_pin':>11} {'floor':>9} {'x floor':>8} "
               f"{'rel diff vs DAE':>16} {'residual':>9} {'cold s0 us':>11}")
    for r in sc["rows"]:
        out.append(f"   {r['m']:4d} {r['nq']:4d} {r['hybrid_pin_us']['median']:11.2f} "
                   f"{r['floor_us']['median']:9.2f} {r['ratio_to_floor']:8.2f} "
                   f"{r['max_rel_diff_tau_vs_full_dae']:16.2e} {r['max_residual']:9.1e} "
                   f"{r['cold_first_sample_us']:11.0f}")
    out.append(f"   fitted exponent: hybrid_pin {sc['exponent']:.3f}, floor "
               f"{sc['floor_exponent']:.3f}")
    out.append("")
    out.append("5. targets")
    cfg = result["config"]
    if cfg["samples"] < FULL_SAMPLES or cfg["robot"] != "forging":
        out.append(f"   (this run: {cfg['robot']}, {cfg['samples']} samples; the targets are stated "
                   f"for the forging robot over {FULL_SAMPLES} samples, where the cold assembly "
                   "of sample 0 is amortized: judge them on the full run)")
    for tg in result["targets"]:
        out.append(f"   [{'PASS' if tg['pass'] else 'MISS'}] {tg['target']}: measured "
                   f"{tg['measured']:.3g} {tg['unit']}")
    prof = result.get("profile")
    if prof:
        out.append("")
        out.append(f"   profile of hybrid_pin's batch ({prof['robot']}, {prof['n_samples']} "
                   f"samples, cProfile total {prof['total_us_per_sample']:.1f} us/sample "
                   "with profiler overhead), top by tottime:")
        out.append(f"   ({prof['note']})")
        out.append(f"   {'tottime us/sample':>18} {'share':>6} {'calls/sample':>12}  function")
        for r in prof["top_by_tottime"]:
            out.append(f"   {r['tottime_us_per_sample']:18.2f} {r['tottime_share']:6.1%} "
                       f"{r['ncalls_per_sample']:12.3g}  {r['function']}")
    return "\n".join(out)


def _public(obj: Any) -> Any:
    """JSON-ready copy: private keys (arrays kept for later sections) dropped."""
    if isinstance(obj, dict):
        return {k: _public(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_public(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def run_benchmark(samples: int, repeats: int, ms: tuple[int, ...], robot_name: str = "forging",
                  quick: bool = False, json_out: Path | None = DEFAULT_JSON,
                  profile: bool | None = None) -> dict[str, Any]:
    """Run all sections and write the JSON; ``profile`` None means: only when a target is missed.

    Sub-sections use fewer samples: forward dynamics and scaling a fifth (at least 50), cold
    assembly a hundredth (at least 10); never more than ``samples``.
    """
    t_start = time.perf_counter()

    def sub(frac: int, low: int) -> int:
        return min(samples, max(low, samples // frac))

    spec, robot = load_case(robot_name)
    idyn = bench_inverse_dynamics(robot_name, spec, robot, samples, repeats)
    n_fd = sub(5, 50)
    _, _, _, ddU = motion_of(robot_name, robot, samples)
    fdyn = bench_forward_dynamics(robot, idyn["_S"][:n_fd], idyn["_dS"][:n_fd],
                                  idyn["_tau"][:n_fd], ddU[:n_fd], repeats)
    asm = bench_assembly(robot, idyn["_U"], sub(100, 10), repeats)
    scaling = bench_scaling(ms, sub(5, 50), repeats)
    targets = evaluate_targets(idyn, scaling)
    result: dict[str, Any] = {
        "machine": machine_info(),
        "config": {"samples": samples, "repeats": repeats, "quick": quick, "robot": robot_name,
                   "scaling_m": list(ms), "warmup_samples": WARMUP_SAMPLES,
                   "timing": "interleaved round-robin, gc disabled per call, median and "
                             "min/max/IQR over rounds of us per sample"},
        "inverse_dynamics": idyn, "forward_dynamics": fdyn, "assembly": asm,
        "scaling": scaling, "targets": targets,
        "all_targets_pass": bool(all(t["pass"] for t in targets)),
        "agree": bool(idyn["same_tau"] and fdyn["same_ddu"] and scaling["same_tau"]),
        "profile": None,
    }
    if profile or (profile is None and not result["all_targets_pass"]):
        log("[bench] profiling hybrid_pin's batch ...")
        result["profile"] = profile_hybrid_pin(robot_name, robot, min(samples, PROFILE_SAMPLES))
    result["seconds"] = time.perf_counter() - t_start
    public = _public(result)
    if json_out is not None:
        json_out = Path(json_out)
        json_out.parent.mkdir(parents=True, exist_ok=True)
        json_out.write_text(json.dumps(public, indent=2) + "\n", encoding="utf-8")
    return public


def main(argv: list[str] | None = None) -> int:
    """Entry point: run, print the tables, write the JSON; 0 if all methods agree."""
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_SAMPLES} samples, {QUICK_REPEATS} rounds, m in {QUICK_M}")
    ap.add_argument("--samples", type=int, default=None,
                    help=f"trajectory samples (default {FULL_SAMPLES}, quick {QUICK_SAMPLES})")
    ap.add_argument("--repeats", type=int, default=None,
                    help=f"timed rounds per method (default {FULL_REPEATS}, quick "
                         f"{QUICK_REPEATS})")
    ap.add_argument("--json", type=Path, default=DEFAULT_JSON, help="output JSON path")
    ap.add_argument("--robot", default="forging",
                    help="forging (Fig. 10 input) or an example arm: A, B, C, D, A_cylinder, mixed")
    ap.add_argument("--profile", action="store_true",
                    help="always profile hybrid_pin's batch (default: only on a missed target)")
    args = ap.parse_args(argv)
    samples = args.samples or (QUICK_SAMPLES if args.quick else FULL_SAMPLES)
    repeats = args.repeats or (QUICK_REPEATS if args.quick else FULL_REPEATS)
    if samples < 2 or repeats < 1:
        ap.error("--samples must be >= 2 and --repeats >= 1")
    ms = QUICK_M if args.quick else FULL_M
    result = run_benchmark(samples, repeats, ms, args.robot, args.quick, args.json,
                           profile=True if args.profile else None)
    print(format_report(result))
    print(f"\nwrote {args.json} ({result['seconds']:.1f} s)")
    if not result["agree"]:
        print("methods DISAGREE beyond the tolerance (see max rel diff above)")
        return 1
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
