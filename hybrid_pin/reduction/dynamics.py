"""The minimal-form dynamics of the paper: Eq. (10) reduced to the n independent coordinates u.

Symbol table (Chu et al. 2020, Section 3; all vectors in Pinocchio's configuration order unless
they carry a ``_u`` suffix, which means the order of ``robot.u_names``):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
s, ṡ, s̈      configuration [rad, m] and its rates (Pinocchio q, v, a; nq == nv)
M            the (nq, nq) mass matrix of the whole tree (pin.crba, symmetrized)    (11)
C ṡ          Coriolis and centrifugal forces (pin.nonLinearEffects minus g)        (10)
g            gravity forces ∂Π/∂s (pin.computeGeneralizedGravity)                  (12), (13)
J            ∂f/∂s, rows = independent closure rows (hybrid_pin.closures)          (10), (16)
λ            Lagrange multipliers, one per closure row                             (10)
R            [E; -J_z⁻¹ J_u], ṡ = R u̇                                              (25)
Ṙ u̇          the z̈ of ü = 0: J_z (Ṙ u̇)_z = -γ with γ = J̇ ṡ; zero on u               (15)
M̄            Rᵀ M R                                                                (17)
C̄ u̇          Rᵀ (M Ṙ u̇ + C ṡ)                                                       (17)
Ḡ            Rᵀ g                                                                  (17)
τ_u          Rᵀ τ, the actuator forces [N·m on revolute, N on prismatic u]         (17)
===========  ====================================================================  =========

Equation (10) is ``M s̈ + C ṡ + g + Jᵀ λ = τ`` with ``f(s) = 0``; with ṡ = R u̇ and
s̈ = R ü + Ṙ u̇ (Eq. 15) and Rᵀ Jᵀ = 0 (Eq. 14), multiplying by Rᵀ eliminates λ and gives
Eq. (17): ``M̄ ü + C̄ u̇ + Ḡ = τ_u``.

:class:`ReducedDynamics` evaluates these terms with Pinocchio's tree algorithms (``rnea``,
``crba``) on its own ``pin.Data``; the closure kinematics (f, J, R, γ, Ṙu̇) come from the
kernels (:func:`hybrid_pin.kernels.select`) on the robot's data. Every per-state call takes
one path with or without ``guess``, ``loads`` or ``payload``: the stepper's warm step (compiled
where it serves, lifting ṡ and s̈ in the same call), the robust solver once where that does not
decide, then Pinocchio's tree dynamics projected through R. Neither is thread-safe: use one
instance per thread (with :meth:`HybridRobot.copy`); a call from a second thread while one runs
raises :class:`~hybrid_pin.exceptions.ConcurrentUseError` (the methods of ``_GUARDED``).

Sign of the multipliers. The closure rows of a loop are ``f = P R_Cᵀ (p_succ - p_pred)`` in the
closure frame C on the predecessor side (P = ``loop.rows``), so ``-Jᵀ λ`` is the generalized force
of a force ``F_pred = R_C Pᵀ λ`` applied on the predecessor at the cut point and the opposite
force on the successor. In C: ``F_pred = λ @ P``, which is exactly Pinocchio's ``lambda_c``
for our ``RigidConstraintModel`` (joint1 = predecessor, LOCAL frame = C; its in-plane part).
:meth:`ReducedDynamics.reaction_forces` reports the force on the **successor**,
``F_succ = -λ @ P``.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import AbstractContextManager

import numpy as np
import pinocchio as pin

from hybrid_pin._exclusive import exclusive_methods, new_guard
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.assembly.robust import check_guess
from hybrid_pin.model import HybridModel
from hybrid_pin.reduction.fast import (
    checked_vector,
    finite_result,
    limit_array,
    plain_arrays,
    project_tau,
)
from hybrid_pin.reduction.limits import check_actuated_limits, slack_limits
from hybrid_pin.reduction.loads import PayloadModels, ResolvedLoads, use_loads
from hybrid_pin.reduction.multipliers import compute_multipliers, reaction_forces
from hybrid_pin.reduction.terms import (
    InverseDynamicsResult,
    MinimalTerms,
    StageTerms,
    TermBuffers,
    compute_projected_bias,
    compute_projected_terms,
    solve_spd,
)
from hybrid_pin.reduction.tracker import Tracker
from hybrid_pin.reduction.trajectory import (
    forward_dynamics_trajectory,
    inverse_dynamics_trajectory,
)
from hybrid_pin.reduction.velocity import compute_velocity_map
from hybrid_pin.simulation import SimulationResult, simulate

__all__ = ["ReducedDynamics"]

log = logging.getLogger(__name__)


_GUARDED = ("compute_velocity_map", "compute_terms", "inverse_dynamics",
            "inverse_dynamics_from", "forward_dynamics_from", "tracker", "inverse_dynamics_trajectory",
            "forward_dynamics", "forward_dynamics_trajectory", "terms_at_velocity", "step_terms",
            "simulate", "compute_multipliers", "reaction_forces")


@exclusive_methods(*_GUARDED)
class ReducedDynamics:
    """Minimal-form dynamics of a :class:`HybridModel` (see the module docstring).

    Every dynamics method takes the keywords ``loads`` (:class:`~.loads.ExternalLoad` list,
    wrenches at named frames) and ``payload`` (a point mass [kg] at the end-effector frame);
    without them the results are those of the unloaded robot (:mod:`.loads`).

    Args:
        robot: the hybrid robot; its ``model`` gravity is used throughout.
    """

    def __init__(self, robot: HybridModel) -> None:
        self._in_use = new_guard()  # one caller at a time (hybrid_pin._exclusive)
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # created once; every method reuses it
        self.n, self.nq = robot.n_u, robot.nq
        self.buffers = TermBuffers(self.nq, self.n)
        self.buffers.R[robot.u_idx] = np.eye(self.n)
        #: the per-state fast path and its warm start (the last state assembled here)
        self.stepper = TrajectoryStepper(robot, continuation=False)
        self.payloads = PayloadModels(robot.model, robot.ee_frame)
        self._u_limits = list(zip(*(b.tolist() for b in slack_limits(robot))))  # (lo, hi) floats
        self._lim, self._no_lim = limit_array(robot), np.zeros((2, 0))  # (for the compiled step)

    def loaded(self, loads=None, payload=None) -> AbstractContextManager[ResolvedLoads | None]:
        """A block in which ``model``/``data`` carry the payload (:func:`loads.use_loads`)."""
        return use_loads(self, loads, payload)

    def external_force(self, ext: ResolvedLoads | None, s: np.ndarray) -> np.ndarray | None:
        """(nq,) τ_ext of the loads at s on the current model (None without loads)."""
        return None if ext is None else ext.generalized_force(self.model, self.data, s)

    # ------------------------------------------------------------------ kinematics of R
    def compute_velocity_map(self, s: np.ndarray, ds: np.ndarray | None = None,
                   du: np.ndarray | None = None, stepper: TrajectoryStepper | None = None,
                   ddu: np.ndarray | None = None) -> tuple[float, np.ndarray | None]:
        """R into ``buf.R`` and, for a velocity, Ṙ u̇ into ``buf.rdot_du``: see
        :func:`hybrid_pin.reduction.velocity.compute_velocity_map` (arguments, errors; the
        arrays are checked here: ValueError naming a wrong shape or a non-finite entry)."""
        s = self.check_vector("s", s, self.nq)
        ds = None if ds is None else self.check_vector("ds", ds, self.nq)
        du = None if du is None else self.check_vector("du", du, self.n)
        ddu = None if ddu is None else self.check_vector("ddu", ddu, self.n)
        return compute_velocity_map(self.robot, self.buffers, s, ds, du, stepper, ddu)

    def _advance(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray,
                 ddu: np.ndarray | None = None, guess: np.ndarray | None = None,
                 lim: np.ndarray | None = None) -> tuple[np.ndarray, float] | None:
        """``stepper``'s step to u and the lift of Eq. (15): R into ``buf.R``, ṡ = R u̇,
        Ṙu̇ and (with ü) s̈ = R ü + Ṙu̇ into ``buf.lw``; (s, σ_min). The compiled step lifts in
        the same call; after any other step the velocity map lifts from the step's f, J, R, H.
        With ``lim``, for arrays of the right type and shape whose values the compiled step
        checks (finite, u within ``lim``, :meth:`TrajectoryStepper.step_checked`): None,
        nothing changed, where it refuses them or does not serve."""
        buf = self.buffers
        s = (stepper.step(u, guess=guess, du=du, ddu=ddu, lw=buf.lw) if lim is None
             else stepper.step_checked(u, du, ddu, buf.lw, lim, guess))
        if s is None:
            return None
        if stepper.lifted:
            np.copyto(buf.R, stepper.R)
            return s, stepper.sigma_min
        sigma, _ = compute_velocity_map(self.robot, buf, s, du=du, stepper=stepper, ddu=ddu)
        return s, sigma

    _finite_result = staticmethod(finite_result)

    # ------------------------------------------------------------------ Eq. (17)
    def compute_terms(self, s: np.ndarray, ds: np.ndarray) -> MinimalTerms:
        """All terms of Eq. (17) at an assembled state.

        Args:
            s: (nq,) assembled configuration.
            ds: (nq,) ṡ = R u̇ (a velocity compatible with the closures).

        Raises:
            SingularConfigurationError: a loop is at a dead centre.
        """
        s = self.check_vector("s", s, self.nq)
        ds = self.check_vector("ds", ds, self.nq)
        return self._terms(s, ds=ds)

    def _terms(self, s: np.ndarray, ds: np.ndarray | None = None,
               du: np.ndarray | None = None, stepper: TrajectoryStepper | None = None) -> MinimalTerms:
        sigma, _ = compute_velocity_map(self.robot, self.buffers, s, ds=ds, du=du, stepper=stepper)
        ds = self.buffers.ds if ds is None else ds
        M, m_bar, c_bar, g_bar, g = compute_projected_terms(
            self.model, self.data, s, ds, self.buffers.R, self.buffers.rdot_du, self.buffers.M)
        return MinimalTerms(R=self.buffers.R.copy(), Rdot_du=self.buffers.rdot_du.copy(), M=M.copy(),
                            M_bar=m_bar, C_bar_du=c_bar, G_bar=g_bar, g=g, sigma_min=sigma)

    def inverse_dynamics(self, u, du, ddu, guess: np.ndarray | None = None, *,
                         loads=None, payload=None, check_limits: bool = True) -> InverseDynamicsResult:
        """τ_u for a motion (u, u̇, ü): assemble, lift, one rnea, project (Eq. 17); with loads
        τ_u = Rᵀ (rnea - τ_ext). The same path with or without guess, loads or payload: the
        warm step from the last call (or from ``guess``), compiled where it serves.

        Args:
            u, du, ddu: (n,) u [rad, m], u̇ and ü, order of ``robot.u_names``.
            guess: (nq,) configuration to warm-start the assembly from.
            loads: ExternalLoad list (wrenches at named frames), or None.
            payload: point mass [kg] at the end-effector frame, or None.
            check_limits: refuse a u outside the actuated joints' limits (default).

        Raises:
            JointLimitError: ``check_limits`` and u outside a limit (naming the joint).
            LoopClosureError, AssemblyModeError: u cannot be assembled (naming the loop).
            SingularConfigurationError: a loop is at a dead centre.
        """
        if plain_arrays(self.n, u, du, ddu) and (guess is None or plain_arrays(self.nq, guess)):
            res = self._inverse(self.stepper, u, du, ddu, guess, loads, payload,
                                self._lim if check_limits else self._no_lim)
            if res is not None:
                return res
        u = self.check_vector("u", u, self.n)
        if check_limits and not all(lo <= x <= hi for (lo, hi), x in zip(self._u_limits,
                                                                          u.tolist())):
            check_actuated_limits(self.robot, u, single=True)
        if guess is not None:
            guess = check_guess(self.robot, guess)
        res = self._inverse(self.stepper, u, self.check_vector("du", du, self.n),
                            self.check_vector("ddu", ddu, self.n), guess, loads, payload)
        assert res is not None  # (None only with limits for the compiled step to check)
        return res

    def inverse_dynamics_from(self, stepper: TrajectoryStepper, u, du, ddu,
                              guess: np.ndarray | None = None, loads=None, payload=None
                              ) -> InverseDynamicsResult:
        """:meth:`inverse_dynamics` with the warm start of ``stepper`` (a tracker's)."""
        if plain_arrays(self.n, u, du, ddu) and (guess is None or plain_arrays(self.nq, guess)):
            res = self._inverse(stepper, u, du, ddu, guess, loads, payload, self._no_lim)
            if res is not None:
                return res
        res = self._inverse(stepper, self.check_vector("u", u, self.n),
                            self.check_vector("du", du, self.n), self.check_vector("ddu", ddu, self.n),
                            guess, loads, payload)
        assert res is not None  # (None only with limits for the compiled step to check)
        return res

    def _inverse(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray,
                 ddu: np.ndarray, guess: np.ndarray | None, loads, payload,
                 lim: np.ndarray | None = None) -> InverseDynamicsResult | None:
        """The inverse dynamics of the per-state calls: ``stepper``'s step to u with the lift
        (:meth:`_advance`; with ``lim`` None where the compiled step refuses the inputs: the
        caller's full checks then name them), one rnea (minus the loads' τ_ext), τ_u = Rᵀ τ."""
        buf = self.buffers
        model, data = self.payloads.tree(self.model, self.data, payload)
        ext = self.payloads.bind(model, loads)  # (a bad load is refused before the state moves)
        advanced = self._advance(stepper, u, du, ddu, guess, lim)
        if advanced is None:
            return None
        s = advanced[0]
        tau = pin.rnea(model, data, s, buf.ds, buf.dds)
        if ext is not None:
            tau = tau - ext.generalized_force(model, data, s)
        tau_u = project_tau(buf.R, tau)
        if tau_u is None:
            tau_u = self._finite_result(
                "tau_u", buf.R.T @ tau,
                lambda: f"u = {u.tolist()}, du = {du.tolist()}, ddu = {ddu.tolist()}")
        return InverseDynamicsResult(tau_u=tau_u, s=s.copy(), ds=buf.ds.copy(), dds=buf.dds.copy())

    def forward_dynamics_from(self, stepper: TrajectoryStepper, u, du, tau_u) -> np.ndarray:
        """ü for (u, u̇, τ_u): u assembled by ``stepper`` (a tracker's), then Eq. (17)."""
        u = self.check_vector("u", u, self.n)
        du = self.check_vector("du", du, self.n)
        tau_u = self.check_vector("tau_u", tau_u, self.n)
        _, terms, _ = self.step_terms(stepper, u, du)
        return self._finite_result("ddu", self.solve_acceleration(terms, tau_u),
                                   lambda: f"u = {u.tolist()}, du = {du.tolist()}, "
                                           f"tau_u = {tau_u.tolist()}")

    def tracker(self, u0, guess: np.ndarray | None = None) -> Tracker:
        """A controller's handle with its own warm start, assembled at u0
        (:class:`hybrid_pin.reduction.tracker.Tracker`: one per thread)."""
        return Tracker(self, TrajectoryStepper(self.robot, guess, continuation=False), u0)

    def inverse_dynamics_trajectory(self, U, dU, ddU,
                                    progress: Callable[[int], None] | None = None, *,
                                    loads=None, payload=None, check_limits: bool = True
                                    ) -> tuple[np.ndarray, np.ndarray]:
        """τ_u along a sampled motion, assembly warm-started from the previous sample.

        Args:
            U, dU, ddU: (N, n) samples of u, u̇, ü.
            progress: called with the index of the last sample done (after each sample,
                or after each chunk of samples on the batch path).
            loads, payload: as in :meth:`inverse_dynamics` (the same at every sample).
            check_limits: JointLimitError at the first sample and joint outside the limits (default).

        Returns:
            (tau, S): (N, n) actuator forces and (N, nq) assembled configurations.
        """
        with self.loaded(loads, payload) as ext:
            tau, S = inverse_dynamics_trajectory(self, U, dU, ddU, progress, ext, check_limits=check_limits)
        return self._finite_result("tau_u", tau, lambda: "this trajectory"), S

    def forward_dynamics(self, s: np.ndarray, ds: np.ndarray, tau_u, *, loads=None,
                         payload=None) -> np.ndarray:
        """ü from M̄ ü = τ_u + Rᵀ τ_ext - C̄ u̇ - Ḡ (Eq. 17), by Cholesky factorization of M̄.

        Args:
            s, ds: (nq,) assembled state, ṡ = R u̇.
            tau_u: (n,) actuator forces [N·m, N].
            loads, payload: as in :meth:`inverse_dynamics`.
        """
        tau_u = self.check_vector("tau_u", tau_u, self.n)
        s, ds = self.check_vector("s", s, self.nq), self.check_vector("ds", ds, self.nq)
        model, data = self.payloads.tree(self.model, self.data, payload)
        ext = self.payloads.bind(model, loads)
        buf = self.buffers
        compute_velocity_map(self.robot, buf, s, ds=ds)
        m_bar, bias = compute_projected_bias(model, data, s, ds, buf.R, buf.rdot_du, buf.M)
        rhs = tau_u - bias
        if ext is not None:
            rhs += buf.R.T @ ext.generalized_force(model, data, s)
        return self._finite_result("ddu", solve_spd(m_bar, rhs),
                                   lambda: f"|ds| = {np.abs(ds).max():.3g}, "
                                           f"tau_u = {tau_u.tolist()}")

    def forward_dynamics_trajectory(self, S, dS, TAU, *, loads=None, payload=None
                                    ) -> np.ndarray:
        """ü at many assembled states at once (a trajectory or any set of states).

        Args:
            S, dS: (N, nq) assembled configurations and velocities ṡ = R u̇.
            TAU: (N, n) actuator forces τ_u [N·m, N].
            loads, payload: as in :meth:`inverse_dynamics` (the same at every state).

        Returns:
            (N, n) ü, the same as :meth:`forward_dynamics` state by state; for planar point
            closures and at least BATCH_MIN_SAMPLES states the closure kinematics are
            evaluated for all states together (:mod:`hybrid_pin.kernels.batch`).

        Raises:
            NotAssembledError, SingularConfigurationError: as :meth:`forward_dynamics`, naming
                the loop (and the state).
        """
        with self.loaded(loads, payload) as ext:
            ddu = forward_dynamics_trajectory(self, S, dS, TAU, ext)
        return self._finite_result("ddu", ddu, lambda: "these states and forces")

    # ------------------------------------------------------------------ simulation
    def check_vector(self, name: str, value, length: int) -> np.ndarray:
        """``value`` as a checked (length,) float array (n: of u, else nq), or ValueError."""
        return checked_vector(self.robot, name, value, length)

    def terms_at_velocity(self, s: np.ndarray, du: np.ndarray,
                          stepper: TrajectoryStepper | None = None
                          ) -> tuple[MinimalTerms, np.ndarray]:
        """The terms of Eq. (17) at the assembled s with ṡ = R u̇, and that ṡ (a copy);
        ``stepper``: the one whose last step returned s (its kinematics are reused)."""
        terms = self._terms(s, du=du, stepper=stepper)
        return terms, self.buffers.ds.copy()

    def step_terms(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray
                   ) -> tuple[np.ndarray, StageTerms, np.ndarray]:
        """(s, terms, ṡ) of one simulator stage or controller tick: ``stepper``'s warm step to
        u with the lift of u̇ (:meth:`_advance`), then M, M̄ and C̄u̇ + Ḡ at (s, ṡ = R u̇), enough
        for :meth:`solve_acceleration`: a :class:`StageTerms` of views of its buffers, valid until
        the next call."""
        buf = self.buffers
        advanced = self._advance(stepper, u, du)
        assert advanced is not None  # (None only with limits for the compiled step to check)
        s, sigma = advanced
        m_bar, bias = compute_projected_bias(self.model, self.data, s, buf.ds, buf.R, buf.rdot_du,
                                             buf.M)
        return s, StageTerms(R=buf.R, M=buf.M, M_bar=m_bar, bias=bias, sigma_min=sigma), buf.ds

    def solve_acceleration(self, terms: MinimalTerms | StageTerms, tau_u: np.ndarray) -> np.ndarray:
        """ü from M̄ ü = τ_u - C̄ u̇ - Ḡ (Cholesky: M̄ must be positive definite)."""
        return solve_spd(terms.M_bar, tau_u - terms.bias)

    def simulate(self, u0, du0, tau_of_t: Callable[[float], np.ndarray] | np.ndarray,
                 t_end: float, dt: float, *, loads=None, payload=None, **options) -> SimulationResult:
        """Integrate Eq. (17) with fixed-step RK4 in the minimal state (u, u̇): see
        :func:`hybrid_pin.simulation.simulate` (arguments, errors, ``options`` stop_at_limits
        and progress); ``loads``, ``payload`` as in :meth:`inverse_dynamics` (their work is in
        the recorded work)."""
        with self.loaded(loads, payload) as ext:
            external = None if ext is None else lambda s: ext.generalized_force(self.model, self.data, s)
            return simulate(self, u0, du0, tau_of_t, t_end, dt, external, **options)

    # ------------------------------------------------------------------ multipliers
    def compute_multipliers(self, s: np.ndarray, ds: np.ndarray, ddu, *, loads=None,
                            payload=None) -> np.ndarray:
        """λ of Eq. (10), stacked like the closure rows: see
        :func:`hybrid_pin.reduction.multipliers.compute_multipliers`."""
        return compute_multipliers(self, s, ds, ddu, loads, payload)

    def reaction_forces(self, s: np.ndarray, ds: np.ndarray, ddu, *, loads=None,
                        payload=None) -> dict[str, np.ndarray]:
        """Force of each cut pin on its successor side, in the closure frame C: see
        :func:`hybrid_pin.reduction.multipliers.reaction_forces` (components, frames)."""
        return reaction_forces(self, s, ds, ddu, loads, payload)

    def __repr__(self) -> str:
        return f"ReducedDynamics({self.robot!r})"
