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
of a step are not checked (the step size bounds how far past a limit the stop is detected). A
step that fails (a loop that cannot close, a dead centre) raises its error with these two too.
``stop_at_limits=False`` integrates past the limits (the description's limits then mean
nothing to the run).

Held actuators (``hold={joint: None | K}``): an actuator is an ideal force source, so a boom
"held" by a constant force creeps as soon as anything else moves. ``hold`` turns chosen
actuated joints k into

* a locked valve (``None``): u̇_k = ü_k = 0, and the force τ_k that holds the stroke is solved
  for at every stage (mixed forward/inverse dynamics: with F the free joints and H the held,
  M̄_FF ü_F = τ_F - b_F and τ_H = M̄_HF ü_F + b_H, b = C̄ u̇ + Ḡ - Rᵀ τ_ext; the free ones follow
  their input forces, and the locked joint's own input force is not used);
* an oil column of stiffness K [N/m, or N·m/rad on a revolute joint]: τ_k = τ_in,k - K (u_k -
  u_k(0)) with τ_in its input force. For a cylinder K = β A² / V (β the oil's bulk modulus
  [Pa], A the piston area on the loaded side [m²], V the oil volume under the piston [m³]).
  Hook: :mod:`hybrid_pin.hydraulics` (cylinder bore and dead volumes) is where K of a described
  cylinder is to come from; :func:`simulate` takes the number.

``SimulationResult.tau`` records the forces applied at every sample (input, spring and held
forces), and ``work`` their work (zero for a locked joint, which does not move).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import pinocchio as pin

from hybrid_pin.assembly import TrajectoryStepper, solve_assembly
from hybrid_pin.exceptions import HybridPinError, InputLimitError, MissingReferenceError, SpecError
from hybrid_pin.kernels.at_state import state_rows
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction.limits import check_actuated_limits, first_violation, slack_limits
from hybrid_pin.reduction.terms import project
from hybrid_pin.tolerances import MAX_SIM_STEPS

__all__ = ["SimulationResult", "StateDynamics", "Terms", "simulate", "rk4_step", "MAX_SIM_STEPS",
           "SIM_POLISH_TOL", "HeldJoints", "resolve_hold"]

#: the simulator's stages are closed to this [m, rad] (a polish step above it): with states
#: closed only to ~1e-14, the residual's round-off shows in the energy balance (forging, 2 s:
#: drift ~5e-11 J at 1e-14, ~3e-12 J at 2e-16)
SIM_POLISH_TOL = 2e-16


class Terms(Protocol):
    """What :func:`simulate` records of the terms of Eq. (17) at a state
    (:class:`hybrid_pin.reduction.MinimalTerms` has them)."""

    R: np.ndarray
    M: np.ndarray
    sigma_min: float

    @property
    def M_bar(self) -> np.ndarray:
        """(n, n) Rᵀ M R."""
        ...

    @property
    def bias(self) -> np.ndarray:
        """(n,) C̄ u̇ + Ḡ: M̄ ü = τ_u - bias."""
        ...


class StateDynamics(Protocol):
    """What :func:`simulate` needs of a dynamics object (Eq. 17 at one state)."""

    robot: ModelData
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

    def stage_acceleration(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray,
                           tau_u: np.ndarray
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """(s, ü, M, σ_min, ṡ): :meth:`step_terms` and :meth:`solve_acceleration` in one
        (no loads; M and ṡ may be views valid until the next call)."""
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
        tau: (N, n) the actuator forces applied [N·m, N]: the input τ_u(t), plus the oil
            column's -K (u_k - u_k(0)) and, for a locked joint, the force that holds it
            (``hold``); None for a result built without it.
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
    tau: np.ndarray | None = None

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
        names = ("t", "U", "dU", "S", "kinetic", "potential", "work", "residual", "sigma_min")
        out: dict[str, Any] = {f: np.array(getattr(self, f)[:rows]) for f in names}
        out["tau"] = None if self.tau is None else np.array(self.tau[:rows])
        return SimulationResult(**out)


@dataclass(frozen=True)
class HeldJoints:
    """The ``hold`` of a run resolved to indices of u: ``locked`` (valves shut) and ``spring``
    (oil columns) with their stiffnesses ``stiffness`` [N/m or N·m/rad], ``free`` the rest."""

    locked: np.ndarray
    spring: np.ndarray
    stiffness: np.ndarray
    free: np.ndarray


def resolve_hold(u_names: tuple[str, ...], hold: Mapping[str, float | None] | None
                 ) -> HeldJoints | None:
    """``hold`` ({actuated joint: None for a locked valve, or K > 0 [N/m, N·m/rad] for an oil
    column}) as indices of u, or None for no hold.

    Raises:
        MissingReferenceError: a name that is not an actuated joint (naming ``hold``).
        SpecError: a stiffness that is not a finite number > 0; every actuated joint locked
            (nothing would move: there is nothing to simulate).
    """
    if not hold:
        return None
    locked, spring, stiffness = [], [], []
    for name, k in hold.items():
        if name not in u_names:
            raise MissingReferenceError(f"hold[{name}]", name, list(u_names))
        idx = u_names.index(name)
        if k is None:
            locked.append(idx)
            continue
        try:
            value = float(k)
        except (TypeError, ValueError):
            value = float("nan")
        if not (math.isfinite(value) and value > 0.0):
            raise SpecError(f"hold[{name}]", k, "None (a locked valve) or a stiffness K > 0 "
                            "[N/m or N·m/rad] (an oil column, K = β A² / V)")
        spring.append(idx)
        stiffness.append(value)
    if len(locked) == len(u_names):
        raise SpecError("hold", sorted(hold), "at least one actuated joint not locked (with "
                        "every valve shut nothing moves)")
    free = [k for k in range(len(u_names)) if k not in locked]
    return HeldJoints(np.array(locked, dtype=int), np.array(spring, dtype=int),
                      np.array(stiffness, dtype=float), np.array(free, dtype=int))


def rk4_step(rate: Callable[[float, np.ndarray], np.ndarray], t: float, x: np.ndarray,
             h: float, k1: np.ndarray | None = None) -> np.ndarray:
    """One classical Runge–Kutta step of dx/dt = rate(t, x) from (t, x) over h (``k1``: the
    rate at (t, x) when the caller has it already). The integrator of :func:`simulate`; the
    plants of ``scripts/mpc.py`` and ``scripts/computed_torque.py`` take the same step."""
    if k1 is None:
        k1 = rate(t, x)
    k2 = rate(t + h / 2, x + h / 2 * k1)
    k3 = rate(t + h / 2, x + h / 2 * k2)
    k4 = rate(t + h, x + h * k3)
    return x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def simulate(dyn: StateDynamics, u0, du0,
             tau_of_t: Callable[[float], np.ndarray] | np.ndarray, t_end: float, dt: float,
             external: Callable[[np.ndarray], np.ndarray] | None = None, *,
             stop_at_limits: bool = True,
             progress: Callable[[int], None] | None = None,
             hold: Mapping[str, float | None] | None = None) -> SimulationResult:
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
        hold: {actuated joint: None (a locked valve: u̇_k = 0, its holding force solved for)
            or K [N/m, N·m/rad] (an oil column: -K (u_k - u_k0) added to its input force)};
            see the module docstring. A locked joint must start at rest (du0_k = 0).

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
    held = resolve_hold(tuple(dyn.robot.u_names), hold)
    if held is not None and held.locked.size and np.any(du0[held.locked] != 0.0):
        names = [dyn.robot.u_names[k] for k in held.locked]
        raise SpecError("du0", du0.tolist(), f"0 for the locked joints {names} (a shut valve "
                        "holds its stroke still)")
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
    TAU = np.empty((steps + 1, n))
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
        tau_ext = None
        if stepper is not None and held is None and external is None:  # (the usual stage)
            s, ddu, m_full, sigma, ds = dyn.stage_acceleration(stepper, u, du, tau)
        else:
            if stepper is not None:
                s, terms, ds = dyn.step_terms(stepper, u, du)
            else:
                s, (terms, ds) = u.copy(), dyn.terms_at_velocity(u.copy(), du, None)
            if held is not None and held.spring.size:  # oil columns: -K (u_k - u_k0)
                tau = tau.copy()
                tau[held.spring] -= held.stiffness * (u[held.spring] - u0[held.spring])
            tau_ext = None if external is None else project(terms.R, external(s))
            if held is not None and held.locked.size:
                ddu, tau = _solve_locked(terms, tau, tau_ext, held)
            else:
                ddu = dyn.solve_acceleration(terms, tau if tau_ext is None else tau + tau_ext)
            m_full, sigma = terms.M, terms.sigma_min
        if record is not None:
            U[record], dU[record], S[record] = u, du, s
            kin[record] = 0.5 * ds @ m_full @ ds
            pot[record] = pin.computePotentialEnergy(dyn.model, dyn.data, s)
            work[record] = x[2 * n]
            if stepper is not None and stepper.residual == stepper.residual:
                resid[record] = stepper.residual  # max |f| at s, from the step that closed it
            else:
                res = state_rows(dyn.robot, s)[0]
                resid[record] = float(np.abs(res).max()) if res.size else 0.0
            sig[record] = sigma
            TAU[record] = tau
        applied = tau if tau_ext is None else tau + tau_ext  # work: τ_u and the loads
        return np.concatenate([du, ddu, [applied @ du]])

    bounds = list(zip(*(b.tolist() for b in slack_limits(dyn.robot))))  # (lo, hi) floats
    x = np.concatenate([u0, du0, [0.0]])
    def recorded(k: int) -> SimulationResult:  # (the first k steps' records)
        return SimulationResult(t=t, U=U, dU=dU, S=S, kinetic=kin, potential=pot, work=work,
                                residual=resid, sigma_min=sig, tau=TAU).head(k)

    for k in range(steps):
        tk = t[k]
        try:
            x = rk4_step(stage, tk, x, h, k1=stage(tk, x, record=k))
        except HybridPinError as exc:  # (a loop that cannot close, a dead centre, divergence)
            _stopped(exc, float(tk), k, recorded(k))
            raise
        if progress is not None:
            progress(k)
        if stop_at_limits and not all(lo <= v <= hi for (lo, hi), v in zip(bounds, x[:n].tolist())) \
                and first_violation(dyn.robot, x[:n]) is not None:
            check_actuated_limits(dyn.robot, x[:n], offset=k + 1, time=float(t[k + 1]),
                                  result=recorded(k + 1))
    stage(t[-1], x, record=steps)
    return SimulationResult(t=t, U=U, dU=dU, S=S, kinetic=kin, potential=pot, work=work,
                            residual=resid, sigma_min=sig, tau=TAU)


def _stopped(exc: Exception, time: float, step: int, result: SimulationResult) -> None:
    """Give ``exc`` ``.time`` (of the step it stopped in), ``.result`` (the run before) and a note."""
    setattr(exc, "time", time)  # noqa: B010 (not every error class has them)
    setattr(exc, "result", result)  # noqa: B010
    getattr(exc, "add_note")(f"in the step from t = {time:.6g} s (step {step}): the run up to "  # noqa: B009
                             "there is the error's .result")  # (add_note: Python >= 3.11)


def _solve_locked(terms: Terms, tau: np.ndarray, tau_ext: np.ndarray | None, held: HeldJoints
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(ü, τ_u) with ü = 0 on the locked joints H: M̄_FF ü_F = τ_F - b_F, τ_H = M̄_HF ü_F + b_H
    (b = C̄ u̇ + Ḡ - Rᵀ τ_ext); τ_u is ``tau`` with the holding forces τ_H in place."""
    b = terms.bias if tau_ext is None else terms.bias - tau_ext
    m_bar, f, h = terms.M_bar, held.free, held.locked
    ddu = np.zeros(len(tau))
    ddu[f] = np.linalg.solve(m_bar[np.ix_(f, f)], tau[f] - b[f])
    out = tau.copy()
    out[h] = m_bar[np.ix_(h, f)] @ ddu[f] + b[h]
    return ddu, out
