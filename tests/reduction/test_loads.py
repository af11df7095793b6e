"""Tests of hybrid_pin.reduction.loads: external loads and a payload (issue 14, item 5).

Oracles, each independent of the Jacobian route τ_ext = Σ J_fᵀ F of the code under test:

* virtual work at random assembled poses: the loads' share of τ_u (loaded minus unloaded
  statics) satisfies ΔP = Δτ_u · u̇ = -F · v for any u̇, with v the frame's spatial velocity
  from ``pin.getFrameVelocity`` after ``forwardKinematics(s, ṡ = R u̇)``;
* Pinocchio's ``constraintDynamics`` given τ = Sᵀ τ_u + τ_ext, where τ_ext comes from
  ``rnea`` with per-joint external forces (``fext``, each wrench moved to its joint's frame by
  hand): its s̈ against ours, its ``lambda_c`` against ``reaction_forces``;
* a payload m against a model built here by adding a point mass ``pin.Inertia(m, p, 0)`` to
  the inertia of the end effector's body (p: the frame origin in that body's joint frame)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import kkt_dynamics, model_with_point_mass, random_u, robot_by_name
from _minimal_oracle import external_torque

import hybrid_pin
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics

#: virtual work: Δτ_u·u̇ against -F·v, both sums of O(|F| |v|) products of double precision
#: terms of an assembled state (closure residual ≤ 1e-12), relative to |F| |v|; the issue asks
#: 1e-8
VIRTUAL_WORK_RTOL = 1e-8
#: s̈ against constraintDynamics (the issue asks 1e-9); the proximal solver with mu = 1e-12
#: moves its s̈ by ~1e-12 relative
DDS_RTOL = 1e-9
#: pin forces with loads against lambda_c, relative to the largest (as in reduction/test_multipliers.py)
FORCE_RTOL = 1e-9
#: payload against an independently built model: the same tree algorithms on inertias that
#: differ by the rounding of one addition (the issue asks 1e-12, relative to |τ_u|)
PAYLOAD_RTOL = 1e-12
#: batch forms against the per-state forms: two assembly routes, each to 1e-12 residual
BATCH_RTOL = 1e-9
N_STATES = 4
ROBOTS = ["forging", "A", "B", "C", "D", "A_cylinder", "mixed"]


def _loads(rob, rng) -> list[ExternalLoad]:
    """A tool wrench at the end effector (world axes) and one on a loop body (local axes)."""
    ee = rob.model.frames[rob.ee_frame].name
    other = rob.model.frames[rob.loops[0].succ_frame].name if rob.loops else ee
    return [ExternalLoad(ee, force=tuple(rng.normal(size=3) * 100),
                         moment=tuple(rng.normal(size=3) * 10), reference="world"),
            ExternalLoad(other, force=tuple(rng.normal(size=3) * 50),
                         moment=tuple(rng.normal(size=3) * 5), reference="local")]


def _state(rob, rd, name, rng):
    s = rob.assemble(random_u(name, rng))
    du = rng.normal(size=rob.n_u)
    return s, du, rd.compute_terms(s, rob.velocity(s, du)), rob.velocity(s, du)


@pytest.mark.parametrize("name", ROBOTS)
def test_statics_of_loads_equal_virtual_work(name: str) -> None:
    """ΔP = Δτ_u · u̇ = -Σ F · v at random assembled poses, for any u̇ (world and local)."""
    rob = robot_by_name(name)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(14)
    data = rob.model.createData()
    worst = 0.0
    for _ in range(N_STATES):
        s, du, _, ds = _state(rob, rd, name, rng)
        loads = _loads(rob, rng)
        zero = np.zeros(rob.n_u)
        u = s[rob.u_idx]
        # random assembled poses span the closable ranges, beyond the declared limits at
        # times: a test of the loads, not of the limit check
        d_tau = rd.inverse_dynamics(u, zero, zero, guess=s, loads=loads,
                                    check_limits=False).tau_u \
            - rd.inverse_dynamics(u, zero, zero, guess=s, check_limits=False).tau_u
        pin.forwardKinematics(rob.model, data, s, ds)
        power, scale = 0.0, 0.0
        for ld in loads:
            ref = pin.LOCAL_WORLD_ALIGNED if ld.reference == "world" else pin.LOCAL
            v = pin.getFrameVelocity(rob.model, data, rob.model.getFrameId(ld.frame), ref)
            power -= ld.wrench @ v.vector
            scale += np.linalg.norm(ld.wrench) * np.linalg.norm(v.vector)
        worst = max(worst, abs(d_tau @ du - power) / scale)
    print(f"{name}: virtual work rel {worst:.1e} (tol {VIRTUAL_WORK_RTOL:.0e})")
    assert worst <= VIRTUAL_WORK_RTOL


@pytest.mark.parametrize("name", ROBOTS)
def test_forward_dynamics_with_loads_equals_constraint_dynamics(name: str) -> None:
    """s̈ = R ü + Ṙ u̇ from forward_dynamics(loads) equals constraintDynamics' s̈ for
    τ = Sᵀ τ_u + τ_ext (τ_ext from rnea with fext)."""
    rob = robot_by_name(name)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(15)
    worst = 0.0
    for _ in range(N_STATES):
        s, du, terms, ds = _state(rob, rd, name, rng)
        loads = _loads(rob, rng)
        tau_u = rng.normal(size=rob.n_u) * 50
        ddu = rd.forward_dynamics(s, ds, tau_u, loads=loads)
        tau = external_torque(rob, s, loads)
        tau[rob.u_idx] += tau_u
        ddq, _, _ = kkt_dynamics(rob, s, ds, tau)
        ours = terms.R @ ddu + terms.Rdot_du
        worst = max(worst, float(np.abs(ours - ddq).max() / np.abs(ddq).max()))
    print(f"{name}: s̈ vs constraintDynamics rel {worst:.1e} (tol {DDS_RTOL:.0e})")
    assert worst <= DDS_RTOL


@pytest.mark.parametrize(("name", "kind"), [("forging", "point"), ("forging", "6d"),
                                            ("A_cylinder", "point"), ("mixed", "point")])
def test_reaction_forces_with_loads_equal_constraint_dynamics(name: str, kind: str) -> None:
    """Pin forces under loads (inverse dynamics τ_u, then constraintDynamics with τ_ext) equal
    Pinocchio's multipliers, projected on the loop plane as in reduction/test_multipliers.py."""
    rob = robot_by_name(name, kind)
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(16)
    worst = 0.0
    for _ in range(N_STATES):
        s = rob.assemble(random_u(name, rng))
        du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
        loads = _loads(rob, rng)
        res = rd.inverse_dynamics(s[rob.u_idx], du, ddu, guess=s, loads=loads)
        tau = external_torque(rob, res.s, loads)
        tau[rob.u_idx] += res.tau_u
        ddq, lam, _ = kkt_dynamics(rob, res.s, res.ds, tau)
        np.testing.assert_allclose(ddq, res.dds, rtol=0, atol=DDS_RTOL * np.abs(ddq).max())
        forces = rd.reaction_forces(res.s, res.ds, ddu, loads=loads)
        start, ours, theirs = 0, [], []
        for lp in rob.loops:
            size = 3 if lp.kind == "point" else 6
            n = np.asarray(lp.record.axis, float)
            n /= np.linalg.norm(n)
            rows = lp.rows  # (e1, e2[, moment about n]) in C, checked in test_multipliers.py
            lam_lp = lam[start:start + size]
            ours.append(forces[lp.name])
            theirs.append(-(rows[:, :size] @ lam_lp))  # successor side, in-plane components
            start += size
        a, b = np.concatenate(ours), np.concatenate(theirs)
        worst = max(worst, float(np.abs(a - b).max() / np.abs(b).max()))
    print(f"{name}/{kind}: pin forces with loads vs lambda_c rel {worst:.1e}")
    assert worst <= FORCE_RTOL


@pytest.mark.parametrize("name", ["forging", "A_cylinder", "mixed"])
def test_payload_equals_point_mass_on_last_link(name: str) -> None:
    """τ_u, ü and λ with payload m equal Rᵀ rnea / Eq. (17) on the independently built model."""
    rob = robot_by_name(name)
    rd = ReducedDynamics(rob)
    mass = 37.5  # [kg]
    model = model_with_point_mass(rob, mass)
    data = model.createData()
    rng = np.random.default_rng(17)
    worst, worst_fd = 0.0, 0.0
    for _ in range(N_STATES):
        s, du, _, _ = _state(rob, rd, name, rng)
        ddu = rng.normal(size=rob.n_u)
        res = rd.inverse_dynamics(s[rob.u_idx], du, ddu, guess=s, payload=mass)
        terms = rd.compute_terms(res.s, res.ds)  # R at the state the call assembled
        tau_full = pin.rnea(model, data, res.s, res.ds, res.dds)
        expect = terms.R.T @ tau_full
        worst = max(worst, float(np.abs(res.tau_u - expect).max() / np.abs(expect).max()))
        if rob.loops:  # multipliers: J_zᵀ λ = -τ[z] on the loaded model
            lam = rd.compute_multipliers(res.s, res.ds, ddu, payload=mass)
            jz_t = rob.split_jacobian(res.s)[1].T
            ref = -np.linalg.solve(jz_t, tau_full[rob.z_idx])
            worst = max(worst, float(np.abs(lam - ref).max() / np.abs(ref).max()))
        # forward dynamics on the payload model: the same τ_u gives back ü (a linear solve
        # with M̄: its conditioning, not the payload, sets this error)
        back = rd.forward_dynamics(res.s, res.ds, expect, payload=mass)
        worst_fd = max(worst_fd, float(np.abs(back - ddu).max() / np.abs(ddu).max()))
    print(f"{name}: payload vs point-mass model rel {worst:.1e} (tol {PAYLOAD_RTOL:.0e}); "
          f"ü round trip {worst_fd:.1e} (tol {BATCH_RTOL:.0e})")
    assert worst <= PAYLOAD_RTOL
    assert worst_fd <= BATCH_RTOL
    assert rd.model is rob.model  # the payload copy is used only within the call


def test_payload_equals_its_weight_at_rest() -> None:
    """At rest a payload m is the world force m g at the end effector (a second route)."""
    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    u, zero = np.array([0.3, 0.1, 0.15, 0.0]), np.zeros(4)
    weight = ExternalLoad(rob.model.frames[rob.ee_frame].name,
                          force=tuple(12.0 * rob.model.gravity.linear))
    a = rd.inverse_dynamics(u, zero, zero, payload=12.0).tau_u
    b = rd.inverse_dynamics(u, zero, zero, loads=[weight]).tau_u
    np.testing.assert_allclose(a, b, rtol=0, atol=PAYLOAD_RTOL * np.abs(b).max())


@pytest.mark.parametrize("route", ["walked", "stepped"])
def test_batch_forms_with_loads_equal_per_state(route: str, request) -> None:
    """The trajectory forms on the compiled walk, and on the stepped route (the per-state
    stepper, sample after sample), against the per-state calls."""
    if route == "stepped":
        request.getfixturevalue("stepped")
    n_samples = 40
    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(18)
    loads, mass = _loads(rob, rng), 5.0
    t = np.linspace(0.0, 1.0, n_samples)[:, None]
    U = np.array([0.3, 0.1, 0.15, 0.0]) + t * np.array([0.5, 0.05, 0.04, 1.0])
    dU = np.tile([0.5, 0.05, 0.04, 1.0], (n_samples, 1))
    ddU = rng.normal(size=U.shape)
    tau, S = rd.inverse_dynamics_trajectory(U, dU, ddU, loads=loads, payload=mass)
    per = [rd.inverse_dynamics(U[k], dU[k], ddU[k], loads=loads, payload=mass)
           for k in range(n_samples)]
    ref = np.array([r.tau_u for r in per])
    assert np.abs(tau - ref).max() <= BATCH_RTOL * np.abs(ref).max()
    dS = np.array([r.ds for r in per])
    ddu = rd.forward_dynamics_trajectory(S, dS, ref, loads=loads, payload=mass)
    ddu_ref = np.array([rd.forward_dynamics(S[k], dS[k], ref[k], loads=loads, payload=mass)
                        for k in range(n_samples)])
    assert np.abs(ddu - ddu_ref).max() <= BATCH_RTOL * np.abs(ddu_ref).max()
    assert np.abs(ddu - ddU).max() <= BATCH_RTOL * np.abs(ddU).max()  # and back to ü


@pytest.mark.parametrize("count", [1, 2])
def test_warm_inverse_dynamics_with_loads_equals_constraint_dynamics(count: int) -> None:
    """A controller's warm calls along the Fig. 10 motion with one tool wrench (the single
    frame Jacobian) or two loads (stacked), projected in the compiled call: constraintDynamics
    under τ = Sᵀ τ_u + τ_ext (τ_ext from rnea with fext) gives back the lifted s̈."""
    from hybrid_pin.paper import paper_input

    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    loads = _loads(rob, np.random.default_rng(23))[:count]
    U, dU, ddU = paper_input(np.arange(6) * 1e-3)
    worst = 0.0
    for k in range(U.shape[0]):
        res = rd.inverse_dynamics(U[k], dU[k], ddU[k], loads=loads)
        tau = external_torque(rob, res.s, loads)
        tau[rob.u_idx] += res.tau_u
        ddq, _, _ = kkt_dynamics(rob, res.s, res.ds, tau)
        worst = max(worst, float(np.abs(res.dds - ddq).max() / np.abs(ddq).max()))
    assert rd.engine.stepper.fallbacks == 1  # (the first call only: all others compiled)
    assert worst <= DDS_RTOL


def test_no_loads_is_byte_identical() -> None:
    """Without loads (None, []) and payload (None, 0) every result is bit for bit today's."""
    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(19)
    s, du, _, ds = _state(rob, rd, "forging", rng)
    u, ddu = s[rob.u_idx], rng.normal(size=4)
    # (a first call from s: the one that calibrates the branch monitor may take another route
    # to the same state, equal to round-off only; every call after it takes the same one)
    rd.inverse_dynamics(u, du, ddu, guess=s)
    base = rd.inverse_dynamics(u, du, ddu, guess=s).tau_u
    for kw in ({"loads": None}, {"loads": []}, {"payload": None}, {"payload": 0.0}):
        assert np.array_equal(rd.inverse_dynamics(u, du, ddu, guess=s, **kw).tau_u, base)
        assert np.array_equal(rd.forward_dynamics(s, ds, base, **kw),
                              rd.forward_dynamics(s, ds, base))
        a, b = rd.reaction_forces(s, ds, ddu, **kw), rd.reaction_forces(s, ds, ddu)
        assert all(np.array_equal(a[k], b[k]) for k in b)
    U = np.tile(u, (40, 1))
    Z = np.zeros_like(U)
    assert np.array_equal(rd.inverse_dynamics_trajectory(U, Z, Z, loads=[])[0],
                          rd.inverse_dynamics_trajectory(U, Z, Z)[0])


def test_simulate_with_loads_keeps_the_energy_balance() -> None:
    """A constant world force and a payload: K + P - W (W including the loads' work) stays
    constant to the RK4 error, and the loads change the motion."""
    rob = robot_by_name("A_cylinder")
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(20)
    u0 = random_u("A_cylinder", rng)
    loads = [ExternalLoad(rob.model.frames[rob.ee_frame].name, force=(30.0, 0.0, -20.0))]
    free = rd.simulate(u0, np.zeros(3), np.zeros(3), 0.2, 1e-3)
    run = rd.simulate(u0, np.zeros(3), np.zeros(3), 0.2, 1e-3, loads=loads, payload=2.0)
    scale = float(np.abs(run.kinetic).max() + np.abs(run.work).max())
    print(f"energy drift {run.energy_drift:.2e} J of {scale:.2e} J")
    assert run.energy_drift <= 1e-6 * scale
    assert np.abs(run.U - free.U).max() > 1e-3
    assert rd.model is rob.model


def test_bad_loads_name_the_field() -> None:
    rob = robot_by_name("forging")
    rd = ReducedDynamics(rob)
    u, zero = np.array([0.3, 0.1, 0.15, 0.0]), np.zeros(4)
    with pytest.raises(ValueError, match=r"loads\[0\]\.frame = 'nope'.*valid frames: .*'E'"):
        rd.inverse_dynamics(u, zero, zero, loads=[ExternalLoad("nope", force=(1, 0, 0))])
    with pytest.raises(ValueError, match=r"reference = 'base'.*\['local', 'world'\]"):
        ExternalLoad("E", reference="base")
    with pytest.raises(ValueError, match=r"ExternalLoad\.force"):
        ExternalLoad("E", force=(1.0, np.nan, 0.0))
    with pytest.raises(ValueError, match=r"payload = -1"):
        rd.inverse_dynamics(u, zero, zero, payload=-1.0)
    with pytest.raises(TypeError, match=r"loads\[0\]"):
        rd.inverse_dynamics(u, zero, zero, loads=[(1, 2, 3)])
    assert hybrid_pin.ExternalLoad is ExternalLoad


def test_a_trackers_inverse_dynamics_takes_loads_and_a_payload() -> None:
    """A controller's tracker with a tool wrench and a payload along the Fig. 10 motion:
    constraintDynamics on the tree with the point mass added (``model_with_point_mass``) under
    τ = Sᵀ τ_u + τ_ext gives back the lifted s̈ (before: the tracker took neither)."""
    from hybrid_pin.paper import paper_input

    rob = robot_by_name("forging")
    tracker = ReducedDynamics(rob).tracker(paper_input(np.zeros(1))[0][0])
    loads = _loads(rob, np.random.default_rng(29))[:1]
    mass = 25.0
    U, dU, ddU = paper_input(np.arange(5) * 1e-3)
    heavy = model_with_point_mass(rob, mass)
    data, cms = heavy.createData(), rob.constraint_models
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(heavy, data, cms, cds)
    prox = pin.ProximalSettings(1e-14, 1e-12, 50)
    worst = 0.0
    for k in range(U.shape[0]):
        res = tracker.inverse_dynamics(U[k], dU[k], ddU[k], loads=loads, payload=mass)
        tau = external_torque(rob, res.s, loads)
        tau[rob.u_idx] += res.tau_u
        ddq = pin.constraintDynamics(heavy, data, res.s, res.ds, tau, cms, cds, prox)
        worst = max(worst, float(np.abs(res.dds - ddq).max() / np.abs(ddq).max()))
    assert worst <= DDS_RTOL
    plain = tracker.inverse_dynamics(U[-1], dU[-1], ddU[-1]).tau_u  # (the loads matter)
    assert np.abs(plain - res.tau_u).max() > 1e3 * DDS_RTOL * np.abs(res.tau_u).max()
