"""Dynamics of many states: per sample on the stacked kernel, or all at once on the numpy one.

:func:`inverse_dynamics_stepped` runs the trajectory stepper of :mod:`hybrid_pin.assembly`
(stacked Pinocchio kernel) sample after sample; :func:`inverse_dynamics_batch` and
:func:`forward_dynamics_batch` run on the numpy kernel (:mod:`hybrid_pin.kernels.batch`).
Which one serves a call is decided by :func:`hybrid_pin.kernels.select`. On the numpy kernel the
closure kinematics (R, Ṙ u̇, the drift) of a chunk of states come from the batch kernel in
one pass; only the tree's dynamics stay per-sample Pinocchio calls (``rnea`` for the inverse
dynamics, ``crba`` and ``nonLinearEffects`` for the forward dynamics: a batched numpy RNEA was
measured and is no faster than the loop of ``rnea`` calls). The results equal the per-state
route of :class:`hybrid_pin.reduction.ReducedDynamics` (tested against it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import finite_rows
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.assembly.batch import close, predict
from hybrid_pin.assembly.stepper import note_sample
from hybrid_pin.closures import check_assembled, check_velocity
from hybrid_pin.exceptions import (
    HybridPinError,
    IncompatibleVelocityError,
    NotAssembledError,
    SingularConfigurationError,
)
from hybrid_pin.kernels import BatchKernel, select
from hybrid_pin.model import HybridModel
from hybrid_pin.reduction.limits import check_actuated_limits
from hybrid_pin.reduction.loads import ResolvedLoads
from hybrid_pin.reduction.terms import not_positive_definite
from hybrid_pin.tolerances import ASSEMBLY_TOL, SINGULAR_TOL, STATE_TOL, velocity_tol

if TYPE_CHECKING:
    from hybrid_pin.reduction._engine import DynamicsEngine

__all__ = ["TreeDynamics", "inverse_dynamics_stepped", "inverse_dynamics_batch",
           "inverse_dynamics_trajectory", "forward_dynamics_trajectory",
           "forward_dynamics_batch"]


class TreeDynamics(Protocol):
    """What the stepped route needs of a dynamics object: the robot and its per-state inverse
    dynamics from a given stepper."""

    robot: HybridModel
    model: pin.Model
    data: pin.Data
    nq: int

    def inverse_dynamics_from(self, stepper: TrajectoryStepper, u, du, ddu,
                              guess: np.ndarray | None = None, loads=None, payload=None) -> Any:
        """``DynamicsEngine.inverse_dynamics_from`` (``ReducedDynamics(robot).engine``)."""
        ...


def inverse_dynamics_batch(kern: BatchKernel, U: np.ndarray, dU: np.ndarray, ddU: np.ndarray,
                           tol: float, data: pin.Data, progress=None,
                           model: pin.Model | None = None, ext: ResolvedLoads | None = None
                           ) -> tuple[np.ndarray, np.ndarray]:
    """τ_u (N, n) and S (N, nq) for a sampled motion, chunk by chunk: close the
    predicted states, then ṡ, s̈ and the drift from the same kinematics pass, and one
    ``pinocchio.rnea`` of the tree per sample (in ``data``; of ``model``, the kernel's by
    default, e.g. a payload copy), minus the loads' τ_ext when ``ext`` is given."""
    u_idx, z_idx = kern.u_idx, kern.z_idx
    model = kern.model if model is None else model
    rnea = pin.rnea
    n = U.shape[0]
    S = predict(kern, U)
    tau = np.empty_like(U)
    for sl in kern.chunks(n):
        blocks, kin = close(kern, S, U, sl, tol)
        diag_inv = [kern.inv2(d) for d in kern.diag(blocks)]
        Sc = S[sl]
        dS = np.empty_like(Sc)
        dS[:, u_idx] = dU[sl]
        dS[:, z_idx] = -kern.solve_z(blocks, kern.ju_times(blocks, dU[sl]), diag_inv)
        gamma = kern.drift(Sc, dS, kin)
        ddS = np.empty_like(Sc)
        ddS[:, u_idx] = ddU[sl]
        ddS[:, z_idx] = -kern.solve_z(blocks, kern.ju_times(blocks, ddU[sl]) + gamma,
                                      diag_inv)
        full = np.empty_like(Sc)
        for k in range(Sc.shape[0]):  # numpy cannot beat this call per sample (measured)
            full[k] = rnea(model, data, Sc[k], dS[k], ddS[k])
            if ext is not None:
                full[k] -= ext.generalized_force(model, data, Sc[k])
        # τ_u = Rᵀ τ = τ_u-rows - J_uᵀ J_z⁻ᵀ τ_z-rows
        mu = kern.solve_zt(blocks, full[:, z_idx], diag_inv)
        t = full[:, u_idx].copy()
        for k in range(kern.m):
            for li, up in kern.ucols[k]:
                t[:, up] -= np.einsum("nb,nb->n", blocks[k][:, :, li], mu[:, kern.rows[k]])
        tau[sl] = t
        if progress is not None:
            progress(sl.stop - 1)
    return tau, S

def forward_dynamics_batch(kern: BatchKernel, S: np.ndarray, dS: np.ndarray, TAU: np.ndarray,
                           data: pin.Data, model: pin.Model | None = None,
                           ext: ResolvedLoads | None = None) -> np.ndarray:
    """ü (N, n) at N assembled states (S, ṡ) for actuator forces TAU (N, n), Eq. (17)
    chunk by chunk: R and Ṙu̇ from the batched closure kinematics, one ``crba`` and one
    ``nonLinearEffects`` of the tree per sample (in ``data``), then M̄ = RᵀMR and
    M̄ ü = τ_u - Rᵀ(h + M Ṙu̇) solved for all samples at once (``model``: the kernel's by
    default; ``ext``: loads whose τ_ext is subtracted from h).

    Raises:
        NotAssembledError: a state violates a closure by more than STATE_TOL.
        SingularConfigurationError: a loop is at a dead centre in some state.
        IncompatibleVelocityError: some ṡ violates J ṡ = 0.
        HybridPinError: M̄ is not positive definite in some state.
    """
    u_idx, z_idx = kern.u_idx, kern.z_idx
    n, nu, nq = S.shape[0], len(u_idx), kern.nq
    model = kern.model if model is None else model
    crba, nle = pin.crba, pin.nonLinearEffects
    out = np.empty((n, nu))
    for sl in kern.chunks(n):
        Sc, dSc = S[sl], dS[sl]
        m_ = Sc.shape[0]
        f, blocks, kin = kern.closure(Sc)
        diag = kern.diag(blocks)
        # per state, in the order of the per-state route: assembled, clear of a dead
        # centre, velocity compatible (J ṡ = 0); the first offending state is reported
        sig = np.array([kern.sigma_min([d]) for d in diag])  # (m, N)
        vres = kern.jac_times(blocks, dSc)
        flags = (~(np.max(np.abs(f), axis=1) <= STATE_TOL) | np.any(sig < SINGULAR_TOL, 0)
                 | ~(np.max(np.abs(vres), axis=1)
                     <= velocity_tol(np.max(np.abs(dSc), axis=1))))
        for i in np.nonzero(flags)[0][:1]:
            check_assembled(kern.robot, f[i], sl.start + int(i))
            k = int(np.argmin(sig[:, i]))
            if sig[k, i] < SINGULAR_TOL:
                raise SingularConfigurationError(kern.loops[k].name, float(sig[k, i]),
                                                 SINGULAR_TOL, sl.start + int(i))
            check_velocity(kern.robot, vres[i], dSc[i], sl.start + int(i))
        diag_inv = [kern.inv2(d) for d in diag]
        # R = [E; -J_z⁻¹ J_u] column by column, Ṙu̇ = [0; -J_z⁻¹ γ]
        Rm = np.zeros((m_, nq, nu))
        unit = np.zeros((m_, nu))
        for i in range(nu):
            unit[:] = 0.0
            unit[:, i] = 1.0
            Rm[:, u_idx[i], i] = 1.0
            Rm[:, z_idx, i] = -kern.solve_z(blocks, kern.ju_times(blocks, unit), diag_inv)
        rdot = np.zeros((m_, nq))
        rdot[:, z_idx] = -kern.solve_z(blocks, kern.drift(Sc, dSc, kin), diag_inv)
        M = np.empty((m_, nq, nq))
        h = np.empty((m_, nq))
        for k in range(m_):  # crba fills the upper triangle
            M[k] = crba(model, data, Sc[k])
            h[k] = nle(model, data, Sc[k], dSc[k])
            if ext is not None:
                h[k] -= ext.generalized_force(model, data, Sc[k])
        M = np.triu(M) + np.triu(M, 1).transpose(0, 2, 1)
        Rt = Rm.transpose(0, 2, 1)
        m_bar = Rt @ M @ Rm
        m_bar = 0.5 * (m_bar + m_bar.transpose(0, 2, 1))
        rhs = TAU[sl] - (Rt @ (h + (M @ rdot[:, :, None])[:, :, 0])[:, :, None])[:, :, 0]
        try:  # the factorization is the positive-definiteness check
            np.linalg.cholesky(m_bar)
        except np.linalg.LinAlgError as exc:
            bad = int(np.argmin(np.linalg.eigvalsh(m_bar)[:, 0]))
            raise not_positive_definite(m_bar[bad], sl.start + bad) from exc
        out[sl] = np.linalg.solve(m_bar, rhs[:, :, None])[:, :, 0]
    return out


def inverse_dynamics_stepped(rd: TreeDynamics, U: np.ndarray, dU: np.ndarray,
                             ddU: np.ndarray, progress: Callable[[int], None] | None,
                             ext: ResolvedLoads | None = None
                             ) -> tuple[np.ndarray, np.ndarray]:
    """τ_u (N, n) and S (N, nq) sample after sample: the per-state inverse dynamics of ``rd``
    (a ReducedDynamics' ``engine``; its ``inverse_dynamics_from``: the warm step, the lift, one rnea) on a
    stepper of its own that continues the motion (a branch flip between samples is an
    :class:`~hybrid_pin.exceptions.AssemblyModeError`); an error names its sample."""
    stepper = TrajectoryStepper(rd.robot)
    n_samples = U.shape[0]
    tau = np.empty_like(U)
    S = np.empty((n_samples, rd.nq))
    for k in range(n_samples):
        try:
            res = rd.inverse_dynamics_from(stepper, U[k], dU[k], ddU[k], loads=ext)
        except (HybridPinError, ValueError) as exc:
            note_sample(exc, k)
            raise
        tau[k], S[k] = res.tau_u, res.s
        if progress is not None:
            progress(k)
    return tau, S


def inverse_dynamics_trajectory(rd: DynamicsEngine, U, dU, ddU, progress: Callable[[int], None] | None = None,
                                ext: ResolvedLoads | None = None, *, check_limits: bool = True
                                ) -> tuple[np.ndarray, np.ndarray]:
    """Body of :meth:`ReducedDynamics.inverse_dynamics_trajectory` (``rd`` its engine, its model carrying
    any payload; ``ext`` the loads): checks (shapes, finite values, the actuated limits unless
    ``check_limits`` is False), then the batch kernel or the stepper
    (:func:`hybrid_pin.kernels.select`)."""
    U, dU, ddU = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (U, dU, ddU))
    if not (U.shape == dU.shape == ddU.shape) or U.shape[1] != rd.n:
        raise ValueError(f"U, dU, ddU have shapes {U.shape}, {dU.shape}, {ddU.shape}; "
                         f"expected (N, {rd.n}) each")
    finite_rows(U=U, dU=dU, ddU=ddU)
    robot = rd.robot
    if check_limits:  # before any computing, the same on every route
        check_actuated_limits(robot, U)
    if not robot.loops:
        tau = np.empty_like(U)
        S = np.asarray(U, dtype=float).copy()
        for k in range(U.shape[0]):
            tau[k] = rd.inverse_dynamics(U[k], dU[k], ddU[k], loads=ext,
                                         check_limits=False).tau_u  # checked above
            if progress is not None:
                progress(k)
        return tau, S
    kern = select(robot, U.shape[0])
    if isinstance(kern, BatchKernel):
        return inverse_dynamics_batch(kern, U, dU, ddU, ASSEMBLY_TOL, rd.data, progress,
                                      rd.model, ext)
    return inverse_dynamics_stepped(rd, U, dU, ddU, progress, ext)


def forward_dynamics_trajectory(rd: DynamicsEngine, S, dS, TAU, ext: ResolvedLoads | None = None
                                ) -> np.ndarray:
    """Body of :meth:`ReducedDynamics.forward_dynamics_trajectory` (``rd`` its engine; ``ext``: loads)."""
    S, dS, TAU = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (S, dS, TAU))
    if not (S.shape == dS.shape and S.shape[1] == rd.nq and TAU.shape == (len(S), rd.n)):
        raise ValueError(f"S, dS, TAU have shapes {S.shape}, {dS.shape}, {TAU.shape}; "
                         f"expected (N, {rd.nq}), (N, {rd.nq}), (N, {rd.n})")
    finite_rows(S=S, dS=dS, TAU=TAU)
    kern = select(rd.robot, S.shape[0])
    if isinstance(kern, BatchKernel):
        return forward_dynamics_batch(kern, S, dS, TAU, rd.data, rd.model, ext)
    out = np.empty((S.shape[0], rd.n))
    for k in range(S.shape[0]):
        try:
            out[k] = rd.forward_dynamics(S[k], dS[k], TAU[k], loads=ext)
        except (NotAssembledError, IncompatibleVelocityError,
                SingularConfigurationError) as exc:
            raise exc.at_sample(k) from None
    return out
