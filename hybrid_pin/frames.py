"""A frame of the tree as a function of the actuated coordinates u, through the loops.

Symbols (paper Section 3 and :mod:`hybrid_pin.closure_derivatives`):

===========  ====================================================================  =========
symbol       meaning                                                               equation
===========  ====================================================================  =========
s(u)         the assembled configuration; ∂s/∂u = R                                (25)
p(u)         world position of the frame's origin [m]
J_f          (6, nq) frame Jacobian at its origin, LOCAL_WORLD_ALIGNED
J_f R        (6, n) ∂(v_f)/∂u̇: [∂p/∂u; the angular part] in world axes             (25)
∂²p/∂u∂u     (3, n, n): Hess(p)[R e_j, R e_k] + J_lin ∂R/∂u_k e_j,
             ∂R/∂u_k e_j = -H ∂(J R e_j)/∂s R e_k                                  (25)
===========  ====================================================================  =========

The Hessian takes, per column j of R, one ``pin.computeForwardKinematicsDerivatives`` at
(s, v = R e_j): the frame's LOCAL velocity derivative gives Hess(p)[R e_j, ·] and the closure
rows' derivative ∂(J R e_j)/∂s (:func:`hybrid_pin.closure_derivatives.compute_closure_derivatives`).
No finite differences.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin._validate import vector
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.closure_derivatives import ClosureFrames, compute_closure_derivatives, skew
from hybrid_pin.exceptions import MissingReferenceError
from hybrid_pin.kernels.at_state import state_velocity_maps
from hybrid_pin.model_data import ModelData

__all__ = ["FrameKinematics", "frame_kinematics", "frame_jacobian_at"]

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
LOCAL = pin.ReferenceFrame.LOCAL


@dataclass(frozen=True)
class FrameKinematics:
    """A frame's placement and its derivatives over u at one assembled state.

    Attributes:
        frame: the frame's name.
        placement: the frame in the world (``pin.SE3``).
        position: (3,) world position of its origin [m].
        jacobian: (6, n) J_f R, LOCAL_WORLD_ALIGNED ([linear; angular] velocity of the frame
            per unit u̇) [m/rad, 1, ...].
        position_jacobian: (3, n) ∂p/∂u, its first three rows.
        position_hessian: (3, n, n) ∂²p/∂u_j∂u_k, or None when not asked for.
        s: (nq,) the assembled configuration [rad, m].
    """

    frame: str
    placement: pin.SE3
    position: np.ndarray
    jacobian: np.ndarray
    position_jacobian: np.ndarray
    position_hessian: np.ndarray | None
    s: np.ndarray


#: the closure-frame buffers of each robot (built once: their view of ``robot.data.oMf`` too)
_CLOSURE_FRAMES: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def _closure_frames(robot: ModelData) -> ClosureFrames:
    cf = _CLOSURE_FRAMES.get(robot)
    if cf is None:
        cf = _CLOSURE_FRAMES[robot] = ClosureFrames(robot)
    return cf


def _frame_id(robot: ModelData, frame) -> int:
    if not isinstance(frame, str) or not robot.model.existFrame(frame):
        raise MissingReferenceError("frame", frame, [f.name for f in robot.model.frames])
    return robot.model.getFrameId(frame)


def frame_kinematics(robot: ModelData, frame: str, u, *, guess: np.ndarray | None = None,
                     hessian: bool = False) -> FrameKinematics:
    """The placement of ``frame`` at the assembled s(u), its Jacobian J_f R over u and (with
    ``hessian``) the second derivatives of its position.

    Args:
        robot: the hybrid robot.
        frame: name of a frame of ``robot.model`` (a link, a joint, the end effector, ...).
        u: (n,) actuated coordinates [rad, m], order of ``robot.u_names``.
        guess: (nq,) configuration to warm-start the assembly from (e.g. the last s).
        hessian: compute ``position_hessian`` as well (n more kinematics passes).

    Raises:
        MissingReferenceError: no frame of that name (listing the frames).
        ValueError: u is not (n,) finite numbers (naming it).
        LoopClosureError, AssemblyModeError, SingularConfigurationError: u cannot be assembled
            (naming the loop).
    """
    fid = _frame_id(robot, frame)
    u = vector("u", u, robot.n_u, f" for {list(robot.u_names)}")
    s = solve_assembly(robot, u, guess).s.copy()
    R, H = state_velocity_maps(robot, s)
    model, data = robot.model, robot.data  # (the package's data of the robot: no allocation)
    jac = frame_jacobian_at(robot, fid, s, R)
    placement = pin.SE3(data.oMf[fid])
    hess = _position_hessian(robot, model, data, fid, s, R, H) if hessian else None
    return FrameKinematics(frame=frame, placement=placement,
                           position=placement.translation.copy(), jacobian=jac,
                           position_jacobian=jac[:3].copy(), position_hessian=hess, s=s)


def frame_jacobian_at(robot: ModelData, fid: int, s: np.ndarray, R: np.ndarray) -> np.ndarray:
    """(6, k) J_f R: the frame's Jacobian (LOCAL_WORLD_ALIGNED, [v; ω]) at the assembled s times
    the velocity map's columns R (nq, k) (all of R, or the columns of some u); the joint
    Jacobians and frame placements of ``robot.data`` are left at s."""
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, s)
    pin.updateFramePlacements(model, data)
    return pin.getFrameJacobian(model, data, fid, LWA) @ R


def _position_hessian(robot: ModelData, model: pin.Model, data: pin.Data, fid: int,
                      s: np.ndarray, R: np.ndarray, H: np.ndarray) -> np.ndarray:
    """(3, n, n) ∂²p/∂u_j∂u_k (module docstring)."""
    n = R.shape[1]
    out = np.empty((3, n, n))
    zero = np.zeros(model.nv)
    j_lin = pin.getFrameJacobian(model, data, fid, LWA)[:3]
    cf = _closure_frames(robot) if robot.loops else None
    for j in range(n):
        pin.computeForwardKinematicsDerivatives(model, data, s, R[:, j], zero)
        pin.updateFramePlacements(model, data)
        v_dq, _, _, jac_local = pin.getFrameAccelerationDerivatives(model, data, fid, LOCAL)
        rot = data.oMf[fid].rotation
        p_dot = rot @ (jac_local[:3] @ R[:, j])
        d_pdot = rot @ v_dq[:3] - skew(p_dot) @ (rot @ jac_local[3:])  # ∂(J_lin R e_j)/∂s
        term = d_pdot @ R
        if cf is not None:
            compute_closure_derivatives(model, data, cf, R[:, j].copy(), zero)
            term -= j_lin @ (H @ (cf.B @ R))  # J_lin ∂R/∂u_k e_j
        out[:, j, :] = term
    return out
