"""The spatial Bennett arm and the coupled bipod: builders, closed forms, hand-built states.

The Bennett linkage's closed-form input/output relation and its derivatives give s, ṡ and s̈
along the closed motion without any solver; the bipod's states are built by hand from its
geometry (each barrel points at its pin, each stroke is the pivot-pin distance)."""

from __future__ import annotations

import functools
import math
from types import SimpleNamespace

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin import examples


def iq(model: pin.Model, name: str) -> int:
    return model.joints[model.getJointId(name)].idx_q


def bennett_motion(model: pin.Model, q1: float, t1: float, dq1: float, dt1: float):
    """(s, ṡ, s̈) on the closed Bennett motion with q̈1 = θ̈1 = 0, from the closed form."""
    t2 = examples.bennett_output_angle(t1)
    g1 = -math.sin(t2) / math.sin(t1)                       # dθ2/dθ1
    g2 = -(math.cos(t2) * g1 * math.sin(t1) - math.sin(t2) * math.cos(t1)) / math.sin(t1) ** 2
    s, ds, dds = (np.zeros(model.nq) for _ in range(3))
    for name, val, rate, acc in (("q1", q1, dq1, 0.0), ("q2", t1, dt1, 0.0),
                                 ("qk2", t1, dt1, 0.0), ("qk1", t2, g1 * dt1, g2 * dt1 ** 2),
                                 ("mb", t2, g1 * dt1, g2 * dt1 ** 2)):
        i = iq(model, name)
        s[i], ds[i], dds[i] = val, rate, acc
    return s, ds, dds


#: (q1, θ1, q̇1, θ̇1) in each half of the Bennett's circuit: θ1 in (0, π) is assembly mode +1
#: (the label is flat at the folded poses θ1 = 0, π), θ1 in (-π, 0) mode -1
BENNETT_PLUS = [(0.4, 0.3, 0.7, 1.3), (-1.0, 1.0, -0.5, 2.0), (2.0, 2.0, 1.5, -0.8),
                (0.1, 2.7, 0.2, 0.6)]
BENNETT_MINUS = [(0.0, -0.7, 0.3, 1.1), (1.2, -2.2, -0.4, 0.9)]


@functools.cache
def bennett(mode: int = 1) -> hybrid_pin.HybridRobot:
    arm = examples.bennett_arm()
    arm["loops"][0]["assembly_mode"] = mode
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))


def bennett_cases():
    """(robot, closed-form s, ṡ, s̈) at every test state, with the robot of its half."""
    for mode, states in ((1, BENNETT_PLUS), (-1, BENNETT_MINUS)):
        rob = bennett(mode)
        for q1, t1, dq1, dt1 in states:
            yield (rob, *bennett_motion(rob.model, q1, t1, dq1, dt1))


def all_rows(rob: hybrid_pin.HybridRobot) -> SimpleNamespace:
    """The Bennett weld with all six rows (the library keeps the three angular ones)."""
    lp = rob.loops[0]
    return SimpleNamespace(kind="6d", rows=np.eye(6), pred_frame=lp.pred_frame,
                           succ_frame=lp.succ_frame)


def full_jacobian(rob: hybrid_pin.HybridRobot, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(f, J) of all six rows of the weld at s (Pinocchio's frame Jacobians, in C)."""
    data = rob.model.createData()
    pin.computeJointJacobians(rob.model, data, s)
    pin.updateFramePlacements(rob.model, data)
    return closure_oracle.loop_rows(rob.model, data, all_rows(rob))


def wrapped(a: np.ndarray) -> np.ndarray:
    return (a + np.pi) % (2 * np.pi) - np.pi


@functools.cache
def bipod() -> hybrid_pin.HybridRobot:
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(examples.coupled_arm()))


#: the barrel length of both cylinders [m]: stroke = |pivot - pin| - BARREL
BARREL = 0.4


def bipod_state(q1: float, q2: float, q3: float) -> np.ndarray:
    """An exactly closed bipod state built by hand: each barrel points at its pin (rotation
    about -y by the pin's elevation seen from the pivot), each stroke is the distance."""
    rob = bipod()
    model, data = rob.model, rob.model.createData()
    s = np.zeros(rob.nq)
    s[iq(model, "q1")], s[iq(model, "q2")], s[iq(model, "q3")] = q1, q2, q3
    pin.framesForwardKinematics(model, data, s)
    for lp in rob.loops:
        pivot = data.oMi[model.getJointId(f"qb_{lp.name}")]
        d = pivot.rotation.T @ (data.oMf[lp.succ_frame].translation - pivot.translation)
        s[iq(model, f"qb_{lp.name}")] = math.atan2(d[2], d[0])
        s[iq(model, f"s_{lp.name}")] = float(np.linalg.norm(d)) - BARREL
    return s


BIPOD_POSES = [(0.0, 0.5, -0.8), (0.7, 0.3, -0.5), (-1.2, 0.8, -1.2), (2.0, 0.6, -0.4)]
