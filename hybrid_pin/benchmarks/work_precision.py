"""Section 7 of the benchmark: simulation work against precision, ours and MuJoCo's (issue 24).

The case: 1 s of the forging robot from the Fig. 10 state at t = 0 (u, u̇ of
:func:`hybrid_pin.paper.paper_input`), the actuator forces held at that state's inverse dynamics
τ_u (a constant: neither simulator pays for evaluating an input). The end state is
x = (u, u̇) at t = 1 s [rad, m, rad/s, m/s]; its error is max |x - x_ref| over the entries.

* ``hybrid_pin``: ``ReducedDynamics.simulate`` (RK4 in the minimal coordinates) at each dt of
  :data:`OUR_DTS`, timed whole, the cold assembly of u0 at the start included (on a
  ``ReducedDynamics`` whose kernels are built);
* ``mujoco``: our own export (:func:`hybrid_pin.mjcf.build_mjcf` at the assembled start: the
  file's RK4, solver tolerance and loop ``solref``/``solimp``) with ``opt.timestep`` = dt for
  each dt of :data:`MUJOCO_DTS`, started at the same assembled state (qpos, qvel by joint
  name, the motors' ctrl = τ_u); timed is the ``mj_step`` loop.

The reference x_ref is ours at :data:`REF_DT` (RK4's error falls as dt⁴: at that step it is
far below :data:`ACCURACY`). MuJoCo converges to the same state: its run at
:data:`MUJOCO_REF_DT` is compared with x_ref (``mujoco_ref_vs_ours``; its soft loops leave a
few 1e-7). For each simulator the step it needs is the largest dt of its list whose error is
at most :data:`ACCURACY`; the walls at those steps are medians over the rounds (ours and
MuJoCo's runs interleaved in every round), and the target is ours at most
:data:`TARGET_RATIO` x MuJoCo's.
"""

from __future__ import annotations

import importlib.util
import logging
import time
from typing import Any

import numpy as np

from hybrid_pin.mjcf import build_mjcf, compile_mjcf
from hybrid_pin.mjcf_maps import joint_addresses
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.robot import HybridRobot

__all__ = ["ACCURACY", "MUJOCO_DTS", "OUR_DTS", "TARGET_RATIO", "bench_work_precision",
           "evaluate_work_precision", "needed_step"]

log = logging.getLogger(__name__)

#: simulated time [s]
T_END = 1.0
#: the end-state accuracy asked [rad, m, rad/s, m/s]
ACCURACY = 1e-6
#: our steps [s] (1 s divided evenly by each)
OUR_DTS = (0.05, 0.04, 0.025, 0.02, 0.01, 0.005)
#: MuJoCo's steps [s]
MUJOCO_DTS = (2e-3, 1e-3, 5e-4, 2.5e-4, 1.25e-4)
#: the reference: ours at this step [s] (RK4's error ~dt⁴: 7e-10 measured at 5 ms, so ~5e-15)
REF_DT = 2.5e-4
#: MuJoCo's own finest run [s] (--quick: the second), compared with the reference
MUJOCO_REF_DT, QUICK_MUJOCO_REF_DT = 2.5e-5, 1.25e-4
#: target: our wall at the step we need at most this x MuJoCo's at the step it needs
TARGET_RATIO = 0.5
#: the steps of --quick (ours, MuJoCo's): around the ones each needs
QUICK_OUR_DTS, QUICK_MUJOCO_DTS = (0.04, 0.025, 0.02), (1e-3, 5e-4, 2.5e-4)


class _MujocoRun:
    """Our MJCF export of ``robot`` compiled in MuJoCo, started at (s0, ṡ0) with ctrl = τ_u."""

    def __init__(self, robot: HybridRobot, s0: np.ndarray, ds0: np.ndarray,
                 tau_u: np.ndarray) -> None:
        import mujoco

        self.mujoco = mujoco
        self.model, _, _ = compile_mjcf(build_mjcf(robot, s0))
        mm = self.model
        qadr, dofadr = joint_addresses(robot.model, mm)
        self.act = [mujoco.mj_name2id(mm, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
                    for name in robot.u_names]
        self.qadr, self.dofadr = qadr, dofadr
        self.u_q, self.u_v = qadr[robot.u_idx], dofadr[robot.u_idx]
        self.s0, self.ds0, self.tau_u = s0, ds0, tau_u

    def run(self, dt: float) -> tuple[float, np.ndarray]:
        """(wall [s] of the mj_step loop, end state (u, u̇)) for 1 s at step dt."""
        mujoco, mm = self.mujoco, self.model
        mm.opt.timestep = dt
        data = mujoco.MjData(mm)
        data.qpos[self.qadr], data.qvel[self.dofadr] = self.s0, self.ds0
        data.ctrl[self.act] = self.tau_u
        step = mujoco.mj_step
        steps = int(round(T_END / dt))
        t0 = time.perf_counter()
        for _ in range(steps):
            step(mm, data)
        wall = time.perf_counter() - t0
        return wall, np.concatenate([data.qpos[self.u_q], data.qvel[self.u_v]])


def _ours(rd: ReducedDynamics, u0: np.ndarray, du0: np.ndarray, tau_u: np.ndarray,
          dt: float) -> tuple[float, np.ndarray]:
    """(wall [s] of simulate, cold start included, end state (u, u̇)) for 1 s at step dt."""
    t0 = time.perf_counter()
    res = rd.simulate(u0, du0, tau_u, T_END, dt)
    wall = time.perf_counter() - t0
    return wall, np.concatenate([res.U[-1], res.dU[-1]])


def needed_step(rows: list[dict[str, Any]]) -> dict[str, Any] | None:
    """The row of the largest dt whose error is at most ACCURACY (None: no dt reaches it)."""
    ok = [r for r in rows if r["error"] <= ACCURACY]
    return max(ok, key=lambda r: r["dt"]) if ok else None


def bench_work_precision(robot: HybridRobot, rounds: int = 3, quick: bool = False
                         ) -> dict[str, Any]:
    """Section 7 (module docstring): errors and walls per dt, the steps needed, the ratio.

    Args:
        robot: the forging robot (the Fig. 10 start state).
        rounds: timed rounds (each runs every dt of both simulators, interleaved).
        quick: only the steps of QUICK_OUR_DTS, QUICK_MUJOCO_DTS.

    Returns:
        The section's JSON; ``{"skipped": reason}`` when MuJoCo is not installed.
    """
    if importlib.util.find_spec("mujoco") is None:
        return {"skipped": "mujoco is not installed (pip install 'hybrid_pin[mujoco]')"}
    u0, du0, ddu0 = (a[0].copy() for a in paper_input(np.array([0.0])))
    rd = ReducedDynamics(robot)
    start = rd.inverse_dynamics(u0, du0, ddu0)
    tau_u = start.tau_u
    mj = _MujocoRun(robot, start.s, start.ds, tau_u)
    ours_dts, mj_dts = (QUICK_OUR_DTS, QUICK_MUJOCO_DTS) if quick else (OUR_DTS, MUJOCO_DTS)
    mj_ref_dt = QUICK_MUJOCO_REF_DT if quick else MUJOCO_REF_DT
    log.info(f"[bench] work-precision: references (ours dt {REF_DT:g} s, MuJoCo "
             f"{mj_ref_dt:g} s) ...")
    x_ref = _ours(rd, u0, du0, tau_u, REF_DT)[1]
    mj_ref = mj.run(mj_ref_dt)[1]
    walls: dict[tuple[str, float], list[float]] = {}
    ends: dict[tuple[str, float], np.ndarray] = {}
    for r in range(max(1, rounds)):
        log.info(f"[bench] work-precision round {r + 1}/{rounds} ...")
        for k in range(max(len(ours_dts), len(mj_dts))):  # interleaved: ours, MuJoCo, ...
            for name, dts, run in (("hybrid_pin", ours_dts,
                                    lambda dt: _ours(rd, u0, du0, tau_u, dt)),
                                   ("mujoco", mj_dts, mj.run)):
                if k < len(dts):
                    wall, x = run(dts[k])
                    walls.setdefault((name, dts[k]), []).append(wall)
                    ends[(name, dts[k])] = x
    out: dict[str, Any] = {"t_end_s": T_END, "accuracy": ACCURACY, "rounds": max(1, rounds),
                           "reference_dt_s": REF_DT, "mujoco_reference_dt_s": mj_ref_dt,
                           "mujoco_ref_vs_ours": float(np.abs(mj_ref - x_ref).max()),
                           "end_state_reference": x_ref.tolist(),
                           "mujoco_settings": {"integrator": int(mj.model.opt.integrator),
                                               "tolerance": float(mj.model.opt.tolerance),
                                               "iterations": int(mj.model.opt.iterations)}}
    for name, dts in (("hybrid_pin", ours_dts), ("mujoco", mj_dts)):
        rows = [{"dt": dt, "steps": int(round(T_END / dt)),
                 "error": float(np.abs(ends[(name, dt)] - x_ref).max()),
                 "wall_ms": float(np.median(walls[(name, dt)]) * 1e3),
                 "wall_ms_each": [w * 1e3 for w in walls[(name, dt)]]} for dt in dts]
        out[name] = {"rows": rows, "needed": needed_step(rows)}
    ours_need, mj_need = out["hybrid_pin"]["needed"], out["mujoco"]["needed"]
    out["ratio"] = (ours_need["wall_ms"] / mj_need["wall_ms"]
                    if ours_need is not None and mj_need is not None else None)
    return out


def evaluate_work_precision(wp: dict[str, Any]) -> list[dict[str, Any]]:
    """PASS/MISS of the work-precision target (none when the section was skipped)."""
    if "skipped" in wp:
        return []
    ratio = wp["ratio"]
    return [{"target": f"simulate 1 s to {ACCURACY:g} <= {TARGET_RATIO:g}x MuJoCo's wall",
             "measured": float("nan") if ratio is None else float(ratio),
             "unit": "x MuJoCo (each at the step it needs)",
             "pass": bool(ratio is not None and ratio <= TARGET_RATIO)}]
