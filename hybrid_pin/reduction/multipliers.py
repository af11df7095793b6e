"""Lagrange multipliers of Eq. (10) and the pin forces they give, for a :class:`ReducedDynamics`.

Sign and frame conventions: :mod:`hybrid_pin.reduction.dynamics` (module docstring) and the
README's *Pin-force convention*.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import pinocchio as pin

if TYPE_CHECKING:
    from hybrid_pin.reduction._engine import DynamicsEngine

__all__ = ["compute_multipliers", "reaction_forces"]


def compute_multipliers(rd: DynamicsEngine, s: np.ndarray, ds: np.ndarray, ddu, loads=None,
                        payload=None) -> np.ndarray:
    """λ of Eq. (10), stacked like the closure rows, for τ = [τ_u on u, 0 on z].

    With τ = rnea(s, ṡ, s̈) - τ_ext = M s̈ + C ṡ + g - τ_ext, the z rows of Eq. (10)
    read ``J_zᵀ λ = -τ[z]`` (J_z square: one row per dependent coordinate); the u rows
    then give τ_u = τ[u] + J_uᵀ λ = Rᵀ τ. Units: [N] for force rows, [N·m] for moment rows.

    Args:
        s, ds: (nq,) assembled state with ṡ = R u̇.
        ddu: (n,) ü.
        loads, payload: as in :meth:`ReducedDynamics.inverse_dynamics`.
    """
    s = rd.check_vector("s", s, rd.nq)
    ds = rd.check_vector("ds", ds, rd.nq)
    ddu = rd.check_vector("ddu", ddu, rd.n)
    robot, buf = rd.robot, rd.buffers
    if not robot.loops:
        return np.zeros(0)
    _, jz = rd.compute_velocity_map(s, ds=ds)
    assert jz is not None  # the robot has loops
    np.matmul(buf.R, ddu, out=buf.dds)
    buf.dds += buf.rdot_du
    with rd.loaded(loads, payload) as ext:
        t_ext = rd.external_force(ext, s)
        tau = pin.rnea(rd.model, rd.data, s, ds, buf.dds)
        if t_ext is not None:
            tau = tau - t_ext
    return -np.linalg.solve(jz.T, tau[robot.z_idx])


def reaction_forces(rd: DynamicsEngine, s: np.ndarray, ds: np.ndarray, ddu, loads=None,
                    payload=None) -> dict[str, np.ndarray]:
    """Force of each cut pin on its successor side, in the closure frame C.

    The multipliers λ of Eq. (10) (:func:`compute_multipliers`) give the force on the
    predecessor ``λ @ rows`` in C (see the module docstring), so the successor receives
    ``F_succ = -λ @ rows``. The values returned are its components along the loop's rows:

    * ``point`` closure, planar loop: 2 in-plane components [N] along (e1, e2), where the
      rows are e1 ⟂ n and e2 = n × e1 for the pin axis n (``loop.record.axis`` in C), so
      (e1, e2, n) is right-handed. The axial component (along n) is **absent**: the axial
      row of the 3D point constraint is identically zero on a planar loop (the loop cannot
      move along n), so that force does no virtual work and the rigid-body dynamics do not
      determine it (it is statically indeterminate, carried by the bearings).
    * ``6d`` closure, planar loop: 2 in-plane force components [N] and the moment about n
      [N·m] (the out-of-plane force and the two bending moments are absent for the same
      reason).
    * spatial loop (all rows): the 3 (point) or 6 (6d) components in C.
    * spatial ``6d`` weld with ``full_check`` (angular rows, e.g. a Bennett linkage): the 3
      moment components [N·m] in C. Its six rows have rank 3, so the reaction wrench is
      statically indeterminate up to the wrenches the closed loop carries without motion;
      this is the representative with zero force. Only its generalized force Jᵀ F on the
      joints is unique (what Pinocchio's ``J_cᵀ lambda_c`` equals; ``lambda_c`` itself is
      the proximal solver's split).

    Args:
        s, ds: (nq,) assembled state with ṡ = R u̇.
        ddu: (n,) ü (τ_u is the one of :meth:`ReducedDynamics.inverse_dynamics` for this motion).
        loads, payload: as in :meth:`ReducedDynamics.inverse_dynamics`.

    Returns:
        {loop name: components}, in the order of ``robot.loops``.
    """
    lam = compute_multipliers(rd, s, ds, ddu, loads, payload)
    return {lp.name: -lam[lp.row_slice] for lp in rd.robot.loops}
