"""Symbolic (sympy) model of a Class III hybrid arm by the paper's method, from its ArmSpec.

The model is built from the same :class:`~hybrid_pin.spec.ArmSpec` as the Pinocchio model but
shares no code with it: :mod:`hybrid_pin.symbolic.expressions` composes transforms from the
spec's joint origins and axes and follows the Lagrangian of Section 3;
:mod:`hybrid_pin.symbolic.source` generates the numeric functions by ``sympy.cse`` + the NumPy
printer. This module holds the result, :class:`SymbolicModel`, and its builder.

Symbol table (paper Section 3; the expressions' own table is in
:mod:`hybrid_pin.symbolic.expressions`):

===============  =============================================================  ==========
symbol           meaning                                                        equation
===============  =============================================================  ==========
u, z             actuated and dependent coordinates                             (14)
J_u, J_z         ∂f/∂u, ∂f/∂z                                                   (16)
R, Ṙ u̇           [E; -J_z⁻¹ J_u] and [0; -J_z⁻¹ J̇ ṡ] (J_z⁻¹ numerical)          (25), (15)
M̄, C̄u̇, Ḡ         Rᵀ M R, Rᵀ (M Ṙ u̇ + C ṡ), Rᵀ g                                 (17)
===============  =============================================================  ==========

Only ``point`` closures are supported symbolically (a ``6d`` weld raises
:class:`HybridPinError`). Units: lengths [m], angles [rad], masses [kg], forces [N] or
torques [N m].
"""

from __future__ import annotations

import logging
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.spec import ArmSpec
from hybrid_pin.symbolic._sympy import require_sympy
from hybrid_pin.symbolic.expressions import PLANAR_TOL, build_expressions
from hybrid_pin.symbolic.source import build_source, compile_source

if TYPE_CHECKING:
    import sympy

__all__ = ["SymbolicModel", "MinimalForm", "build_symbolic_model", "PLANAR_TOL"]

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class MinimalForm:
    """Minimal-form terms of Eq. (17) at one state (all in the order of u)."""

    R: np.ndarray  # (nq, n)
    Rdot_du: np.ndarray  # (nq,)
    M: np.ndarray  # (nq, nq)
    C_ds: np.ndarray  # (nq,)
    g: np.ndarray  # (nq,)
    M_bar: np.ndarray  # (n, n)
    C_bar_du: np.ndarray  # (n,)
    G_bar: np.ndarray  # (n,)



class SymbolicModel:
    """Symbolic kinematics and dynamics of an arm, with generated numeric functions.

    Attributes (sympy): ``s``, ``ds`` (symbols in configuration order), ``rotations``,
    ``positions``, ``coms``, ``omegas`` (per link, world frame), ``residual`` (nc x 1),
    ``jacobian`` (nc x nq), ``drift`` (J̇ṡ), ``end_effector`` (3 x 1), ``M``, ``C_ds``, ``g``,
    ``potential`` and ``rows`` (per loop, numpy). ``source`` is the generated numpy module and
    ``build_seconds`` the time the build took [s].

    Numeric methods take ``s`` and ``ds`` in configuration order (``joint_names``).
    """

    def __init__(self, spec: ArmSpec, joint_names: Sequence[str], u_idx: np.ndarray,
                 z_idx: np.ndarray) -> None:
        sp = require_sympy()
        self.spec = spec
        self.joint_names = tuple(joint_names)
        self.u_idx = np.asarray(u_idx, dtype=int)
        self.z_idx = np.asarray(z_idx, dtype=int)
        self.u_names = tuple(self.joint_names[i] for i in self.u_idx)
        self.z_names = tuple(self.joint_names[i] for i in self.z_idx)
        self.link_names: tuple[str, ...] = ()
        self.loop_names: tuple[str, ...] = ()
        self.s: tuple[sympy.Symbol, ...] = ()
        self.ds: tuple[sympy.Symbol, ...] = ()
        self.rotations: dict[str, sympy.Matrix] = {}
        self.positions: dict[str, sympy.Matrix] = {}
        self.coms: dict[str, sympy.Matrix] = {}
        self.omegas: dict[str, sympy.Matrix] = {}
        self.rows: dict[str, np.ndarray] = {}
        self.residual = sp.zeros(0, 1)
        self.jacobian = sp.zeros(0, 0)
        self.drift = sp.zeros(0, 1)
        self.end_effector = sp.zeros(3, 1)
        self.M = sp.zeros(0, 0)
        self.C_ds = sp.zeros(0, 1)
        self.g = sp.zeros(0, 1)
        self.potential: sympy.Expr = sp.Integer(0)
        self.source = ""
        self.build_seconds = 0.0
        self._ns: dict[str, Any] = {}

    # ------------------------------------------------------------------ sizes
    @property
    def nq(self) -> int:
        """Number of coordinates in s."""
        return len(self.joint_names)

    @property
    def n_u(self) -> int:
        """Number of independent coordinates u."""
        return len(self.u_idx)

    @property
    def n_constraints(self) -> int:
        """Number of independent closure equations (rows of f)."""
        return int(self.residual.shape[0])

    @property
    def J_u(self) -> sympy.Matrix:
        """∂f/∂u as a sympy matrix (nc x n)."""
        return self.jacobian[:, list(self.u_idx)]

    @property
    def J_z(self) -> sympy.Matrix:
        """∂f/∂z as a sympy matrix (nc x nc)."""
        return self.jacobian[:, list(self.z_idx)]

    # ------------------------------------------------------------------ numerics
    def _call(self, name: str, *args: np.ndarray) -> Any:
        return self._ns[name](*args)

    def compute_residual(self, s: np.ndarray) -> np.ndarray:
        """f(s), shape (nc,) [m]."""
        return self._call("residual", s)

    def compute_jacobian(self, s: np.ndarray) -> np.ndarray:
        """J(s) = ∂f/∂s, shape (nc, nq)."""
        return self._call("constraint_jacobian", s)

    def compute_split_jacobian(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(J_u, J_z) of Eq. (25)."""
        return self._call("J_u", s), self._call("J_z", s)

    def compute_drift(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """γ = J̇ ṡ, shape (nc,)."""
        return self._call("drift", s, ds)

    def compute_end_effector(self, s: np.ndarray) -> np.ndarray:
        """End-effector position in the world [m], shape (3,)."""
        return self._call("end_effector", s)

    def compute_placements(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(rotations (nb, 3, 3), positions (nb, 3)) of the link frames in the world."""
        return self._call("placements", s)

    def compute_centres_of_mass(self, s: np.ndarray) -> np.ndarray:
        """Centres of mass of the links (``link_names`` order) in the world [m], (nb, 3)."""
        return self._call("centres_of_mass", s)

    def compute_angular_velocities(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """Angular velocities of the links in the world [rad/s], (nb, 3)."""
        return self._call("angular_velocities", s, ds)

    def compute_closure_points(self, s: np.ndarray) -> tuple[np.ndarray, np.ndarray,
                                                              np.ndarray]:
        """(p_pred (nl, 3), p_succ (nl, 3), R_C (nl, 3, 3)) of every loop's cut, world."""
        return self._call("closure_points", s)

    def compute_mass_matrix(self, s: np.ndarray) -> np.ndarray:
        """M(s), Eq. (11), shape (nq, nq) [kg, kg m, kg m²]."""
        return self._call("mass_matrix", s)

    def compute_coriolis(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """C(s, ṡ) ṡ, shape (nq,) [N, N m]."""
        return self._call("coriolis", s, ds)

    def compute_gravity(self, s: np.ndarray) -> np.ndarray:
        """g(s) = ∂Π/∂s, Eq. (13), shape (nq,) [N, N m]."""
        return self._call("gravity", s)

    def compute_potential_energy(self, s: np.ndarray) -> float:
        """Π(s) [J]."""
        return self._call("potential_energy", s)

    def compute_R(self, s: np.ndarray) -> np.ndarray:
        """R = [E; -J_z⁻¹ J_u], Eq. (25), rows in configuration order, shape (nq, n)."""
        return self._call("R_matrix", s)

    def compute_Rdot_du(self, s: np.ndarray, ds: np.ndarray) -> np.ndarray:
        """Ṙ u̇ = [0; -J_z⁻¹ J̇ ṡ] at an assembled state with ṡ = R u̇, shape (nq,)."""
        return self._call("Rdot_du", s, ds)

    def compute_minimal_form(self, s: np.ndarray, ds: np.ndarray) -> MinimalForm:
        """M̄, C̄u̇, Ḡ of Eq. (17) (and the terms they are made of) at an assembled state."""
        return MinimalForm(*self._call("minimal_form", s, ds))

    def compute_inverse_dynamics(self, s: np.ndarray, ds: np.ndarray,
                                 ddu: np.ndarray) -> np.ndarray:
        """τ_u = M̄ ü + C̄ u̇ + Ḡ, Eq. (17), at an assembled state with ṡ = R u̇ [N, N m]."""
        return self._call("inverse_dynamics", s, ds, ddu)

    def __repr__(self) -> str:
        return (f"SymbolicModel({self.spec.name!r}, nq={self.nq}, u={list(self.u_names)}, "
                f"loops={list(self.loop_names)})")

# ---------------------------------------------------------------------- construction
def _default_z_order(spec: ArmSpec, joint_names: Sequence[str]) -> list[str]:
    """Dependent joints: main links first, then loop members per loop (as HybridRobot)."""
    act = set(spec.actuated)
    order = [lk.joint.name for lk in spec.main_links]
    for lp in spec.loops:
        order += [lp.lk1.joint.name, lp.lk2.joint.name]
    rest = [j for j in joint_names if j not in order]
    return [j for j in order + rest if j not in act]



def build_symbolic_model(spec: ArmSpec, joint_names: Sequence[str] | None = None,
                         dependent: Sequence[str] | None = None) -> SymbolicModel:
    """Build the symbolic model of ``spec`` and generate its numeric functions.

    Args:
        spec: the arm description (the same object the Pinocchio model is built from).
        joint_names: configuration order of s; default: the spec's tree order
            (``spec.links``), which is the order Pinocchio gives the generated URDF.
        dependent: order of z; default: main links, then each loop's lk1, lk2 (as
            :class:`hybrid_pin.HybridRobot`).

    Raises:
        HybridPinError: for a ``6d`` closure (not supported symbolically) or a joint order
            that does not name every joint of the spec exactly once.
        MissingDependencyError: sympy is not installed (``pip install 'hybrid_pin[symbolic]'``).
    """
    require_sympy()
    t0 = time.perf_counter()
    for lp in spec.loops:
        if lp.closure.kind != "point":
            raise HybridPinError(
                f"loop {lp.name!r}: closure kind {lp.closure.kind!r} is not supported by the "
                "symbolic model (only 'point' closures)")
    tree_names = [lk.joint.name for lk in spec.links]
    names = list(joint_names) if joint_names is not None else tree_names
    if sorted(names) != sorted(tree_names):
        raise HybridPinError(f"joint order {names} does not match the spec's joints "
                             f"{tree_names}")
    z_names = list(dependent) if dependent is not None else _default_z_order(spec, names)
    u_idx = np.array([names.index(n) for n in spec.actuated], dtype=int)
    z_idx = np.array([names.index(n) for n in z_names], dtype=int)
    sm = SymbolicModel(spec, names, u_idx, z_idx)
    ex = build_expressions(spec, names)
    sm.s, sm.ds = ex.s, ex.ds
    sm.link_names, sm.loop_names = ex.link_names, ex.loop_names
    sm.rotations, sm.positions = ex.rotations, ex.positions
    sm.coms, sm.omegas, sm.rows = ex.coms, ex.omegas, ex.rows
    sm.residual, sm.jacobian, sm.drift = ex.residual, ex.jacobian, ex.drift
    sm.end_effector = ex.end_effector
    sm.M, sm.C_ds, sm.g, sm.potential = ex.M, ex.C_ds, ex.g, ex.potential
    t_sym = time.perf_counter()
    log.info("symbolic model of %s: expressions in %.1f s", spec.name, t_sym - t0)

    sm.source = build_source(ex, spec.name, names, u_idx, z_idx)
    sm._ns = compile_source(sm.source)
    sm.build_seconds = time.perf_counter() - t0
    log.info("symbolic model of %s: code generated in %.1f s", spec.name,
             sm.build_seconds - (t_sym - t0))
    return sm

