"""The assembly-mode label of a loop whose own dependent coordinates are a pivot and a slide.

The label of :mod:`hybrid_pin.assembly`, n · ((A − M) × (B − M)) with A and B the loop's nearest
revolute pivots (:func:`hybrid_pin.topology.loop_pivots`), tells the two branches of a four-bar
apart where the loop solves for those two pivots. A planar loop may instead solve for one
revolute joint R and one prismatic joint of world axis d:

* a passive strut or gas spring (its barrel angle and its stroke; the link's joint is set by
  another loop): the triangle of its pivot, its pin and the link's pivot flips wherever the
  link turns the pin across the line of the two pivots, a regular pose;
* a telescope driven by a cylinder (the barrel angle and the telescope's slide): its side of
  the cut has no revolute pivot, so A = B and the triangle is flat ("a dead centre") everywhere;
* an in-line slider-crank driven at the crank (the coupler angle and the slider): the triangle
  of the crank's ground pivot, the crank pin and the wrist pin is flat wherever the crank lies
  along the slider's line, a regular pose.

(A ``6d`` closure's pin joint, the third own coordinate of its weld, turns about M and is
left out.) Their two branches are the two sides of the foot of the perpendicular from R onto the line
the slide moves M along: the sign of (R − M) · d. Its loop's 2x2 J_z block has the columns
n × (M − R) and ±d, singular exactly where (M − R) ⟂ d, so that sign changes only at the loop's
own dead centre. It is the same label with A = R and B = R + 1 m · (n × d), since
n · (w × (w + n × d)) = w · d for w = R − M and n ⟂ d. ``LoopClosure.mode_b`` holds
(R's joint id, the slide's joint id, d in the slide's joint frame) and
:func:`hybrid_pin.closures.compute_loop_mode_value` evaluates it at every state.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

__all__ = ["with_mode_points"]


def _mode_b(model: pin.Model, data: pin.Data, lp: Any, joint_types: Mapping[str, str]
            ) -> tuple[int, int, np.ndarray] | None:
    """(R's joint id, the slide's joint id, d in the slide's joint frame) of a planar loop whose
    own z are one revolute and one prismatic joint (besides a 6d closure's pin), else None."""
    by_q = {model.joints[j].idx_q: j for j in range(1, model.njoints)}
    own = [by_q[int(q)] for q in lp.own_z if model.names[by_q[int(q)]] != lp.cut]
    if not lp.planar or len(own) != 2:
        return None
    kinds = {joint_types[model.names[j]]: j for j in own}
    if set(kinds) != {"revolute", "prismatic"}:
        return None
    p = kinds["prismatic"]
    pin.computeJointJacobians(model, data, pin.neutral(model))
    d = data.J[:3, model.joints[p].idx_v]  # the slide's world axis at the neutral pose
    return kinds["revolute"], p, data.oMi[p].rotation.T @ (d / np.linalg.norm(d))


def with_mode_points(model: pin.Model, loops: Sequence[Any], own_z: Mapping[str, tuple[int, ...]],
                     joint_types: Mapping[str, str], sequential: bool = True) -> tuple[Any, ...]:
    """The loops with their ``own_z`` and, where the module docstring's case holds, ``mode_b``
    (only where J_z is block-triangular, ``sequential``: a coupled loop's own block is not where
    its dead centres are, and keeps the two-pivot label and the continuity check)."""
    data = model.createData()
    out = []
    for lp in loops:
        lp = dataclasses.replace(lp, own_z=own_z[lp.name])
        mode_b = _mode_b(model, data, lp, joint_types) if sequential else None
        out.append(dataclasses.replace(lp, mode_b=mode_b))
    return tuple(out)
