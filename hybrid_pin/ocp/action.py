"""A crocoddyl differential action model of a hybrid arm in minimal coordinates.

The loops are gone from the optimal control problem: the state is x = [u, u̇], the control
τ_u, and every x is assembled by construction (z from u, on the description's branches).

====================  ===========================================================  ==========
symbol                meaning                                                      equation
====================  ===========================================================  ==========
x = [u, u̇]            the state (:class:`~hybrid_pin.ocp.state.MinimalState`)
ẋ = [u̇, ü]            ``data.xout`` = ü from M̄ ü = τ_u + Rᵀτ_ext − C̄u̇ − Ḡ            (17)
F_x = [∂ü/∂u, ∂ü/∂u̇]  ``data.Fx`` (n, 2n), analytic
F_u = ∂ü/∂τ_u = M̄⁻¹   ``data.Fu`` (n, n)
ℓ(x, τ_u)             the cost, a ``crocoddyl.CostModelSum`` on the same state
====================  ===========================================================  ==========

``calc`` runs the forward dynamics on the state's tracker (its warm start: the last state
assembled, in a rollout the previous knot or integrator stage), ``calcDiff`` the analytic
derivatives :meth:`hybrid_pin.reduction.ReducedDynamics.forward_dynamics_derivatives` at the
state this knot's ``calc`` assembled (kept in ``data.stage``: no second assembly, crba, rnea
or solve; warm-started from that s where the state was not kept). Costs are crocoddyl's own
(``ResidualModelState``, ``ResidualModelControl`` ... on the :class:`MinimalState`) or the
residuals of :mod:`hybrid_pin.ocp.residuals`. Integrate with
``crocoddyl.IntegratedActionModelEuler`` or ``IntegratedActionModelRK``; solve with
``SolverFDDP`` or ``SolverBoxFDDP`` (control bounds: ``u_lb``, ``u_ub``, e.g.
:func:`hybrid_pin.ocp.bounds.control_bounds`).

A state that cannot be assembled (a trial step of a line search beyond a loop's closable
range) gives a NaN ü and cost in ``calc`` (a Python exception would abort crocoddyl's solver
instead of rejecting the step): crocoddyl's line search rejects such a trial step and
shortens it. The error is counted and kept (:meth:`MinimalState.reject`). A
:class:`~hybrid_pin.exceptions.ConcurrentUseError` is raised, never turned into a NaN: the
models of one :class:`MinimalState` must run in one thread (``problem.nthreads = 1``, crocoddyl's
default).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from hybrid_pin._validate import plain_arrays
from hybrid_pin.exceptions import ConcurrentUseError, HybridPinError
from hybrid_pin.kernels.at_state import state_velocity
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.ocp._croco import crocoddyl
from hybrid_pin.ocp.state import MinimalState, NonFiniteStateError

__all__ = ["DifferentialActionModelMinimal", "DifferentialActionDataMinimal"]


class DifferentialActionModelMinimal(crocoddyl.DifferentialActionModelAbstract):
    """Forward dynamics of Eq. (17) with costs, for crocoddyl (see the module docstring).

    Args:
        state: the :class:`MinimalState` of the robot (shared by all models of a problem).
        costs: a ``crocoddyl.CostModelSum(state, state.n)``.
        loads: ``ExternalLoad`` list (wrenches at named frames), or None.
        payload: a point mass [kg] at the end-effector frame, or None.

    Attributes:
        costs: the cost sum; ``hstate``: the :class:`MinimalState`.
    """

    def __init__(self, state: MinimalState, costs: Any, *, loads=None,
                 payload: float | None = None) -> None:
        crocoddyl.DifferentialActionModelAbstract.__init__(self, state, state.n, costs.nr)
        self.hstate = state
        self.costs = costs
        self.loads, self.payload = loads, payload
        self._plain = loads is None and payload is None  # the tracker's path
        self._n = state.n

    def calc(self, data: DifferentialActionDataMinimal, x: np.ndarray,
             u: np.ndarray | None = None) -> None:
        """ü into ``data.xout`` and the cost into ``data.cost`` (u None: the cost only, a
        terminal node). A state that does not assemble (or a non-finite x, τ_u) gives NaN
        ü and cost, which crocoddyl's line search rejects, and is counted in
        :attr:`MinimalState.rejected`."""
        try:
            self._calc(data, x, u)
        except ConcurrentUseError:  # a second thread (crocoddyl's nthreads > 1): never a NaN
            raise
        except HybridPinError as exc:  # (a trial state the loops cannot take)
            self.hstate.reject(exc)
            data.xout[:] = np.nan
            data.cost = np.nan
            data.s = None
            data.stage.valid = False

    def _calc(self, data: DifferentialActionDataMinimal, x: np.ndarray,
              u: np.ndarray | None) -> None:
        n = self._n
        q, dq = x[:n], x[n:]
        st = self.hstate
        if not (math.isfinite(x.dot(x)) and (u is None or math.isfinite(u.dot(u)))) and not (
                np.isfinite(x).all() and (u is None or np.isfinite(u).all())):  # (fast path: v·v)
            raise NonFiniteStateError(x, u)
        if u is None:
            data.s = st.assemble(q)
            self.costs.calc(data.costs, x)
            data.cost = data.costs.cost
            return
        if self._plain:
            tracker, stage = st.tracker, data.stage
            # (crocoddyl's arrays, finite as checked above: not checked again by the tracker)
            checked = plain_arrays(2 * n, x) and plain_arrays(n, u)
            data.xo[:] = tracker.forward_dynamics(q, dq, u, stage, checked)
            data.s = stage.s if stage.valid else tracker.s  # (the kept copy: no second one)
            st.note(q, data.s)
        else:
            data.s = st.assemble(q)
            ds = state_velocity(st.robot, data.s, dq)
            data.xout[:] = st.dynamics.forward_dynamics(data.s, ds, u, loads=self.loads,
                                                        payload=self.payload)
        self.costs.calc(data.costs, x, u)
        data.cost = data.costs.cost

    def calcDiff(self, data: DifferentialActionDataMinimal, x: np.ndarray,  # noqa: N802
                 u: np.ndarray | None = None) -> None:
        """F_x, F_u (analytic) and the cost's derivatives, after :meth:`calc` at the same x."""
        n = self._n
        if u is None:
            self.costs.calcDiff(data.costs, x)
        else:
            d = self.hstate.dynamics.forward_dynamics_derivatives(
                x[:n], x[n:], u, guess=data.s, loads=self.loads, payload=self.payload,
                check_limits=False, stage=data.stage)  # (limits: the problem's costs)
            self.costs.calcDiff(data.costs, x, u)
            c = data.costs
            fill_derivatives(data.fx, data.fu, data.lx, data.lxx, data.lu, data.luu, data.lxu,
                             d.dddu_du, d.dddu_ddu, d.dddu_dtau, c.Lx, c.Lxx, c.Lu, c.Luu,
                             c.Lxu.reshape(2 * n, n))
            return
        data.Lx[:] = data.costs.Lx
        data.Lxx[:, :] = data.costs.Lxx

    def createData(self) -> DifferentialActionDataMinimal:  # noqa: N802
        """A data object with the cost sum's data."""
        return DifferentialActionDataMinimal(self)


@jit
def fill_derivatives(fx, fu, lx, lxx, lu, luu, lxu, dddu_du, dddu_ddu, dddu_dtau, c_lx, c_lxx,
                     c_lu, c_luu, c_lxu):
    """F_x = [∂ü/∂u, ∂ü/∂u̇], F_u = M̄⁻¹ and the cost's derivatives into the data's arrays (one
    compiled call instead of eight crossings into crocoddyl's data)."""
    n = fu.shape[0]
    for a in range(n):
        for b in range(n):
            fx[a, b], fx[a, n + b], fu[a, b] = dddu_du[a, b], dddu_ddu[a, b], dddu_dtau[a, b]
    for i in range(lx.shape[0]):
        lx[i] = c_lx[i]
        for j in range(lx.shape[0]):
            lxx[i, j] = c_lxx[i, j]
        for b in range(lu.shape[0]):
            lxu[i, b] = c_lxu[i, b]
    for a in range(lu.shape[0]):
        lu[a] = c_lu[a]
        for b in range(lu.shape[0]):
            luu[a, b] = c_luu[a, b]


class DifferentialActionDataMinimal(crocoddyl.DifferentialActionDataAbstract):
    """The data of :class:`DifferentialActionModelMinimal`.

    Attributes:
        costs: the cost sum's data; ``s``: (nq,) the configuration the last ``calc``
            assembled (None before the first); ``stage``: its state for ``calcDiff``.
    """

    def __init__(self, model: DifferentialActionModelMinimal) -> None:
        crocoddyl.DifferentialActionDataAbstract.__init__(self, model)
        self.costs = model.costs.createData(crocoddyl.DataCollectorAbstract())
        self.s: np.ndarray | None = None
        #: the state ``calc`` assembled (tracker path), for ``calcDiff`` at the same x, τ_u
        self.stage = model.hstate.dynamics.kept_stage()
        # views of this data's own arrays (crocoddyl keeps them in place: fetched once); with
        # n = 1 eigenpy hands the 1-row F_x and the 1-column L_xu over as 1-D: views in 2-D
        n = model.state.nv
        self.fx, self.fu, self.lx, self.lxx = self.Fx.reshape(n, 2 * n), self.Fu, self.Lx, self.Lxx
        self.lu, self.luu, self.lxu, self.xo = self.Lu, self.Luu, self.Lxu.reshape(2 * n, n), self.xout
