"""The preallocated buffers of the minimal-form derivatives
(:mod:`hybrid_pin.reduction.derivatives`) and the loads as joint-local external forces of
Pinocchio's ``computeRNEADerivatives``.

Pinocchio takes external forces as a ``StdVec_Force`` (one ``pin.Force`` per joint, in the
joint's frame). :class:`DerivativeBuffers` keeps one such vector and ``F``, a (njoints, 6)
numpy view of its memory (:func:`hybrid_pin.closure_derivatives.element_view`), so the loads are
written into Pinocchio's vector directly: no ``pin.Force`` is built and no element is set from
Python on the hot path. Where no view can be made, ``F`` is a plain array and
:meth:`DerivativeBuffers.sync` copies it into the vector row by row. (The closure forces
are not external forces of Pinocchio's pass: their term is the compiled algebra's,
:func:`~hybrid_pin.reduction.derivative_algebra.closure_force_term`.)
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_pin.closure_derivatives import ClosureFrames, element_view
from hybrid_pin.reduction.loads import ResolvedLoads

__all__ = ["DerivativeBuffers", "load_forces", "tree_forces"]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


class DerivativeBuffers:
    """Preallocated buffers of the derivatives of one robot's dynamics: the loads as external
    forces (joint-local, ``F`` (njoints, 6) [N, N·m], a view of Pinocchio's vector ``fext``),
    the closure frames' derivatives (:class:`~hybrid_pin.closure_derivatives.ClosureFrames`),
    and the work arrays of one call (τ', ∂τ'/∂s; M, ü, s̈ of the forward call).

    Args:
        robot: the hybrid model.
    """

    def __init__(self, robot) -> None:
        model = robot.model
        nj, nq = model.njoints, model.nq
        self.fext = pin.StdVec_Force()
        for _ in range(nj):
            self.fext.append(pin.Force.Zero())
        view = element_view(self.fext, "vector", nj)
        self.F = np.zeros((nj, 6)) if view is None else view
        #: where F is not a view of fext: fext's elements' own views (for ``sync``)
        self.rows = None if view is not None else [self.fext[j].vector for j in range(nj)]
        self.cf = ClosureFrames(robot)  # (its frames' parents and placements too)
        #: no world-axes load: no rotation term on ∂τ/∂s (a (0, 0) array; else (nq, nq))
        self.no_correction = np.zeros((0, 0))
        self.tau_prime, self.dds, self.M = np.zeros(nq), np.zeros(nq), np.zeros((nq, nq))

    def sync(self) -> None:
        """Pinocchio's ``fext`` from ``F`` (nothing to do where ``F`` is a view of it)."""
        if self.rows is not None:
            for row, f in zip(self.rows, self.F):
                row[:] = f


def load_forces(model: pin.Model, data: pin.Data, ext: ResolvedLoads | None,
                ws: DerivativeBuffers) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """Add the loads to ``ws.F`` as joint-local forces (at the current ``data.oMf``); returns the
    world-axes ones as (frame, f_local, m_local), for their rotation term (a world-axes load
    does not turn with its body)."""
    world: list[tuple[int, np.ndarray, np.ndarray]] = []
    if ext is None:
        return world
    for fid, ref, w in ext.items:
        frame = model.frames[fid]
        if ref == LWA:
            rot_t = data.oMf[fid].rotation.T
            f_loc, m_loc = rot_t @ w[:3], rot_t @ w[3:]
            world.append((fid, f_loc, m_loc))
        else:
            f_loc, m_loc = w[:3], w[3:]
        ws.F[frame.parentJoint] += frame.placement.act(pin.Force(f_loc, m_loc)).vector
    return world


def tree_forces(model: pin.Model, data: pin.Data, s: np.ndarray, ext: ResolvedLoads | None,
                ws: DerivativeBuffers) -> tuple[bool, list[tuple[int, np.ndarray, np.ndarray]]]:
    """The loads at s as Pinocchio's external forces (``ws.F``, its other rows zero; the frame
    placements computed for them, as Pinocchio's rnea does not update ``data.oMf``): (whether
    there are loads, the world-axes ones of :func:`load_forces`). Nothing to do without
    loads."""
    if ext is None or len(ext.items) == 0:
        return False, []
    pin.framesForwardKinematics(model, data, s)
    ws.F.fill(0.0)
    world = load_forces(model, data, ext, ws)
    ws.sync()
    return True, world
