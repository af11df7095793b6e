"""The load chart's start pose: where its inverse kinematics starts and its plane is taken.

The chart starts at the middle of each actuated joint's limits (its held joints at their
values). A designer's arm need not close there: a cylinder whose mid-stroke lies beyond the
stroke its loop can close at (``check`` prints each cylinder's closable range) has no pose at
the middle. :func:`start_pose` then tries the free joints at other fractions of their ranges,
nearest the middle first, and keeps the first pose that assembles; a bounded number of cold
assemblies (:data:`START_FRACTIONS` per free joint, fewer of them on an arm with more than 3
free joints: at most :data:`MAX_START_TRIES` poses).
Where none closes, the error says it is the chart's start pose, the poses tried and the first
loop's error, instead of a bare closure error of a pose the user never asked for.
"""

from __future__ import annotations

import itertools
from collections.abc import Mapping

import numpy as np

from hybrid_pin.exceptions import LoopClosureError
from hybrid_pin.robot import HybridRobot
from hybrid_pin.workspace import UNREACHABLE_ERRORS

__all__ = ["START_FRACTIONS", "MAX_START_TRIES", "start_pose"]

#: the fractions of each free joint's range tried for the start pose, the middle first
START_FRACTIONS = (0.5, 0.3, 0.7, 0.1, 0.9, 0.02, 0.98)
#: most start poses tried (cold assemblies, ~ms each): 7 fractions of up to 3 free joints
MAX_START_TRIES = 343


def start_pose(robot: HybridRobot, fixed: Mapping[str, float]) -> tuple[np.ndarray, np.ndarray]:
    """(u, s) of the chart's start: u at the middle of each actuated joint's limits (0 where a
    limit is infinite; ``fixed`` joints at their values), or, where that does not close, the
    first pose of :data:`START_FRACTIONS` of the free joints' ranges that does (nearest the
    middle first).

    Raises:
        LoopClosureError: no pose tried closes (the middle pose's error, saying it is the
            chart's start pose and what was tried); AssemblyModeError or
            SingularConfigurationError where that was the middle pose's error.
    """
    model = robot.model
    lo, hi = model.lowerPositionLimit[robot.u_idx], model.upperPositionLimit[robot.u_idx]
    finite = np.isfinite(lo) & np.isfinite(hi)
    u0 = np.where(finite, 0.5 * (lo + hi), 0.0)
    for k, name in enumerate(robot.u_names):
        if name in fixed:
            u0[k] = fixed[name]
    varied = [k for k, name in enumerate(robot.u_names) if name not in fixed and finite[k]]
    # (as many of the fractions as keep their product within MAX_START_TRIES: all 7 for up to
    # 3 free joints; never the 7^n product of a long arm, built and sorted for nothing)
    k = len(START_FRACTIONS)
    while k > 1 and k ** len(varied) > MAX_START_TRIES:
        k -= 1
    combos = sorted(itertools.product(START_FRACTIONS[:k], repeat=len(varied)),
                    key=lambda fr: (sum(abs(f - 0.5) for f in fr), fr))
    first: Exception | None = None
    for fr in combos:
        u = u0.copy()
        for k, f in zip(varied, fr):
            u[k] = lo[k] + f * (hi[k] - lo[k])
        try:
            return u, robot.assemble(u)
        except UNREACHABLE_ERRORS as exc:
            first = first or exc
    free = [robot.u_names[k] for k in varied]
    where = (f"the load chart's start pose: no pose of the free joints {free} at the fractions "
             f"{list(START_FRACTIONS[:k])} of their ranges closes ({len(combos)} tried, held "
             f"{dict(fixed)}); this is the first, at the middle of the ranges")
    if isinstance(first, LoopClosureError):
        raise LoopClosureError(first.loop, first.residual, first.u, first.closable_range,
                               where) from first
    assert first is not None  # (at least the middle pose was tried)
    raise first
