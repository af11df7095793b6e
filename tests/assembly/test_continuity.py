"""A continued motion does not jump to another solution of coupled loops (the continuity test).

The coupled bipod (two cylinders sharing the boom, ``examples.coupled_arm``) has a fold near
s_lift ≈ 0.494 m at s_reach = 0.35 m: past it the pair closes only on other solutions with the
same assembly modes, so the per-loop labels do not see a warm step that lands there. Oracles:
the closure residual of every returned state by Pinocchio's placements
(tests/_closure_oracle.py), and the dependent coordinates' steps against the first-order motion
R Δu with R from the closure oracle's own Jacobians (numpy's solve), not the package's.
"""

from __future__ import annotations

import numpy as np
import pytest
from _closure_oracle import r_map, residual

from hybrid_pin import build_robot, examples, spec_from_dict
from hybrid_pin.exceptions import AssemblyModeError

#: every returned state closes as an assembled one [m]
CLOSED_TOL = 1e-9
#: a continuous 41-sample motion: each z step within this fraction of its first-order motion
#: plus the curvature's share (0.2 at these 4 mm steps; a jump is ~1.7 rad, 70x the step)
STEP_RATIO = 0.2


@pytest.fixture(scope="module")
def bipod():
    return build_robot(spec_from_dict(examples.coupled_arm()))


def _motion(end: float) -> np.ndarray:
    U = np.zeros((41, 3))
    U[:, 1], U[:, 2] = np.linspace(0.35, end, 41), 0.35
    return U


def test_a_motion_before_the_fold_is_continuous(bipod):
    U = _motion(0.49)
    S = bipod.assemble_trajectory(U)
    z = np.asarray(bipod.z_idx)
    for k in range(1, len(U)):
        assert np.abs(residual(bipod, S[k])).max() < CLOSED_TOL
        lin = r_map(bipod, S[k - 1])[z] @ (U[k] - U[k - 1])
        step = S[k, z] - S[k - 1, z]
        assert np.linalg.norm(step - lin) <= STEP_RATIO * np.linalg.norm(lin) + 1e-9, k


@pytest.mark.hostile
def test_a_motion_past_the_fold_is_refused_not_jumped(bipod):
    """Before the continuity test this returned states 1.68 rad apart (samples 38-39), both
    in the declared modes, without an error."""
    with pytest.raises(AssemblyModeError, match="dead centre") as info:
        bipod.assemble_trajectory(_motion(0.5012))
    assert info.value.loop in {lp.name for lp in bipod.loops}
