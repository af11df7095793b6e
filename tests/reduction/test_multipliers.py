"""Tests of hybrid_pin.reduction.multipliers: the pin forces λ (``reaction_forces``).

Convention under test (README, *Dynamics*): per loop, in the cut frame C on the predecessor
side, e1 = n × x_C / |n × x_C| (y_C instead of x_C when n ∥ x_C), e2 = n × e1, so that
(e1, e2, n) is right-handed with n the pin axis; the components reported are those of the
force that the pin exerts on the **successor** body, F_succ = λ_x e1 + λ_y e2 [N] (a ``6d``
closure adds the moment about n [N·m]).

Oracles:

* Pinocchio's ``constraintDynamics``: its ``lambda_c`` (all 3 or 6 components, in C, on the
  predecessor) is projected on the loop plane with n alone (never with our rows) and compared
  with ``F_succ`` rebuilt from the reported components and the documented axes;
* statics of free bodies, by hand, for the single-cylinder arm at rest: the moments about the
  passive shoulder q2 (bodies l2, l3) and about the barrel pivot qk1 (barrel and rod) give the
  two in-plane components of the pin force from the weights alone;
* the physical sign on the forging robot's boom cylinder."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import ARM_NAMES, kkt_dynamics, random_u, robot_by_name
from _dynamics import reduced_named, robot_named

from hybrid_pin.reduction import ReducedDynamics

#: e1, e2, n orthonormal and right-handed: built from unit vectors by two cross products
AXES_TOL = 1e-14
#: λ against an independent computation, relative to the largest pin force (the issue asks
#: 1e-9); measured ≤ 3.8e-15 against constraintDynamics, ≤ 4e-16 against the statics: ~250x
FORCE_REL_TOL = 1e-12
#: Pinocchio's proximal solver (mu = 0 gives NaN: the axial row of a planar point closure is
#: redundant; mu = 1e-12 moves λ by ~1e-12 relative, far below FORCE_REL_TOL)
N_STATES = 4

#: robots whose loops the convention is checked on (point and 6d closures)
ROBOTS = [(n, k) for n in ("forging",) + ARM_NAMES for k in ("point", "6d")]


def _axes(lp) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(e1, e2, n) of a planar loop in C as documented, rebuilt from the record's axis alone."""
    n = np.asarray(lp.record.axis, float)
    n = n / np.linalg.norm(n)
    ref = np.array([1.0, 0.0, 0.0]) if np.linalg.norm(np.cross(n, [1.0, 0, 0])) > 0.5 \
        else np.array([0.0, 1.0, 0.0])
    e1 = np.cross(n, ref)
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(n, e1), n


@pytest.mark.parametrize(("name", "kind"), ROBOTS)
def test_rows_are_e1_e2_right_handed_about_the_pin_axis(name: str, kind: str) -> None:
    """Every planar loop's rows: e1 ⟂ n, e2 = n × e1 (e1 × e2 = n), and e1 as documented."""
    rob = robot_by_name(name, kind)
    for lp in rob.loops:
        assert lp.planar
        e1_doc, e2_doc, n = _axes(lp)
        e1, e2 = lp.rows[0, :3], lp.rows[1, :3]
        np.testing.assert_allclose(np.cross(e1, e2), n, atol=AXES_TOL, err_msg=lp.name)
        np.testing.assert_allclose(e1, e1_doc, atol=AXES_TOL, err_msg=lp.name)
        np.testing.assert_allclose(e2, e2_doc, atol=AXES_TOL, err_msg=lp.name)
        if kind == "6d":  # third row: the moment about n, no force part
            np.testing.assert_allclose(lp.rows[2], np.r_[0.0, 0.0, 0.0, n], atol=AXES_TOL)
            assert not np.any(lp.rows[:2, 3:])


def _succ_force_from_report(lp, comp: np.ndarray) -> np.ndarray:
    """F_succ in C (3, or 6 with the moment) from the reported components and documented axes."""
    e1, e2, n = _axes(lp)
    force = comp[0] * e1 + comp[1] * e2
    if lp.kind == "point":
        return force
    return np.concatenate([force, comp[2] * n])


def _succ_force_from_pinocchio(lp, lam: np.ndarray) -> np.ndarray:
    """F_succ in C from Pinocchio's lambda_c (on the predecessor): minus its in-plane part
    (the force along n and the bending moments are not determined by the dynamics)."""
    _, _, n = _axes(lp)
    force = -(lam[:3] - n * (n @ lam[:3]))
    if lp.kind == "point":
        return force
    return np.concatenate([force, -n * (n @ lam[3:6])])


@pytest.mark.parametrize(("name", "kind"), [("forging", "point"), ("forging", "6d"),
                                            ("A_cylinder", "point"), ("A_cylinder", "6d"),
                                            ("mixed", "point")])
def test_pin_forces_equal_constraint_dynamics_multipliers(name: str, kind: str) -> None:
    """Random moving states: λ from our reduction equals Pinocchio's, in C, on the successor."""
    rob = robot_by_name(name, kind)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(21)
    worst = 0.0
    for _ in range(N_STATES):
        s = rob.assemble(random_u(name, rng))
        du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
        res = rd.inverse_dynamics(s[rob.u_idx], du, ddu, guess=s)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = res.tau_u
        lam = kkt_dynamics(rob, res.s, res.ds, tau)[1]
        forces = rd.reaction_forces(res.s, res.ds, ddu)
        ours, theirs, start = [], [], 0
        for lp in rob.loops:
            size = 3 if lp.kind == "point" else 6
            ours.append(_succ_force_from_report(lp, forces[lp.name]))
            theirs.append(_succ_force_from_pinocchio(lp, lam[start:start + size]))
            start += size
        a, b = np.concatenate(ours), np.concatenate(theirs)
        worst = max(worst, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    print(f"{name}/{kind}: pin forces vs constraintDynamics rel {worst:.1e}")
    assert worst < FORCE_REL_TOL


def _statics_cylinder_pin_force(rob, s: np.ndarray) -> np.ndarray:
    """World force [N] of the pin on l2 for the single-cylinder arm at rest, by hand.

    Free body {l2, l3}: the shoulder q2 is a free pivot, so the moments about its axis of the
    weights and of the pin force F vanish. Free body {barrel k1, rod k2}: likewise about the
    barrel pivot qk1, with -F at the pin (the stroke force is internal to it). F ⟂ n.
    """
    model = rob.model
    data = model.createData()
    pin.forwardKinematics(model, data, s)
    g = model.gravity.linear
    lp = rob.loop("cyl")
    pin.updateFramePlacements(model, data)
    m_pin = data.oMf[lp.succ_frame].translation

    def joint(name: str) -> int:
        return model.getJointId(name)

    n = data.oMi[joint("q2")].rotation @ np.array([0.0, -1.0, 0.0])  # axis of q2 in the world

    def weight_moment(bodies: tuple[str, ...], about: np.ndarray) -> float:
        out = 0.0
        for b in bodies:
            j = joint(b)
            inertia = model.inertias[j]
            com = data.oMi[j].act(inertia.lever)
            out += n @ np.cross(com - about, inertia.mass * g)
        return out

    o2, a = data.oMi[joint("q2")].translation, data.oMi[joint("qk1")].translation
    # in-plane basis (t1, t2) ⟂ n; unknown F = x t1 + y t2
    t1 = np.cross(n, [0.0, 0.0, 1.0])
    t1 /= np.linalg.norm(t1)
    t2 = np.cross(n, t1)
    rows = np.array([[n @ np.cross(m_pin - o2, t) for t in (t1, t2)],
                     [-(n @ np.cross(m_pin - a, t)) for t in (t1, t2)]])
    rhs = -np.array([weight_moment(("q2", "q3"), o2), weight_moment(("qk1", "qk2"), a)])
    x, y = np.linalg.solve(rows, rhs)
    return x * t1 + y * t2


def test_cylinder_pin_force_equals_free_body_statics() -> None:
    """The single-cylinder arm at rest in several poses: λ equals the hand statics, and the
    documented sign holds (with the forearm out, the weight compresses the cylinder: the rod
    pushes l2 away from the barrel, along +x_C, so λ_y < 0 since e2 = -x_C for n = -y_C).

    Point closure only: with a ``6d`` closure the weld's successor is the split half of the
    rod, not l2, and the force differs by that half's weight."""
    rob = robot_by_name("A_cylinder")
    rd = ReducedDynamics(rob)
    lp = rob.loop("cyl")
    e1, e2, n = _axes(lp)
    np.testing.assert_allclose(e2, [-1.0, 0.0, 0.0], atol=AXES_TOL)  # -x_C, x_C along the rod
    worst = 0.0
    for k, u in enumerate(([0.0, 0.12, 0.3], [0.7, 0.05, -0.8], [-2.0, 0.2, 1.5],
                           [1.0, 0.02, 0.0])):
        s = rob.assemble(np.array(u))
        zero = np.zeros(rob.nq)
        comp = rd.reaction_forces(s, zero, np.zeros(rob.n_u))["cyl"]
        data = rob.model.createData()
        pin.framesForwardKinematics(rob.model, data, s)
        rot_c = data.oMf[lp.pred_frame].rotation
        ours = rot_c @ (comp[0] * e1 + comp[1] * e2)
        hand = _statics_cylinder_pin_force(rob, s)
        worst = max(worst, float(np.max(np.abs(ours - hand)) / np.max(np.abs(hand))))
        if k == 0:
            assert comp[1] < -10.0      # compressed: the rod pushes l2 away from the barrel
    print(f"A_cylinder: pin force vs free-body statics rel {worst:.1e}")
    assert worst < FORCE_REL_TOL


def test_reaction_force_sign_on_the_boom_cylinder() -> None:
    """Physical sign: the boom's weight compresses cylinder θ1, so its rod pushes l2 outward."""
    rob, rd = robot_named("forging"), reduced_named("forging")
    u = np.array([0.0, 0.15, 0.2, 0.0])
    s = rob.assemble(u)
    f = rd.reaction_forces(s, np.zeros(rob.nq), np.zeros(4))["theta1"]
    lp = rob.loop("theta1")
    force_c = f @ lp.rows                 # in C = rod-tip frame, x along the rod
    assert force_c[0] > 100.0             # on l2, along +x_C: pushed away from the barrel
    tau = rd.inverse_dynamics(u, np.zeros(4), np.zeros(4)).tau_u
    assert tau[1] > 100.0                 # F12 pushes the rod out
