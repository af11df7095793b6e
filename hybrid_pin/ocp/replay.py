"""An optimal τ_u(t) replayed open-loop: on the package's simulator and on MuJoCo.

The optimiser holds τ_u constant over each knot interval (zero-order hold), so both replays
do: :func:`replay_on_simulator` runs :meth:`hybrid_pin.reduction.ReducedDynamics.simulate`
(RK4 in minimal coordinates, z re-assembled at every stage) interval by interval with each
interval's constant force, from the solution's start; :func:`replay_on_mujoco` exports the
robot (:func:`hybrid_pin.mjcf.build_mjcf`, the loops as MuJoCo equalities), starts MuJoCo at the
solution's assembled s0 and ṡ0 = R u̇0, and steps it with ``ctrl`` = the interval's τ_u. Each
returns the replayed u and frame position at the knots and their largest distances from the
optimised ones. The simulator's error is the optimiser's integration error (its RK4 or Euler
step against a 1 ms RK4); MuJoCo's adds its soft loops and its own integrator (see the
README's *MuJoCo*); both grow with the arm's open-loop (gravity) instability.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.at_state import state_velocity
from hybrid_pin.kinematics import compute_frame_position
from hybrid_pin.mjcf import MjcfSettings, build_mjcf, compile_mjcf
from hybrid_pin.mjcf_maps import joint_addresses
from hybrid_pin.ocp.solution import OcpSolution
from hybrid_pin.reduction import ReducedDynamics

__all__ = ["ReplayResult", "replay_on_mujoco", "replay_on_simulator"]

#: the simulator's step in a replay [s] (20 per knot of a 20 ms problem)
REPLAY_DT = 1e-3


@dataclass(frozen=True)
class ReplayResult:
    """A replay at the knots: ``U`` (N+1, n) [rad, m], ``tip`` (N+1, 3) [m]; ``u_error``
    max |U − U_opt| [rad or m], ``tip_error`` max |tip − tip_opt| [m]; ``engine``: which."""

    engine: str
    U: np.ndarray
    tip: np.ndarray
    u_error: float
    tip_error: float


def _result(engine: str, sol: OcpSolution, U: np.ndarray, tip: np.ndarray) -> ReplayResult:
    return ReplayResult(engine, U, tip, float(np.abs(U - sol.U).max()),
                        float(np.linalg.norm(tip - sol.tip, axis=1).max()))


def replay_on_simulator(sol: OcpSolution, dt: float = REPLAY_DT) -> ReplayResult:
    """τ_u of ``sol`` replayed on :meth:`ReducedDynamics.simulate` (see the module docstring);
    ``dt``: its largest RK4 step [s] (at most the knot step)."""
    robot, spec = sol.spec.robot, sol.spec
    dyn = ReducedDynamics(robot)
    U = np.empty_like(sol.U)
    tip = np.empty_like(sol.tip)
    u, du = sol.U[0].copy(), sol.dU[0].copy()
    U[0], tip[0] = u, compute_frame_position(robot, sol.S[0], spec.frame)
    for k in range(spec.knots):
        res = dyn.simulate(u, du, sol.tau[k], spec.dt, min(dt, spec.dt), stop_at_limits=False,
                           loads=spec.loads(), payload=spec.payload)
        u, du = res.U[-1].copy(), res.dU[-1].copy()
        U[k + 1], tip[k + 1] = u, compute_frame_position(robot, res.S[-1], spec.frame)
    return _result("hybrid_pin simulate (RK4)", sol, U, tip)


def replay_on_mujoco(sol: OcpSolution, settings: MjcfSettings | None = None) -> ReplayResult:
    """τ_u of ``sol`` replayed on MuJoCo (see the module docstring); ``settings``: the
    MJCF's constraint and integrator settings (default :class:`MjcfSettings`).

    Raises:
        MissingDependencyError: MuJoCo is not installed (``pip install 'hybrid_pin[mujoco]'``).
        HybridPinError: the knot step is not a whole number of MuJoCo steps; the problem has a
            payload or a tool force (the MJCF export carries neither).
    """
    import mujoco  # (compile_mjcf has checked that it is installed)

    robot, spec = sol.spec.robot, sol.spec
    if spec.payload is not None or spec.tool_force is not None:
        raise HybridPinError("the MuJoCo replay does not carry the problem's payload or tool "
                             "force (the MJCF export has neither); replay on the simulator")
    mj_model, data, _ = compile_mjcf(build_mjcf(robot, sol.S[0],
                                                    settings=settings or MjcfSettings()))
    h = float(mj_model.opt.timestep)
    per_knot = int(round(spec.dt / h))
    if per_knot < 1 or abs(per_knot * h - spec.dt) > 1e-9 * spec.dt:
        raise HybridPinError(f"the knot step {spec.dt:g} s is not a whole number of MuJoCo "
                             f"steps of {h:g} s")
    qadr, vadr = joint_addresses(robot.model, mj_model)
    act = [mujoco.mj_name2id(mj_model, mujoco.mjtObj.mjOBJ_ACTUATOR, name)
           for name in robot.u_names]
    data.qpos[qadr] = sol.S[0]
    data.qvel[vadr] = state_velocity(robot, sol.S[0], sol.dU[0])
    U = np.empty_like(sol.U)
    tip = np.empty_like(sol.tip)
    U[0], tip[0] = sol.U[0], compute_frame_position(robot, sol.S[0], spec.frame)
    s = np.empty(robot.nq)
    for k in range(spec.knots):
        data.ctrl[act] = sol.tau[k]
        for _ in range(per_knot):
            mujoco.mj_step(mj_model, data)
        s[:] = data.qpos[qadr]
        U[k + 1], tip[k + 1] = s[robot.u_idx], compute_frame_position(robot, s, spec.frame)
    return _result("MuJoCo", sol, U, tip)
