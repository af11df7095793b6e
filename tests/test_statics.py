"""Tests of hybrid_pin.statics: holding forces, force envelopes and joint reactions.

Oracles:

* Newton-Euler of every body, computed here from Pinocchio's ``forwardKinematics`` (``data.v``,
  ``data.a``, ``data.oMi``) on a model built here (with the payload added by hand): the sum of
  the forces on each body — the reaction of its own joint, minus those of its child joints, the
  pin wrenches on it and the external loads, all from the report — equals m (a_c - g), and the
  sum of the moments about its centre of mass equals I_c ω̇ + ω × I_c ω;
* ``reaction_forces`` (checked against constraintDynamics in reduction/test_multipliers.py and
  reduction/test_loads.py) for the cut pins, and the per-state inverse dynamics for the
  holding forces."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import model_with_point_mass, random_u, robot_by_name

from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.statics import compute_holding_forces, compute_joint_reactions, force_envelope

#: Newton-Euler balance of each body, relative to the largest joint force [N] (issue: 1e-9);
#: the reactions come from one rnea on an assembled state (closure residual ≤ 1e-12)
BALANCE_RTOL = 1e-9
#: the same numbers by two routes (λ rows, or inverse dynamics per state vs the batch route)
SAME_RTOL = 1e-12
BATCH_RTOL = 1e-9
N_STATES = 3


def _loads(rob, rng):
    ee = rob.model.frames[rob.ee_frame].name
    other = rob.model.frames[rob.loops[0].pred_frame].name
    return [ExternalLoad(ee, force=tuple(rng.normal(size=3) * 100),
                         moment=tuple(rng.normal(size=3) * 10)),
            ExternalLoad(other, force=tuple(rng.normal(size=3) * 50),
                         moment=tuple(rng.normal(size=3) * 5), reference="local")]


def _world_load(model, data, ld):
    """(frame id, world force, world moment, world point) of an ExternalLoad."""
    fid = model.getFrameId(ld.frame)
    rot = data.oMf[fid].rotation if ld.reference == "local" else np.eye(3)
    return fid, rot @ np.asarray(ld.force), rot @ np.asarray(ld.moment), \
        data.oMf[fid].translation.copy()


@pytest.mark.parametrize(("name", "kind"), [("forging", "point"), ("forging", "6d"),
                                            ("A_cylinder", "point"), ("mixed", "point"),
                                            ("B", "point"), ("D", "point")])
def test_every_body_obeys_newton_euler(name: str, kind: str) -> None:
    rob = robot_by_name(name, kind)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(24)
    mass = 4.0
    model = model_with_point_mass(rob, mass)
    data = model.createData()
    g = model.gravity.linear
    parent = list(model.parents)
    worst = 0.0
    for _ in range(N_STATES):
        s0 = rob.assemble(random_u(name, rng))
        du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
        loads = _loads(rob, rng)
        res = rd.inverse_dynamics(s0[rob.u_idx], du, ddu, guess=s0, loads=loads, payload=mass)
        rep = compute_joint_reactions(rob, res.s, res.ds, ddu, loads=loads, payload=mass,
                                      dyn=rd)
        np.testing.assert_allclose(rep.tau[rob.u_idx], res.tau_u, rtol=0,
                                   atol=SAME_RTOL * 1e3 * np.abs(res.tau_u).max())
        pin.forwardKinematics(model, data, res.s, res.ds, res.dds)
        pin.updateFramePlacements(model, data)
        nb = model.njoints
        force = np.zeros((nb, 3))   # world, sum of forces on each body
        moment = np.zeros((nb, 3))  # world, about the body's centre of mass
        com = [data.oMi[j].act(model.inertias[j].lever) for j in range(nb)]

        def add(j, f, m, p, force=force, moment=moment, com=com):
            force[j] += f
            moment[j] += m + np.cross(p - com[j], f)

        for j in range(1, nb):
            w = rep.joints_world[model.names[j]]
            p = data.oMi[j].translation
            add(j, w.force, w.moment, p)             # from the parent, on j
            add(parent[j], -w.force, -w.moment, p)   # reaction on the parent
        for lp in rob.loops:
            w = rep.pins[lp.name]  # on the successor, in C
            rot = data.oMf[lp.pred_frame].rotation
            f, m = rot @ w.force, rot @ w.moment
            add(model.frames[lp.succ_frame].parentJoint, f, m,
                data.oMf[lp.succ_frame].translation)
            add(model.frames[lp.pred_frame].parentJoint, -f, -m,
                data.oMf[lp.pred_frame].translation)
        for ld in loads:
            fid, f, m, p = _world_load(model, data, ld)
            add(model.frames[fid].parentJoint, f, m, p)
        scale = max(np.abs(w.force).max() for w in rep.joints_world.values())
        for j in range(1, nb):
            inert = model.inertias[j]
            rot = data.oMi[j].rotation
            v, a = data.v[j], data.a[j]  # local, at the joint origin
            c = inert.lever
            acc_c = a.linear + np.cross(a.angular, c) \
                + np.cross(v.angular, v.linear + np.cross(v.angular, c))
            om, dom = rot @ v.angular, rot @ a.angular
            ic = rot @ inert.inertia @ rot.T  # rotational inertia about the com, world axes
            worst = max(worst,
                        float(np.abs(force[j] - inert.mass * (rot @ acc_c - g)).max()) / scale,
                        float(np.abs(moment[j] - (ic @ dom + np.cross(om, ic @ om))).max())
                        / scale)
        assert rep.passive_residual <= SAME_RTOL * 1e3 * scale
    print(f"{name}/{kind}: Newton-Euler per body rel {worst:.1e} (tol {BALANCE_RTOL:.0e})")
    assert worst <= BALANCE_RTOL


@pytest.mark.parametrize(("name", "kind"), [("forging", "point"), ("forging", "6d"),
                                            ("mixed", "point")])
def test_pin_wrenches_equal_reaction_forces(name: str, kind: str) -> None:
    rob = robot_by_name(name, kind)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(25)
    s = rob.assemble(random_u(name, rng))
    du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
    ds = rob.velocity(s, du)
    loads = _loads(rob, rng)
    rep = compute_joint_reactions(rob, s, ds, ddu, loads=loads, payload=2.0)
    ref = rd.reaction_forces(s, ds, ddu, loads=loads, payload=2.0)
    for lp in rob.loops:
        w = rep.pins[lp.name]
        full = np.concatenate([w.force, w.moment])[:lp.rows.shape[1]]
        comp = lp.rows @ full  # the components along the loop's rows (orthonormal rows)
        scale = np.abs(ref[lp.name]).max()
        np.testing.assert_allclose(comp, ref[lp.name], rtol=0, atol=SAME_RTOL * scale)
        assert w.frame == f"C of loop {lp.name}"
    assert set(rep.joints) == {rob.model.names[j] for j in range(1, rob.model.njoints)}


def test_holding_forces_and_envelope() -> None:
    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(26)
    U = np.array([random_u("forging", rng) for _ in range(40)])  # the compiled walk
    loads = [ExternalLoad("E", force=(0.0, 0.0, -500.0))]
    hold = compute_holding_forces(rob, U, loads=loads, payload=10.0, dyn=rd)
    zero = np.zeros(rob.n_u)
    ref = np.array([rd.inverse_dynamics(u, zero, zero, loads=loads, payload=10.0).tau_u
                    for u in U])
    assert np.abs(hold.tau - ref).max() <= BATCH_RTOL * np.abs(ref).max()
    assert hold.u_names == tuple(rob.u_names)
    assert hold.units == ("N*m", "N", "N", "N*m")
    env = force_envelope(hold)
    assert list(env) == list(rob.u_names)
    for i, nm in enumerate(rob.u_names):
        e, col = env[nm], hold.tau[:, i]
        assert (e.min, e.max) == (col.min(), col.max())
        assert col[e.index_min] == e.min and col[e.index_max] == e.max
        assert np.array_equal(e.u_at_max, U[e.index_max])
        assert e.push == max(col.max(), 0.0) and e.pull == max(-col.min(), 0.0)
    with pytest.raises(ValueError, match="no poses"):
        force_envelope(type(hold)(hold.u_names, hold.units, U[:0], hold.S[:0], hold.tau[:0]))
