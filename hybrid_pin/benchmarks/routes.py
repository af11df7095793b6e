"""The four routes the benchmark compares with hybrid_pin (see :mod:`hybrid_pin.benchmarks`).

* the symbolic model's route (the paper's): Newton on its residual, R, Ṙu̇, τ_u = Rᵀ(M s̈ + …);
* :class:`FullDAE`: paper Eq. (10) as one KKT-style linear system per sample;
* :func:`floor_pass`: one ``pin.rnea`` and one ``pin.computeJointJacobians`` per sample;
* :func:`cold_first_sample_us`: the single cold assembly a batch's sample 0 costs.

The symbolic route needs sympy (``pip install 'hybrid_pin[symbolic]'``): without it this module
does not import (``hybrid-pin bench`` then reports a MissingDependencyError naming the extra).
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.assembly import ASSEMBLY_TOL, solve_assembly
from hybrid_pin.benchmarks.settings import SYMBOLIC_MAX_NEWTON
from hybrid_pin.kernels.at_state import state_drift, state_rows
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec import ArmSpec
from hybrid_pin.symbolic import build_symbolic_model

__all__ = ["FullDAE", "cold_first_sample_us", "floor_pass", "symbolic_inverse_dynamics",
           "symbolic_model"]

_SYMBOLIC_CACHE: dict[str, Any] = {}


def symbolic_model(spec: ArmSpec, robot: HybridRobot):
    """The symbolic model of ``spec`` in the robot's coordinate order (cached in-process)."""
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

    def __init__(self, robot: HybridRobot) -> None:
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
            jac = state_rows(robot, s)[1]
            ju, jz = jac[:, u_idx], jac[:, z_idx]
            ds[u_idx] = dU[k]
            ds[z_idx] = -np.linalg.solve(jz, ju @ dU[k])
            h = pin.nonLinearEffects(model, data, s, ds)
            gamma = state_drift(robot, s, ds)
            A[:nq, :nz] = M[:, z_idx]
            A[:nq, nz + n:] = jac.T
            A[nq:, :nz] = jz
            b[:nq] = -h - M[:, u_idx] @ ddU[k]
            b[nq:] = -gamma - ju @ ddU[k]
            tau[k] = np.linalg.solve(A, b)[nz:nz + n]
        return tau, S


def cold_first_sample_us(robot: HybridRobot, u: np.ndarray) -> float:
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

