"""Tipping of a crane on its support polygon: the payload each footprint edge allows.

The rule (ISO 4305 / EN 12999 style: the tipping load is ``safety`` × the rated load): about
each edge's line, with d(p) the horizontal distance of a point p outside the edge (positive
outside the footprint, negative inside) and g cancelling,

    Σ_bodies m_i·d(c_i) + m_c·d(c_c) + safety·m·d(p_tool) ≤ 0,

the stabilising moment of the dead weights (the arm's moving bodies at their centres of mass
c_i, the carrier m_c at c_c) is at least the overturning moment of ``safety`` × the payload m
at the tool point. The footprint lies in the world x-y plane (gravity along −z).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from hybrid_pin.exceptions import SpecError
from hybrid_pin.robot import HybridRobot
from hybrid_pin.spec.limits import check_number

__all__ = ["Footprint", "compute_body_masses", "compute_tipping_bounds"]


@dataclass(frozen=True)
class Footprint:
    """The support polygon of a carrier and the carrier's weight, for the tipping check.

    Args:
        corners: (k, 2) corners x, y [m] in the world frame, in order around the polygon
            (either sense), convex, k ≥ 3.
        carrier_mass: the carrier's mass [kg] (everything below the arm's first joint: chassis,
            outriggers, ballast; the arm's base link is not in the model's bodies).
        carrier_com: (3,) the carrier's centre of mass [m], world.

    Raises:
        SpecError: naming ``--footprint``, ``--carrier-mass`` or ``--carrier-com``.
    """

    corners: np.ndarray
    carrier_mass: float
    carrier_com: np.ndarray

    def __post_init__(self) -> None:
        try:
            c = np.asarray(self.corners, dtype=float)
        except (TypeError, ValueError):
            c = np.zeros((0, 2))
        if c.ndim != 2 or c.shape[1] != 2 or c.shape[0] < 3 or not np.isfinite(c).all():
            shown = c.tolist() if c.size else self.corners
            raise SpecError("--footprint", shown, "at least 3 corners x,y [m], finite")
        for v in c.ravel():
            check_number(float(v), "--footprint")
        edges = np.roll(c, -1, axis=0) - c
        if (np.hypot(edges[:, 0], edges[:, 1]) <= 0.0).any():
            raise SpecError("--footprint", c.tolist(), "distinct consecutive corners")
        cross = edges[:, 0] * np.roll(edges[:, 1], -1) - edges[:, 1] * np.roll(edges[:, 0], -1)
        if not ((cross > 0).all() or (cross < 0).all()):
            raise SpecError("--footprint", c.tolist(), "a convex polygon, corners in order "
                            "(the tipping lines are its edges)")
        mass = check_number(self.carrier_mass, "--carrier-mass")
        if mass < 0.0:
            raise SpecError("--carrier-mass", mass, "a mass >= 0 [kg]")
        com = np.asarray(self.carrier_com, dtype=float)
        if com.shape != (3,) or not np.isfinite(com).all():
            raise SpecError("--carrier-com", com.tolist(), "X,Y,Z: three finite numbers [m]")
        for v in com:
            check_number(float(v), "--carrier-com")
        object.__setattr__(self, "corners", c)
        object.__setattr__(self, "carrier_mass", mass)
        object.__setattr__(self, "carrier_com", com)

    @property
    def edge_names(self) -> tuple[str, ...]:
        """``"c1-c2"``, …: edge k runs from corner k to corner k + 1 (1-based, as given)."""
        k = len(self.corners)
        return tuple(f"c{i + 1}-c{(i + 1) % k + 1}" for i in range(k))

    def outward_distances(self, points: np.ndarray) -> np.ndarray:
        """(k, N) horizontal distance [m] of each point (N, ≥2; x, y used) outside each edge's
        line: positive outside the footprint, negative inside."""
        c = self.corners
        edges = np.roll(c, -1, axis=0) - c
        area2 = float(np.sum(c[:, 0] * np.roll(c[:, 1], -1) - np.roll(c[:, 0], -1) * c[:, 1]))
        normal = np.column_stack([edges[:, 1], -edges[:, 0]]) * (1.0 if area2 > 0 else -1.0)
        normal /= np.hypot(normal[:, 0], normal[:, 1])[:, None]
        p = np.atleast_2d(np.asarray(points, dtype=float))[:, :2]
        return np.einsum("kd,knd->kn", normal, p[None, :, :] - c[:, None, :])


def compute_tipping_bounds(footprint: Footprint, masses: np.ndarray, coms: np.ndarray,
                           tool: np.ndarray, safety: float) -> np.ndarray:
    """(k,) the largest payload [kg] each footprint edge allows (the module docstring's rule).

    Args:
        footprint: the support polygon and carrier.
        masses: (b,) the arm bodies' masses [kg]; coms: (b, 3) their centres of mass [m], world.
        tool: (3,) the tool point [m], world; safety: the factor on the payload's moment [-].
    """
    d_arm = footprint.outward_distances(coms)  # (k, b)
    d_car = footprint.outward_distances(footprint.carrier_com[None, :])[:, 0]
    d_tool = footprint.outward_distances(tool[None, :])[:, 0]
    dead = d_arm @ masses + footprint.carrier_mass * d_car  # [kg m]; g cancels
    out = np.full(len(d_tool), np.inf)
    with np.errstate(divide="ignore", invalid="ignore"):
        over = d_tool > 0.0
        out[over] = -dead[over] / (safety * d_tool[over])
    out[dead > 0.0] = 0.0  # the carrier tips over this edge unladen
    return np.maximum(out, 0.0)


def compute_body_masses(robot: HybridRobot, s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(b,) masses [kg] and (b, 3) world centres of mass [m] of the moving bodies at s."""
    model, data = robot.model, robot.data
    pin.forwardKinematics(model, data, s)
    masses = np.array([model.inertias[j].mass for j in range(1, model.njoints)])
    coms = np.array([data.oMi[j].act(model.inertias[j].lever) for j in range(1, model.njoints)])
    return masses, coms
