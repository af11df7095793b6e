"""The forging robot of the paper and the inputs of its experiments (Chu et al. 2020, Section 4).

The description ships with the package (``hybrid_pin/paper/forging.yaml``, a byte-identical
copy of the canonical ``robots/forging/forging.yaml``, refreshed by
``scripts/generate_forging.py``), so the reproductions run from an installed wheel.

Inputs (paper Section 4; the garbled q1(t) read as π t / 15 and q4 of Fig. 10 a low-confidence
reading, see robots/forging/README.md, "Trajectory readings")::

    kinematics (Figs. 8-9): q1 = π t / 15 [rad], q12 = 0.1 + 0.01 t [m],
                            q22 = 0.15 + 0.005 t [m], q4 = 0, t ∈ [0, 15] s;
    dynamics (Fig. 10):     the same, with q4 = π t / 15 [rad].
"""

from __future__ import annotations

import importlib.resources
from pathlib import Path

import numpy as np

from hybrid_pin.robot import HybridRobot, load

__all__ = ["FORGING_U_NAMES", "T_END", "forging_spec_path", "kinematic_input", "load_forging",
           "paper_input"]

#: duration of the paper's experiments [s]
T_END = 15.0  # [s] duration of the paper's experiments
#: the forging robot's actuated coordinates u, in the paper's order
FORGING_U_NAMES = ("q1", "q12", "q22", "q4")
RATE_Q1 = np.pi / 15.0   # [rad/s]
RATE_Q4 = np.pi / 15.0   # [rad/s] (README: low-confidence reading of Fig. 10's input)


def forging_spec_path() -> Path:
    """Path of the forging robot's description shipped with the package (``forging.yaml``)."""
    ref = importlib.resources.files("hybrid_pin.paper").joinpath("forging.yaml")
    return Path(str(ref))


def load_forging() -> HybridRobot:
    """The forging robot as a :class:`~hybrid_pin.robot.HybridRobot`."""
    return load(forging_spec_path())


def kinematic_input(t: np.ndarray, q4_rate: float = 0.0) -> tuple[np.ndarray, ...]:
    """u(t), u̇(t), ü(t) of the paper's input, each (N, 4) in the order [q1, q12, q22, q4].

    Args:
        t: (N,) times [s].
        q4_rate: dq4/dt [rad/s] (0 for the kinematic experiment, where q4 plays no part).
    """
    t = np.asarray(t, dtype=float)
    u = np.stack([RATE_Q1 * t, 0.1 + 0.01 * t, 0.15 + 0.005 * t, q4_rate * t], axis=1)
    du = np.tile([RATE_Q1, 0.01, 0.005, q4_rate], (len(t), 1))
    ddu = np.zeros_like(u)
    return u, du, ddu


def paper_input(t) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """u(t), u̇(t), ü(t) of Fig. 10's input, with analytic derivatives.

    Args:
        t: time [s], a scalar or an (N,) array.

    Returns:
        (u, du, ddu), each (4,) for a scalar t or (N, 4), columns [q1, q12, q22, q4] in
        [rad, m, m, rad] (and per second, per second squared).
    """
    t_arr = np.asarray(t, dtype=float)
    u, du, ddu = kinematic_input(np.atleast_1d(t_arr), q4_rate=RATE_Q4)  # same q1, q12, q22
    if t_arr.ndim == 0:
        return u[0], du[0], ddu[0]
    return u, du, ddu
