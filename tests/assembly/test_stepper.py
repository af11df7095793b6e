"""Tests of hybrid_pin.assembly.stepper: which start the warm step takes for a guess.

A guess with the bits of the previous state (a controller passing back the state of its last
call) gets the predictor of that state, as no guess does; any other guess is a fresh start
(a Newton from it). Oracles: a spy on the stepper's compiled step (its start argument) and the
minimal-form oracle (tests/_minimal_oracle.py: rnea and the closure oracle's R, Ṙu̇).

Tolerance: dynamics along a motion 1e-9 relative (as tests/reduction/test_fast.py: the same
quantities by two evaluations whose Newton iterates stop at different round-off).
"""

from __future__ import annotations

import _minimal_oracle as minimal
import numpy as np
import pytest
from _arms import forging, rel

from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

DYN_TOL = 1e-9


def _starts(monkeypatch, stepper) -> list[bool]:
    """A list that gets, for each compiled step of ``stepper``, whether it started from the
    predictor of the previous state (start None)."""
    seen: list[bool] = []
    inner = stepper._compiled_step

    def spy(ck, u, start, *args):
        seen.append(start is None)
        return inner(ck, u, start, *args)

    monkeypatch.setattr(stepper, "_compiled_step", spy)
    return seen


@pytest.mark.parametrize("offset", [0.0, 1e-9])
def test_a_guess_with_the_previous_states_bits_takes_the_predictor(monkeypatch, offset):
    """Along the Fig. 10 motion, guess = a copy of the previous call's s takes the predictor
    (like no guess); the same guess moved by 1e-9 rad in one z coordinate is a fresh start.
    Both give the oracle's τ_u and lifted state."""
    robot = forging().copy()
    rd = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(12) * 1e-3)
    prev = rd.inverse_dynamics(U[0], dU[0], ddU[0]).s
    seen = _starts(monkeypatch, rd.engine.stepper)
    z0 = robot.z_idx[0]
    for k in range(1, U.shape[0]):
        guess = prev.copy()
        guess[z0] += offset
        a = rd.inverse_dynamics(U[k], dU[k], ddU[k], guess=guess)
        minimal.check_assembled(robot, a.s, U[k])
        want = minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])
        for x, y in zip((a.tau_u, a.ds, a.dds), want):
            assert rel(x, y) < DYN_TOL
        prev = a.s
    assert seen == [offset == 0.0] * (U.shape[0] - 1)
