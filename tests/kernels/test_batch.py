"""Tests of hybrid_pin.kernels.batch: the numpy kernel against Pinocchio and the closures."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import random_u, robot_by_name

from hybrid_pin.assembly import compute_assembly_modes
from hybrid_pin.closures import compute_drift, compute_jacobian, compute_residual
from hybrid_pin.kernels import BatchKernel

#: same quantities by two algorithms in double precision; both assemble to 1e-12 residual,
#: which moves z by ~1e-12 and τ_u by ~1e-12 relative
AGREE_RTOL = 1e-9
KIN_TOL = 1e-12  # [m, -] the same kinematics evaluated twice

ROBOTS = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def assert_forward_matches_pinocchio(robot, bk: BatchKernel, Q: np.ndarray) -> None:
    """Joint placements of the batch forward kinematics equal pin.forwardKinematics."""
    R, o, _ = bk.forward(Q)
    data = robot.model.createData()
    for k, q in enumerate(Q):
        pin.forwardKinematics(robot.model, data, q)
        for j in range(1, robot.model.njoints):
            assert np.abs(data.oMi[j].translation - o[j, k]).max() < KIN_TOL
            assert np.abs(data.oMi[j].rotation - R[j, k]).max() < KIN_TOL


@pytest.mark.parametrize("name", ROBOTS)
def test_batch_kinematics_and_closure_match_pinocchio_and_closures(name):
    robot = robot_by_name(name)
    bk = BatchKernel(robot)
    assert all(c is not None for c, rev in zip(bk.coord_axis, bk.rev) if rev)  # fast path
    rng = np.random.default_rng(4)
    Q = np.array([robot.assemble(random_u(name, rng)) for _ in range(5)])
    dQ = np.array([robot.velocity(s, rng.normal(size=robot.n_u)) for s in Q])
    assert_forward_matches_pinocchio(robot, bk, Q)
    f, blocks, kin = bk.closure(Q)
    modes = bk.modes(kin)
    gamma = bk.drift(Q, dQ)
    jac = np.zeros((len(Q), robot.n_constraints, robot.nq))  # the blocks, scattered
    for k, lp in enumerate(bk.loops):
        for i, (_, iq, _) in enumerate(bk.cyc[k]):
            jac[:, lp.row_slice, iq] = blocks[k][:, :, i]
    for k, q in enumerate(Q):
        assert np.abs(f[k] - compute_residual(robot, q)).max() < KIN_TOL
        # at assembled states the columns outside each loop's cycle are zero in both
        assert np.abs(jac[k] - compute_jacobian(robot, q)).max() < KIN_TOL
        ref = compute_drift(robot, q, dQ[k])
        assert np.abs(gamma[k] - ref).max() <= AGREE_RTOL * max(1.0, np.abs(ref).max())
        assert list(modes[k]) == list(compute_assembly_modes(robot, q).values())


def test_batch_general_axis_rotation_matches_pinocchio():
    """The Rodrigues branch (any axis) on the forging robot, whose axes are all ±e_k and
    otherwise take the coordinate-axis fast path."""
    robot = robot_by_name("forging")
    bk = BatchKernel(robot)
    bk.coord_axis = [None] * bk.nj
    Q = np.random.default_rng(5).uniform(-3.0, 3.0, (4, robot.nq))
    assert_forward_matches_pinocchio(robot, bk, Q)
