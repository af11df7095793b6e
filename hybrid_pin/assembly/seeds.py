"""The seeds of the robust assembly's search over one group of loops (:mod:`.robust`).

The box of a group's coordinates (a full turn per revolute coordinate, the joint limits per
prismatic one), and in it the product grid of :data:`~hybrid_pin.tolerances.GRID_REVOLUTE` x
:data:`~hybrid_pin.tolerances.GRID_PRISMATIC` values when it has at most
:data:`~hybrid_pin.tolerances.MAX_GRID_STARTS` points, else the first
:data:`~hybrid_pin.tolerances.MAX_COUPLED_STARTS` points of a Halton sequence (the budget of
:mod:`.robust`'s docstring).
"""

from __future__ import annotations

import itertools

import numpy as np

from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import GRID_PRISMATIC, GRID_REVOLUTE, MAX_COUPLED_STARTS, MAX_GRID_STARTS

__all__ = ["halton", "seed_box", "seeds"]


def seed_box(robot: ModelData, s: np.ndarray, cols: np.ndarray,
             revolute: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) of the seed box: a full turn per revolute coordinate, the joint limits
    per prismatic one (the current value ± 1 m where the limits are not finite)."""
    lo = np.where(revolute, -np.pi, robot.model.lowerPositionLimit[cols])
    hi = np.where(revolute, np.pi, robot.model.upperPositionLimit[cols])
    bad = ~(np.isfinite(lo) & np.isfinite(hi)) | (hi - lo > 1e3)
    lo = np.where(bad, s[cols] - 1.0, lo)
    hi = np.where(bad, s[cols] + 1.0, hi)
    return lo, hi


def halton(n: int, dim: int) -> np.ndarray:
    """The first n points (index 1..n) of the Halton sequence in [0, 1)^dim."""
    primes: list[int] = []
    k = 2
    while len(primes) < dim:
        if all(k % p for p in primes):
            primes.append(k)
        k += 1
    out = np.zeros((n, dim))
    for d, base in enumerate(primes):
        for i in range(n):
            f, x, idx = 1.0, 0.0, i + 1
            while idx:
                f /= base
                x += f * (idx % base)
                idx //= base
            out[i, d] = x
    return out


def seeds(robot: ModelData, s: np.ndarray, cols: np.ndarray, revolute: np.ndarray):
    """Seeds of a group: its product grid if small enough, else Halton points (see Budget).
    A generator: nothing is computed unless the given state fails to close."""
    lo, hi = seed_box(robot, s, cols, revolute)
    sizes = np.where(revolute, GRID_REVOLUTE, GRID_PRISMATIC)
    if float(np.prod(sizes.astype(float))) <= MAX_GRID_STARTS:
        grids = []
        for rev, a, b in zip(revolute, lo, hi):
            if rev:
                grids.append(np.linspace(-np.pi, np.pi, GRID_REVOLUTE, endpoint=False)
                             + np.pi / GRID_REVOLUTE)
            else:
                grids.append(np.linspace(a, b, GRID_PRISMATIC))
        yield from itertools.product(*grids)
    else:
        yield from lo + halton(MAX_COUPLED_STARTS, len(cols)) * (hi - lo)
