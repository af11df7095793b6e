"""The per-state fast path (issue 13): warm assembly, ReducedDynamics per state, trackers.

Oracles: the robust solver (solve_assembly with quick=False, from the neutral pose) and
Pinocchio's constraintDynamics; the mirror branch is built by the robust solver from the
description with the loop's assembly mode flipped. No timing is asserted.
"""

from __future__ import annotations

import dataclasses
import functools

import numpy as np
import pytest
from _arms import kkt_dynamics, rel

from hybrid_pin.assembly import solve_assembly
from hybrid_pin.exceptions import AssemblyModeError, LoopClosureError
from hybrid_pin.paper import load_forging, paper_input
from hybrid_pin.reduction import ReducedDynamics

#: fast and robust paths close the same loops to round-off (measured ≤ 1e-15 in s) and then
#: run the same algebra: relative agreement of τ_u, ü (the issue's acceptance bound)
REL_TOL = 1e-9
#: constraintDynamics is a different (regularized, mu = 1e-12) algorithm: as test_reduction
CD_REL_TOL = 3e-10
#: Fig. 10 samples at 1 kHz checked one by one
N_TICKS = 200


@functools.cache
def forging():
    robot = load_forging()
    return robot, ReducedDynamics(robot)


def test_warm_inverse_dynamics_matches_robust_path_along_fig10() -> None:
    robot, rd = forging()
    ref = ReducedDynamics(robot.copy())
    ctrl = rd.tracker(paper_input(0.0)[0])
    worst_s = worst_tau = worst_fd = 0.0
    for k in range(N_TICKS):
        u, du, ddu = paper_input(1e-3 * k)
        fast = ctrl.inverse_dynamics(u, du, ddu)
        s_ref = solve_assembly(ref.robot, u, quick=False).s
        slow = ref.inverse_dynamics(u, du, ddu, guess=s_ref)
        worst_s = max(worst_s, float(np.max(np.abs(fast.s - s_ref))))
        worst_tau = max(worst_tau, rel(fast.tau_u, slow.tau_u))
        worst_fd = max(worst_fd, rel(ctrl.forward_dynamics(u, du, fast.tau_u), ddu))
    print(f"fast vs robust: |s| {worst_s:.1e}, tau rel {worst_tau:.1e}, FD(ID) rel {worst_fd:.1e},"
          f" fallbacks {ctrl.fallbacks}")
    assert worst_s < 1e-12 and worst_tau < REL_TOL and worst_fd < REL_TOL
    assert ctrl.fallbacks <= 1  # only the cold first state


def test_fast_forward_dynamics_matches_constraint_dynamics() -> None:
    robot, rd = forging()
    ctrl = rd.tracker(paper_input(2.0)[0])
    rng = np.random.default_rng(13)
    worst = 0.0
    for k in range(50):
        u, du, _ = paper_input(2.0 + 0.01 * k)
        tau_u = rng.normal(scale=50.0, size=robot.n_u)
        ddu = ctrl.forward_dynamics(u, du, tau_u)
        s = ctrl.s
        ds = robot.velocity(s, du)
        tau = np.zeros(robot.nq)
        tau[robot.u_idx] = tau_u
        dds = kkt_dynamics(robot, s, ds, tau)[0]
        worst = max(worst, rel(ddu, dds[robot.u_idx]))
    print(f"tracker FD vs constraintDynamics: rel {worst:.1e}")
    assert worst < CD_REL_TOL


def mirror_state(robot, u: np.ndarray, loop: str) -> np.ndarray:
    """A closed state for u with ``loop`` in the other assembly mode (robust solver on a copy
    of the model whose description asks for that mode)."""
    other = robot.copy()
    lps = tuple(dataclasses.replace(lp, assembly_mode=-lp.assembly_mode) if lp.name == loop
                else lp for lp in other.loops)
    other.loops = lps
    other.assembly_blocks = tuple(
        (tuple(next(m for m in lps if m.name == lp.name) for lp in grp), cols)
        for grp, cols in other.assembly_blocks)
    return solve_assembly(other, u, quick=False).s


@pytest.mark.parametrize("loop_index", [0, 2])
def test_warm_start_from_the_mirror_branch_gives_the_wanted_branch(loop_index: int) -> None:
    robot, rd = forging()
    u, du, ddu = paper_input(3.0)
    loop = robot.loops[loop_index].name
    try:
        s_mirror = mirror_state(robot, u, loop)
    except (AssemblyModeError, LoopClosureError):
        pytest.skip(f"loop {loop} does not close in its mirror branch at this u")
    s_ref = solve_assembly(robot, u, quick=False).s
    assert np.max(np.abs(s_mirror - s_ref)) > 1e-3  # really the other branch
    for make in (lambda: robot.assemble(u, guess=s_mirror),
                 lambda: rd.inverse_dynamics(u, du, ddu, guess=s_mirror).s):
        s = make()
        assert np.max(np.abs(s - s_ref)) < 1e-12, "the mirror solution came back"


def test_warm_start_beyond_a_newton_basin() -> None:
    """A guess 1.5 rad off on every z (far outside the quick Newton's basin) still gives the
    wanted branch (through the robust fallback), never the mirror."""
    robot, rd = forging()
    u, du, ddu = paper_input(5.0)
    s_ref = solve_assembly(robot, u, quick=False).s
    far = s_ref.copy()
    far[robot.z_idx] += 1.5
    s = rd.inverse_dynamics(u, du, ddu, guess=far).s
    wrap = np.angle(np.exp(1j * (s - s_ref)))
    assert np.max(np.abs(wrap)) < 1e-12


def test_near_dead_centre_fast_equals_robust() -> None:
    """A state near (not at) a dead centre: the fast path (or its fallback) agrees with the
    robust path, or both raise the same typed error."""
    robot, rd = forging()
    ref = ReducedDynamics(robot.copy())
    u0, du, ddu = paper_input(1.0)
    # push the elbow stroke towards the end of its closable range (σ_min falls)
    u = u0.copy()
    worst = 0.0
    ctrl = rd.tracker(u)
    for stroke in np.linspace(u0[2], u0[2] + 0.3, 30):
        u[2] = stroke
        try:
            fast = ctrl.inverse_dynamics(u, du, ddu).tau_u
        except Exception as exc_fast:  # noqa: BLE001 (compared with the robust path's)
            with pytest.raises(type(exc_fast)):
                ref.inverse_dynamics(u, du, ddu, guess=solve_assembly(ref.robot, u,
                                                                    quick=False).s,
                                     check_limits=False)
            break
        s_ref = solve_assembly(ref.robot, u, quick=False).s
        # past q22's declared limit (0.29 m) on purpose, towards the dead centre at 0.30 m:
        # a test of the fast solver against the robust one, not of the limit check
        worst = max(worst, rel(fast, ref.inverse_dynamics(u, du, ddu, guess=s_ref,
                                                          check_limits=False).tau_u))
    print(f"towards the stroke limit: tau rel {worst:.1e}")
    assert worst < REL_TOL
