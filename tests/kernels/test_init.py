"""Tests of hybrid_pin.kernels: the robot's closure kernel (one per robot, on the engine).

At assembled states the kernel's f and J (one call of the closure engine), its geometric
assembly modes and σ_min of every loop's diagonal J_z block (the closed form of the det-sign
monitor) against the closure oracle (tests/_closure_oracle.py: Pinocchio's frame placements
and Jacobians), the package's assembly modes and numpy's SVD of the oracle's blocks. The
engine's own numbers on many more arms and states: tests/kernels/test_compiled_math.py."""

from __future__ import annotations

import _closure_oracle as closure_oracle
import numpy as np
import pytest
from _arms import random_u, robot_by_name

from hybrid_pin import kernels
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.kernels import LoopKernel

#: the same kinematics evaluated by two codes in double precision [m, rad, -]: the quantities
#: are O(1) on these ~1 m arms, round-off is ~1e-15
KERNEL_TOL = 1e-12

#: planar point-closure robots (block-triangular J_z, the det-sign monitor)
POINT_ROBOTS = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def reference_sigma(robot, s: np.ndarray) -> np.ndarray:
    """σ_min of every loop's diagonal J_z block (its rows, its own z) of the oracle's J."""
    jz = closure_oracle.jacobian(robot, s)[:, robot.z_idx]
    col = {int(q): i for i, q in enumerate(robot.z_idx)}
    return np.array([np.linalg.svd(jz[lp.row_slice][:, [col[q] for q in lp.own_z]],
                                   compute_uv=False)[-1] for lp in robot.loops])


@pytest.mark.parametrize("name,kind", [(n, "point") for n in POINT_ROBOTS]
                         + [("forging", "6d"), ("B", "6d")])
def test_kernel_evaluates_on_the_engine(name, kind):
    """f and J, the modes and (the 2x2 monitor of point loops) σ_min at assembled states."""
    robot = robot_by_name(name, kind)
    kern = kernels.stacked_kernel(robot)
    assert isinstance(kern, LoopKernel) and kern is robot.kernel  # built once
    rng = np.random.default_rng(11)
    for _ in range(4):
        s = robot.assemble(random_u(name, rng))
        f, jac = kern.evaluate(s)
        assert np.abs(f - closure_oracle.residual(robot, s)).max() < KERNEL_TOL
        assert np.abs(jac - closure_oracle.jacobian(robot, s)).max() < KERNEL_TOL
        assert kern.modes() == list(compute_assembly_modes(robot, s).values())
        ok, sigma = kern.branch_ok(0.0)
        assert ok
        if kind == "point":
            assert abs(sigma - reference_sigma(robot, s).min()) < KERNEL_TOL
