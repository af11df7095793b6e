"""The closed-form start of a planar four-bar: its two pivots turned onto the circles' meeting point.

For the loops of :func:`hybrid_pin.assembly.ranges.has_pivot_distance_range` (a planar point
loop whose own dependent coordinates are exactly its two revolute pivots A and B, both turning
about the loop normal n; a cylinder loop is one, its stroke then fixed by u), closing the loop
means putting the two copies of the cut point on the meeting point M* of two circles in the
loop plane (:mod:`hybrid_pin.assembly.ranges`): radius r_A about A, radius r_B about B, pivot
distance d. With e the in-plane unit vector from A to B:

    M* - A = a e ± h (n × e),   a = (r_A² - r_B² + d²) / (2 d),   h = √(r_A² - a²)   (in plane)

and the sign is the loop's assembly mode, sign n·((A - M*) × (B - M*)) (the label of
:mod:`hybrid_pin.assembly.robust`). Turning q_A by the angle from P (M_p - A) to M* - A (about
its axis, which is ±n through A) brings the predecessor's copy there, and q_B likewise the
successor's; A does not move with q_B nor B with q_A. The result closes the loop's rows to
round-off: :func:`hybrid_pin.assembly.robust.solve_assembly` tries it as the first start of
such a group (then its damped Newton polishes and checks it), which spares the seeded search.
"""

from __future__ import annotations

import math

import numpy as np

from hybrid_pin.assembly.ranges import has_pivot_distance_range, pivot_geometry
from hybrid_pin.closures import mode_value
from hybrid_pin.model import LoopClosure
from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import MODE_FLAT_TOL

__all__ = ["closed_form_start", "NEAR_FLAT"]

#: no closed-form start when the triangle A M* B is this close to flat: its doubled area h·d
#: [m²] below NEAR_FLAT × MODE_FLAT_TOL (the mode label there is round-off; the seeded search
#: decides, SingularConfigurationError at a dead centre as before)
NEAR_FLAT = 10.0


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b of two 3-vectors (np.cross costs ten times more on one pair)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2],
                     a[0] * b[1] - a[1] * b[0]])


def _turn(v0: np.ndarray, v1: np.ndarray, n: np.ndarray) -> float:
    """The angle [rad] about n from the in-plane vector v0 to v1."""
    return math.atan2(float(n @ _cross(v0, v1)), float(v0 @ v1))


def closed_form_start(robot: ModelData, lp: LoopClosure, s: np.ndarray,
                      geometry: tuple[np.ndarray, ...] | None = None) -> np.ndarray | None:
    """A copy of s with the loop's two pivots turned so that it closes in its assembly mode
    (module docstring), or None where the closed form does not apply (the loop's structure,
    circles that do not meet, a coincident pair of pivots in the plane, a triangle A M* B
    within :data:`NEAR_FLAT` of flat: a dead centre).

    Args:
        robot: the model (``robot.data`` is used as scratch).
        lp: the loop (one group of ``robot.assembly_blocks`` by itself).
        s: (nq,) configuration with u and the z of the groups before set.
        geometry: the loop's :func:`~hybrid_pin.assembly.ranges.pivot_geometry` at s, if
            already known (the kinematics of s, joint Jacobians included, in ``robot.data``).
    """
    if not has_pivot_distance_range(robot, lp):
        return None
    model, data = robot.model, robot.data
    n, a_pt, b_pt, v_a, v_b, ab = pivot_geometry(robot, lp, s) if geometry is None else geometry
    d, r_a, r_b = (math.sqrt(float(v @ v)) for v in (ab, v_a, v_b))  # (norm costs more)
    if not d > 0.0 or not (abs(r_a - r_b) <= d <= r_a + r_b):
        return None
    e = ab / d
    along = (r_a * r_a - r_b * r_b + d * d) / (2.0 * d)
    h = math.sqrt(max(r_a * r_a - along * along, 0.0))
    if not h * d > NEAR_FLAT * MODE_FLAT_TOL:  # at (or within round-off of) a dead centre:
        return None  # the label of the branch is not decided here (the search decides)
    side = _cross(n, e)
    # the two meeting points (relative to A, in plane); the one in the loop's assembly mode
    m_rel = [along * e + h * side, along * e - h * side]
    labels = [float(mode_value(n, a_pt, b_pt, a_pt + m)) for m in m_rel]
    want = lp.assembly_mode
    pick = 0 if (labels[0] >= labels[1]) == (want >= 0) else 1
    target = m_rel[pick]
    out = np.array(s, dtype=float)
    for joint, v0, v1 in ((lp.pivot_pred, v_a, target), (lp.pivot_succ, v_b, target - ab)):
        iv = model.joints[joint].idx_v
        axis = data.J[3:, iv]  # the joint's world axis (±n for a planar loop)
        sign = 1.0 if float(axis @ n) > 0.0 else -1.0
        out[model.joints[joint].idx_q] += sign * _turn(v0, v1, n)
    return out
