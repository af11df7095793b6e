"""The kept stage (hybrid_pin.reduction.stage): the forward derivatives at the state a tracker's
forward dynamics assembled, against central differences of ``forward_dynamics`` (the oracle of
tests/_derivatives.py, which never calls the code under test), and the cases it must not serve.
"""

from __future__ import annotations

import numpy as np
import pytest
from _derivatives import forward_fd, rel_norm, robot_of, state_u

from hybrid_pin.reduction import ReducedDynamics

#: the accuracy target of the derivatives against central differences (as
#: tests/reduction/test_derivatives.py: extrapolated differences, truncation O(h⁴))
FD_TOL = 1e-6
#: arms with point planar, point spatial and 6d closures, the excavator and a loop-free arm
STAGE_ARMS = ("forging", "mixed", "mixed:6d", "excavator", "serial")
#: random states per arm
STATES = 3


@pytest.mark.property
@pytest.mark.parametrize("name", STAGE_ARMS)
def test_kept_stage_matches_central_differences(name):
    robot = robot_of(name)
    dyn = ReducedDynamics(robot)
    rng = np.random.default_rng(sum(map(ord, name)))
    n = dyn.n
    for _ in range(STATES):
        u, du, tau = state_u(name, rng), rng.normal(size=n), 20.0 * rng.normal(size=n)
        stage = dyn.kept_stage()
        tracker = dyn.tracker(u)
        ddu = tracker.forward_dynamics(u, du, tau, keep=stage)
        assert stage.valid and stage.serves(u, du, tau)
        d = dyn.forward_dynamics_derivatives(u, du, tau, stage=stage)
        oracle = forward_fd(dyn, u, du, tau, d.s)
        for got, want in zip((d.dddu_du, d.dddu_ddu, d.dddu_dtau), oracle):
            assert rel_norm(got, want) <= FD_TOL
        ref = dyn.forward_dynamics(*_state(dyn, u, du, d.s), tau)
        assert rel_norm(d.ddu, ref) <= FD_TOL and rel_norm(ddu, ref) <= FD_TOL


def _state(dyn, u, du, s0):
    st = dyn.inverse_dynamics(u, du, np.zeros(u.size), guess=s0)
    return st.s, st.ds


def _forging_arguments(seed: int):
    """The forging robot's dynamics, random (u, u̇, τ_u) of ``seed`` and an empty stage."""
    dyn = ReducedDynamics(robot_of("forging"))
    rng = np.random.default_rng(seed)
    n = dyn.n
    u, du, tau = state_u("forging", rng), rng.normal(size=n), 20.0 * rng.normal(size=n)
    return dyn, u, du, tau, dyn.kept_stage()


@pytest.mark.hostile
def test_a_stage_of_other_arguments_is_not_used():
    """A stage kept at other (u, u̇, τ_u) is ignored: the derivatives are those of the arguments
    given (central differences there), not of the state kept."""
    dyn, u, du, tau, stage = _forging_arguments(7)
    assert not stage.serves(u, du, tau)  # (empty)
    dyn.tracker(u).forward_dynamics(u, du, tau, keep=stage)
    for args in ((u + 1e-3, du, tau), (u, du + 0.1, tau), (u, du, tau + 1.0)):
        assert not stage.serves(*args)
        d = dyn.forward_dynamics_derivatives(*args, stage=stage)
        oracle = forward_fd(dyn, *args, d.s)
        assert rel_norm(d.dddu_du, oracle[0]) <= FD_TOL
        assert rel_norm(d.dddu_ddu, oracle[1]) <= FD_TOL


@pytest.mark.hostile
def test_writing_into_the_returned_acceleration_leaves_the_stage():
    """ü returned by the (unchecked) call is the caller's copy: writing into it changes neither
    the kept ü nor the derivatives there (central differences at the arguments)."""
    dyn, u, du, tau, stage = _forging_arguments(11)
    ddu = dyn.tracker(u).forward_dynamics(u, du, tau, keep=stage)
    ddu[:] = np.nan
    assert stage.serves(u, du, tau) and np.isfinite(stage.ddu).all()
    d = dyn.forward_dynamics_derivatives(u, du, tau, stage=stage)
    oracle = forward_fd(dyn, u, du, tau, d.s)
    ref = dyn.forward_dynamics(*_state(dyn, u, du, d.s), tau)
    assert rel_norm(d.ddu, ref) <= FD_TOL and rel_norm(d.dddu_du, oracle[0]) <= FD_TOL
