"""Whether a continued motion's warm step stayed on its branch (the continuity test).

A warm step from a closed state s_a (at u_a) to u_b closes the loops at some s_b; on the
motion's branch the secant s_b - s_a agrees with the first-order motion R Δu at both ends (R
the velocity map, Δu = u_b - u_a) up to O(Δu²). Where the loops have several solutions with the
same assembly modes (coupled loops: the per-loop labels do not tell them apart, and the det-sign
monitor serves only 2x2 blocks), a step past a fold lands on another solution, and the labels
see nothing. :func:`branch_jump` is that test on the dependent coordinates: a jump when the
secant differs from the first-order motion at either end by more than :data:`JUMP_RATIO` of
the motion. On a curved branch the difference is ½ |z''| Δu² at each end, a fraction
~|z''| Δu / (2 |z'|) of the motion that halves with the step; after a jump it stays O(1)
however short the step. So the stepper, where the test fails, sub-steps (halving Δu from the
previous state, each half tested again): a curved branch passes after a halving or two, and
the sub-stepped state is the motion's continuation; a jump that survives
:data:`MAX_HALVINGS` halvings raises :class:`~hybrid_pin.exceptions.AssemblyModeError` (in the
loop's own mode: "left the motion's branch").
"""

from __future__ import annotations

import numpy as np

from hybrid_pin.model_data import ModelData
from hybrid_pin.tolerances import STATE_TOL

__all__ = ["JUMP_RATIO", "MAX_HALVINGS", "branch_jump"]

#: a step jumped when its secant differs from the first-order motion at an end by more than
#: this fraction of the motion (a smooth branch's difference is ~|z''| Δu / (2 |z'|) of it)
JUMP_RATIO = 0.5
#: sub-steps: a jump that persists after this many halvings of the step is a fold or dead
#: centre of the loops between the samples (2⁻⁸ of the step)
MAX_HALVINGS = 8


def branch_jump(robot: ModelData, s_a: np.ndarray, s_b: np.ndarray, du: np.ndarray,
                lin_a: np.ndarray, lin_b: np.ndarray, ratio: float = JUMP_RATIO
                ) -> tuple[str, float] | None:
    """(loop, size) when the step s_a → s_b (Δu = du) left the branch, else None: the secant
    of the dependent coordinates against their first-order motions at both ends.

    Args:
        robot: the model (its loops' own dependent coordinates name the loop).
        s_a, s_b: (nq,) the closed states before and after the step.
        du: (n,) u_b - u_a.
        lin_a, lin_b: (n_z,) the first-order motions (dz/du) Δu at s_a and s_b (order of
            ``robot.z_idx``).
        ratio: the fraction of the motion a jump exceeds (:data:`JUMP_RATIO`; ``check``'s
            walk, :mod:`hybrid_pin.assembly.dead_centres`, takes a tighter one).

    Returns (the loop whose own z deviate most, in norm; the deviation [rad or m]) or None.
    """
    z = np.asarray(robot.z_idx)
    dz = s_b[z] - s_a[z]
    dev = np.maximum(np.abs(dz - lin_a), np.abs(dz - lin_b))
    scale = max(float(np.linalg.norm(lin_a)), float(np.linalg.norm(lin_b)),
                float(np.linalg.norm(du)))
    size = float(np.linalg.norm(dev))
    if not size > ratio * scale + STATE_TOL:
        return None
    col = {int(q): k for k, q in enumerate(z)}
    worst = max(robot.loops, key=lambda lp: float(np.linalg.norm(
        [dev[col[int(q)]] for q in lp.own_z if int(q) in col] or [0.0])))
    return worst.name, size
