"""The minimal-form dynamics of the paper (Eq. 17): Eq. (10) reduced to the n coordinates u.

* :mod:`~hybrid_pin.reduction.terms`: the terms of Eq. (17) for any velocity map R (M̄, C̄ u̇,
  Ḡ, τ_u = Rᵀ τ) and the result types;
* :mod:`~hybrid_pin.reduction.dynamics`: :class:`ReducedDynamics`, inverse and forward dynamics
  per state and per trajectory (the kernel chosen by :func:`hybrid_pin.kernels.select`),
  multipliers and pin forces; the symbol table;
* :mod:`~hybrid_pin.reduction.derivatives`: analytic ∂τ_u and ∂ü in u, u̇, ü, τ_u (issue 25);
* :mod:`~hybrid_pin.reduction.trajectory`: the same for many states at once on the numpy kernel;
* :mod:`~hybrid_pin.reduction.loads`: external wrenches at named frames and a payload mass;
* :mod:`~hybrid_pin.reduction.multipliers`: the multipliers λ of Eq. (10) and the pin forces.

Forward simulation is in :mod:`hybrid_pin.simulation`.
"""

from hybrid_pin.reduction.derivatives import (
    ForwardDynamicsDerivatives,
    InverseDynamicsDerivatives,
)
from hybrid_pin.reduction.dynamics import ReducedDynamics
from hybrid_pin.reduction.loads import ExternalLoad, build_payload_model
from hybrid_pin.reduction.terms import (
    InverseDynamicsResult,
    MinimalTerms,
    compute_projected_inverse_dynamics,
    compute_projected_terms,
)
from hybrid_pin.reduction.tracker import Tracker
from hybrid_pin.reduction.trajectory import inverse_dynamics_stepped
from hybrid_pin.simulation import SimulationResult
from hybrid_pin.tolerances import STATE_TOL, VELOCITY_TOL, velocity_tol

__all__ = [
    "ExternalLoad",
    "build_payload_model",
    "MinimalTerms",
    "InverseDynamicsResult",
    "InverseDynamicsDerivatives",
    "ForwardDynamicsDerivatives",
    "SimulationResult",
    "ReducedDynamics",
    "Tracker",
    "compute_projected_terms",
    "compute_projected_inverse_dynamics",
    "inverse_dynamics_stepped",
    "STATE_TOL",
    "VELOCITY_TOL",
    "velocity_tol",
]
