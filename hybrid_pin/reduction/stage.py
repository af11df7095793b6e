"""The state a forward-dynamics call assembled, kept for the derivatives at the same state.

An optimal-control solver evaluates the dynamics (``calc``) at every knot and integrator stage,
then their derivatives (``calcDiff``) at the same states. :class:`KeptStage` holds what the
tracker's forward dynamics (:meth:`hybrid_pin.reduction.Tracker.forward_dynamics` with
``keep=``) assembled at (u, u̇, τ_u): s, R, H, ṡ, Ṙu̇, M, h₀ (rnea at s̈ = Ṙu̇) and ü.
:func:`forward_derivatives_at` then differentiates there (the same algebra as
:func:`hybrid_pin.reduction.derivatives.forward_dynamics_derivatives`) without assembling u
again, nor calling ``crba`` and ``rnea`` or solving for ü: those were done by the call that
kept them. It serves only the arguments kept (the same u, u̇, τ_u, bit for bit; no loads,
no payload); the caller takes the full path otherwise (:meth:`KeptStage.serves`).
"""

from __future__ import annotations

import numpy as np

from hybrid_pin._validate import plain_arrays
from hybrid_pin.kernels.compiled_math import jit
from hybrid_pin.reduction.derivative_algebra import invert_derivatives, lifted_accelerations
from hybrid_pin.reduction.derivative_buffers import DerivativeBuffers
from hybrid_pin.reduction.derivatives import ForwardDynamicsDerivatives, compute_minimal_derivatives

__all__ = ["KeptStage", "forward_derivatives_at"]


class KeptStage:
    """Preallocated copies of one forward-dynamics state (see the module docstring).

    Args:
        nq: the configuration size; n: the number of actuated coordinates.

    Attributes:
        valid: whether the arrays hold a state (a failed or non-compiled call clears it).
        key: (3n,) [u, u̇, τ_u] of the state kept.
        s, R, H, ds, rdot_du, M, h0, ddu: s (nq,), R (nq, n), H (nq, nc), ṡ, Ṙu̇ (nq,), M
            (nq, nq), h₀ = rnea(s, ṡ, Ṙu̇) (nq,), ü (n,) [SI].
    """

    def __init__(self, nq: int, n: int) -> None:
        self.valid = False
        self.n = n
        self.key = np.zeros(3 * n)
        self.s, self.R, self.H = np.zeros(nq), np.zeros((nq, n)), np.zeros((nq, nq - n))
        self.ds, self.rdot_du, self.h0 = np.zeros(nq), np.zeros(nq), np.zeros(nq)
        self.M, self.ddu = np.zeros((nq, nq)), np.zeros(n)

    def store(self, u, du, tau_u, s, R, H, ds, rdot_du, h0) -> None:
        """Copy one state in (arrays of the shapes of the attributes; one compiled call). M
        and ü are not copied: the solve wrote them into ``self.M`` and ``self.ddu`` (the caller
        passes those as its outputs); h₀ is taken as it is (a fresh array of ``pin.rnea``)."""
        keep_state(self.key, u, du, tau_u, self.s, s, self.R, R, self.H, H,
                                      self.ds, ds, self.rdot_du, rdot_du)
        self.h0 = h0
        self.valid = True

    def serves(self, u, du, tau_u) -> bool:
        """Whether the state kept is that of (u, u̇, τ_u), bit for bit ((n,) float arrays)."""
        return self.valid and plain_arrays(self.n, u, du, tau_u) \
            and bool(same_key(self.key, u, du, tau_u))


@jit
def keep_state(key, u, du, tau_u, s_to, s, r_to, R, h_to, H, ds_to, ds, rd_to, rdot_du):
    """key = [u, u̇, τ_u] and each ``*_to`` = its source (:meth:`KeptStage.store`)."""
    n = u.shape[0]
    for a in range(n):
        key[a], key[n + a], key[2 * n + a] = u[a], du[a], tau_u[a]
    for i in range(s.shape[0]):
        s_to[i], ds_to[i], rd_to[i] = s[i], ds[i], rdot_du[i]
        for a in range(n):
            r_to[i, a] = R[i, a]
        for c in range(H.shape[1]):
            h_to[i, c] = H[i, c]


@jit
def same_key(key, u, du, tau_u):
    """Whether key = [u, u̇, τ_u] entry by entry (a NaN never matches)."""
    n = u.shape[0]
    for a in range(n):
        if not (key[a] == u[a] and key[n + a] == du[a] and key[2 * n + a] == tau_u[a]):
            return False
    return True


def forward_derivatives_at(engine, ws: DerivativeBuffers, stage: KeptStage
                           ) -> ForwardDynamicsDerivatives | None:
    """The forward derivatives at the kept state (no loads, no payload; the caller checked
    :meth:`KeptStage.serves`), or None where the compiled algebra does not decide (M̄ not
    positive definite, an entry not finite): the caller's full path then names it."""
    model, data = engine.model, engine.data
    s, R, ds, dds, tau_prime = stage.s, stage.R, stage.ds, ws.dds, ws.tau_prime
    lifted_accelerations(R, stage.rdot_du, stage.M, stage.h0, stage.ddu, dds,
                                             tau_prime)
    _, d_u, d_du, m_bar, ok = compute_minimal_derivatives(engine.robot, model, data, s, ds, dds,
                                                          R, stage.H, ws, tau_prime, [], False)
    n = stage.n
    m_inv, out_u, out_du = np.empty((n, n)), np.empty((n, n)), np.empty((n, n))
    if not (ok and invert_derivatives(m_bar, d_u, d_du, m_inv, out_u, out_du)):
        return None
    return ForwardDynamicsDerivatives(ddu=stage.ddu.copy(), dddu_du=out_u, dddu_ddu=out_du,
                                      dddu_dtau=m_inv, s=s.copy())
