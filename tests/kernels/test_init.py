"""Tests of hybrid_pin.kernels: the stacked kernel through the Kernel interface.

The stacked Pinocchio kernel evaluates, at assembled states (ṡ = R u̇), the closure residual,
the Jacobian rows, the drift γ = J̇ṡ, the assembly modes and σ_min of every loop's diagonal J_z
block; the references are the per-loop functions of :mod:`hybrid_pin.closures` (σ_min: the last
singular value of the block of its J, by SVD). The compiled N-state walk is tested in
tests/kernels/test_compiled_batch.py."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import random_u, robot_by_name

from hybrid_pin import kernels
from hybrid_pin.closures import compute_assembly_modes, compute_drift, compute_jacobian, compute_residual
from hybrid_pin.kernels import LoopKernel

#: the same kinematics evaluated by two codes in double precision [m, rad, m/s², -]: the
#: quantities are O(1) on these ~1 m arms, round-off is ~1e-15
KERNEL_TOL = 1e-12

#: planar point-closure robots (block-triangular J_z)
POINT_ROBOTS = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def states(name: str, n: int = 4, seed: int = 11):
    robot = robot_by_name(name)
    rng = np.random.default_rng(seed)
    S = np.array([robot.assemble(random_u(name, rng)) for _ in range(n)])
    dS = np.array([robot.velocity(s, rng.normal(size=robot.n_u)) for s in S])
    return robot, S, dS


def reference_sigma(robot, s: np.ndarray) -> np.ndarray:
    """σ_min of every loop's diagonal J_z block (its rows, its own z) from closures' J."""
    jz = compute_jacobian(robot, s)[:, robot.z_idx]
    col = {int(q): i for i, q in enumerate(robot.z_idx)}
    return np.array([np.linalg.svd(jz[lp.row_slice][:, [col[q] for q in lp.own_z]],
                                   compute_uv=False)[-1] for lp in robot.loops])


def check_kernel(kern: kernels.Kernel, robot, S: np.ndarray, dS: np.ndarray) -> None:
    f, jac = kern.closure_rows(S)
    gamma = kern.closure_drift(S, dS)
    modes = kern.assembly_modes(S)
    sigma = kern.block_sigma_min(S)
    for k, s in enumerate(S):
        assert np.abs(f[k] - compute_residual(robot, s)).max() < KERNEL_TOL
        assert np.abs(jac[k] - compute_jacobian(robot, s)).max() < KERNEL_TOL
        ref = compute_drift(robot, s, dS[k])
        assert np.abs(gamma[k] - ref).max() <= KERNEL_TOL * max(1.0, np.abs(ref).max())
        assert list(modes[k]) == list(compute_assembly_modes(robot, s).values())
        assert np.abs(sigma[k] - reference_sigma(robot, s)).max() < KERNEL_TOL


@pytest.mark.parametrize("name", POINT_ROBOTS)
def test_stacked_kernel_matches_closures(name):
    robot, S, dS = states(name)
    stacked = kernels.stacked_kernel(robot)
    assert isinstance(stacked, LoopKernel) and stacked is robot.kernel  # built once
    check_kernel(stacked, robot, S, dS)


@pytest.mark.parametrize("name,kind", [("forging", "6d"), ("B", "6d")])
def test_stacked_kernel_matches_closures_on_6d_welds(name, kind):
    robot = robot_by_name(name, kind)
    rng = np.random.default_rng(12)
    S = np.array([robot.assemble(random_u(name, rng)) for _ in range(3)])
    dS = np.array([robot.velocity(s, rng.normal(size=robot.n_u)) for s in S])
    check_kernel(kernels.stacked_kernel(robot), robot, S, dS)


@pytest.mark.parametrize("name", POINT_ROBOTS)
def test_stacked_kernel_matches_closures_away_from_closure(name):
    """The residual at states that do not close (assembled z plus 0.05 rad/m of noise): at a
    closed state f ≈ 0 whatever its sign, so only here is the sign checked. (J is compared at
    closed states only: away from closure the rows of J are a convention of each code — the
    closure frame's Jacobian, not the derivative of f.)"""
    robot, S, _ = states(name, n=3, seed=13)
    rng = np.random.default_rng(14)
    S = S.copy()
    S[:, robot.z_idx] += rng.normal(scale=0.05, size=(len(S), len(robot.z_idx)))
    f, _ = kernels.stacked_kernel(robot).closure_rows(S)
    for k, s in enumerate(S):
        ref = compute_residual(robot, s)
        assert np.abs(ref).max() > 1e-3  # really open
        assert np.abs(f[k] - ref).max() < KERNEL_TOL
