"""Closed-form closable ranges: whether one planar loop can close at all, decided before a seed.

A planar point loop whose own dependent coordinates (its diagonal block of J_z) are exactly the
two revolute pivots A (predecessor side) and B (successor side) of its cut, both turning about
the loop normal n, closes iff two circles in its plane meet. While the robust solver closes
this loop (:func:`hybrid_pin.assembly.robust.solve_assembly`, one group of
``robot.assembly_blocks``) only q_A and q_B move, and

* turning q_A rotates the predecessor side about A's axis (parallel to n): A stays put and the
  cut point M_p keeps its in-plane distance r_A = |P (M_p - A)| from it (P = I - n nᵀ);
* turning q_B likewise keeps r_B = |P (M_s - B)| and B fixed;
* A does not move with q_B nor B with q_A (neither pivot is an ancestor of the other: they lie
  on the two sides of the cut), so d = |P (A - B)| is fixed too.

The loop's rows are the in-plane components of M_s - M_p (:func:`hybrid_pin.topology.closure_rows`),
so it closes iff the circle of radius r_A about A meets the circle of radius r_B about B:

    |r_A - r_B| <= d <= r_A + r_B                                    (triangle inequality)

and no state is closer to closing than the violation ``max(|r_A - r_B| - d, d - r_A - r_B)``
[m] (the smallest in-plane gap of M_s - M_p). Revolute limits play no part (the robust solver
seeds and wraps the dependent revolutes over a full turn). For a cylinder loop (a stroke
between A and M_p, an actuated coordinate then) r_A = offset + stroke, which gives
:func:`closable_stroke_range`. Where any condition fails (a coupled group, a pivot that is not
one of the loop's own z, a spatial loop) nothing is decided here: the search decides.

At a range end the triangle is flat: the loop closes at a dead centre, and the search keeps
deciding (a :class:`~hybrid_pin.exceptions.SingularConfigurationError` there); only a violation
above :data:`~hybrid_pin.tolerances.CLOSED_FORM_TOL` is refused at once.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from hybrid_pin.closures import unit_axis
from hybrid_pin.exceptions import LoopClosureError
from hybrid_pin.model import LoopClosure
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import CLOSABLE_END_MARGIN, CLOSED_FORM_TOL

__all__ = [
    "closable_stroke_range",
    "driven_stroke_range",
    "pose_free_stroke_range",
    "swept_stroke_range",
    "compute_pivot_distance_range",
    "pivot_geometry",
    "has_pivot_distance_range",
    "joint_of_q",
    "check_closable",
]


def joint_of_q(robot: ModelData, iq: int) -> int:
    """The joint id whose first configuration index is ``iq`` (KeyError if none)."""
    for j in range(1, robot.model.njoints):
        if robot.model.joints[j].idx_q == iq:
            return j
    raise KeyError(iq)


def closable_stroke_range(robot: ModelData, lp: LoopClosure, s: np.ndarray
                          ) -> tuple[str, float, float] | None:
    """(joint, lower, upper) stroke range [m] over which a cylinder loop can close, else None.

    For a loop whose predecessor side slides (a rod in a barrel pivoted at A) and whose successor
    turns about B, with A and B fixed relative to each other: the pin M stays at r = |P (M - B)|
    from B, so the in-plane pin-to-pin length L = |P (M - A)| must lie in [|d - r|, d + r] with
    d = |P (A - B)| (P = I - n nᵀ, the loop plane). The stroke q moves M along the rod axis e
    (world): P (M - A) = w + q P e, with w = P (M - A) at q = 0, so

        L(q)² = |P e|² (q - q*)² + h²,   q* = -(P e · w) / |P e|²,   h² = |w|² - |P e|² q*²

    and L ∈ [L_lo, L_hi] on two stroke intervals mirrored about q* (the stroke at which the rod
    eye would pass closest to the barrel pivot). The one returned is on the side of q* where
    the joint's declared mid-stroke lies (the rod tip beyond the barrel pivot, as the cylinder
    is drawn): a rod axis pointing from the eye back to the barrel pivot (strokes that shorten
    the cylinder) gets the interval below q*, one pointing away from it the interval above.
    This is the one place the sign of the rod axis enters the closable range (``check``,
    studies, the workspace, the assembly's errors all read it from here). A slide with no
    revolute pivot before it on the loop (a slider running on the loop's base) takes as A the
    crank's pivot on the loop's other side (:func:`hybrid_pin.topology.loop_pivots`), fixed on
    the slide's body: the range is where the slider's pin lies within crank ± coupler of it.
    Where the label's pivot is no joint of the loop (none found: the common ancestor's), no
    range is returned.
    """
    if lp.prismatic_pred is None or lp.pivot_pred == lp.pivot_succ:
        return None  # (no stroke; or the successor slides, a telescope: it turns about no B)
    model, data = robot.model, robot.data
    if model.joints[lp.pivot_pred].idx_q not in lp.cycle_q:
        return None  # no barrel pivot A on the loop: a slider on its base (a slider-crank)
    jid = joint_of_q(robot, lp.prismatic_pred)
    s = np.array(s, dtype=float)
    s[lp.prismatic_pred] = 0.0  # w at zero stroke, whatever the stroke asked
    pin.computeJointJacobians(model, data, s)
    pin.updateFramePlacements(model, data)
    n = data.oMf[lp.pred_frame].rotation @ unit_axis(lp)

    def in_plane(v: np.ndarray) -> np.ndarray:
        return v - (v @ n) * n

    a = data.oMi[lp.pivot_pred].translation
    b = data.oMi[lp.pivot_succ].translation
    d = float(np.linalg.norm(in_plane(b - a)))
    r = float(np.linalg.norm(in_plane(data.oMf[lp.succ_frame].translation - b)))
    w = in_plane(data.oMf[lp.pred_frame].translation - a)
    jac = pin.getFrameJacobian(model, data, lp.pred_frame, pin.LOCAL_WORLD_ALIGNED)
    e = in_plane(jac[:3, model.joints[jid].idx_v])  # dM/dq: the rod axis in the plane
    ee = float(e @ e)
    if ee < CLOSED_FORM_TOL:  # a rod along the pin axis: the stroke does not move M in-plane
        return None
    q_star = -float(e @ w) / ee
    h2 = max(float(w @ w) - ee * q_star**2, 0.0)
    near = np.sqrt(max(abs(d - r) ** 2 - h2, 0.0) / ee)
    far = np.sqrt(max((d + r) ** 2 - h2, 0.0) / ee)
    mid = 0.5 * (model.lowerPositionLimit[lp.prismatic_pred]
                 + model.upperPositionLimit[lp.prismatic_pred])
    side = -1.0 if np.isfinite(mid) and mid < q_star else 1.0
    lo, hi = sorted((q_star + side * near, q_star + side * far))
    return (model.names[jid], float(lo), float(hi))


def driven_stroke_range(robot: ModelData, lp: LoopClosure, s: np.ndarray
                        ) -> tuple[str, float, float] | None:
    """:func:`closable_stroke_range` where the stroke is an actuated joint (the range a refusal
    of u names: a passive slider's range says nothing about the u asked for), else None."""
    if lp.prismatic_pred is None or lp.prismatic_pred not in robot.u_idx:
        return None
    return closable_stroke_range(robot, lp, s)


def pose_free_stroke_range(robot: ModelData, lp: LoopClosure, s: np.ndarray
                           ) -> tuple[str, float, float] | None:
    """:func:`closable_stroke_range` where it holds at every pose: the pivots A and B hang on
    one body (a cylinder between base and link, as in a type A loop), so the range does not
    depend on the other joints (what ``check``, the workspace and the studies apply over a
    sweep); else None."""
    parents = robot.model.parents
    if parents[lp.pivot_pred] != parents[lp.pivot_succ]:
        return None
    return closable_stroke_range(robot, lp, s)


def has_pivot_distance_range(robot: ModelData, lp: LoopClosure) -> bool:
    """Whether the closed form of the module docstring holds for ``lp``: a planar point loop
    whose own z are exactly its two pivots A and B, both one-coordinate revolute joints on its
    cycle, neither an ancestor of the other (its revolute axes are parallel to n: planar).
    A property of the structure: decided once per model and loop (kept in its hybrid data)."""
    known = robot.hybrid_data.kernels.setdefault("pivot_distance_range", {})
    if lp.name not in known:
        known[lp.name] = _has_pivot_distance_range(robot, lp)
    return known[lp.name]


def _has_pivot_distance_range(robot: ModelData, lp: LoopClosure) -> bool:
    model = robot.model
    a, b = lp.pivot_pred, lp.pivot_succ
    if lp.kind != "point" or not lp.planar or lp.rank != 2 or not (a and b) or a == b:
        return False
    cycle = {j for j in range(1, model.njoints) if model.joints[j].idx_q in lp.cycle_q}
    if not {a, b} <= cycle:
        return False
    if any(robot.joint_types[model.names[j]] != "revolute" or model.joints[j].nq != 1
           for j in (a, b)):
        return False
    if a in model.supports[b] or b in model.supports[a]:
        return False
    return set(lp.own_z) == {model.joints[a].idx_q, model.joints[b].idx_q}


def pivot_geometry(robot: ModelData, lp: LoopClosure, s: np.ndarray
                   ) -> tuple[np.ndarray, ...]:
    """(n, A, B, v_A, v_B, AB) of ``lp`` at s [m]: the loop normal n (world), the pivots A and
    B, and the in-plane vectors (P v = v - (v·n) n) from A to the predecessor's copy of the cut
    point, from B to the successor's and from A to B. The kinematics of s (joint Jacobians,
    frame placements) are left in ``robot.data``. The one evaluation behind the closable range
    and the closed-form start (:mod:`hybrid_pin.assembly.closed_form`)."""
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, s)
    pin.updateFramePlacements(model, data)
    n = data.oMf[lp.pred_frame].rotation @ unit_axis(lp)

    def in_plane(v: np.ndarray) -> np.ndarray:
        return v - (v @ n) * n

    a = data.oMi[lp.pivot_pred].translation.copy()
    b = data.oMi[lp.pivot_succ].translation.copy()
    return (n, a, b, in_plane(data.oMf[lp.pred_frame].translation - a),
            in_plane(data.oMf[lp.succ_frame].translation - b), in_plane(b - a))


def compute_pivot_distance_range(robot: ModelData, lp: LoopClosure, s: np.ndarray,
                                 geometry: tuple[np.ndarray, ...] | None = None
                                 ) -> tuple[float, float, float]:
    """(d, lower, upper) [m]: the in-plane pivot distance d = |P (A - B)| at s and the range
    [|r_A - r_B|, r_A + r_B] it must lie in for ``lp`` to close (module docstring; only
    meaningful where :func:`has_pivot_distance_range`); ``geometry``: its
    :func:`pivot_geometry` at s, if already known."""
    _, _, _, v_a, v_b, ab = pivot_geometry(robot, lp, s) if geometry is None else geometry
    r_a, r_b = float(np.linalg.norm(v_a)), float(np.linalg.norm(v_b))
    return float(np.linalg.norm(ab)), abs(r_a - r_b), r_a + r_b


def check_closable(robot: ModelData, lp: LoopClosure, s: np.ndarray, u: np.ndarray,
                   geometry: tuple[np.ndarray, ...] | None = None) -> None:
    """Raise :class:`LoopClosureError` at once if ``lp`` provably cannot close at s.

    Args:
        robot: the hybrid robot.
        lp: one loop solved on its own (a one-loop group of ``robot.assembly_blocks``).
        s: (nq,) configuration with u and the loops solved before ``lp`` in place.
        u: (n,) the actuated coordinates asked for (quoted in the error).
        geometry: the loop's :func:`pivot_geometry` at s, if already known.

    Raises:
        LoopClosureError: the pivot distance lies outside its closable range by more than
            :data:`~hybrid_pin.tolerances.CLOSED_FORM_TOL` (naming the loop, the distance, the
            range and, for a cylinder, the stroke range like the search's error).
    """
    if not has_pivot_distance_range(robot, lp):
        return
    d, lo, hi = compute_pivot_distance_range(robot, lp, s, geometry)
    gap = max(lo - d, d - hi)
    if not gap > CLOSED_FORM_TOL:
        return
    names = robot.model.names
    detail = (f"decided from the closed form before any seed: the in-plane distance {d:.6g} m "
              f"of its pivots {names[lp.pivot_pred]!r} and {names[lp.pivot_succ]!r} lies "
              f"outside [{lo:.6g}, {hi:.6g}] m, the distances at which it closes")
    raise LoopClosureError(lp.name, gap, u, driven_stroke_range(robot, lp, s), detail=detail)


def swept_stroke_range(lower: float, upper: float, closable: tuple[float, float]
                       ) -> tuple[float, float]:
    """The part of a stroke's limits [lower, upper] a sweep covers: the limits intersected with
    its ``closable`` range (:func:`closable_stroke_range`'s lower, upper), an end of that range
    inside the limits taken :data:`~hybrid_pin.tolerances.CLOSABLE_END_MARGIN` of the range short
    (it is a dead centre, where no pose assembles). The one rule of ``workspace``, the studies'
    grids and ``view --sweep``."""
    c_lo, c_hi = closable
    step_in = CLOSABLE_END_MARGIN * (c_hi - c_lo)
    return (c_lo + step_in if c_lo > lower else lower,
            c_hi - step_in if c_hi < upper else upper)
