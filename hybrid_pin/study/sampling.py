"""How a study samples its parameters: a full grid, a Latin hypercube or plain random draws.

* ``grid``: the Cartesian product of every parameter's values (a ``range`` needs a ``count``:
  ``count`` evenly spaced values including both ends; a ``values`` list as given); the last
  parameter varies fastest. A distribution has no grid and is refused.
* ``lhs``: ``samples`` candidates; each parameter's unit interval is cut into ``samples``
  strata, each stratum used once (an independent random permutation per parameter), a uniform
  draw inside it, then mapped through the parameter's inverse CDF (a range: uniform over it; a
  list: the stratum's share of the list; normal: ``statistics.NormalDist.inv_cdf``).
* ``random``: ``samples`` independent draws per parameter from the same distributions.

Draws come from ``numpy.random.default_rng(seed)`` (seed 0 unless given), so a study file
gives the same candidates on every machine and run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from hybrid_pin.exceptions import StudyError

__all__ = ["SAMPLING_METHODS", "MAX_CANDIDATES", "Sampling", "sample_values"]

#: the values of ``sampling.method``
SAMPLING_METHODS = ("grid", "lhs", "random")
#: candidates of one study at most (a 10 x 10 x 10 x 10 x 10 grid is 1e5; a million
#: candidates is a cluster's job: split it into studies of this size)
MAX_CANDIDATES = 200_000


@dataclass(frozen=True)
class Sampling:
    """The sampling of a study: ``method``, ``samples`` (lhs/random) and ``seed``."""

    method: str
    samples: int | None
    seed: int

    @staticmethod
    def parse(raw: Any, parameters: Sequence[Any]) -> Sampling:
        """Validate the ``sampling`` mapping of a study against its parameters.

        Raises:
            StudyError: unknown method, missing/bad samples or seed, a grid over a parameter
                without a finite set of values, more than MAX_CANDIDATES candidates.
        """
        if not isinstance(raw, dict):
            raise StudyError("sampling", raw, "a mapping with method: grid, lhs or random")
        unknown = [k for k in raw if k not in ("method", "samples", "seed")]
        if unknown:
            raise StudyError(f"sampling.{str(unknown[0])[:60]}", raw[unknown[0]],
                             "one of the fields ['method', 'samples', 'seed']")
        method = raw.get("method", "grid")
        if not isinstance(method, str) or method not in SAMPLING_METHODS:
            raise StudyError("sampling.method", method, f"one of {list(SAMPLING_METHODS)}")
        seed = raw.get("seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise StudyError("sampling.seed", seed, "a non-negative integer")
        if method == "grid":
            if "samples" in raw:
                raise StudyError("sampling.samples", raw["samples"], "no samples for a grid "
                                 "(its size is the product of the parameters' counts)")
            counts = []
            for i, p in enumerate(parameters):
                n = grid_count(p)
                if n is None:
                    raise StudyError(f"parameters[{i}]", p.name, "a range with a count or a "
                                     "list of values on a grid (a distribution needs "
                                     "sampling lhs or random)")
                counts.append(n)
            if math.prod(counts) > MAX_CANDIDATES:
                raise StudyError("sampling", f"grid of {math.prod(counts)} candidates",
                                 f"at most {MAX_CANDIDATES} candidates")
            return Sampling("grid", None, int(seed))
        samples = raw.get("samples")
        if isinstance(samples, bool) or not isinstance(samples, int) \
                or not 1 <= samples <= MAX_CANDIDATES:
            raise StudyError("sampling.samples", samples, f"an integer in [1, {MAX_CANDIDATES}]")
        return Sampling(method, int(samples), int(seed))


def grid_count(p: Any) -> int | None:
    """Values of parameter ``p`` on a grid (None if it has no finite set)."""
    if p.values is not None:
        return len(p.values)
    return p.count if p.count is not None else None


def _grid_axis(p: Any) -> np.ndarray:
    if p.values is not None:
        return np.asarray(p.values, dtype=float)
    return np.linspace(p.low, p.high, p.count)


def _from_unit(p: Any, u: np.ndarray) -> np.ndarray:
    """Map uniform draws u in [0, 1) through parameter ``p``'s inverse CDF."""
    if p.values is not None:
        vals = np.asarray(p.values, dtype=float)
        return vals[np.minimum((u * len(vals)).astype(int), len(vals) - 1)]
    if p.distribution is not None:
        kind, a, b = p.distribution
        if kind == "normal":
            nd = NormalDist(a, b)
            return np.array([nd.inv_cdf(min(max(x, 1e-12), 1.0 - 1e-12)) for x in u])
        return a + u * (b - a)
    return p.low + u * (p.high - p.low)


def sample_values(sampling: Sampling, parameters: Sequence[Any]) -> np.ndarray:
    """(N, P) parameter values of the candidates, in candidate order."""
    if sampling.method == "grid":
        axes = [_grid_axis(p) for p in parameters]
        mesh = np.meshgrid(*axes, indexing="ij")
        return np.column_stack([m.ravel() for m in mesh])
    n = int(sampling.samples or 0)
    rng = np.random.default_rng(sampling.seed)
    cols = []
    for p in parameters:
        if sampling.method == "lhs":
            u = (rng.permutation(n) + rng.random(n)) / n
        else:
            u = rng.random(n)
        cols.append(_from_unit(p, u))
    return np.column_stack(cols)
