"""Where the load chart's grid points lie: the arm's plane, the tool point's lateral offset.

A crane's load chart rates the hook by its outreach r, the horizontal distance of the tool
point from the slew axis, and its height h (world z); it does not depend on the azimuth. The
chart holds the slew joint (at 0 unless ``--fix`` says otherwise) and places each grid point
where the free joints can put the tool point:

- two free joints (a planar arm: boom and jib, the wrist held) move the tool point in a plane
  through the start tool point with normal n = J₀ × J₁ (the free joints' tool Jacobian at the
  start pose). A held wrist tilt, or a tool mounted beside the boom, leaves that plane at a
  *lateral offset* c from the slew axis (c = n̂_xy·(p − a) at height h, with n̂_xy the plane's
  horizontal normal). The point at outreach r then lies in the plane at the in-plane reach
  x = √(r² − c²): p = a + x·e + c·n̂_xy, z = h (e the horizontal in-plane direction toward the
  start tool point). Outreach below |c| is unreachable, and the chart says so;
- three free joints move the tool point in space: any azimuth will do, and the point is
  placed in the vertical plane through the slew axis and the start tool point (c = 0).

The plane is the arm's plane when the free joints' axes are parallel (the crane's boom,
knuckle and jib); free joints with skew axes move the tool point on a curved surface, and the
inverse kinematics then finds only the points of the plane that lie on it (others are marked
out of reach, never placed wrongly: the chart checks the tool point it reached).

Symbols: a (3,) a point of the slew axis [m]; p (3,) the tool point [m]; n̂ (3,) the unit
normal of the tool's plane; c the lateral offset [m]; e (3,) horizontal unit vector [-].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

__all__ = ["LATERAL_TOL", "ChartPlane", "build_chart_plane", "lateral_offset_reason"]

#: a lateral offset below this [m] counts as none: the targets are then exactly those of an arm
#: whose plane contains the slew axis (round-off of the Jacobian's cross product is ~1e-16 m)
LATERAL_TOL = 1e-12
#: the tool's plane is horizontal (no chart over heights) when |n̂_xy| is below this [-]
HORIZONTAL_TOL = 1e-9


@dataclass(frozen=True)
class ChartPlane:
    """The surface the chart's targets are placed on.

    Attributes:
        axis_point: (3,) a point of the slew axis [m], world.
        direction: (3,) e, horizontal unit vector toward the start tool point [-].
        normal: (3,) n̂, the unit normal of the free joints' plane, or None (three free
            joints: targets in the vertical plane through the axis and the start tool point).
        origin: (3,) the start tool point, a point of the plane [m].
    """

    axis_point: np.ndarray
    direction: np.ndarray
    normal: np.ndarray | None
    origin: np.ndarray

    def lateral_offset(self, height: float) -> float:
        """c [m]: the signed horizontal distance of the plane from the slew axis at ``height``,
        positive to the left looking out along ``direction`` (0 below :data:`LATERAL_TOL` or
        without a plane)."""
        if self.normal is None:
            return 0.0
        n = self.normal
        nu = math.hypot(n[0], n[1])
        q0 = self.origin - self.axis_point
        c = (n[0] * q0[0] + n[1] * q0[1] - n[2] * (height - self.origin[2])) / nu
        return 0.0 if abs(c) < LATERAL_TOL else float(c)

    def target(self, radius: float, height: float) -> np.ndarray | None:
        """The tool point [m] at outreach ``radius`` and world z ``height``, or None where the
        outreach is below the lateral offset."""
        c = self.lateral_offset(height)
        if abs(c) > radius:
            return None
        target = self.axis_point + radius * self.direction
        if c != 0.0 and self.normal is not None:
            side = np.array([self.normal[0], self.normal[1], 0.0])
            side /= np.linalg.norm(side)
            target = self.axis_point + math.sqrt(radius**2 - c**2) * self.direction + c * side
        target[2] = height
        return target


def build_chart_plane(axis_point: np.ndarray, tool: np.ndarray,
                      jac_free: np.ndarray) -> ChartPlane:
    """The chart's plane from the start tool point and the free joints' tool Jacobian.

    Args:
        axis_point: (3,) a point of the slew axis [m]; tool: (3,) the start tool point [m].
        jac_free: (3, k) the tool point's velocity per free joint at the start pose
            [m/s per rad/s or m/s].
    """
    q0 = np.asarray(tool, dtype=float) - axis_point
    q0[2] = 0.0
    rho = float(np.linalg.norm(q0))
    toward = q0 / rho if rho > 1e-9 else np.array([1.0, 0.0, 0.0])
    if jac_free.shape[1] != 2:
        return ChartPlane(axis_point, toward, None, np.asarray(tool, dtype=float))
    n = np.cross(jac_free[:, 0], jac_free[:, 1])
    n = n / np.linalg.norm(n)
    nu = math.hypot(n[0], n[1])
    if nu < HORIZONTAL_TOL:  # the free joints move the tool point in a horizontal plane
        return ChartPlane(axis_point, toward, None, np.asarray(tool, dtype=float))
    e = np.array([-n[1], n[0], 0.0]) / nu
    if e @ q0 < 0.0 or (abs(e @ q0) <= 1e-9 and e @ toward < 0.0):
        e = -e
    if n[0] * -e[1] + n[1] * e[0] < 0.0:  # n̂_xy along ẑ × e: c > 0 left of e
        n = -n
    plane = ChartPlane(axis_point, toward, n, np.asarray(tool, dtype=float))
    if plane.lateral_offset(float(tool[2])) == 0.0 and rho > 1e-9:
        return plane  # the plane holds the axis: e toward the tool point, as before
    return ChartPlane(axis_point, e, n, np.asarray(tool, dtype=float))


def lateral_offset_reason(offset: float, held: str) -> str:
    """The sentence for a grid point inside the lateral offset ``offset`` [m]."""
    return (f"the tool point keeps a lateral offset of {abs(offset):.4g} m from the boom's "
            f"plane through the slew axis ({held}): outreach below {abs(offset):.4g} m is "
            "unreachable")
