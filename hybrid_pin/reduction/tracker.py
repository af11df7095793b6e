"""A controller's handle on the per-state dynamics: its own warm start, one state per call.

``ctrl = dyn.tracker(u0)`` (:meth:`hybrid_pin.reduction.ReducedDynamics.tracker`) keeps a
:class:`~hybrid_pin.assembly.TrajectoryStepper` of its own: every call assembles u from the
state of its last call (a first-order predictor, one Newton step with the block-triangular
J_z, the residual and branch checks of the final state; the robust solver only as fallback),
then evaluates Eq. (17) on the kinematics that step left in the stacked kernel.

Threads. A tracker is not thread-safe (a call from a second thread while one runs raises
:class:`~hybrid_pin.exceptions.ConcurrentUseError`), and neither is what it runs on: it shares the
``pin.Data`` and arrays of its :class:`ReducedDynamics` and the stacked kernel in the robot's
data. Several trackers of one ``ReducedDynamics`` may be used in turn from one thread
(each keeps its own warm start). For parallel use give every thread its own robot
(``HybridRobot(robot.hybrid_model)``: the same model, its own data; or ``robot.copy()``),
its own ``ReducedDynamics`` and its own tracker.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from hybrid_pin._exclusive import exclusive_methods
from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.reduction.terms import InverseDynamicsResult

if TYPE_CHECKING:
    from hybrid_pin.reduction._engine import DynamicsEngine
    from hybrid_pin.reduction.stage import KeptStage

__all__ = ["Tracker"]


@exclusive_methods("assemble", "inverse_dynamics", "forward_dynamics")
class Tracker:
    """Per-state inverse and forward dynamics with a warm start of its own.

    Args:
        engine: the engine of the :class:`ReducedDynamics` it evaluates on
            (``dyn.engine``).
        stepper: its own stepper (``continuation=False``).
        u0: (n,) first u [rad, m]; assembled now (cold unless the stepper has a guess).
    """

    def __init__(self, engine: DynamicsEngine, stepper: TrajectoryStepper, u0) -> None:
        self._in_use = engine.in_use  # its dynamics' buffers: one caller at a time for both
        self.engine = engine
        self.stepper = stepper
        stepper.step(engine.check_vector("u0", u0, engine.n))

    @property
    def s(self) -> np.ndarray:
        """(nq,) the state of the last call (a copy)."""
        assert self.stepper.prev is not None  # assembled at construction
        return self.stepper.prev.copy()

    def assemble(self, u) -> np.ndarray:
        """(nq,) the configuration for u, warm-started from the last call (a copy)."""
        return self.stepper.step(self.engine.check_vector("u", u, self.engine.n)).copy()

    def inverse_dynamics(self, u, du, ddu, *, loads=None, payload=None) -> InverseDynamicsResult:
        """τ_u for (u, u̇, ü), with ``loads`` (ExternalLoad list) and a ``payload`` [kg] as in
        :meth:`ReducedDynamics.inverse_dynamics` (the same path, from this tracker's state)."""
        return self.engine.inverse_dynamics_from(self.stepper, u, du, ddu, None, loads, payload)

    def forward_dynamics(self, u, du, tau_u, keep: KeptStage | None = None,
                         checked: bool = False) -> np.ndarray:
        """ü for (u, u̇) and τ_u [N·m, N], by Eq. (17) at the state assembled for u;
        ``keep``: a :class:`~hybrid_pin.reduction.stage.KeptStage` (``dyn.kept_stage()``) that
        gets that state, for :meth:`ReducedDynamics.forward_dynamics_derivatives` at the same
        (u, u̇, τ_u) (``stage=``; cleared where the compiled path did not serve).
        ``checked``: the caller has checked that u, u̇, τ_u are (n,) float64 C-contiguous
        writeable arrays with finite entries (an action model on crocoddyl's arrays): they are
        not checked again, and where the state was kept ü is ``keep.ddu`` itself (no copy)."""
        return self.engine.forward_dynamics_from(self.stepper, u, du, tau_u, keep, checked)

    @property
    def fallbacks(self) -> int:
        """Calls that needed the robust solver (the fast path did not close)."""
        return self.stepper.fallbacks
