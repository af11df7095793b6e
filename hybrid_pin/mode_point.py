"""The assembly-mode point B of a loop whose own dependent coordinates are a pivot and a slide.

The label of :mod:`hybrid_pin.assembly`, n · ((A − M) × (B − M)) with A and B the loop's nearest
revolute pivots (:func:`hybrid_pin.topology.loop_pivots`), tells the two branches of a four-bar
apart where the loop solves for those two pivots. A planar loop may instead solve for a
revolute pivot A and a prismatic joint of world axis d:

* a passive strut or gas spring (its barrel angle and its stroke; the link's joint is set by
  another loop): the label of A, M and the link's pivot flips wherever the link turns the pin
  across the line of the two pivots, a regular pose (J_z's block is never singular there);
* a telescope driven by a cylinder (the barrel angle and the telescope's slide): its side of
  the cut has no revolute pivot, so A = B and the label is identically 0 ("a dead centre"
  everywhere).

Their two branches are the two sides of the foot of the perpendicular from A onto the slide's
line: the sign of (A − M) · d, which flips exactly where the loop's 2x2 J_z block is singular
(∂|M − A|/∂(slide) = 0). It is the same label with B = A + 1 m · (n × d), since
n · (w × (w + n × d)) = w · d for w = A − M and n ⟂ d. That point is fixed in the body
carrying the slide (the prismatic joint's parent, which carries A too), so it is stored as
(joint id, point in that joint's frame) in ``LoopClosure.mode_b`` and used by
:func:`hybrid_pin.closures.compute_loop_mode_value`.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

__all__ = ["with_mode_points"]

#: [m] the distance of B from A (any non-zero length gives the same sign)
MODE_ARM = 1.0


def _mode_b(model: pin.Model, data: pin.Data, lp: Any, joint_types: Mapping[str, str]
            ) -> tuple[int, np.ndarray] | None:
    """(joint id, B in that joint's frame [m]) of a planar loop whose own z are its pivot A
    (``lp.pivot_pred``) and a prismatic joint on the body of A's joint or of A's parent, else
    None. ``data`` holds the placements at the neutral configuration."""
    if not lp.planar or len(lp.own_z) != 2:
        return None
    by_q = {model.joints[j].idx_q: j for j in range(1, model.njoints)}
    joints = [by_q[int(q)] for q in lp.own_z]
    a = lp.pivot_pred
    if a not in joints:
        return None
    p = next(j for j in joints if j != a)
    if joint_types[model.names[p]] != "prismatic" or joint_types[model.names[a]] != "revolute":
        return None
    body = model.parents[p]  # the body carrying the slide's axis d
    if body not in (a, model.parents[a]):
        return None
    pin.computeJointJacobians(model, data, pin.neutral(model))
    d = data.J[:3, model.joints[p].idx_v]  # the slide's world axis at the neutral pose
    n = data.oMf[lp.pred_frame].rotation @ (lp.record.axis / np.linalg.norm(lp.record.axis))
    b_world = data.oMi[a].translation + MODE_ARM * np.cross(n, d / np.linalg.norm(d))
    return body, data.oMi[body].actInv(b_world)


def with_mode_points(model: pin.Model, loops: Sequence[Any], own_z: Mapping[str, tuple[int, ...]],
                     joint_types: Mapping[str, str]) -> tuple[Any, ...]:
    """The loops with their ``own_z`` and, where the module docstring's case holds, ``mode_b``."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, pin.neutral(model))
    out = []
    for lp in loops:
        lp = dataclasses.replace(lp, own_z=own_z[lp.name])
        out.append(dataclasses.replace(lp, mode_b=_mode_b(model, data, lp, joint_types)))
    return tuple(out)
