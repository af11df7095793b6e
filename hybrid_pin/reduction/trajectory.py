"""Dynamics of many states: the compiled walk where it serves, else state by state.

:func:`inverse_dynamics_walked` takes the closure kinematics of a sampled motion from the
compiled walk (:func:`hybrid_pin.assembly.trajectory.walk_trajectory`: assembly, R, ṡ, s̈ of
every sample), then one ``pinocchio.rnea`` of the tree per sample and τ_u = Rᵀ τ
(:func:`hybrid_pin.kernels.compiled_batch.project_forces`). :func:`forward_dynamics_walked`
evaluates f, σ_min, J ṡ, R and Ṙu̇ of N given states in one compiled call
(:func:`hybrid_pin.kernels.compiled_batch.at_states`), then per state ``crba`` and ``rnea`` (at
(s, ṡ, Ṙu̇): C̄u̇ + Ḡ before the projection) and the projection and Cholesky solve of
:mod:`hybrid_pin.kernels.compiled_terms`. Where the walk does not serve the robot (6d or spatial
loops, coupled J_z, a loop whose det signs do not decide its branch),
:func:`inverse_dynamics_stepped` and the per-state forward dynamics serve (the same engine,
state by state).
The results equal the per-state route of :class:`hybrid_pin.reduction.ReducedDynamics` (tested
against it).
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import finite_rows
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.assembly.stepper import note_sample
from hybrid_pin.assembly.trajectory import walk_trajectory, walks
from hybrid_pin.exceptions import (
    HybridPinError,
    IncompatibleVelocityError,
    NotAssembledError,
    SingularConfigurationError,
)
from hybrid_pin.kernels import compiled_batch as cb
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction.limits import check_actuated_limits
from hybrid_pin.reduction.loads import ResolvedLoads
from hybrid_pin.reduction.terms import not_positive_definite
from hybrid_pin.tolerances import CHUNK, SINGULAR_TOL, STATE_TOL, velocity_tol

if TYPE_CHECKING:
    from hybrid_pin.reduction._engine import DynamicsEngine

__all__ = ["TreeDynamics", "inverse_dynamics_stepped", "inverse_dynamics_walked",
           "inverse_dynamics_trajectory", "forward_dynamics_trajectory",
           "forward_dynamics_walked", "walks_states"]


class TreeDynamics(Protocol):
    """What the stepped route needs of a dynamics object: the robot and its per-state inverse
    dynamics from a given stepper."""

    robot: ModelData
    model: pin.Model
    data: pin.Data
    nq: int

    def inverse_dynamics_from(self, stepper: TrajectoryStepper, u, du, ddu,
                              guess: np.ndarray | None = None, loads=None, payload=None) -> Any:
        """``DynamicsEngine.inverse_dynamics_from`` (``ReducedDynamics(robot).engine``)."""
        ...


def inverse_dynamics_walked(robot: ModelData, U: np.ndarray, dU: np.ndarray,
                            ddU: np.ndarray, model: pin.Model, data: pin.Data,
                            progress: Callable[[int], None] | None = None,
                            ext: ResolvedLoads | None = None) -> tuple[np.ndarray, np.ndarray]:
    """τ_u (N, n) and S (N, nq) of a sampled motion on the compiled engine
    (:func:`hybrid_pin.assembly.trajectory.walks` must hold): the walk's S, ṡ, s̈ and R chunk by
    chunk, one ``pinocchio.rnea`` of ``model`` (in ``data``; a payload copy, say) per sample,
    minus the loads' τ_ext when ``ext`` is given, and τ_u = Rᵀ τ."""
    tau = np.empty((U.shape[0], robot.n_u))
    full = np.empty((min(CHUNK, U.shape[0]), robot.nq))
    rnea = pin.rnea

    def chunk(sl: slice, S: np.ndarray, dS: np.ndarray, ddS: np.ndarray,
              rmaps: np.ndarray) -> None:
        for k in range(len(S)):  # Pinocchio owns the tree: one rnea per sample
            full[k] = rnea(model, data, S[k], dS[k], ddS[k])
            if ext is not None:
                full[k] -= ext.generalized_force(model, data, S[k])
            if progress is not None:
                progress(sl.start + k)
        bad = cb.project_forces(rmaps, full[:len(S)], tau[sl])
        if bad >= 0:
            raise HybridPinError(f"tau_u is not finite ({tau[sl.start + bad].tolist()}) at "
                                 f"sample {sl.start + bad}: the inputs are too large for double "
                                 "precision")

    S, _, _ = walk_trajectory(robot, U, dU, ddU, chunk=chunk)
    return tau, S


def forward_dynamics_walked(rd: DynamicsEngine, S: np.ndarray, dS: np.ndarray,
                            TAU: np.ndarray, ext: ResolvedLoads | None = None) -> np.ndarray:
    """ü (N, n) at N assembled states (S, ṡ) for actuator forces TAU (N, n), Eq. (17), on the
    compiled engine (:func:`walks_states` must hold): f, σ_min, J ṡ, R and Ṙu̇ of a chunk of
    states in one compiled call, then per state ``crba`` and ``rnea`` at (s, ṡ, Ṙu̇) of
    ``rd.model`` (minus the loads' τ_ext) and the compiled projection and Cholesky solve.

    Raises (for the first offending state, as the per-state call does, naming the state):
        NotAssembledError, SingularConfigurationError, IncompatibleVelocityError.
        HybridPinError: M̄ is not positive definite in some state.
    """
    robot, model, data = rd.robot, rd.model, rd.data
    ck = stacked_kernel(robot).compiled
    assert ck is not None
    n_states, nq, n, nc = S.shape[0], robot.nq, robot.n_u, robot.n_constraints
    out = np.empty((n_states, n))
    width = min(CHUNK, n_states)
    err, sig, vres = np.empty(width), np.empty(width), np.empty((width, nc))
    R, rdot = np.empty((width, nq, n)), np.empty((width, nq))
    m_full, m_bar, cg = np.empty((nq, nq)), np.empty((n, n)), np.empty((2, n))
    crba, rnea = pin.crba, pin.rnea
    for c0 in range(0, n_states, CHUNK):
        sl = slice(c0, min(n_states, c0 + CHUNK))
        Sc, dSc, tau_c = (np.ascontiguousarray(a[sl]) for a in (S, dS, TAU))
        m = Sc.shape[0]
        cb.at_states(ck.ji, ck.jf, ck.li, ck.lf, ck.bl, ck.ix, ck.kw, Sc, dSc, err[:m],
                     sig[:m], vres[:m], R[:m], rdot[:m])
        # per state, in the order of the per-state route: assembled, clear of a dead centre,
        # velocity compatible; the first offending state gets the per-state call's error
        bad = (~(err[:m] <= STATE_TOL) | ~(sig[:m] >= SINGULAR_TOL)
               | ~(np.abs(vres[:m]).max(axis=1) <= velocity_tol(np.abs(dSc).max(axis=1))))
        for i in np.flatnonzero(bad)[:1]:
            try:
                rd.forward_dynamics(Sc[i], dSc[i], tau_c[i], loads=ext)
            except (NotAssembledError, IncompatibleVelocityError,
                    SingularConfigurationError) as exc:
                raise exc.at_sample(c0 + int(i)) from None
        for k in range(m):  # Pinocchio owns the tree: crba and rnea per state
            mu = crba(model, data, Sc[k])
            h = rnea(model, data, Sc[k], dSc[k], rdot[k])
            if ext is not None:
                h = h - ext.generalized_force(model, data, Sc[k])
            if not cb.project_solve(mu, R[k], h, tau_c[k], m_full, m_bar, cg, out[c0 + k]):
                raise not_positive_definite(m_bar, c0 + k)
    return out


def walks_states(robot: ModelData) -> bool:
    """Whether :func:`forward_dynamics_walked` serves ``robot`` (the compiled kernel serves it,
    with the det-sign monitor's block-triangular J_z)."""
    return bool(robot.loops) and stacked_kernel(robot).monitor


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
    ``check_limits`` is False), then the compiled walk (:func:`inverse_dynamics_walked`) where
    it serves, else the stepper (:func:`inverse_dynamics_stepped`)."""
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
    if walks(robot):
        return inverse_dynamics_walked(robot, U, dU, ddU, rd.model, rd.data, progress, ext)
    return inverse_dynamics_stepped(rd, U, dU, ddU, progress, ext)


def forward_dynamics_trajectory(rd: DynamicsEngine, S, dS, TAU, ext: ResolvedLoads | None = None
                                ) -> np.ndarray:
    """Body of :meth:`ReducedDynamics.forward_dynamics_trajectory` (``rd`` its engine; ``ext``:
    loads): :func:`forward_dynamics_walked` where it serves, else state by state."""
    S, dS, TAU = (np.atleast_2d(np.asarray(a, dtype=float)) for a in (S, dS, TAU))
    if not (S.shape == dS.shape and S.shape[1] == rd.nq and TAU.shape == (len(S), rd.n)):
        raise ValueError(f"S, dS, TAU have shapes {S.shape}, {dS.shape}, {TAU.shape}; "
                         f"expected (N, {rd.nq}), (N, {rd.nq}), (N, {rd.n})")
    finite_rows(S=S, dS=dS, TAU=TAU)
    if walks_states(rd.robot):
        return forward_dynamics_walked(rd, S, dS, TAU, ext)
    out = np.empty((S.shape[0], rd.n))
    for k in range(S.shape[0]):
        try:
            out[k] = rd.forward_dynamics(S[k], dS[k], TAU[k], loads=ext)
        except (NotAssembledError, IncompatibleVelocityError,
                SingularConfigurationError) as exc:
            raise exc.at_sample(k) from None
    return out
