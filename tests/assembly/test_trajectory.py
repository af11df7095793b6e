"""Tests of hybrid_pin.assembly.trajectory: a trajectory of u and warm starts.

Along the paper's Fig. 8 input: the paper's constraint equations (26)-(33) vanish and the
assembly mode never switches; warm and cold assembly agree; errors name their sample; a warm
start from the mirror branch or far outside the quick Newton's basin gives the described
branch."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import forging_and_dynamics, mirror_state, paper_equations, paper_order, random_u, robot_by_name

import hybrid_pin
from hybrid_pin import LoopClosureError
from hybrid_pin.assembly import compute_assembly_modes, solve_assembly
from hybrid_pin.exceptions import AssemblyModeError
from hybrid_pin.paper import paper_input

#: the issue's bound for the paper's equations on our assembled states [m]
PAPER_TOL = 1e-9


def test_paper_constraints_vanish_along_fig8(fig8):
    """(26)-(33), decoded (robots/forging/README.md; (32)-(33) with the documented fixes)."""
    robot, _, _, S = fig8
    paper = paper_equations()
    assert "(32) as printed" in paper.EXCLUDED and "(33) as printed" in paper.EXCLUDED
    worst = max(np.max(np.abs(paper.constraint_residuals(paper_order(robot, s)))) for s in S)
    assert worst < PAPER_TOL
    # the print itself is not a closure (documented and excluded explicitly)
    printed = max(np.max(np.abs(paper.constraint_residuals_as_printed(paper_order(robot, s))))
                  for s in S)
    assert printed > 1e-2


def test_fig8_never_switches_assembly_mode(fig8):
    robot, _, _, S = fig8
    wanted = {lp.name: lp.assembly_mode for lp in robot.loops}
    for s in S:
        assert compute_assembly_modes(robot, s) == wanted
    # geometric check of the branch, independent of the mode label: the parallelograms
    # stay parallelograms (q31 = q2, l41 parallel to l3) and the elbow bends down (q3 < 0)
    sp = np.array([paper_order(robot, s) for s in S])
    q2, q3, q31, q32, q41, _q42 = sp[:, 4], sp[:, 5], sp[:, 8], sp[:, 9], sp[:, 10], sp[:, 11]
    assert np.allclose(q31, q2, atol=1e-10)
    assert np.allclose(np.cos(q32 + q41 - q3), 1.0, atol=1e-10)
    assert np.all(q3 < 0)


@pytest.mark.parametrize("name", ["A", "B", "C", "D", "A_cylinder", "mixed"])
def test_warm_and_cold_start_agree(name):
    robot = robot_by_name(name)
    rng = np.random.default_rng(2)
    u0 = random_u(name, rng)
    U = u0 + np.linspace(0, 0.05, 20)[:, None]
    S = robot.assemble_trajectory(U)
    for uk, sk in zip(U, S):
        cold = robot.assemble(uk)
        assert np.allclose(np.cos(cold), np.cos(sk), atol=1e-9)
        assert np.allclose(np.sin(cold), np.sin(sk), atol=1e-9)


NAN = float("nan")


@pytest.mark.hostile
def test_trajectory_errors_name_the_sample():
    """A stroke beyond the closable range from sample 50 on (batch path) and from sample 5
    (per-sample path): the LoopClosureError carries the sample; NaN in U is named with its
    sample; the closable range reported does not depend on the stroke asked for."""
    robot = robot_by_name("A_cylinder")
    ranges = set()
    for n in (10, 100):
        U = np.tile([0.1, 0.1, 0.2], (n, 1))
        U[n // 2:, 1] = 0.6
        with pytest.raises(hybrid_pin.LoopClosureError, match="cyl") as err:
            robot.assemble_trajectory(U)
        assert err.value.sample == n // 2
        ranges.add(err.value.closable_range)
        U[n // 2:, 1] = 0.1
        U[3, 2] = NAN
        with pytest.raises(ValueError, match="U has non-finite entries at sample 3"):
            robot.assemble_trajectory(U)
    for stroke in (1e6, -1e6, 1e17):
        with pytest.raises(hybrid_pin.LoopClosureError) as err:
            robot.assemble([0.1, stroke, 0.2])
        ranges.add(err.value.closable_range)
    lows, highs = [r[1] for r in ranges], [r[2] for r in ranges]
    assert {r[0] for r in ranges} == {"qk2"}
    assert max(lows) - min(lows) < 1e-12 and max(highs) - min(highs) < 1e-12, ranges


@pytest.mark.parametrize("loop_index", [0, 2])
def test_warm_start_from_the_mirror_branch_gives_the_wanted_branch(loop_index: int) -> None:
    robot, rd = forging_and_dynamics()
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
    robot, rd = forging_and_dynamics()
    u, du, ddu = paper_input(5.0)
    s_ref = solve_assembly(robot, u, quick=False).s
    far = s_ref.copy()
    far[robot.z_idx] += 1.5
    s = rd.inverse_dynamics(u, du, ddu, guess=far).s
    wrap = np.angle(np.exp(1j * (s - s_ref)))
    assert np.max(np.abs(wrap)) < 1e-12
