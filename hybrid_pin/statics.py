"""Designer statics: holding forces over many poses, force envelopes, reactions at every joint.

Symbols (Chu et al. 2020, Eqs. 10 and 17; frames as in the README's *Pin-force convention*):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
τ_u          actuator forces [N·m, N] holding (or moving) the arm, u̇ = ü = 0 for     (17)
             holding, with the external loads and payload
λ            the loop multipliers; ``λ @ rows`` is the wrench of a cut pin on its      (10)
             predecessor in the closure frame C, its opposite on the successor
f_j          Pinocchio's ``data.f[j]`` after ``rnea`` with the pin wrenches and
             the external loads as external forces: the wrench that joint j
             transmits from its parent body to its child body, in the frame of
             joint j, about its origin
===========  ====================================================================  =========

With the pin wrenches applied as external forces the tree is free of constraints, so one
``rnea`` gives every tree joint's reaction, and the joint torques it returns are τ_u on the
actuated coordinates and zero on the passive ones (:attr:`JointReactions.passive_residual`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.robot import HybridRobot

__all__ = ["HoldingForces", "ActuatorEnvelope", "Wrench", "JointReactions",
           "compute_holding_forces", "force_envelope", "compute_joint_reactions",
           "compute_pin_wrenches"]


@dataclass
class HoldingForces:
    """Actuator forces that hold the arm still at many poses.

    Attributes:
        u_names: the actuated coordinates, in the order of the columns.
        units: ``"N*m"`` (revolute) or ``"N"`` (prismatic) per actuator.
        U: (N, n) poses u [rad, m].
        S: (N, nq) the assembled configurations.
        tau: (N, n) holding forces τ_u [N·m, N]: u̇ = ü = 0, gravity, loads and payload.
    """

    u_names: tuple[str, ...]
    units: tuple[str, ...]
    U: np.ndarray
    S: np.ndarray
    tau: np.ndarray


@dataclass
class ActuatorEnvelope:
    """The range of one actuator's force over a set of poses, and where its ends occur.

    A positive τ_u acts in the sense of increasing u: on a cylinder (prismatic u = stroke) it
    pushes (extends), a negative one pulls (retracts).

    Attributes:
        name: the actuated coordinate.
        unit: ``"N*m"`` or ``"N"``.
        min, max: the smallest and largest τ_u [N·m, N].
        index_min, index_max: the pose index of each.
        u_at_min, u_at_max: (n,) the pose u of each.
        push: the largest positive τ_u (0 when never positive) [N·m, N].
        pull: the largest |τ_u| of a negative τ_u (0 when never negative) [N·m, N].
    """

    name: str
    unit: str
    min: float
    max: float
    index_min: int
    index_max: int
    u_at_min: np.ndarray
    u_at_max: np.ndarray
    push: float
    pull: float


@dataclass
class Wrench:
    """A force and a moment, with the frame they are expressed in and the point they act at.

    Attributes:
        force: (3,) [N].
        moment: (3,) [N·m] about ``point``.
        frame: the axes (e.g. ``"joint q2"``, ``"C of loop theta1"``, ``"world"``).
        point: where the moment is taken (e.g. ``"origin of joint q2"``).
    """

    force: np.ndarray
    moment: np.ndarray
    frame: str
    point: str


@dataclass
class JointReactions:
    """Reaction wrenches at every tree joint and every cut pin at one state.

    Attributes:
        joints: {joint name: wrench} that the joint transmits from its parent body to its
            child body, in the joint's frame (its child side, Pinocchio's joint frame) about
            the joint origin; ``data.f[j]``.
        joints_world: the same wrenches in world axes, about the joint origin.
        pins: {loop name: wrench} that the cut pin exerts on its successor body, in the
            closure frame C of the predecessor side, about the cut point (origin of C); its
            in-plane components are ``ReducedDynamics.reaction_forces`` (the axial force and
            the bending moments, not determined by the dynamics, are zero here).
        tau: (nq,) joint torques of the unconstrained tree under the pin wrenches [N·m, N].
        passive_residual: max |τ| over the passive coordinates (zero up to round-off).
    """

    joints: dict[str, Wrench]
    joints_world: dict[str, Wrench]
    pins: dict[str, Wrench]
    tau: np.ndarray
    passive_residual: float


def _units(robot: HybridRobot) -> tuple[str, ...]:
    kinds = []
    for q in robot.u_idx:
        j = next(j for j in range(1, robot.model.njoints) if robot.model.idx_vs[j] == q)
        kinds.append("N" if "P" in robot.model.joints[j].shortname().replace("JointModel", "")
                     else "N*m")
    return tuple(kinds)


def compute_holding_forces(robot: HybridRobot, U, loads: Sequence[ExternalLoad] | None = None,
                           payload: float | None = None,
                           dyn: ReducedDynamics | None = None,
                           progress: Callable[[int], None] | None = None) -> HoldingForces:
    """Holding forces at N poses, on the batch route of the inverse dynamics (u̇ = ü = 0).

    Args:
        robot: the robot.
        U: (N, n) poses u [rad, m], order of ``robot.u_names``.
        loads: external wrenches (:class:`~hybrid_pin.reduction.ExternalLoad`), or None.
        payload: point mass [kg] at the end-effector frame, or None.
        dyn: the :class:`ReducedDynamics` to use (a new one by default).
        progress: called with the index of the last pose done.

    Raises:
        LoopClosureError, AssemblyModeError, SingularConfigurationError: a pose cannot be
            assembled or is at a dead centre (naming the loop and the sample).
    """
    dyn = ReducedDynamics(robot) if dyn is None else dyn
    U = np.atleast_2d(np.asarray(U, dtype=float))
    zero = np.zeros_like(U)
    tau, S = dyn.inverse_dynamics_trajectory(U, zero, zero, progress, loads=loads,
                                             payload=payload)
    return HoldingForces(u_names=tuple(robot.u_names), units=_units(robot), U=U.copy(), S=S,
                         tau=tau)


def force_envelope(holding: HoldingForces) -> dict[str, ActuatorEnvelope]:
    """Per actuator: the min/max force over the poses, where each occurs, push and pull.

    Args:
        holding: the result of :func:`compute_holding_forces` (or any τ_u over poses).

    Returns:
        {actuated coordinate name: envelope}, in the order of ``u_names``.
    """
    tau, U = holding.tau, holding.U
    if tau.shape[0] == 0:
        raise ValueError("force_envelope: no poses")
    out = {}
    for i, name in enumerate(holding.u_names):
        col = tau[:, i]
        lo, hi = int(np.argmin(col)), int(np.argmax(col))
        out[name] = ActuatorEnvelope(
            name=name, unit=holding.units[i], min=float(col[lo]), max=float(col[hi]),
            index_min=lo, index_max=hi, u_at_min=U[lo].copy(), u_at_max=U[hi].copy(),
            push=float(max(col[hi], 0.0)), pull=float(max(-col[lo], 0.0)))
    return out


def compute_pin_wrenches(robot: HybridRobot, lam: np.ndarray) -> dict[str, np.ndarray]:
    """(6,) [force; moment] of each cut pin on its successor, in C about the cut point
    (``-λ @ rows``; a point closure has no moment)."""
    out = {}
    for lp in robot.loops:
        w = -(lam[lp.row_slice] @ lp.rows)
        out[lp.name] = w if w.shape[0] == 6 else np.concatenate([w, np.zeros(3)])
    return out


def compute_joint_reactions(robot: HybridRobot, s: np.ndarray, ds: np.ndarray, ddu,
                            loads: Sequence[ExternalLoad] | None = None,
                            payload: float | None = None,
                            dyn: ReducedDynamics | None = None) -> JointReactions:
    """The reaction wrench at every tree joint and cut pin at an assembled state.

    The multipliers (:meth:`ReducedDynamics.compute_multipliers`) give each pin's wrench; it
    is applied, with the external loads, as external forces of one ``pin.rnea`` of the tree
    (on the payload model with a payload), whose ``data.f`` are the joint reactions.

    Args:
        robot: the robot.
        s, ds: (nq,) assembled state with ṡ = R u̇.
        ddu: (n,) ü (zeros for statics).
        loads, payload: as in :meth:`ReducedDynamics.inverse_dynamics`.
        dyn: the :class:`ReducedDynamics` to use (a new one by default).
    """
    dyn = ReducedDynamics(robot) if dyn is None else dyn
    engine = dyn.engine
    s = engine.check_vector("s", s, robot.nq)
    ds = engine.check_vector("ds", ds, robot.nq)
    ddu = engine.check_vector("ddu", ddu, robot.n_u)
    lam = dyn.compute_multipliers(s, ds, ddu, loads=loads, payload=payload)
    terms = dyn.compute_terms(s, ds)
    dds = terms.R @ ddu + terms.Rdot_du
    pins = compute_pin_wrenches(robot, lam)
    with engine.loaded(loads, payload) as ext:
        model, data = engine.model, engine.data
        pin.framesForwardKinematics(model, data, s)
        fext = pin.StdVec_Force()
        for _ in range(model.njoints):
            fext.append(pin.Force.Zero())

        def apply(fid: int, w_local: np.ndarray) -> None:  # a wrench in frame fid's axes
            frame = model.frames[fid]
            fext[frame.parentJoint] += frame.placement.act(pin.Force(w_local[:3], w_local[3:]))

        for lp in robot.loops:
            w_c = pins[lp.name]  # on the successor, in C (the predecessor's cut frame)
            apply(lp.pred_frame, -w_c)
            rot = data.oMf[lp.succ_frame].rotation.T @ data.oMf[lp.pred_frame].rotation
            apply(lp.succ_frame, np.concatenate([rot @ w_c[:3], rot @ w_c[3:]]))
        for fid, ref, w in (ext.items if ext is not None else []):
            if ref == pin.ReferenceFrame.LOCAL_WORLD_ALIGNED:
                rot = data.oMf[fid].rotation.T
                w = np.concatenate([rot @ w[:3], rot @ w[3:]])
            apply(fid, w)
        tau = pin.rnea(model, data, s, ds, dds, fext).copy()
        joints, joints_world = {}, {}
        for j in range(1, model.njoints):
            name = model.names[j]
            f = data.f[j]
            rot = data.oMi[j].rotation
            joints[name] = Wrench(f.linear.copy(), f.angular.copy(), f"joint {name}",
                                  f"origin of joint {name}")
            joints_world[name] = Wrench(rot @ f.linear, rot @ f.angular, "world",
                                        f"origin of joint {name}")
    pin_out = {name: Wrench(w[:3].copy(), w[3:].copy(), f"C of loop {name}",
                            f"cut point of loop {name}") for name, w in pins.items()}
    passive = float(np.abs(tau[robot.z_idx]).max()) if len(robot.z_idx) else 0.0
    return JointReactions(joints=joints, joints_world=joints_world, pins=pin_out, tau=tau,
                          passive_residual=passive)
