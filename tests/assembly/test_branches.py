"""Tests of hybrid_pin.assembly.branches: loops whose branch is not known yet.

A URDF+ loop without ``hp:assembly_mode`` that sits at a dead centre at s = 0 (the grbda-style
four-bar and six-bar of ``tests/data/urdfplus/``) loads with its branch unknown; the branch
comes from a given state, ``load(..., assembly_modes=...)`` or ``--assembly-mode``. Oracles: the
assembled states against closed forms written here (circle intersection of the dyad, the
Freudenstein equation of the four-bar)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _descriptions import FOUR_BAR, GRBDA_LOOP, SIX_BAR

import hybrid_pin
from hybrid_pin import SpecError
from hybrid_pin.assembly import BranchUnknownError
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import MissingReferenceError

#: assembled joint values against the closed forms [rad]: the assembly closes to 1e-12 [m]
#: and the poses tested keep σ_min(J_z) above ~0.02 m/rad, so angles agree to ~1e-10
ANGLE_TOL = 1e-9
#: the Freudenstein equation at an assembled state (dimensionless, O(1) terms; round-off)
FREUDENSTEIN_TOL = 1e-9
#: four-bar: crank a, coupler b, rocker c, ground d [m] (the file's comment)
A, B, C, D = 0.1, 0.3, 0.2, 0.2
#: six-bar: chain link lengths and dyad lengths [m]
CHAIN = (0.1, 0.2, 0.3)
DYAD = (0.4, 0.2)


def _cross(p: np.ndarray, q: np.ndarray) -> float:
    return float(p[0] * q[1] - p[1] * q[0])


def _meet(p: np.ndarray, rp: float, q: np.ndarray, rq: float, mode: int,
          pivot_pred: np.ndarray | None = None, pivot_succ: np.ndarray | None = None
          ) -> np.ndarray:
    """The point M with |M - p| = rp and |M - q| = rq (circle intersection, by hand), the one
    of the two whose README assembly mode sign(z · ((A - M) × (B - M))) is ``mode``, with A and
    B the pivots of the predecessor and successor sides."""
    e = float(np.linalg.norm(p - q))
    unit = (p - q) / e
    x = (rq * rq - rp * rp + e * e) / (2.0 * e)  # from q along unit
    h = math.sqrt(max(rq * rq - x * x, 0.0))
    normal = np.array([-unit[1], unit[0]])
    for sign in (1.0, -1.0):
        m = q + x * unit + sign * h * normal
        if np.sign(_cross(pivot_pred - m, pivot_succ - m)) == mode:
            return m
    raise AssertionError("no intersection in this branch")


def _wrap(x: float) -> float:
    return math.remainder(x, 2.0 * math.pi)


def four_bar_closed_form(u: float, mode: int) -> tuple[float, float]:
    """(joint2, joint3) of the grbda-style four-bar at crank angle u in branch ``mode``: the
    coupler's end M meets the rocker's end (pred side: the rocker, pivot R; succ side: the
    coupler, pivot P)."""
    p = A * np.array([math.cos(u), math.sin(u)])
    r = np.array([D, 0.0])
    m = _meet(p, B, r, C, mode, pivot_pred=r, pivot_succ=p)
    q3 = math.atan2(m[1] - r[1], m[0] - r[0])
    q2 = math.atan2(m[1] - p[1], m[0] - p[0]) - u
    return _wrap(q2), _wrap(q3)


def freudenstein_residual(theta: float, psi: float) -> float:
    """K1 cos ψ - K2 cos θ + K3 - cos(θ - ψ) for crank angle θ and rocker angle ψ (both from
    the ground line): zero on every closed state of the four-bar."""
    k1, k2 = D / A, D / C
    k3 = (A * A - B * B + C * C + D * D) / (2.0 * A * C)
    return k1 * math.cos(psi) - k2 * math.cos(theta) + k3 - math.cos(theta - psi)


def six_bar_closed_form(u: np.ndarray, mode: int) -> tuple[float, float]:
    """(joint4, joint5) of the grbda-style six-bar: the chain's end T (three links, relative
    angles u) is reached by the dyad from the origin (elbow E, |E| = 0.4, |T - E| = 0.2); the
    pred side is link3 (pivot joint3), the succ side link5 (pivot joint5 at E)."""
    angles = np.cumsum(u)
    points = [np.zeros(2)]
    for length, ang in zip(CHAIN, angles, strict=True):
        points.append(points[-1] + length * np.array([math.cos(ang), math.sin(ang)]))
    t, j3 = points[3], points[2]
    # E is the meeting point of |E - 0| = DYAD[0] and |E - T| = DYAD[1]; the mode is of the
    # triangle (j3, T, E): solve for E, then label it by the cut point M = T
    e_pt = None
    for cand_mode in (1, -1):
        cand = _meet(np.zeros(2), DYAD[0], t, DYAD[1], cand_mode,
                     pivot_pred=np.zeros(2), pivot_succ=t)
        if np.sign(_cross(j3 - t, cand - t)) == mode:
            e_pt = cand
    assert e_pt is not None
    q4 = math.atan2(e_pt[1], e_pt[0])
    q5 = math.atan2(t[1] - e_pt[1], t[0] - e_pt[0]) - q4
    return _wrap(q4), _wrap(q5)


def _four_bar_state(u: float, mode: int) -> np.ndarray:
    return np.array([u, *four_bar_closed_form(u, mode)])


def _six_bar_state(u: np.ndarray, mode: int) -> np.ndarray:
    return np.array([*u, *six_bar_closed_form(u, mode)])


def _angles_close(got: np.ndarray, want: np.ndarray) -> float:
    return max(abs(_wrap(float(g - w))) for g, w in zip(got, want, strict=True))


@pytest.mark.hostile
@pytest.mark.parametrize("path", [FOUR_BAR, SIX_BAR], ids=["four_bar", "six_bar"])
def test_dead_centre_files_load_with_the_branch_unknown(path):
    """grbda-style files at a dead centre at q = 0 load; the branch is unknown until needed,
    and an assembly that needs it without a state names the loop and the three ways."""
    robot = hybrid_pin.load(path)
    assert [lp.name for lp in robot.loops] == [GRBDA_LOOP]
    assert compute_assembly_modes(robot, np.zeros(robot.nq)) == {GRBDA_LOOP: 0}  # the dead centre
    assert [lp.assembly_mode for lp in robot.loops] == [0]
    u = np.full(robot.n_u, 0.5)
    with pytest.raises(BranchUnknownError, match=rf"assembly_modes\[{GRBDA_LOOP}\].*dead centre.*"
                                                 rf"--assembly-mode {GRBDA_LOOP}=1") as info:
        robot.assemble(u)
    assert info.value.loop == GRBDA_LOOP
    with pytest.raises(BranchUnknownError, match="also at the state given"):
        robot.assemble(u, guess=np.zeros(robot.nq))  # the given state is the dead centre
    with pytest.raises(BranchUnknownError):
        robot.assemble_trajectory(np.tile(u, (3, 1)))


@pytest.mark.hostile
@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("u", [0.5, 1.2, 2.5, -0.8, -2.9])
def test_four_bar_branches_against_the_closed_form(mode, u):
    """load(..., assembly_modes) and a given state both assemble the branch of the closed
    form; the Freudenstein equation holds at the state."""
    by_option = hybrid_pin.load(FOUR_BAR, assembly_modes={GRBDA_LOOP: mode})
    want = _four_bar_state(u, mode)
    s = by_option.assemble([u])
    assert _angles_close(s, want) < ANGLE_TOL
    assert abs(freudenstein_residual(s[0], s[2])) < FREUDENSTEIN_TOL
    assert compute_assembly_modes(by_option, s) == {GRBDA_LOOP: mode}
    free = hybrid_pin.load(FOUR_BAR)  # branch from the given state (z off by 0.1 rad)
    guess = want + np.array([0.0, 0.1, -0.1])
    s_free = free.assemble([u], guess=guess)
    assert _angles_close(s_free, want) < ANGLE_TOL


@pytest.mark.hostile
@pytest.mark.parametrize("mode", [1, -1])
def test_four_bar_trajectory_from_a_given_state(mode):
    """assemble_trajectory from a state in one branch stays in it (each sample checked
    against the closed form); the robot keeps its chosen branch with with_assembly_modes."""
    robot = hybrid_pin.load(FOUR_BAR)
    U = np.linspace(0.3, 2.8, 40)[:, None]
    S = robot.assemble_trajectory(U, guess=_four_bar_state(0.3, mode))
    for u, s in zip(U[:, 0], S, strict=True):
        assert _angles_close(s, _four_bar_state(u, mode)) < ANGLE_TOL
    fixed = robot.with_assembly_modes(compute_assembly_modes(robot, S[-1]))
    assert [lp.assembly_mode for lp in fixed.loops] == [mode]
    assert _angles_close(fixed.assemble([1.0]), _four_bar_state(1.0, mode)) < ANGLE_TOL


@pytest.mark.hostile
@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("u", [(0.2, 0.3, -0.1), (-0.5, 0.4, 0.6), (1.0, -0.7, 0.2)])
def test_six_bar_branches_against_the_closed_form(mode, u):
    """The six-bar (a 3-link chain closed by a dyad, extended at q = 0) in both branches."""
    u = np.array(u)
    want = _six_bar_state(u, mode)
    by_option = hybrid_pin.load(SIX_BAR, assembly_modes={GRBDA_LOOP: mode})
    assert by_option.u_names == ("joint1", "joint2", "joint3")
    s = by_option.assemble(u)
    assert _angles_close(s, want) < ANGLE_TOL
    free = hybrid_pin.load(SIX_BAR)
    s_free = free.assemble(u, guess=want + np.array([0, 0, 0, 0.1, -0.1]))
    assert _angles_close(s_free, want) < ANGLE_TOL


@pytest.mark.hostile
def test_assembly_modes_argument_is_checked():
    """An unknown loop or a mode other than ±1 is refused naming assembly_modes."""
    with pytest.raises(MissingReferenceError, match=r"assembly_modes.*'nope'.*constraint1"):
        hybrid_pin.load(FOUR_BAR, assembly_modes={"nope": 1})
    for bad in (0, 2, True, "1"):
        with pytest.raises(SpecError, match=rf"assembly_modes\[{GRBDA_LOOP}\]"):
            hybrid_pin.load(FOUR_BAR, assembly_modes={GRBDA_LOOP: bad})


def test_flat_zero_configuration_asks_for_the_assembly_mode(tmp_path):
    """A loop with no hp:assembly_mode that is at a dead centre at s = 0 loads with its branch
    unknown (issue 23 item 6); an assembly that needs the branch and has none names the loop."""
    text = """<?xml version="1.0"?>
<robot name="flat">
  <link name="b"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="j1" type="continuous"><parent link="b"/><child link="l1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="continuous" independent="false"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="j3" type="continuous" independent="false"><parent link="b"/><child link="l3"/>
    <axis xyz="0 0 1"/></joint>
  <loop name="c" type="revolute"><predecessor link="l3"><origin xyz="0.3 0 0"/></predecessor>
    <successor link="l2"><origin xyz="0.2 0 0"/></successor><axis xyz="0 0 1"/></loop>
</robot>
"""
    path = tmp_path / "flat.urdf"
    path.write_text(text, encoding="utf-8")
    robot = hybrid_pin.load(path)
    assert [lp.assembly_mode for lp in robot.loops] == [0]
    with pytest.raises(hybrid_pin.SpecError, match=r"assembly_modes\[c\].*dead centre.*"
                                                   r"--assembly-mode c=1"):
        robot.assemble([0.3])
