"""Forward simulation of Eq. (17) in the minimal state (u, u̇), with energy bookkeeping.

:func:`simulate` integrates M̄ ü = τ_u - C̄ u̇ - Ḡ with fixed-step RK4, re-assembling z at every
stage, and records K, P, the work of τ_u, the closure residual and σ_min; it runs on any
:class:`StateDynamics` (:class:`hybrid_pin.reduction.ReducedDynamics` is one, and its
``simulate`` method calls this). :class:`SimulationResult` carries the run.

End stops (``stop_at_limits=True``, the default): the actuated joints' position limits are an
*event stop*, not a contact model. u0 and the state after every RK4 step are checked against
the limits (:mod:`hybrid_pin.reduction.limits`); at the first step where an actuated joint is
outside them the run stops and :class:`~hybrid_pin.exceptions.JointLimitError` names the
joint, the step, its time and value, and carries in ``.result`` the run up to the last step
inside the limits. No impact, spring or damper is modelled, and the intermediate RK4 stages
of a step are not checked (the step size bounds how far past a limit the stop is detected).
``stop_at_limits=False`` integrates past the limits (the description's limits then mean
nothing to the run).
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from hybrid_pin.assembly import TrajectoryStepper, solve_assembly
from hybrid_pin.closures import compute_residual
from hybrid_pin.exceptions import HybridPinError, InputLimitError, SpecError
from hybrid_pin.model import HybridModel
from hybrid_pin.reduction.limits import check_actuated_limits, first_violation, slack_limits
from hybrid_pin.tolerances import MAX_SIM_STEPS

__all__ = ["SimulationResult", "StateDynamics", "Terms", "simulate", "MAX_SIM_STEPS",
           "SIM_POLISH_TOL"]

#: the simulator's stages are closed to this [m, rad] (a polish step above it): with states
#: closed only to ~1e-14, the residual's round-off shows in the energy balance (forging, 2 s:
#: drift ~5e-11 J at 1e-14, ~3e-12 J at 2e-16)
SIM_POLISH_TOL = 2e-16


class Terms(Protocol):
    """What :func:`simulate` records of the terms of Eq. (17) at a state
    (:class:`hybrid_pin.reduction.Terms` has them)."""

    R: np.ndarray
    M: np.ndarray
    sigma_min: float


class StateDynamics(Protocol):
    """What :func:`simulate` needs of a dynamics object (Eq. 17 at one state)."""

    robot: HybridModel
    model: pin.Model
    data: pin.Data
    n: int
    nq: int

    def check_vector(self, name: str, value, length: int) -> np.ndarray:
        """``value`` as a checked (length,) float array, or ValueError naming it."""
        ...

    def terms_at_velocity(self, s: np.ndarray, du: np.ndarray,
                          stepper: TrajectoryStepper | None = None
                          ) -> tuple[Terms, np.ndarray]:
        """The terms of Eq. (17) at (s, ṡ = R u̇), and that ṡ (``stepper``: the one whose
        last step returned s, whose kinematics it may reuse)."""
        ...

    def step_terms(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray
                   ) -> tuple[np.ndarray, Terms, np.ndarray]:
        """(s, terms, ṡ): ``stepper``'s step to u and :meth:`terms_at_velocity` there (the
        terms may be views valid until the next call)."""
        ...

    def solve_acceleration(self, terms: Any, tau_u: np.ndarray) -> np.ndarray:
        """ü from M̄ ü = τ_u - C̄ u̇ - Ḡ for the ``terms`` :meth:`terms_at_velocity` gave."""
        ...


@dataclass
class SimulationResult:
    """A forward-dynamics run in minimal coordinates, with its energy bookkeeping.

    All arrays have one row per recorded instant (N = steps + 1).

    Attributes:
        t: (N,) time [s].
        U, dU: (N, n) u [rad, m] and u̇ [rad/s, m/s].
        S: (N, nq) assembled configurations.
        kinetic: (N,) ½ ṡᵀ M ṡ [J].
        potential: (N,) -Σ m_j gᵀ c_j, Pinocchio's computePotentialEnergy with the model's
            gravity g and the centres of mass c_j [J].
        work: (N,) ∫ (τ_u + Rᵀ τ_ext) · u̇ dt from t[0] (τ_ext: external loads, if any),
            integrated with the same RK4 stages [J].
        residual: (N,) max |f(s)| of the closures [m, rad].
        sigma_min: (N,) smallest singular value of the J_z loop blocks [m/rad].
    """

    t: np.ndarray
    U: np.ndarray
    dU: np.ndarray
    S: np.ndarray
    kinetic: np.ndarray
    potential: np.ndarray
    work: np.ndarray
    residual: np.ndarray
    sigma_min: np.ndarray

    @property
    def energy_balance(self) -> np.ndarray:
        """(N,) K + P - W [J]; constant for an exact integration."""
        return self.kinetic + self.potential - self.work

    @property
    def energy_drift(self) -> float:
        """Largest |(K + P - W)(t) - (K + P - W)(t0)| over the run [J]."""
        bal = self.energy_balance
        return float(np.max(np.abs(bal - bal[0])))

    def head(self, rows: int) -> SimulationResult:
        """The first ``rows`` instants of the run (copies)."""
        return SimulationResult(*(np.array(getattr(self, f)[:rows]) for f in (
            "t", "U", "dU", "S", "kinetic", "potential", "work", "residual", "sigma_min")))


def simulate(dyn: StateDynamics, u0, du0,
             tau_of_t: Callable[[float], np.ndarray] | np.ndarray, t_end: float, dt: float,
             external: Callable[[np.ndarray], np.ndarray] | None = None, *,
             stop_at_limits: bool = True,
             progress: Callable[[int], None] | None = None) -> SimulationResult:
    """Integrate Eq. (17) with fixed-step RK4 in the minimal state (u, u̇).

    z is re-assembled at every RK4 stage (warm-started from the previous stage with a
    first-order predictor, :class:`hybrid_pin.assembly.TrajectoryStepper`), so the
    closures hold to the assembly tolerance throughout. The work of τ_u is an extra RK4
    state (dW/dt = τ_u · u̇), so that K + P - W is conserved to the integration error.

    Args:
        u0, du0: (n,) initial u [rad, m] and u̇ [rad/s, m/s].
        tau_of_t: τ_u(t) [N·m, N] as a callable of t [s], or a constant (n,) array.
        t_end: duration [s].
        dt: largest step [s]; the step used is t_end / ceil(t_end / dt).
        external: s -> (nq,) τ_ext, the generalized force of external loads at s (added as
            Rᵀ τ_ext to τ_u, and its work to ``work``), or None.
        stop_at_limits: the actuated joints' position limits are event stops (see the module
            docstring); False integrates past them.
        progress: called with the index of each step done (a progress bar), or None.

    Raises:
        SpecError: t_end or dt not a finite number > 0, or dt > t_end (InputLimitError: more
            than MAX_SIM_STEPS steps t_end / dt).
        JointLimitError: ``stop_at_limits`` and u0, or u after some step, is outside an
            actuated joint's limits: names the joint, the step, its time [s] and value;
            ``.result`` is the run up to the step before (None for u0).
        LoopClosureError, AssemblyModeError, SingularConfigurationError: the motion left
            the assemblable region or reached a dead centre (naming the loop).
    """
    u0 = dyn.check_vector("u0", u0, dyn.n)
    du0 = dyn.check_vector("du0", du0, dyn.n)
    try:
        t_end, dt = float(t_end), float(dt)
    except (TypeError, ValueError) as exc:
        raise SpecError("t_end, dt", (t_end, dt), "numbers [s]") from exc
    for name, value in (("t_end", t_end), ("dt", dt)):
        if not (np.isfinite(value) and value > 0):
            raise SpecError(name, value, "a finite number > 0 [s]")
    if dt > t_end:  # ceil(t_end / dt) would be 0 steps past 1e12
        raise SpecError("dt", dt, f"a step of at most t_end = {t_end:.6g} s")
    if t_end / dt > MAX_SIM_STEPS:
        raise InputLimitError("t_end / dt", f"{t_end / dt:.3g} steps", f"{MAX_SIM_STEPS:.0e}",
                              "steps")
    if callable(tau_of_t):
        user_fn = tau_of_t

        def tau_fn(t: float) -> np.ndarray:
            return dyn.check_vector(f"tau_of_t({t:.6g})", user_fn(t), dyn.n)
    else:
        tau_const = dyn.check_vector("tau_of_t", tau_of_t, dyn.n).copy()

        def tau_fn(t: float) -> np.ndarray:
            return tau_const
    if stop_at_limits:
        check_actuated_limits(dyn.robot, u0, time=0.0)
    steps = int(np.ceil(t_end / dt - 1e-12))
    h = t_end / steps
    n, nq = dyn.n, dyn.nq
    t = np.linspace(0.0, t_end, steps + 1)
    U = np.empty((steps + 1, n))
    dU = np.empty((steps + 1, n))
    S = np.empty((steps + 1, nq))
    kin, pot, work, resid, sig = (np.empty(steps + 1) for _ in range(5))
    # predictor + quick Newton from the previous stage, robust solver as fallback; the
    # branch of every loop is checked at every stage
    # closed to round-off (SIM_POLISH_TOL), not only to QUICK_POLISH_TOL: K + P - W feels it
    stepper = TrajectoryStepper(dyn.robot, solve_assembly(dyn.robot, u0).s,
                                polish_tol=SIM_POLISH_TOL) if dyn.robot.loops else None

    def stage(tk: float, x: np.ndarray, record: int | None = None) -> np.ndarray:
        """dx/dt for x = (u, u̇, W); records the diagnostics at step ``record``."""
        if not math.isfinite(x.dot(x)) and not np.all(np.isfinite(x)):  # (x·x: one call)
            raise HybridPinError(f"the simulation diverged near t = {tk:.6g} s "
                                 f"(u = {x[:n].tolist()}, du = {x[n:2 * n].tolist()}); "
                                 "forces too large or dt too long")
        u, du = x[:n], x[n:2 * n]
        tau = tau_fn(tk)  # checked (n,) float array
        # the stepper's warm step with the lift (one compiled call where it serves), then
        # the tree's terms from Pinocchio projected through R
        if stepper is not None:
            s, terms, ds = dyn.step_terms(stepper, u, du)
        else:
            s = u.copy()
            terms, ds = dyn.terms_at_velocity(s, du, None)
        if external is not None:  # the loads' generalized force in minimal coordinates
            tau = tau + terms.R.T @ external(s)
        ddu = dyn.solve_acceleration(terms, tau)
        m_full, sigma = terms.M, terms.sigma_min
        if record is not None:
            U[record], dU[record], S[record] = u, du, s
            kin[record] = 0.5 * ds @ m_full @ ds
            pot[record] = pin.computePotentialEnergy(dyn.model, dyn.data, s)
            work[record] = x[2 * n]
            if stepper is not None and stepper.residual == stepper.residual:
                resid[record] = stepper.residual  # max |f| at s, from the step that closed it
            else:
                res = compute_residual(dyn.robot, s)
                resid[record] = float(np.abs(res).max()) if res.size else 0.0
            sig[record] = sigma
        return np.concatenate([du, ddu, [tau @ du]])

    bounds = list(zip(*(b.tolist() for b in slack_limits(dyn.robot))))  # (lo, hi) floats
    x = np.concatenate([u0, du0, [0.0]])
    for k in range(steps):
        tk = t[k]
        k1 = stage(tk, x, record=k)
        k2 = stage(tk + h / 2, x + h / 2 * k1)
        k3 = stage(tk + h / 2, x + h / 2 * k2)
        k4 = stage(tk + h, x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
        if progress is not None:
            progress(k)
        if stop_at_limits and not all(lo <= v <= hi for (lo, hi), v in zip(bounds, x[:n].tolist())) \
                and first_violation(dyn.robot, x[:n]) is not None:
            partial = SimulationResult(t=t, U=U, dU=dU, S=S, kinetic=kin, potential=pot,
                                       work=work, residual=resid, sigma_min=sig).head(k + 1)
            check_actuated_limits(dyn.robot, x[:n], offset=k + 1, time=float(t[k + 1]),
                                  result=partial)
    stage(t[-1], x, record=steps)
    return SimulationResult(t=t, U=U, dU=dU, S=S, kinetic=kin, potential=pot, work=work,
                            residual=resid, sigma_min=sig)
