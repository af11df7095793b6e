"""The velocity maps of the minimal form at one state: R, Ṙu̇ (and ṡ, s̈) for
:class:`hybrid_pin.reduction.ReducedDynamics` (symbols in :mod:`hybrid_pin.reduction.dynamics`).

Two routes give the same quantities, both on the closure engine
(:class:`hybrid_pin.kernels.compiled.CompiledKernel`): the stepper's (its last step left f, J,
R and H of s: copied, not recomputed; the lift ṡ, γ, Ṙu̇, s̈ in one call) and, at a state given
by the caller, one call for f, J, σ_min, R, H, J ṡ, γ and Ṙu̇. Each route checks its state with
:mod:`hybrid_pin.kernels.at_state`'s ``check_closed`` and ``checked_sigma`` (one owner of those
decisions).
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.assembly import TrajectoryStepper
from hybrid_pin.closures import check_velocity
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.at_state import check_closed, checked_sigma
from hybrid_pin.model_data import ModelData
from hybrid_pin.reduction.terms import TermBuffers

__all__ = ["compute_velocity_map"]


def compute_velocity_map(robot: ModelData, buf: TermBuffers, s: np.ndarray,
                         ds: np.ndarray | None = None, du: np.ndarray | None = None,
                         stepper: TrajectoryStepper | None = None, ddu: np.ndarray | None = None
                         ) -> tuple[float, np.ndarray | None]:
    """R into ``buf.R`` (one closure Jacobian) and, for a velocity, Ṙ u̇ into ``buf.rdot_du``.

    Args:
        robot, buf: the robot and the buffers of its dynamics.
        s: (nq,) assembled configuration.
        ds: (nq,) ṡ, or None; with ``du`` instead, ṡ = R u̇ is formed into ``buf.ds``.
        du: (n,) u̇, or None.
        stepper: with ``du``, the stepper whose last step returned s (the fast path): f and
            J at s are in the stacked kernel, R and H = [0; J_z⁻¹] in the stepper, closure and
            branch checked, so nothing is evaluated twice; None (or without ``du``) for a
            state given by the caller.
        ddu: (n,) ü with ``du``: s̈ = R ü + Ṙ u̇ is formed into ``buf.dds`` as well.

    Returns:
        (sigma_min, J_z), J_z None without loops and on the stepper's path.

    Raises:
        SingularConfigurationError: a loop is at a dead centre (naming it).
    """
    if du is not None:
        ds = buf.ds
    if not robot.loops:  # R = E (rows of u), Ṙ = 0
        if du is not None:
            np.matmul(buf.R, du, out=buf.ds)
            if ddu is not None:
                np.matmul(buf.R, ddu, out=buf.dds)
        return np.inf, None
    kern = stacked_kernel(robot)
    ck = kern.compiled  # the closure engine (a robot with loops)
    assert ck is not None
    if stepper is None or du is None:  # a state given by the caller: f, J, σ_min, R, H (and
        # J ṡ, γ, Ṙu̇) in one call
        given = ds is not None and du is None
        sigma, regular = ck.at_state(s, ds if given else None, buf.R, buf.H, buf.lw)
        check_closed(robot, kern, ck)  # (the checks of kernels.at_state, one owner)
        sigma = checked_sigma(robot, kern, sigma)
        jz = kern.J.take(robot.z_idx, axis=1)
        if not regular:
            kern.velocity_maps()  # (raises the LinAlgError of a singular A)
        if ds is None:
            return sigma, jz
        if given:  # a velocity given by the caller must satisfy J ṡ = 0
            check_velocity(robot, buf.lw[4, :robot.n_constraints], ds)
        elif du is not None:
            ck.lift(buf.R, du, ddu, buf.lw)
        return sigma, jz
    # the stepper's maps are those of s: copied, not recomputed
    sigma = stepper.sigma_min
    np.copyto(buf.R, stepper.R)
    sigma = checked_sigma(robot, kern, sigma)
    if ds is None:
        return sigma, None
    if ck.last_s is not s:  # (a state the robust solver closed: the engine's kinematics of s)
        ck.rows(s, kern.f, kern.J)
    ck.lift(buf.R, du, ddu, buf.lw)  # ṡ = R u̇, γ, Ṙu̇ (and s̈) in one call
    stepper.note_drift(du, buf.rdot_du)  # (the stepper's next predictor: higher order)
    return sigma, None
