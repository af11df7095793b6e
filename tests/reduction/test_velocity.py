"""Tests of hybrid_pin.reduction.velocity: R and Ṙu̇ at one state.

Oracle: a central difference of R u̇ at assembled neighbours."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging
from _closure_oracle import r_map as compute_R
from _dynamics import ALL_NAMES, random_states, reduced_named, rel_err, robot_named

from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_velocity_map_checks_its_inputs():
    """compute_velocity_map takes sequences like the other methods and names a wrong input."""
    robot = forging()
    rd = ReducedDynamics(robot)
    engine = rd.engine  # the hook lives on the package-private engine
    U, dU, ddU = paper_input(np.array([0.5]))
    res = rd.inverse_dynamics(U[0], dU[0], ddU[0])
    engine.compute_velocity_map(res.s, ds=res.ds)
    expected = engine.buffers.R.copy(), engine.buffers.rdot_du.copy()
    engine.compute_velocity_map(res.s.tolist(), ds=res.ds.tolist())
    buf = engine.buffers
    assert np.array_equal(buf.R, expected[0]) and np.array_equal(buf.rdot_du, expected[1])
    with pytest.raises(ValueError, match="ds has shape"):
        engine.compute_velocity_map(res.s, ds=res.ds[:-1])
    with pytest.raises(ValueError, match="s has non-finite"):
        engine.compute_velocity_map(np.full(robot.nq, np.nan), ds=res.ds)


#: central differences of R along ṡ with steps h and 2h (h = FD_STEP) and one Richardson
#: step: truncation ~h⁴ (the plain h-difference leaves h²|∂³R| ≈ 3e-6 on fast forging
#: states) and assembly noise <= ASSEMBLY_TOL / h ≈ 1e-8 (in practice round-off: measured
#: ≤ 4.8e-11, forging); relative to max(|Ṙ u̇|, |u̇|²): ~100x
FD_REL_TOL = 5e-9
FD_STEP = 1e-4


def _central_rdot(rob, u: np.ndarray, du: np.ndarray, s: np.ndarray, h: float) -> np.ndarray:
    """(R(s(u + h u̇)) - R(s(u - h u̇))) u̇ / 2h at assembled neighbours of s."""
    s_plus, s_minus = rob.assemble(u + h * du, s), rob.assemble(u - h * du, s)
    return (compute_R(rob, s_plus) @ du - compute_R(rob, s_minus) @ du) / (2 * h)


@pytest.mark.parametrize("name", ALL_NAMES)
def test_rdot_du_matches_central_difference(name: str) -> None:
    """Ṙu̇ of compute_terms against a central difference of R u̇ (the oracle's R at
    assembled neighbours)."""
    rob, rd = robot_named(name), reduced_named(name)
    worst = 0.0
    for u, du, _, s in random_states(name, seed=2):
        terms = rd.compute_terms(s, rob.velocity(s, du))
        fd = (4.0 * _central_rdot(rob, u, du, s, FD_STEP)
              - _central_rdot(rob, u, du, s, 2 * FD_STEP)) / 3.0
        worst = max(worst, rel_err(terms.Rdot_du, fd, floor=float(np.max(du ** 2))))
        if name == "B":   # an exact parallelogram: R is constant, Ṙ u̇ = 0
            assert np.max(np.abs(terms.Rdot_du)) < 1e-12
    print(f"{name}: Ṙu̇ vs central difference rel {worst:.1e}")
    assert worst < FD_REL_TOL


@pytest.mark.hostile
@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_a_closed_orientation_with_an_open_position_is_refused_naming_the_loop():
    """A spatial 4R that is not a Bennett linkage (one side 0.31 m): at the Bennett's angles
    its three angular rows close and its position gap (Pinocchio's placements) is open. The
    dynamics at that state go through the compiled engine's full gap and refuse it, naming
    the loop and the gap."""
    import _closure_oracle as oracle
    from _spatial import bennett_motion

    from hybrid_pin import build_robot, examples, spec_from_dict
    from hybrid_pin.exceptions import NotAssembledError

    desc = examples.bennett_arm()
    desc["loops"][0]["lk2"]["joint"]["origin"]["xyz"] = [-0.31, 0.0, 0.0]
    robot = build_robot(spec_from_dict(desc))
    s, ds, _ = bennett_motion(robot.model, 0.4, 1.0, 0.0, 0.0)
    loop, gap = oracle.full_gap(robot, s)  # (Pinocchio's placements, all components)
    assert loop == "bennett" and gap > 1e-3 and stacked_kernel(robot).compiled is not None
    assert np.abs(oracle.residual(robot, s)).max() < 1e-12  # (the rows alone: closed)
    with pytest.raises(NotAssembledError, match="'bennett'") as err:
        ReducedDynamics(robot).compute_terms(s, ds)
    assert abs(err.value.residual - gap) < 1e-12
