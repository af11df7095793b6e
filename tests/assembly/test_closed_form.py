"""The closed-form start of a planar four-bar (hybrid_pin.assembly.closed_form, issue 24).

Oracles: the seeded damped-Newton search of the robust solver with the closed form switched off
(a second algorithm: its own seeds and iterations), and the loops' residuals and assembly modes
at the returned state. Tolerances: the closed form is exact but for round-off, so its residual
is below 1e-12 [m] before any Newton step; the two routes agree to 1e-9 (mod 2π for revolute
coordinates: the search wraps them), the search's own closure tolerance being ASSEMBLY_TOL.
"""

from __future__ import annotations

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import arm, random_u, robot_by_name

from hybrid_pin.assembly import closed_form, robust
from hybrid_pin.closures import compute_assembly_modes

CLOSED_TOL = 1e-12
SAME_TOL = 1e-9
ARMS = ("forging", "A", "B", "C", "A_cylinder")


def random_states(name: str, count: int, seed: int):
    """Cold-assembled states at random u over the arm's range (seeded, ``_arms.random_u``)."""
    robot = robot_by_name(name)
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < count:
        u = random_u(name, rng)
        try:
            out.append(robot.copy().assemble(u))
        except Exception:  # noqa: BLE001 (a u outside the workspace: draw again)
            continue
    return out


def wrapped(a: np.ndarray, b: np.ndarray) -> float:
    d = np.mod(a - b + np.pi, 2.0 * np.pi) - np.pi
    return float(np.max(np.abs(d)))


@pytest.mark.parametrize("name", ARMS)
def test_the_closed_form_closes_each_loop_in_its_mode(name):
    """Group by group from the neutral configuration, the closed form alone closes every loop
    to round-off in the assembly mode of the description, at the state of a cold assembly."""
    robot = robot_by_name(name)
    for s_ref in random_states(name, 8, seed=7):
        s = pin.neutral(robot.model)
        s[robot.u_idx] = s_ref[robot.u_idx]
        for lps, _ in robot.assembly_blocks:
            assert len(lps) == 1
            start = closed_form.closed_form_start(robot, lps[0], s)
            assert start is not None, lps[0].name
            s = start
        residuals = closure_oracle.loop_residuals(robot, s)
        assert max(float(np.abs(r).max()) for r in residuals.values()) < CLOSED_TOL
        assert compute_assembly_modes(robot, s) == {lp.name: lp.assembly_mode
                                                     for lp in robot.loops}
        assert wrapped(s, s_ref) < SAME_TOL


@pytest.mark.parametrize("name", ARMS)
def test_cold_assembly_is_that_of_the_seeded_search(name, monkeypatch):
    """A cold robot.assemble(u) (which starts from the closed form) gives the state of the
    robust solver's seeded search with the closed form switched off."""
    robot = robot_by_name(name)
    states = random_states(name, 6, seed=11)
    with_cf = [robot.copy().assemble(s[robot.u_idx]) for s in states]
    monkeypatch.setattr(robust, "closed_form_start", lambda *args: None)
    for s_cf, s in zip(with_cf, states):
        searched = robust.solve_assembly(robot.copy(), s[robot.u_idx], quick=False).s
        assert wrapped(s_cf, searched) < SAME_TOL


def test_not_applicable_loops_are_left_to_the_search():
    """Loops the closed form does not cover (type D's own z, the mixed arm's prismatic pivot):
    None, and the cold assembly still closes them by the search."""
    for name in ("D", "mixed"):
        robot = arm(name)
        s = pin.neutral(robot.model)
        covered = [closed_form.closed_form_start(robot, lps[0], s) is not None
                   for lps, _ in robot.assembly_blocks if len(lps) == 1]
        assert not all(covered), name
        s_ref = random_states(name, 1, seed=3)[0]
        residuals = closure_oracle.loop_residuals(robot, s_ref)
        assert max(float(np.abs(r).max()) for r in residuals.values()) < 1e-10
