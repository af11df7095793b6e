"""The terms of Eq. (17) for any velocity map R: the projected tree dynamics and their results.

With R and Ṙ u̇ from the closures (:class:`hybrid_pin.reduction.ReducedDynamics`), the tree's
dynamics from Pinocchio (``crba``, ``nonLinearEffects``, ``computeGeneralizedGravity``,
``rnea``) projected through R give M̄ = Rᵀ M R, C̄ u̇ = Rᵀ (M Ṙ u̇ + C ṡ), Ḡ = Rᵀ g and
τ_u = Rᵀ τ (symbols in :mod:`hybrid_pin.reduction.dynamics`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.kernels.compiled_terms import cholesky_solve, project_force, reduced_mass
from hybrid_pin.kernels.compiled_terms import project as project_terms

__all__ = [
    "MinimalTerms",
    "StageTerms",
    "InverseDynamicsResult",
    "TermBuffers",
    "symmetrize_upper",
    "not_positive_definite",
    "solve_spd",
    "compute_projected_terms",
    "compute_projected_bias",
    "compute_projected_inverse_dynamics",
    "project",
    "reduced_mass_of",
]


@dataclass
class MinimalTerms:
    """The terms of Eq. (17) at one state (s, ṡ); arrays are copies owned by the caller.

    Attributes:
        R: (nq, n) ṡ = R u̇, rows in configuration order (Eq. 25).
        Rdot_du: (nq,) Ṙ u̇ [rad/s², m/s²], the s̈ of ü = 0 (zero on u), configuration order.
        M: (nq, nq) tree mass matrix [kg, kg·m, kg·m²] (Eq. 11).
        M_bar: (n, n) Rᵀ M R, symmetric positive definite.
        C_bar_du: (n,) Rᵀ (M Ṙ u̇ + C ṡ) [N·m or N].
        G_bar: (n,) Rᵀ g [N·m or N].
        g: (nq,) tree gravity forces [N·m or N] (Eq. 12).
        sigma_min: smallest singular value over the loops' diagonal J_z blocks (``inf`` without
            loops), the distance from a dead centre [m/rad].
    """

    R: np.ndarray
    Rdot_du: np.ndarray
    M: np.ndarray
    M_bar: np.ndarray
    C_bar_du: np.ndarray
    G_bar: np.ndarray
    g: np.ndarray
    sigma_min: float

    @property
    def bias(self) -> np.ndarray:
        """(n,) C̄ u̇ + Ḡ, the right-hand side's state part: M̄ ü = τ_u - bias."""
        return self.C_bar_du + self.G_bar


@dataclass
class StageTerms:
    """What one simulator stage or controller tick needs of Eq. (17) at (s, ṡ = R u̇): views of
    the dynamics' buffers, valid until its next call (no gravity pass: the bias is one
    ``rnea``).

    Attributes:
        R: (nq, n) ṡ = R u̇.
        M: (nq, nq) tree mass matrix.
        M_bar: (n, n) Rᵀ M R.
        bias: (n,) C̄ u̇ + Ḡ = Rᵀ rnea(s, ṡ, Ṙu̇).
        sigma_min: as in :class:`MinimalTerms`.
    """

    R: np.ndarray
    M: np.ndarray
    M_bar: np.ndarray
    bias: np.ndarray
    sigma_min: float


@dataclass
class InverseDynamicsResult:
    """Actuator forces for a motion of u and the lifted state of the whole tree.

    Attributes:
        tau_u: (n,) τ_u = Rᵀ τ [N·m on revolute u, N on prismatic u], order of ``u_names``.
        s, ds, dds: (nq,) assembled configuration, ṡ = R u̇ and s̈ = R ü + Ṙ u̇.
    """

    tau_u: np.ndarray
    s: np.ndarray
    ds: np.ndarray
    dds: np.ndarray


class TermBuffers:
    """Preallocated arrays of :class:`ReducedDynamics` (overwritten by every call)."""

    def __init__(self, nq: int, n: int) -> None:
        self.R = np.zeros((nq, n))
        self.M = np.zeros((nq, nq))
        #: rows ṡ, Ṙu̇, s̈, γ and J ṡ (first nc entries): what the compiled kernel writes
        self.lw = np.zeros((5, nq))
        self.H = np.zeros((nq, nq - n))  # [0; J_z⁻¹] of the last state given by a caller
        self.zero_q = np.zeros(nq)       # (read-only) zeros
        self.ds, self.rdot_du, self.dds = self.lw[0], self.lw[1], self.lw[2]


@functools.cache
def _strict_lower(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Row and column indices of the strictly lower triangle of an (n, n) matrix (made once)."""
    return np.tril_indices(n, -1)


def symmetrize_upper(src: np.ndarray, out: np.ndarray) -> np.ndarray:
    """Full symmetric matrix from the upper triangle of ``src`` (pin.crba fills only that):
    the upper triangle copied, the strictly lower one its transpose (no arithmetic)."""
    lower = _strict_lower(src.shape[0])
    np.copyto(out, src)
    out[lower] = src.T[lower]
    return out


def not_positive_definite(m_bar: np.ndarray, sample: int | None = None) -> HybridPinError:
    """The error for a reduced mass matrix that is not positive definite (at state ``sample``)."""
    where = "" if sample is None else f" at state {sample}"
    return HybridPinError(f"the reduced mass matrix M_bar is not positive definite{where} "
                          f"(eigenvalues {np.linalg.eigvalsh(m_bar).tolist()}); "
                          "a body on the loops has no inertia?")


def solve_spd(m_bar: np.ndarray, rhs: np.ndarray) -> np.ndarray:
    """x from M̄ x = rhs by the Cholesky factorization M̄ = L Lᵀ (compiled,
    :func:`~hybrid_pin.kernels.compiled_terms.cholesky_solve`), which is the
    positive-definiteness check (:func:`not_positive_definite` when a pivot is not > 0 or
    NaN)."""
    x = np.empty(rhs.shape[0])
    if not cholesky_solve(np.ascontiguousarray(m_bar, dtype=float),
                          np.ascontiguousarray(rhs, dtype=float), x):
        raise not_positive_definite(m_bar)
    return x


def compute_projected_terms(
    model: pin.Model, data: pin.Data, s: np.ndarray, ds: np.ndarray, R: np.ndarray,
    rdot_du: np.ndarray, M_out: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Project the tree dynamics through R: the kernel of Eq. (17) for any (R, Ṙ u̇); C̄ u̇
    from one ``pin.rnea`` at (s, ṡ, Ṙ u̇), which is M Ṙ u̇ + C ṡ + g.

    Args:
        model, data: a Pinocchio tree and a data of it (reused, not allocated).
        s, ds: (nq,) configuration and ṡ = R u̇.
        R: (nq, n) velocity map; the identity for a serial arm.
        rdot_du: (nq,) Ṙ u̇ (zero for a serial arm).
        M_out: optional (nq, nq) array for the symmetrized mass matrix.

    Returns:
        (M, M_bar, C_bar_du, G_bar, g) as in :class:`MinimalTerms`.
    """
    nq = model.nv
    M = np.empty((nq, nq)) if M_out is None else M_out
    mu = pin.crba(model, data, s)
    g = pin.computeGeneralizedGravity(model, data, s).copy()
    h = pin.rnea(model, data, s, ds, rdot_du)  # M Ṙu̇ + C ṡ + g: one inverse-dynamics pass
    n = R.shape[1]
    m_bar, cg = np.empty((n, n)), np.empty((2, n))
    project_terms(mu, R, h, g, M, m_bar, cg)
    return M, m_bar, cg[0], cg[1], g


def compute_projected_bias(
    model: pin.Model, data: pin.Data, s: np.ndarray, ds: np.ndarray, R: np.ndarray,
    rdot_du: np.ndarray, M_out: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(M̄, C̄ u̇ + Ḡ) of Eq. (17) at (s, ṡ) without a gravity pass: M = crba(s) into ``M_out``
    (symmetrized), M̄ = Rᵀ M R and C̄ u̇ + Ḡ = Rᵀ rnea(s, ṡ, Ṙu̇) (= Rᵀ (M Ṙu̇ + C ṡ + g)): what
    one simulator stage or forward-dynamics call needs (arguments as
    :func:`compute_projected_terms`)."""
    n = R.shape[1]
    mu = pin.crba(model, data, s)
    h = pin.rnea(model, data, s, ds, rdot_du)
    m_bar, cg = np.empty((n, n)), np.empty((2, n))
    project_terms(mu, R, h, np.zeros(R.shape[0]), M_out, m_bar, cg)
    return m_bar, cg[0]


def project(R: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Rᵀ v (n,) for a generalized force v (nq,) (τ_u = Rᵀ τ, Eq. 17): the one projection,
    :func:`~hybrid_pin.kernels.compiled_terms.project_force` (the caller checks that the
    result is finite)."""
    out = np.empty(R.shape[1])
    project_force(np.ascontiguousarray(R, dtype=float), np.ascontiguousarray(v, dtype=float), out)
    return out


def reduced_mass_of(R: np.ndarray, M: np.ndarray) -> np.ndarray:
    """M̄ = Rᵀ M R (n, n) from the full symmetric M: the one form of it,
    :func:`~hybrid_pin.kernels.compiled_terms.reduced_mass`."""
    out = np.empty((R.shape[1], R.shape[1]))
    reduced_mass(np.ascontiguousarray(M, dtype=float), np.ascontiguousarray(R, dtype=float), out)
    return out


def compute_projected_inverse_dynamics(
    model: pin.Model, data: pin.Data, s: np.ndarray, ds: np.ndarray, dds: np.ndarray,
    R: np.ndarray,
) -> np.ndarray:
    """τ_u = Rᵀ rnea(s, ṡ, s̈) (Eq. 17 with λ eliminated) with one pass of pin.rnea."""
    return project(R, pin.rnea(model, data, s, ds, dds))
