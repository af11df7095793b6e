"""Package-private: the state and the per-state hooks behind one :class:`ReducedDynamics`.

Nobody's API (``ReducedDynamics(robot).engine``; the user's methods are those of
:class:`~hybrid_pin.reduction.ReducedDynamics`, which are thin calls of the ones here).
:class:`DynamicsEngine` owns what the dynamics computes with: its own ``pin.Data`` (the
payload model's within :meth:`loaded`), the buffers of R, Ṙu̇, M (:class:`TermBuffers`), the
warm-start stepper, the payload models, the actuated limits and the one-caller lock. Its
methods other modules of the package call: the tracker (:meth:`inverse_dynamics_from`,
:meth:`forward_dynamics_from`), the simulator (:meth:`step_terms`, :meth:`terms_at_velocity`,
:meth:`solve_acceleration`; :class:`~hybrid_pin.simulation.StateDynamics`), the trajectory
routes (:class:`~hybrid_pin.reduction.trajectory.TreeDynamics`), the multipliers and statics
(:meth:`loaded`, :meth:`external_force`, :meth:`compute_velocity_map`, :meth:`check_vector`).
Symbols, paths and sign conventions: :mod:`hybrid_pin.reduction.dynamics`.
"""

from __future__ import annotations

from contextlib import AbstractContextManager
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin._exclusive import exclusive_methods, new_guard
from hybrid_pin._validate import plain_arrays
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.assembly.robust import check_guess
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled_terms import solve_projected
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction.fast import (
    checked_vector,
    finite_result,
    lift_given_state,
    limit_array,
    project_result,
)
from hybrid_pin.reduction.limits import check_actuated_limits, slack_limits
from hybrid_pin.reduction.loads import PayloadModels, ResolvedLoads, use_loads
from hybrid_pin.reduction.stage import KeptStage
from hybrid_pin.reduction.terms import (
    InverseDynamicsResult,
    MinimalTerms,
    StageTerms,
    TermBuffers,
    compute_projected_bias,
    compute_projected_terms,
    project,
    solve_spd,
)
from hybrid_pin.reduction.velocity import compute_velocity_map

__all__ = ["DynamicsEngine"]

#: the hooks that touch the buffers (the user's methods of ReducedDynamics are guarded there;
#: so are the callers of inverse_dynamics_from and forward_dynamics_from, the tracker's
#: methods and the trajectory routes, on the same lock: a second guard there cost ~1 μs a call)
_GUARDED = ("compute_velocity_map", "terms_at_velocity", "step_terms", "stage_acceleration")


@exclusive_methods(*_GUARDED)
class DynamicsEngine:
    """The state and hooks of one :class:`~hybrid_pin.reduction.ReducedDynamics` (see the
    module docstring; not thread-safe: a call from a second thread while one runs raises
    :class:`~hybrid_pin.exceptions.ConcurrentUseError`).

    Args:
        robot: the hybrid robot; its ``model`` gravity is used throughout.
    """

    def __init__(self, robot: ModelData) -> None:
        self._in_use = self.in_use = new_guard()  # one caller at a time (hybrid_pin._exclusive)
        self.robot = robot
        self.model = robot.model
        self.data = robot.model.createData()  # created once; every method reuses it
        self.n, self.nq = robot.n_u, robot.nq
        self.buffers = TermBuffers(self.nq, self.n)
        self.buffers.R[robot.u_idx] = np.eye(self.n)
        #: the per-state fast path and its warm start (the last state assembled here)
        self.stepper = TrajectoryStepper(robot, continuation=False)
        self.payloads = PayloadModels(robot.model, robot.ee_frame)
        self.u_limits = list(zip(*(b.tolist() for b in slack_limits(robot))))  # (lo, hi) floats
        self.lim, self.no_lim = limit_array(robot), np.zeros((2, 0))  # (for the compiled step)
        self._ck: Any = False  # the compiled kernel of a given state (found on first use)
        self._figures = np.zeros(5)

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
                 lim: np.ndarray | None = None, copy_r: bool = True
                 ) -> tuple[np.ndarray, float] | None:
        """``stepper``'s step to u and the lift of Eq. (15): R into ``buf.R`` (with ``copy_r``
        False and a compiled lift R stays in ``stepper.R`` only), ṡ = R u̇,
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
            if copy_r:
                np.copyto(buf.R, stepper.R)
            return s, stepper.sigma_min
        sigma, _ = compute_velocity_map(self.robot, buf, s, du=du, stepper=stepper, ddu=ddu)
        return s, sigma

    def _given_state(self, s, ds) -> float | None:
        """R, H and Ṙu̇ into the buffers at a state given by the caller in one compiled call
        (:func:`~.fast.lift_given_state`; plain arrays, a robot the compiled kernel serves with
        its 2x2 monitor): σ_min, or None where that does not decide (nothing raised here: the
        caller's full path, :func:`compute_velocity_map`, checks and names the failure)."""
        ck = self._ck
        if ck is False:
            kern = stacked_kernel(self.robot) if self.robot.loops else None
            ck = self._ck = kern.compiled if kern is not None and kern.monitor else None
        if ck is None or not plain_arrays(self.nq, s, ds):
            return None
        buf = self.buffers
        return lift_given_state(ck, buf.R, buf.H, buf.lw, s, ds, self._figures)

    # ------------------------------------------------------------------ Eq. (17)
    def compute_terms(self, s: np.ndarray, ds: np.ndarray) -> MinimalTerms:
        """Body of :meth:`ReducedDynamics.compute_terms` (arguments, errors)."""
        sigma = self._given_state(s, ds)
        if sigma is None:
            s = self.check_vector("s", s, self.nq)
            ds = self.check_vector("ds", ds, self.nq)
        return self._terms(s, ds=ds, sigma=sigma)

    def _terms(self, s: np.ndarray, ds: np.ndarray | None = None,
               du: np.ndarray | None = None, stepper: TrajectoryStepper | None = None,
               sigma: float | None = None) -> MinimalTerms:
        if sigma is None:  # (else the velocity map at s is in the buffers already)
            sigma, _ = compute_velocity_map(self.robot, self.buffers, s, ds=ds, du=du,
                                            stepper=stepper)
        ds = self.buffers.ds if ds is None else ds
        M, m_bar, c_bar, g_bar, g = compute_projected_terms(  # (M: the caller's, not a copy)
            self.model, self.data, s, ds, self.buffers.R, self.buffers.rdot_du,
            np.empty((self.nq, self.nq)))
        return MinimalTerms(R=self.buffers.R.copy(), Rdot_du=self.buffers.rdot_du.copy(), M=M,
                            M_bar=m_bar, C_bar_du=c_bar, G_bar=g_bar, g=g, sigma_min=sigma)

    def inverse_dynamics(self, u, du, ddu, guess: np.ndarray | None = None, loads=None,
                         payload=None, check_limits: bool = True) -> InverseDynamicsResult:
        """Body of :meth:`ReducedDynamics.inverse_dynamics` (arguments, errors): the warm
        step from the last call (or from ``guess``), compiled where it serves."""
        if plain_arrays(self.n, u, du, ddu) and (guess is None or plain_arrays(self.nq, guess)):
            res = self._inverse(self.stepper, u, du, ddu, guess, loads, payload,
                                self.lim if check_limits else self.no_lim)
            if res is not None:
                return res
        u = self.check_vector("u", u, self.n)
        if check_limits and not all(lo <= x <= hi for (lo, hi), x in zip(self.u_limits,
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
            res = self._inverse(stepper, u, du, ddu, guess, loads, payload, self.no_lim)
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
        model, data = (self.model, self.data) if payload is None else \
            self.payloads.tree(self.model, self.data, payload)
        # (a bad load is refused before the state moves)
        ext = None if loads is None else self.payloads.bind(model, loads)
        advanced = self._advance(stepper, u, du, ddu, guess, lim, copy_r=False)
        if advanced is None:
            return None
        s = advanced[0]
        lw = buf.lw
        tau = pin.rnea(model, data, s, buf.ds, buf.dds)  # (rows 0 and 2 of lw)
        jw = None if ext is None else ext.jacobians(model, data, s)  # τ_ext = Jᵀ w, projected
        lifted = stepper.lifted  # (R in the stepper's maps, else in buf.R)
        done = project_result(stepper.maps if lifted else buf.R, self.n, tau, lw, s, jw)
        if done is not None:
            state = done[1]
            return InverseDynamicsResult(done[0], state[0], state[1], state[2])
        r_map = stepper.R if lifted else buf.R
        tau_u = finite_result(
            "tau_u", project(r_map, tau if jw is None else tau - jw[1] @ jw[0]),
            lambda: f"u = {u.tolist()}, du = {du.tolist()}, ddu = {ddu.tolist()}")
        return InverseDynamicsResult(tau_u=tau_u, s=s.copy(), ds=buf.ds.copy(), dds=buf.dds.copy())

    def lift_checked(self, u, du, ddu, guess: np.ndarray | None = None,
                     check_limits: bool = True) -> tuple[np.ndarray, np.ndarray]:
        """The per-state path's state at (u, u̇, ü), inputs checked as :meth:`inverse_dynamics`
        does: (s, H) copies, with R, ṡ and s̈ = R ü + Ṙu̇ in ``buffers`` (valid until the next
        call; H = [0; J_z⁻¹], (nq, nc)). The derivatives' entry (:mod:`.derivatives`)."""
        if plain_arrays(self.n, u, du, ddu) and (guess is None or plain_arrays(self.nq, guess)):
            fast = self._advance(self.stepper, u, du, ddu, guess,
                                 self.lim if check_limits else self.no_lim)
            if fast is not None:  # the compiled step checked the values
                return fast[0].copy(), self.stepper.H.copy()
        u = self.check_vector("u", u, self.n)
        du, ddu = self.check_vector("du", du, self.n), self.check_vector("ddu", ddu, self.n)
        if check_limits and not all(lo <= x <= hi for (lo, hi), x in zip(self.u_limits,
                                                                          u.tolist())):
            check_actuated_limits(self.robot, u, single=True)
        if guess is not None:
            guess = check_guess(self.robot, guess)
        advanced = self._advance(self.stepper, u, du, ddu, guess)
        assert advanced is not None  # (None only with limits for the compiled step to check)
        return advanced[0].copy(), self.stepper.H.copy()

    def forward_dynamics_from(self, stepper: TrajectoryStepper, u, du, tau_u,
                              keep: KeptStage | None = None, checked: bool = False
                              ) -> np.ndarray:
        """ü for (u, u̇, τ_u): u assembled by ``stepper`` (a tracker's), then Eq. (17) (the
        inputs checked, then :meth:`stage_acceleration`: compiled where it serves; its state
        copied into ``keep`` when that path served, else ``keep`` cleared). ``checked``: the
        caller checked u, u̇, τ_u ((n,) float64 C-contiguous writeable arrays, finite; not
        checked again); ü is then ``keep.ddu`` itself where the state was kept."""
        if not checked:
            u = self.check_vector("u", u, self.n)
            du = self.check_vector("du", du, self.n)
            tau_u = self.check_vector("tau_u", tau_u, self.n)
        ddu = self.stage_acceleration(stepper, u, du, tau_u, keep)[1]
        if keep is not None and keep.valid:  # (the compiled solve: ü finite, the stage's array)
            return ddu if checked else ddu.copy()
        return finite_result("ddu", ddu, lambda: f"u = {u.tolist()}, du = {du.tolist()}, "
                                                 f"tau_u = {tau_u.tolist()}")

    def forward_dynamics(self, s: np.ndarray, ds: np.ndarray, tau_u, *, loads=None,
                         payload=None) -> np.ndarray:
        """Body of :meth:`ReducedDynamics.forward_dynamics` (arguments, errors): without loads
        and payload, a state that passes the compiled checks and a τ_u of the plain type, two
        compiled calls around Pinocchio's crba and rnea; anything else (or a result that is not
        finite, an M̄ not positive definite) the full path, which checks and names it."""
        if loads is None and payload is None and plain_arrays(self.n, tau_u) \
                and self._given_state(s, ds) is not None:
            buf, ddu = self.buffers, np.empty(self.n)
            mu = pin.crba(self.model, self.data, s)
            h = pin.rnea(self.model, self.data, s, ds, buf.rdot_du)
            if solve_projected(mu, buf.R, h, tau_u, buf.M, ddu):
                return ddu
        tau_u = self.check_vector("tau_u", tau_u, self.n)
        s, ds = self.check_vector("s", s, self.nq), self.check_vector("ds", ds, self.nq)
        model, data = self.payloads.tree(self.model, self.data, payload)
        ext = self.payloads.bind(model, loads)
        buf = self.buffers
        compute_velocity_map(self.robot, buf, s, ds=ds)
        m_bar, bias = compute_projected_bias(model, data, s, ds, buf.R, buf.rdot_du, buf.M)
        rhs = tau_u - bias
        if ext is not None:
            rhs += project(buf.R, ext.generalized_force(model, data, s))
        return finite_result("ddu", solve_spd(m_bar, rhs),
                             lambda: f"|ds| = {np.abs(ds).max():.3g}, "
                                     f"tau_u = {tau_u.tolist()}")

    # ------------------------------------------------------------------ hooks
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

    def stage_acceleration(self, stepper: TrajectoryStepper, u: np.ndarray, du: np.ndarray,
                           tau_u: np.ndarray, keep: KeptStage | None = None
                           ) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, np.ndarray]:
        """(s, ü, M, σ_min, ṡ) of one simulator stage without loads: ``stepper``'s warm step
        to u with the lift (the compiled step on u, u̇ as they are where it serves, the
        simulator having checked them finite; else :meth:`_advance`'s full step), Pinocchio's
        crba and rnea, then M̄ ü = τ_u - C̄u̇ - Ḡ in one compiled call
        (:func:`~hybrid_pin.kernels.compiled_terms.solve_projected`; where it does not
        decide, :meth:`step_terms`' projection and :meth:`solve_acceleration`, which name an
        M̄ that is not positive definite). M and ṡ are views of the buffers. ``keep``: a
        :class:`~.stage.KeptStage` that gets the compiled path's state, or is cleared."""
        buf = self.buffers
        advanced = (self._advance(stepper, u, du, None, None, self.no_lim)
                    if plain_arrays(self.n, u, du) else None)
        if advanced is None:
            advanced = self._advance(stepper, u, du)
            assert advanced is not None  # (None only with limits for the compiled step to check)
        s, sigma = advanced
        # (kept: M and ü solved straight into the stage, no copy; ü is then its array)
        ddu, m_out = (np.empty(self.n), buf.M) if keep is None else (keep.ddu, keep.M)
        mu = pin.crba(self.model, self.data, s)
        h = pin.rnea(self.model, self.data, s, buf.ds, buf.rdot_du)
        if solve_projected(mu, buf.R, h, tau_u, m_out, ddu):
            if keep is not None:  # (for the derivatives at this state)
                keep.store(u, du, tau_u, s, buf.R, stepper.H, buf.ds, buf.rdot_du, h)
            return s, ddu, m_out, sigma, buf.ds
        # (not decided: M̄ not positive definite or not finite; the checked path names it)
        if keep is not None:
            keep.valid = False
        m_bar, bias = compute_projected_bias(self.model, self.data, s, buf.ds, buf.R, buf.rdot_du,
                                             buf.M)
        return s, solve_spd(m_bar, tau_u - bias), buf.M, sigma, buf.ds

    def solve_acceleration(self, terms: MinimalTerms | StageTerms, tau_u: np.ndarray) -> np.ndarray:
        """ü from M̄ ü = τ_u - C̄ u̇ - Ḡ (Cholesky: M̄ must be positive definite)."""
        return solve_spd(terms.M_bar, tau_u - terms.bias)
