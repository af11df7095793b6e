"""Tests of hybrid_pin.kernels.compiled_linalg: the compiled log of a rotation and inverse.

Oracles: ``pin.exp3`` (the log inverts Pinocchio's exponential), ``pin.log3`` away from π
(near π Pinocchio's own log loses digits: 3e-11 at 4 mrad from π, measured by the same round
trip) and ``numpy.linalg.inv`` (LAPACK)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

from hybrid_pin.kernels import compiled_linalg as cl
from hybrid_pin.kernels.compiled import compiled_available

#: exp3(log3(R)) = R to round-off (measured < 1e-15)
ROUND_TRIP_TOL = 1e-14
#: the rotation vector agrees with Pinocchio's to round-off of entries of size π where
#: Pinocchio's is accurate (angles below :data:`PIN_ACCURATE`)
LOG_TOL = 1e-12
#: [rad] below this angle pin.log3 round-trips to 1e-15
PIN_ACCURATE = 2.8
#: A⁻¹ of a well-conditioned 6x6 matrix (condition < 1e2) by two eliminations
INV_TOL = 1e-12

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")


def _rotations(rng: np.random.Generator):
    """Random rotations, and rotations by angles near 0, near π and at the branch switch."""
    for _ in range(200):
        yield pin.exp3(rng.uniform(-np.pi, np.pi, 3))
    for angle in (0.0, 1e-12, 1e-9, 1e-5, 9.99e-5, 1e-4, 2.0, np.arccos(-0.99) - 1e-9,
                  np.arccos(-0.99) + 1e-9, 3.0, np.pi - 1e-6, np.pi - 1e-9):
        axis = rng.normal(size=3)
        yield pin.exp3(angle * axis / np.linalg.norm(axis))


@pytest.mark.property
def test_log3_equals_pinocchio():
    rng = np.random.default_rng(11)
    out = np.empty(3)
    for rot in _rotations(rng):
        cl.log3(np.ascontiguousarray(rot), out)
        assert np.linalg.norm(out) <= np.pi + 1e-15
        np.testing.assert_allclose(pin.exp3(out), rot, rtol=0.0, atol=ROUND_TRIP_TOL)
        if np.linalg.norm(out) < PIN_ACCURATE:
            np.testing.assert_allclose(out, pin.log3(rot), rtol=0.0, atol=LOG_TOL)


@pytest.mark.property
def test_block_solve_equals_lapack_and_refuses_a_singular_block():
    """J_z⁻¹ rhs by block forward substitution against numpy's dense solve, on random block
    lower-triangular J_z (blocks of 2, 3 and 1 z, each group reading some z of the groups
    before: its ``others``), rows and columns scattered in J as a model lays them out."""
    rng = np.random.default_rng(5)
    sizes, nv = (2, 3, 1), 9
    nc = sum(sizes)
    zcols = np.array([7, 1, 4, 0, 8, 2])  # (configuration columns of the z, in group order)
    for _ in range(20):
        jac = np.zeros((nc, nv))
        jac[:, [3, 5, 6]] = rng.uniform(-1.0, 1.0, (nc, 3))  # (the u columns)
        bl = np.full((3, 3 + 2 * 3 + 5), -1, dtype=np.int64)
        r0, done = 0, []
        for g, size in enumerate(sizes):
            rows, cols = list(range(r0, r0 + size)), list(zcols[r0:r0 + size])
            block = np.eye(size) * 3.0 + rng.uniform(-1.0, 1.0, (size, size))
            jac[np.ix_(rows, cols)] = block
            others = [q for q in done if rng.uniform() < 0.7]
            jac[np.ix_(rows, others)] = rng.uniform(-1.0, 1.0, (size, len(others)))
            bl[g, :3] = size, len(others), 3
            bl[g, 3:3 + size], bl[g, 6:6 + size] = rows, cols
            bl[g, 9:9 + len(others)] = others
            done += cols
            r0 += size
        rhs = rng.uniform(-1.0, 1.0, (nc, 4))
        out = np.full((nv, 4), np.nan)
        assert cl.block_solve(bl, jac, rhs, out)
        np.testing.assert_allclose(out[zcols], np.linalg.solve(jac[:, zcols], rhs), rtol=0.0,
                                   atol=INV_TOL)
    jac[:, zcols[3]] = 0.0  # (an exact zero pivot in the second block: the test is exact)
    assert not cl.block_solve(bl, jac, rhs, out)
