"""Tests of hybrid_pin.kernels.compiled_calls' packed arguments (pack_model, stepper_arrays):
the compiled step takes the model's seven arrays in two flat buffers and the stepper's three
in one, so each array the Python side holds must be a C-contiguous view of its buffer with the
values it was built from (a copy would leave the compiled step reading stale signs or
kinematics). Oracles: the arrays given to pack_model, numpy's own memory sharing, and
Pinocchio's f and J (the stacked kernel's) at an assembled state of the forging robot.

Tolerance: J against Pinocchio's frame Jacobians 1e-12 (as tests/kernels/test_compiled.py).
"""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging

from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.kernels.compiled_calls import pack_model, st_size, stepper_arrays
from hybrid_pin.paper import paper_input

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

JAC_TOL = 1e-12


def test_pack_model_views_hold_the_given_arrays():
    """Each of the eight arrays comes back equal to the one given, C-contiguous, and a view of
    ib (the int arrays) or fb (the float ones): a write through it is seen in the buffer."""
    rng = np.random.default_rng(7)
    nj, m, nq = 5, 2, 7
    ints = [rng.integers(0, 9, size=shape) for shape in ((nj, 3), (m, 14), (nq,), (2, 9))]
    floats = [rng.standard_normal(shape) for shape in ((nj, 15), (m, 60), (2, m), (nj, 27))]
    ji, li, ix, bl = ints
    jf, lf, sg, kw = floats
    ib, fb, *views = pack_model(ji, jf, li, lf, ix, sg, kw, bl)
    assert ib.dtype == np.int64 and fb.dtype == np.float64
    for got, want, buf in zip(views, (ji, jf, li, lf, ix, sg, kw, bl),
                              (ib, fb, ib, fb, ib, fb, fb, ib), strict=True):
        assert got.shape == want.shape and np.array_equal(got, want)
        assert got.flags.c_contiguous and np.shares_memory(got, buf)
    views[5][1, 0] = 42.0  # sg, written in place by sync_signs
    assert 42.0 in fb


def test_stepper_arrays_are_views_of_one_work_array():
    """st, pred and hmap: zeros of their shapes, C-contiguous, disjoint views of work."""
    nq, n, nc = 12, 4, 8
    work, st, pred, hmap = stepper_arrays(nq, n, nc)
    assert (st.shape, pred.shape, hmap.shape) == ((st_size(n),), (nq, n + 2), (nq, nc))
    assert work.size == st.size + pred.size + hmap.size and not work.any()
    for a in (st, pred, hmap):
        assert a.flags.c_contiguous and np.shares_memory(a, work)
    pred[-1, -1], hmap[0, 0] = 1.0, 2.0
    assert work[st.size + pred.size - 1] == 1.0 and work[st.size + pred.size] == 2.0


def test_the_compiled_kernel_reads_its_packed_arrays():
    """The forging robot's compiled kernel: its arrays are views of its ib, fb, and f and J
    evaluated through them at an assembled state are Pinocchio's (the stacked kernel's)."""
    robot = forging().copy()
    s = robot.assemble(paper_input(np.array([0.0]))[0][0])
    kern = stacked_kernel(robot)
    ck = kern.compiled
    assert ck is not None
    for a, buf in ((ck.ji, ck.ib), (ck.li, ck.ib), (ck.ix, ck.ib), (ck.jf, ck.fb),
                   (ck.lf, ck.fb), (ck.sg, ck.fb), (ck.kw, ck.fb)):
        assert np.shares_memory(a, buf)
    f, jac = np.zeros(kern.nc), np.zeros((kern.nc, kern.nv))
    ck.rows(s, f, jac)
    f_ref, jac_ref = kern.evaluate(s)
    assert np.abs(f).max() < JAC_TOL and np.abs(jac - jac_ref).max() < JAC_TOL
    assert np.abs(f_ref).max() < JAC_TOL
