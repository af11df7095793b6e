"""Tests of hybrid_pin.kernels.at_state: the closure kinematics at a caller's state.

Oracle: tests/_closure_oracle.py (Pinocchio's placements, frame Jacobians and classical
accelerations loop by loop, numpy's inverse of J_z for R and H), on the closure engine. Bad
states: the typed errors naming the loop.
"""

from __future__ import annotations

import _closure_oracle as oracle
import numpy as np
import pytest
from _arms import rel
from _derivatives import robot_of, state_u

from hybrid_pin.exceptions import (
    IncompatibleVelocityError,
    NotAssembledError,
    SingularConfigurationError,
)
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.at_state import (
    state_acceleration,
    state_drift,
    state_rows,
    state_velocity,
    state_velocity_maps,
)

#: f, J, γ: the same Pinocchio quantities, the compiled or stacked form (round-off)
EXACT_TOL = 1e-12
#: R, H, ṡ, s̈: one inverse of [J; S_u] against numpy's inverse of J_z (round-off x cond J_z)
MAPS_TOL = 1e-10
ARMS = ("forging", "excavator", "A", "D", "mixed:6d", "bennett", "bipod", "chain2")


def _check_against_oracle(robot, s: np.ndarray, rng: np.random.Generator) -> None:
    f, jac = state_rows(robot, s)
    assert rel(f, oracle.residual(robot, s)) <= EXACT_TOL
    assert rel(jac, oracle.jacobian(robot, s)) <= EXACT_TOL
    r_map, h_map = state_velocity_maps(robot, s)
    r_ref, h_ref = oracle.velocity_maps(robot, s)
    assert rel(r_map, r_ref) <= MAPS_TOL and rel(h_map, h_ref) <= MAPS_TOL
    du, ddu = rng.normal(size=robot.n_u), rng.normal(size=robot.n_u)
    ds = state_velocity(robot, s, du, assembled=True)
    assert rel(ds, r_ref @ du) <= MAPS_TOL
    assert rel(state_drift(robot, s, ds), oracle.drift(robot, s, ds)) <= EXACT_TOL
    dds = state_acceleration(robot, s, ds, ddu, assembled=True, velocity=True)
    assert rel(dds, oracle.acceleration(robot, s, ds, ddu)) <= MAPS_TOL


@pytest.mark.parametrize("name", ARMS)
def test_quantities_match_the_pinocchio_oracle(name):
    robot = robot_of(name)
    rng = np.random.default_rng(7)
    for _ in range(2):
        _check_against_oracle(robot, robot.assemble(state_u(name, rng)), rng)
    s_off = robot.assemble(state_u(name, rng)) + 1e-3  # f and J away from closure too
    assert rel(state_rows(robot, s_off)[0], oracle.residual(robot, s_off)) <= EXACT_TOL
    assert rel(state_rows(robot, s_off)[1], oracle.jacobian(robot, s_off)) <= EXACT_TOL


@pytest.mark.hostile
def test_open_state_and_incompatible_velocity_name_the_loop():
    robot = robot_of("forging")
    rng = np.random.default_rng(9)
    s = robot.assemble(state_u("forging", rng))
    s_open = s.copy()
    s_open[robot.z_idx[0]] += 1e-3
    name = robot.loop_at_row(int(np.argmax(np.abs(oracle.residual(robot, s_open))))).name
    with pytest.raises(NotAssembledError, match=name):
        state_velocity(robot, s_open, np.zeros(robot.n_u), assembled=True)
    ds = np.zeros(robot.nq)
    ds[robot.z_idx[0]] = 1.0  # ż alone: J ṡ ≠ 0
    with pytest.raises(IncompatibleVelocityError):
        state_acceleration(robot, s, ds, np.zeros(robot.n_u), assembled=True, velocity=True)


def test_caller_state_is_not_kept():
    """The kernel keeps no reference to the caller's s (later edits of it are not read)."""
    robot = robot_of("forging")
    s = robot.assemble(state_u("forging", np.random.default_rng(10)))
    state_rows(robot, s)
    ck = stacked_kernel(robot).compiled
    assert ck is None or ck.last_s is None


@pytest.mark.hostile
def test_dead_centre_names_the_loop():
    """Arm B at s = 0 (q2 = 0, ż pinned by nothing: the parallelogram flat, f = 0 there): the
    closed-form σ_min of its 2x2 block is below SINGULAR_TOL and the SVD check names it."""
    robot = robot_of("B")
    assert stacked_kernel(robot).monitor and stacked_kernel(robot).compiled is not None
    s = np.zeros(robot.nq)
    assert rel(oracle.residual(robot, s), np.zeros(robot.n_constraints)) <= EXACT_TOL
    with pytest.raises(SingularConfigurationError, match="parallelogram"):
        state_velocity_maps(robot, s)
    with pytest.raises(SingularConfigurationError, match="parallelogram"):
        state_velocity(robot, s, np.ones(robot.n_u), assembled=True)
