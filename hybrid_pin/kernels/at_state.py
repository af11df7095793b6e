"""The closure kinematics of one state given by the caller, on the engine: the one owner.

f, J, (R, H), ṡ = R u̇, γ = J̇ṡ and s̈ = R ü + Ṙu̇ at a state s chosen by the caller (not a
Newton iterate), for the package's per-state callers (the facade's residual and Jacobian, the
checked kinematics, the frames, the simulation's and the replays' checks). Each evaluates the
robot's closure engine once (:class:`~hybrid_pin.kernels.compiled.CompiledKernel`: ``rows``,
``drift``, ``velocity_maps``; a robot without loops has nothing to evaluate). The returned
arrays are new (the
kernel's buffers are not handed out). The checks of an evaluated state, :func:`check_closed`
(closed, with the full gap) and :func:`checked_sigma` (the closed-form σ_min, the SVD check
below SINGULAR_TOL), are also those of :func:`hybrid_pin.reduction.velocity.compute_velocity_map`.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.closures import check_assembled, check_jz_conditioning, check_velocity
from hybrid_pin.kernels import compiled_calls as cc
from hybrid_pin.kernels import compiled_math as cm
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import CompiledKernel
from hybrid_pin.kernels.stacked import LoopKernel
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import SINGULAR_TOL

__all__ = ["state_rows", "state_velocity_maps", "state_velocity", "state_drift",
           "state_acceleration", "check_closed", "checked_sigma"]


def check_closed(robot: ModelData, kern: LoopKernel, ck: CompiledKernel | None) -> None:
    """NotAssembledError naming the loop unless the state of the kernel's last evaluation is
    closed: f of ``kern``, with the full gap of the spatial welds from the engine's kinematics
    (``ck``; None: a robot without loops, closed by definition)."""
    if ck is not None:
        check_assembled(robot, kern.f, gap=ck.full_gap() if robot.full_check_loops else None)


def checked_sigma(robot: ModelData, kern: LoopKernel, sigma: float) -> float:
    """σ_min [m/rad] of J_z at the kernel's last evaluation: ``sigma``, the closed form of the
    2x2 blocks, when it is at least SINGULAR_TOL, else (below it, or NaN: no closed form) the
    SVD check, which raises SingularConfigurationError naming the loop."""
    if not sigma >= SINGULAR_TOL:
        sigma = check_jz_conditioning(robot, kern.J[:, robot.z_idx])
    return sigma


def _evaluate(robot: ModelData, s: np.ndarray, assembled: bool
              ) -> tuple[LoopKernel, CompiledKernel | None]:
    """The stacked kernel with f and J of s (and, compiled, the kinematics of s in its work
    arrays); ``assembled``: raise NotAssembledError naming the loop if s is not closed."""
    kern = stacked_kernel(robot)
    ck = kern.compiled
    s = np.array(s, dtype=float)  # (a copy: the kernel keeps no reference to the caller's s)
    if ck is not None:
        ck.rows(s, kern.f, kern.J)
        ck.last_s = None  # (a state of the caller's: no step or lift of anyone else's)
    if assembled:
        check_closed(robot, kern, ck)
    return kern, ck


def state_rows(robot: ModelData, s: np.ndarray, assembled: bool = False
               ) -> tuple[np.ndarray, np.ndarray]:
    """(f, J) at s: the stacked closure rows f [m, rad] (n_constraints,) and J = ∂f/∂s
    (n_constraints, nv); ``assembled``: check first that s is closed (NotAssembledError)."""
    kern, _ = _evaluate(robot, s, assembled)
    return kern.f.copy(), kern.J.copy()


def _maps(robot: ModelData, kern: LoopKernel, ck: CompiledKernel | None, check: bool
          ) -> tuple[np.ndarray, np.ndarray]:
    """(R, H) from J of the last :func:`_evaluate`, J_z checked first (``check``): the closed
    form σ_min of the 2x2 blocks where the monitor serves (compiled_math.block_sigma), the SVD
    check (naming the loop) when that is below SINGULAR_TOL or elsewhere."""
    if check:
        checked_sigma(robot, kern, cm.block_sigma(ck.li, kern.J, np.empty(len(kern.loops)))
                      if ck is not None and kern.monitor else np.nan)
    r_map, h_map = (m.copy() for m in kern.velocity_maps())
    r_map[robot.u_idx] = np.eye(robot.n_u)  # the rows of u exactly (E, 0), not round-off
    h_map[robot.u_idx] = 0.0
    return r_map, h_map


def state_velocity_maps(robot: ModelData, s: np.ndarray, check: bool = True,
                        assembled: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """(R, H) at s: R = [E; -J_z⁻¹ J_u] (nq, n), ṡ = R u̇, and H = [0; J_z⁻¹] (nq, nc), in
    configuration rows (:meth:`LoopKernel.velocity_maps`).

    Args:
        check: the dead-centre check of J_z first (SingularConfigurationError naming the loop).
        assembled: check first that s is closed (NotAssembledError naming the loop).
    """
    kern, ck = _evaluate(robot, s, assembled)
    return _maps(robot, kern, ck, check)


def state_velocity(robot: ModelData, s: np.ndarray, du: np.ndarray,
                   assembled: bool = False) -> np.ndarray:
    """ṡ = R u̇ (ż = -J_z⁻¹ J_u u̇) at s, configuration order [rad/s, m/s]."""
    return state_velocity_maps(robot, s, assembled=assembled)[0] @ du


def _gamma(kern: LoopKernel, ck: CompiledKernel | None, s: np.ndarray, ds: np.ndarray
           ) -> np.ndarray:
    """γ at the state of the last :func:`_evaluate` (s)."""
    if ck is not None:
        return ck.drift(np.asarray(ds, dtype=float)).copy()
    return np.zeros(0)  # (no loops)


def state_drift(robot: ModelData, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
    """γ = J̇(s, ṡ) ṡ (n_constraints,) from the classical accelerations of the closure frames
    with s̈ = 0."""
    kern, ck = _evaluate(robot, s, False)
    return _gamma(kern, ck, s, ds)


def state_acceleration(robot: ModelData, s: np.ndarray, ds: np.ndarray, ddu: np.ndarray,
                       assembled: bool = False, velocity: bool = False) -> np.ndarray:
    """s̈ = R ü + Ṙ u̇ (Eq. 15) with Ṙ u̇ = [0; -J_z⁻¹ γ] (the engine's
    :func:`~hybrid_pin.kernels.compiled_calls.rdot`) at an assembled state with J ṡ = 0.

    Args:
        assembled: check first that s is closed (NotAssembledError naming the loop).
        velocity: check first that J ṡ is round-off (IncompatibleVelocityError naming it).
    """
    kern, ck = _evaluate(robot, s, assembled)
    if velocity:
        check_velocity(robot, kern.J @ ds, ds)
    r_map, _ = _maps(robot, kern, ck, True)
    dds = r_map @ ddu
    if ck is not None:
        rdot = np.empty(robot.nq)
        cc.rdot(ck.bl, ck.ix, kern.J, _gamma(kern, ck, s, ds), rdot)
        dds += rdot
    return dds
