"""The state of an optimal control problem in minimal coordinates: x = [u, u̇].

:class:`MinimalState` is a ``crocoddyl.StateVector`` of size 2n (u and u̇ live in a vector
space: the loops are closed by construction at every x, since z is assembled from u), and it
carries what every model of one problem shares: the robot, its
:class:`~hybrid_pin.reduction.ReducedDynamics`, a :class:`~hybrid_pin.reduction.Tracker` whose
warm start is the last state assembled (in a rollout: the previous knot or stage), and the
configuration s assembled for the x being evaluated (so that the action model's dynamics and
the costs on frames assemble each x once).

=======  ===============================================================  ============
symbol   meaning                                                          unit
=======  ===============================================================  ============
x        [u, u̇], the crocoddyl state (2n,)                                [rad, m, /s]
u        actuated coordinates, order of ``robot.u_names``                 [rad, m]
s        (nq,) the assembled configuration of u (Pinocchio q order)       [rad, m]
τ_u      the control (n,), actuator forces                                [N·m, N]
=======  ===============================================================  ============

Not thread-safe (nor is crocoddyl's use of a Python model): one state per problem and thread.
"""

from __future__ import annotations

import numpy as np

from hybrid_pin._validate import vector
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.model_data import ModelData
from hybrid_pin.ocp._croco import crocoddyl
from hybrid_pin.reduction import ReducedDynamics, Tracker

__all__ = ["MinimalState", "NonFiniteStateError"]


class NonFiniteStateError(HybridPinError, ValueError):
    """A trial x or τ_u of a solver holds NaN or inf (a diverged rollout)."""

    def __init__(self, x: np.ndarray, tau: np.ndarray | None) -> None:
        super().__init__(f"non-finite state x = {np.asarray(x).tolist()}"
                         + ("" if tau is None else f", tau_u = {np.asarray(tau).tolist()}"))


class MinimalState(crocoddyl.StateVector):
    """x = [u, u̇] of a hybrid robot, with its shared dynamics and warm start.

    Args:
        robot: the hybrid robot (its ``u_names`` order u).
        dynamics: the :class:`ReducedDynamics` to evaluate on (default: a new one).

    Attributes:
        robot, dynamics: as given; ``n``: the number of actuated coordinates.
    """

    def __init__(self, robot: ModelData, dynamics: ReducedDynamics | None = None) -> None:
        crocoddyl.StateVector.__init__(self, 2 * robot.n_u)
        self.robot = robot
        self.dynamics = ReducedDynamics(robot) if dynamics is None else dynamics
        self.n = robot.n_u
        self._tracker: Tracker | None = None
        self._u: np.ndarray | None = None  # the u of the last assembly
        self._s: np.ndarray | None = None  # its s
        #: trial states a solver asked for that do not assemble (NaN cost returned)
        self.rejected = 0
        #: the last such error (its message names the loop)
        self.last_rejection: HybridPinError | None = None

    def reject(self, exc: HybridPinError) -> None:
        """Count a trial state that could not be evaluated (see the action model)."""
        self.rejected += 1
        self.last_rejection = exc

    @property
    def tracker(self) -> Tracker:
        """The tracker (warm start: the last state assembled), created at the first call."""
        if self._tracker is None:
            self._tracker = self.dynamics.tracker(
                self._u if self._u is not None else self.reference_u())
        return self._tracker

    def reference_u(self) -> np.ndarray:
        """(n,) a u to start the warm start from: the middle of finite limits, else 0."""
        lo = self.robot.model.lowerPositionLimit[self.robot.u_idx]
        hi = self.robot.model.upperPositionLimit[self.robot.u_idx]
        mid = 0.5 * (lo + hi)
        return np.where(np.isfinite(mid), mid, 0.0)

    def assemble(self, u: np.ndarray) -> np.ndarray:
        """(nq,) s for u, warm-started from the last state assembled; the same array for the
        same u as the last call (do not modify it).

        Raises:
            LoopClosureError, AssemblyModeError, SingularConfigurationError: as
                :meth:`hybrid_pin.reduction.Tracker.assemble` (naming the loop).
        """
        if self._u is not None and self._s is not None and np.array_equal(u, self._u):
            return self._s
        if self._tracker is None:
            self._u = np.array(u, dtype=float)
        s = self.tracker.assemble(u)
        self._u, self._s = np.array(u, dtype=float), s
        return s

    def note(self, u: np.ndarray, s: np.ndarray) -> None:
        """Record that ``s`` is the configuration of ``u`` (assembled by a caller)."""
        self._u, self._s = np.array(u, dtype=float), s

    def x_of(self, u, du=None) -> np.ndarray:
        """(2n,) x = [u, u̇] (u̇ default 0), checked: ValueError naming a bad vector."""
        what = f" for {list(self.robot.u_names)}"
        u_arr = vector("u", u, self.n, what)
        du_arr = np.zeros(self.n) if du is None else vector("du", du, self.n, what)
        return np.concatenate([u_arr, du_arr])
