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
kernels (:mod:`hybrid_pin.kernels`) on the robot's data. Every per-state call takes
one path with or without ``guess``, ``loads`` or ``payload``: the stepper's warm step (compiled
where it serves, lifting ṡ and s̈ in the same call), the robust solver once where that does not
decide, then Pinocchio's tree dynamics projected through R. Neither is thread-safe: use one
instance per thread (with :meth:`HybridRobot.copy`); a call from a second thread while one runs
raises :class:`~hybrid_pin.exceptions.ConcurrentUseError` (the methods of ``_GUARDED``).

Who owns what. The methods of :class:`ReducedDynamics` are the user's (the README's *Dynamics*);
the state they compute with and the hooks the other modules of the package call (the tracker's
and the simulator's per-state steps, the multipliers' and statics' checks and loads) belong to
its package-private ``engine`` (:class:`hybrid_pin.reduction._engine.DynamicsEngine`).

Sign of the multipliers. The closure rows of a loop are ``f = P R_Cᵀ (p_succ - p_pred)`` in the
closure frame C on the predecessor side (P = ``loop.rows``), so ``-Jᵀ λ`` is the generalized force
of a force ``F_pred = R_C Pᵀ λ`` applied on the predecessor at the cut point and the opposite
force on the successor. In C: ``F_pred = λ @ P``, which is exactly Pinocchio's ``lambda_c``
for our ``RigidConstraintModel`` (joint1 = predecessor, LOCAL frame = C; its in-plane part).
:meth:`ReducedDynamics.reaction_forces` reports the force on the **successor**,
``F_succ = -λ @ P``.
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin

from hybrid_pin._exclusive import exclusive_methods
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction._engine import DynamicsEngine
from hybrid_pin.reduction.derivatives import (
    DerivativeBuffers,
    ForwardDynamicsDerivatives,
    InverseDynamicsDerivatives,
    forward_dynamics_derivatives,
    inverse_dynamics_derivatives,
)
from hybrid_pin.reduction.fast import finite_result
from hybrid_pin.reduction.multipliers import compute_multipliers, reaction_forces
from hybrid_pin.reduction.stage import KeptStage, forward_derivatives_at
from hybrid_pin.reduction.terms import InverseDynamicsResult, MinimalTerms
from hybrid_pin.reduction.tracker import Tracker
from hybrid_pin.reduction.trajectory import (
    forward_dynamics_trajectory,
    inverse_dynamics_trajectory,
)
from hybrid_pin.simulation import SimulationResult, simulate

__all__ = ["ReducedDynamics"]


_GUARDED = ("compute_terms", "inverse_dynamics", "tracker", "inverse_dynamics_trajectory",
            "forward_dynamics", "forward_dynamics_trajectory", "simulate",
            "compute_multipliers", "reaction_forces", "inverse_dynamics_derivatives",
            "forward_dynamics_derivatives")


@exclusive_methods(*_GUARDED)
class ReducedDynamics:
    """Minimal-form dynamics of a robot (a :class:`~hybrid_pin.model_data.ModelData`; see the
    module docstring).

    Every dynamics method takes the keywords ``loads`` (:class:`~.loads.ExternalLoad` list,
    wrenches at named frames) and ``payload`` (a point mass [kg] at the end-effector frame);
    without them the results are those of the unloaded robot (:mod:`.loads`).

    Args:
        robot: the hybrid robot; its ``model`` gravity is used throughout.

    Attributes:
        robot: the robot; ``n``, ``nq``: the numbers of u and of s.
        engine: package-private (the state and the hooks of the other modules).
    """

    def __init__(self, robot: ModelData) -> None:
        self.engine = DynamicsEngine(robot)
        self._in_use = self.engine.in_use  # one caller at a time, shared with the engine
        self.robot = robot
        self.n, self.nq = robot.n_u, robot.nq
        self.derivative_buffers = DerivativeBuffers(robot)

    @property
    def model(self) -> pin.Model:
        """The Pinocchio model the dynamics runs on (the payload's copy within a call)."""
        return self.engine.model

    @property
    def data(self) -> pin.Data:
        """The dynamics' own ``pin.Data`` (created once; every method reuses it)."""
        return self.engine.data

    # ------------------------------------------------------------------ Eq. (17)
    def compute_terms(self, s: np.ndarray, ds: np.ndarray) -> MinimalTerms:
        """All terms of Eq. (17) at an assembled state.

        Args:
            s: (nq,) assembled configuration.
            ds: (nq,) ṡ = R u̇ (a velocity compatible with the closures).

        Raises:
            SingularConfigurationError: a loop is at a dead centre.
        """
        return self.engine.compute_terms(s, ds)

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
        return self.engine.inverse_dynamics(u, du, ddu, guess, loads, payload, check_limits)

    def inverse_dynamics_derivatives(self, u, du, ddu, *, guess: np.ndarray | None = None,
                                     loads=None, payload=None, check_limits: bool = True
                                     ) -> InverseDynamicsDerivatives:
        """τ_u(u, u̇, ü) and its analytic derivatives ∂τ_u/∂u, ∂τ_u/∂u̇, ∂τ_u/∂ü = M̄
        (:mod:`hybrid_pin.reduction.derivatives`): u assembled on the per-state path as in
        :meth:`inverse_dynamics`, then one ``pin.computeRNEADerivatives`` and the closures'
        second-order terms (compiled, from that call's world kinematics); no finite differences.

        Args:
            u, du, ddu: (n,) u [rad, m], u̇ and ü, order of ``robot.u_names``.
            guess, loads, payload, check_limits: as in :meth:`inverse_dynamics` (the loads and
                the payload are differentiated too).

        Raises:
            ValueError: an argument of the wrong shape or not finite (naming it).
            JointLimitError, LoopClosureError, AssemblyModeError, SingularConfigurationError:
                as :meth:`inverse_dynamics`.
        """
        return inverse_dynamics_derivatives(self.engine, self.derivative_buffers, u, du, ddu,
                                            guess, loads, payload, check_limits)

    def forward_dynamics_derivatives(self, u, du, tau_u, *, guess: np.ndarray | None = None,
                                     loads=None, payload=None, check_limits: bool = True,
                                     stage: KeptStage | None = None
                                     ) -> ForwardDynamicsDerivatives:
        """ü(u, u̇, τ_u) and its analytic derivatives ∂ü/∂u, ∂ü/∂u̇, ∂ü/∂τ_u = M̄⁻¹, from the
        inverse ones at ü (∂ü/∂x = -M̄⁻¹ ∂τ_u/∂x). Unlike :meth:`forward_dynamics`, which takes
        an assembled state (s, ṡ), this takes (u, u̇) and assembles s(u) like
        :meth:`inverse_dynamics` (warm step from the last state or ``guess``).

        Args:
            u, du: (n,) u [rad, m] and u̇, order of ``robot.u_names``.
            tau_u: (n,) actuator forces [N·m, N].
            guess, loads, payload, check_limits: as in :meth:`inverse_dynamics`.
            stage: the state a tracker's ``forward_dynamics(u, du, tau_u, keep=stage)`` kept
                (:meth:`kept_stage`): where it holds these (u, u̇, τ_u) bit for bit, without
                loads and payload, s, R, ü ... are taken from it (no assembly, crba, rnea or
                solve; limits not checked); else it is ignored.

        Raises:
            as :meth:`inverse_dynamics_derivatives`; HybridPinError if M̄ is not positive
            definite.
        """
        if stage is not None and loads is None and payload is None \
                and stage.serves(u, du, tau_u):
            kept = forward_derivatives_at(self.engine, self.derivative_buffers, stage)
            if kept is not None:
                return kept
        return forward_dynamics_derivatives(self.engine, self.derivative_buffers, u, du, tau_u,
                                            guess, loads, payload, check_limits)

    def kept_stage(self) -> KeptStage:
        """An empty :class:`~hybrid_pin.reduction.stage.KeptStage` for this robot (see
        :meth:`forward_dynamics_derivatives`' ``stage``)."""
        return KeptStage(self.robot.nq, self.robot.n_u)

    def tracker(self, u0, guess: np.ndarray | None = None) -> Tracker:
        """A controller's handle with its own warm start, assembled at u0
        (:class:`hybrid_pin.reduction.tracker.Tracker`: one per thread)."""
        return Tracker(self.engine, TrajectoryStepper(self.robot, guess, continuation=False), u0)

    def inverse_dynamics_trajectory(self, U, dU, ddU,
                                    progress: Callable[[int], None] | None = None, *,
                                    loads=None, payload=None, check_limits: bool = True
                                    ) -> tuple[np.ndarray, np.ndarray]:
        """τ_u along a sampled motion, assembly warm-started from the previous sample.

        Args:
            U, dU, ddU: (N, n) samples of u, u̇, ü.
            progress: called with the index of each sample done, in order (on the compiled
                walk after its chunk's kinematics and its own rnea).
            loads, payload: as in :meth:`inverse_dynamics` (the same at every sample).
            check_limits: JointLimitError at the first sample and joint outside the limits (default).

        Returns:
            (tau, S): (N, n) actuator forces and (N, nq) assembled configurations.
        """
        engine = self.engine
        with engine.loaded(loads, payload) as ext:
            tau, S = inverse_dynamics_trajectory(engine, U, dU, ddU, progress, ext,
                                                 check_limits=check_limits)
        return finite_result("tau_u", tau, lambda: "this trajectory"), S

    def forward_dynamics(self, s: np.ndarray, ds: np.ndarray, tau_u, *, loads=None,
                         payload=None) -> np.ndarray:
        """ü from M̄ ü = τ_u + Rᵀ τ_ext - C̄ u̇ - Ḡ (Eq. 17), by Cholesky factorization of M̄.

        Args:
            s, ds: (nq,) assembled state, ṡ = R u̇.
            tau_u: (n,) actuator forces [N·m, N].
            loads, payload: as in :meth:`inverse_dynamics`.
        """
        return self.engine.forward_dynamics(s, ds, tau_u, loads=loads, payload=payload)

    def forward_dynamics_trajectory(self, S, dS, TAU, *, loads=None, payload=None
                                    ) -> np.ndarray:
        """ü at many assembled states at once (a trajectory or any set of states).

        Args:
            S, dS: (N, nq) assembled configurations and velocities ṡ = R u̇.
            TAU: (N, n) actuator forces τ_u [N·m, N].
            loads, payload: as in :meth:`inverse_dynamics` (the same at every state).

        Returns:
            (N, n) ü, the same as :meth:`forward_dynamics` state by state; where the
            compiled engine serves the robot the closure kinematics of all states are one
            compiled call (:func:`hybrid_pin.kernels.compiled_batch.at_states`).

        Raises:
            NotAssembledError, SingularConfigurationError: as :meth:`forward_dynamics`, naming
                the loop (and the state).
        """
        engine = self.engine
        with engine.loaded(loads, payload) as ext:
            ddu = forward_dynamics_trajectory(engine, S, dS, TAU, ext)
        return finite_result("ddu", ddu, lambda: "these states and forces")

    # ------------------------------------------------------------------ simulation
    def simulate(self, u0, du0, tau_of_t: Callable[[float], np.ndarray] | np.ndarray,
                 t_end: float, dt: float, *, loads=None, payload=None, **options) -> SimulationResult:
        """Integrate Eq. (17) with fixed-step RK4 in the minimal state (u, u̇): see
        :func:`hybrid_pin.simulation.simulate` (arguments, errors, ``options`` stop_at_limits
        and progress); ``loads``, ``payload`` as in :meth:`inverse_dynamics` (their work is in
        the recorded work)."""
        engine = self.engine
        with engine.loaded(loads, payload) as ext:
            external = None if ext is None else lambda s: ext.generalized_force(engine.model,
                                                                                 engine.data, s)
            return simulate(engine, u0, du0, tau_of_t, t_end, dt, external, **options)

    # ------------------------------------------------------------------ multipliers
    def compute_multipliers(self, s: np.ndarray, ds: np.ndarray, ddu, *, loads=None,
                            payload=None) -> np.ndarray:
        """λ of Eq. (10), stacked like the closure rows: see
        :func:`hybrid_pin.reduction.multipliers.compute_multipliers`."""
        return compute_multipliers(self.engine, s, ds, ddu, loads, payload)

    def reaction_forces(self, s: np.ndarray, ds: np.ndarray, ddu, *, loads=None,
                        payload=None) -> dict[str, np.ndarray]:
        """Force of each cut pin on its successor side, in the closure frame C: see
        :func:`hybrid_pin.reduction.multipliers.reaction_forces` (components, frames)."""
        return reaction_forces(self.engine, s, ds, ddu, loads, payload)

    def __repr__(self) -> str:
        return f"ReducedDynamics({self.robot!r})"
