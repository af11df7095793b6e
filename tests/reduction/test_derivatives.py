"""Tests of hybrid_pin.reduction.derivatives: analytic ∂τ_u and ∂ü of the minimal form (issue 25).

Oracles, none of which runs the code under test:
* central differences of the package's own ``inverse_dynamics`` and ``forward_dynamics``
  (seeded random assembled states on every example arm, with and without loads and payload);
* Pinocchio's ``computeConstraintDynamicsDerivatives`` (the full-coordinate KKT) mapped to u:
  ∂ü/∂u̇ = S_u ddq_dv R, ∂ü/∂τ_u = S_u ddq_dtau S_uᵀ on every arm, and on the 6d-welded arms
  ∂ü/∂u = S_u (ddq_dq R + ddq_dv ∂ṡ/∂u) with ∂ṡ/∂u by central differences of the velocity
  map. For point closures (CONTACT_3D between two moving bodies) Pinocchio's ddq_dq is not the
  derivative of its own constraintDynamics (measured 0.6-14 relative against its own central
  differences, see :func:`test_pinocchio_point_contact_ddq_dq_is_not_its_own_derivative`), so
  there ∂ü/∂u is checked against central differences of ``pin.constraintDynamics`` along the
  closed states instead;
* the identities ∂τ_u/∂ü = M̄ (``compute_terms``) and ∂ü/∂τ_u M̄ = I.
A mutation of the closure's second-order term is killed. No timing is asserted.
"""

from __future__ import annotations

import functools
import zlib

import numpy as np
import pinocchio as pin
import pytest
from _arms import PROX
from _closure_oracle import velocity as compute_velocity
from _derivatives import (
    DATA_ARM_NAMES,
    DERIVATIVE_ARMS,
    central_differences,
    forward_fd,
    inverse_fd,
    loads_of,
    rel_norm,
    robot_of,
    state_u,
)

import hybrid_pin.reduction.derivatives as derivatives_module
from hybrid_pin.exceptions import HybridPinError, JointLimitError
from hybrid_pin.reduction import ReducedDynamics, derivative_algebra

#: the issue's accuracy target against central differences (tests/_derivatives.STEP, extrapolated:
#: truncation O(h⁴), round-off ~ε/h · |τ|; measured worst 2e-7 with plain differences)
FD_TOL = 1e-6
#: against Pinocchio's KKT derivatives: two exact algorithms in double precision (measured
#: worst 8e-11 on the 6d arms with a central-difference ∂ṡ/∂u, 6e-14 for ∂/∂u̇ and ∂/∂τ_u)
KKT_TOL = 1e-8
#: the identities M̄ and M̄⁻¹: the same products in another order (round-off)
IDENTITY_TOL = 1e-12
#: states per arm and load case in the default run (20 per arm), 100 on the forging robot without
#: loads; the issue's 200 states on every arm and case: the slow test
DEFAULT_STATES, FULL_STATES, DEFAULT_FULL_STATES = 5, 200, 100
FULL_ARMS = ("forging",)
CASES = ("plain", "loads", "payload", "loads+payload")


@functools.cache
def dynamics_of(name: str) -> ReducedDynamics:
    return ReducedDynamics(robot_of(name))


def options(case: str, robot) -> dict:
    out: dict = {}
    if "loads" in case:
        out["loads"] = loads_of(robot)
    if "payload" in case:
        out["payload"] = 7.5
    return out


def sweep(name: str, case: str, states: int, seed: int) -> np.ndarray:
    """Worst relative errors of the six matrices against central differences over ``states``
    random states: (∂τ/∂u, ∂τ/∂u̇, ∂τ/∂ü, ∂ü/∂u, ∂ü/∂u̇, ∂ü/∂τ_u)."""
    dyn = dynamics_of(name)
    opts = options(case, dyn.robot)
    rng = np.random.default_rng(seed)
    n = dyn.n
    worst = np.zeros(6)
    for _ in range(states):
        u, du, ddu = state_u(name, rng), rng.normal(size=n), rng.normal(size=n)
        d = dyn.inverse_dynamics_derivatives(u, du, ddu, **opts)
        oracle = inverse_fd(dyn, u, du, ddu, d.s, **opts)
        tau = 20.0 * rng.normal(size=n)
        f = dyn.forward_dynamics_derivatives(u, du, tau, **opts)
        oracle_f = forward_fd(dyn, u, du, tau, f.s, **opts)
        errs = [rel_norm(a, b) for a, b in zip((d.dtau_du, d.dtau_ddu, d.dtau_dddu,
                                                f.dddu_du, f.dddu_ddu, f.dddu_dtau),
                                               oracle + oracle_f)]
        worst = np.maximum(worst, errs)
    return worst


@pytest.mark.property
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", DERIVATIVE_ARMS)
def test_derivatives_match_central_differences(name, case):
    states = DEFAULT_FULL_STATES if name in FULL_ARMS and case == "plain" else DEFAULT_STATES
    worst = sweep(name, case, states, seed=zlib.crc32(f'{name}/{case}'.encode()))
    assert worst.max() <= FD_TOL, f"{name} {case}: worst relative errors {worst}"


@pytest.mark.property
@pytest.mark.parametrize("name", DATA_ARM_NAMES)
def test_derivatives_match_central_differences_on_arms_written_for_other_tests(name):
    """The arms of tests/data/arms (none of them an example the derivatives were written on),
    with a world and a local wrench and a payload at once."""
    worst = sweep(name, "loads+payload", 3, seed=zlib.crc32(name.encode()))
    assert worst.max() <= FD_TOL, f"{name}: worst relative errors {worst}"


@pytest.mark.slow
@pytest.mark.property
@pytest.mark.parametrize("case", CASES)
@pytest.mark.parametrize("name", DERIVATIVE_ARMS)
def test_derivatives_match_central_differences_full(name, case):
    """The issue's sweep: 200 states on every arm and load case."""
    worst = sweep(name, case, FULL_STATES, seed=1 + zlib.crc32(f'{name}/{case}'.encode()))
    assert worst.max() <= FD_TOL, f"{name} {case}: worst relative errors {worst}"


def kkt(robot, s, ds, tau_u):
    """Pinocchio's constrained forward dynamics and its derivatives under τ = S_uᵀ τ_u."""
    data = robot.model.createData()
    cms = robot.constraint_models
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    prox = pin.ProximalSettings(*PROX)
    pin.initConstraintDynamics(robot.model, data, cms, cds)
    tau = np.zeros(robot.nq)
    tau[robot.u_idx] = tau_u
    dds = pin.constraintDynamics(robot.model, data, s, ds, tau, cms, cds, prox).copy()
    out = pin.computeConstraintDynamicsDerivatives(robot.model, data, cms, cds, prox)
    return dds, out[0].copy(), out[1].copy(), out[2].copy(), (data, cms, cds, prox, tau)


def _state(name: str, seed: int):
    dyn = dynamics_of(name)
    rng = np.random.default_rng(seed)
    u, du, tau = state_u(name, rng), rng.normal(size=dyn.n), 20.0 * rng.normal(size=dyn.n)
    f = dyn.forward_dynamics_derivatives(u, du, tau)
    st = dyn.inverse_dynamics(u, du, np.zeros(dyn.n), guess=f.s)
    return dyn, u, du, tau, f, st


@pytest.mark.parametrize("seed", range(3))
@pytest.mark.parametrize("name", ["forging", "excavator", "A", "B", "C", "D", "A_cylinder",
                                  "mixed", "A:6d", "mixed:6d", "forging:6d", "bipod", "chain2"])
def test_against_pinocchio_kkt_derivatives(name, seed):
    dyn, u, du, tau, f, st = _state(name, seed)
    robot, ui = dyn.robot, dyn.robot.u_idx
    R = dyn.compute_terms(st.s, st.ds).R
    dds, ddq_dq, ddq_dv, ddq_dtau, _ = kkt(robot, st.s, st.ds, tau)
    assert rel_norm(f.ddu, dds[ui]) <= KKT_TOL
    assert rel_norm(f.dddu_ddu, (ddq_dv @ R)[ui]) <= KKT_TOL
    assert rel_norm(f.dddu_dtau, ddq_dtau[np.ix_(ui, ui)]) <= KKT_TOL
    if all(lp.kind == "6d" for lp in robot.loops):
        def sdot(x):
            return compute_velocity(robot, dyn.inverse_dynamics(x, du, 0 * du, guess=st.s).s, du)
        ds_du = central_differences(sdot, u)
        assert rel_norm(f.dddu_du, (ddq_dq @ R + ddq_dv @ ds_du)[ui]) <= KKT_TOL
    else:  # Pinocchio's ddq_dq does not serve point contacts: its dynamics' differences do
        def ddu_pin(x):
            sx = dyn.inverse_dynamics(x, du, 0 * du, guess=st.s)
            return kkt(robot, sx.s, sx.ds, tau)[0][ui]
        assert rel_norm(f.dddu_du, central_differences(ddu_pin, u)) <= FD_TOL


def test_pinocchio_point_contact_ddq_dq_is_not_its_own_derivative():
    """Why the KKT comparison of ∂ü/∂u uses 6d welds: on the forging robot (CONTACT_3D
    between two moving bodies) Pinocchio's ddq_dq R differs from central differences of its own
    constraintDynamics (q along the closed states, v fixed) by order one; with 6d welds it
    agrees. If a Pinocchio release fixes it, this test says so (and the mapping can be used for
    point loops too)."""
    gaps = {}
    for name in ("forging", "forging:6d"):
        dyn, u, du, tau, f, st = _state(name, 0)
        R = dyn.compute_terms(st.s, st.ds).R
        _, ddq_dq, _, _, (data, cms, cds, prox, tau_full) = kkt(dyn.robot, st.s, st.ds, tau)

        def at(x, dyn=dyn, st=st, du=du, data=data, cms=cms, cds=cds, prox=prox, tau_full=tau_full):
            sx = dyn.inverse_dynamics(x, du, 0 * du, guess=st.s).s
            return pin.constraintDynamics(dyn.robot.model, data, sx, st.ds, tau_full, cms, cds,
                                          prox)[dyn.robot.u_idx].copy()
        gaps[name] = rel_norm((ddq_dq @ R)[dyn.robot.u_idx], central_differences(at, u))
    assert gaps["forging:6d"] <= 1e-7
    assert gaps["forging"] > 1e-2


@pytest.mark.parametrize("name", ["forging", "mixed:6d", "bennett", "serial"])
def test_identities(name):
    dyn, u, du, tau, f, st = _state(name, 5)
    d = dyn.inverse_dynamics_derivatives(u, du, f.ddu, guess=f.s)
    m_bar = dyn.compute_terms(st.s, st.ds).M_bar
    assert rel_norm(d.dtau_dddu, m_bar) <= IDENTITY_TOL
    assert rel_norm(f.dddu_dtau @ m_bar, np.eye(dyn.n)) <= IDENTITY_TOL
    # the forward derivative is the inverse one at ü = FD(τ_u): τ_u comes back
    assert rel_norm(d.tau_u, tau) <= 1e-12
    assert rel_norm(f.dddu_du, -np.linalg.solve(m_bar, d.dtau_du)) <= 1e-10
    assert np.allclose(d.s, f.s, rtol=0, atol=1e-14)


def test_no_loads_is_bit_equal_to_empty_loads():
    dyn, u, du, tau, f, st = _state("forging", 2)
    a = dyn.inverse_dynamics_derivatives(u, du, f.ddu, guess=f.s)
    b = dyn.inverse_dynamics_derivatives(u, du, f.ddu, guess=f.s, loads=[], payload=0.0)
    assert np.array_equal(a.dtau_du, b.dtau_du) and np.array_equal(a.tau_u, b.tau_u)


@pytest.mark.parametrize("part", ["B", "A", "Gv", "closure forces"])
def test_a_mutated_second_order_term_is_killed(monkeypatch, part):
    """Scaling one of the closure's second-order terms by 1.01 (B, A, G_v, or the closure
    forces' term in ∂τ/∂s) breaks the sweep's tolerance. The chain runs as Python here, its
    compiled parts called from it, one of them wrapped."""
    if part == "closure forces":
        real = derivative_algebra.closure_force_term

        def mutated(*args):
            corr = args[-1]
            before = corr.copy()
            real(*args)
            corr += 0.01 * (corr - before)

        monkeypatch.setattr(derivative_algebra, "closure_force_term", mutated)
    else:
        real = derivative_algebra.closure_row_derivatives
        index = ("B", "A", "Gv").index(part)

        def mutated(*args):
            real(*args)
            args[6][index] *= 1.01  # (bag: B, A, Gv)

        monkeypatch.setattr(derivative_algebra, "closure_row_derivatives", mutated)
    monkeypatch.setattr(derivatives_module, "chain_derivatives",
                        derivative_algebra.chain_derivatives.py_func)
    worst = sweep("forging", "plain", 3, seed=11)
    assert worst.max() > 100 * FD_TOL


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("args", "match"), [
    ((np.zeros(3), np.zeros(4), np.zeros(4)), "u"),
    ((np.array([0.1, 0.1, 0.1, np.nan]), np.zeros(4), np.zeros(4)), "u"),
    ((np.array([0.1, 0.1, 0.1, 0.1]), np.zeros(5), np.zeros(4)), "du"),
    ((np.array([0.1, 0.1, 0.1, 0.1]), np.zeros(4), [0, 0, np.inf, 0]), "ddu"),
    ((np.array([0.1, 0.1, 0.1, 0.1]), np.zeros(4), "abcd"), "ddu"),
])
def test_bad_inputs_name_the_argument(args, match):
    dyn = dynamics_of("forging")
    with pytest.raises(ValueError, match=match):
        dyn.inverse_dynamics_derivatives(*args)
    with pytest.raises(ValueError, match=match.replace("ddu", "tau_u")):
        dyn.forward_dynamics_derivatives(*args)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.filterwarnings("ignore:overflow encountered:RuntimeWarning")
def test_bad_options_are_refused():
    dyn = dynamics_of("forging")
    u, z = np.array([0.1, 0.1, 0.15, 0.0]), np.zeros(4)
    with pytest.raises(JointLimitError, match="q12"):
        dyn.inverse_dynamics_derivatives(np.array([0.1, 5.0, 0.15, 0.0]), z, z)
    with pytest.raises(ValueError, match="not a frame.*valid frames"):
        from hybrid_pin.reduction import ExternalLoad
        dyn.inverse_dynamics_derivatives(u, z, z, loads=[ExternalLoad(frame="nope")])
    with pytest.raises(ValueError, match="payload"):
        dyn.forward_dynamics_derivatives(u, z, z, payload=-1.0)
    with pytest.raises(ValueError, match="guess|nq"):
        dyn.inverse_dynamics_derivatives(u, z, z, guess=np.zeros(3))
    with pytest.raises(HybridPinError, match="not finite"):
        dyn.forward_dynamics_derivatives(u, z, np.full(4, 1e308))


@pytest.mark.parametrize("case", ["plain", "loads"])
def test_without_views_of_pinocchio_vectors(monkeypatch, case):
    """Where no numpy view of Pinocchio's force vector and frame placements can be made
    (closure_derivatives.element_view gives None), the buffers copy element by element: the
    derivatives still match central differences."""
    import hybrid_pin.closure_derivatives as cd_module
    import hybrid_pin.reduction.derivative_buffers as buffers_module

    monkeypatch.setattr(buffers_module, "element_view", lambda *args: None)
    monkeypatch.setattr(cd_module, "element_view", lambda *args: None)
    dyn = ReducedDynamics(robot_of("forging"))
    assert dyn.derivative_buffers.rows is not None  # (the copying path is the one tested)
    opts = options(case, dyn.robot)
    rng = np.random.default_rng(21)
    for _ in range(2):
        u, du, ddu = state_u("forging", rng), rng.normal(size=dyn.n), rng.normal(size=dyn.n)
        d = dyn.inverse_dynamics_derivatives(u, du, ddu, **opts)
        errs = [rel_norm(a, b) for a, b in zip((d.dtau_du, d.dtau_ddu, d.dtau_dddu),
                                               inverse_fd(dyn, u, du, ddu, d.s, **opts))]
        tau = 20.0 * rng.normal(size=dyn.n)
        f = dyn.forward_dynamics_derivatives(u, du, tau, **opts)
        errs += [rel_norm(a, b) for a, b in zip((f.dddu_du, f.dddu_ddu, f.dddu_dtau),
                                                forward_fd(dyn, u, du, tau, f.s, **opts))]
        assert max(errs) <= FD_TOL, errs


#: a type-A four-bar whose plane is tilted: every loop axis a = [1, 1, 1]/√3 written as is (no
#: rpy), so the pin axis is no coordinate axis of the cut frame C; points in the plane of
#: e1 = [1, -1, 0]/√2 (ground 0.4, crank 0.1, coupler 0.35, rocker 0.3 along e1 at s = 0)
TILTED = """
name: tilted
actuated: [q1, qk1, q3]
end_effector: {name: tool, link: l3, xyz: [0.3, 0, 0]}
a: &a [0.5773502691896258, 0.5773502691896258, 0.5773502691896258]
main_links:
  - {name: l1, joint: {name: q1, type: revolute, origin: {xyz: [0, 0, 0]}, axis: [0, 0, 1]},
     inertial: {mass: 8.0, com: [0, 0, 0.15], inertia: {ixx: 0.1, iyy: 0.1, izz: 0.05}}}
  - {name: l2, joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.3]}, axis: *a},
     inertial: {mass: 4.0, com: [0.2121, -0.2121, 0], inertia: {ixx: 0.06, iyy: 0.06, izz: 0.1}}}
  - {name: l3, joint: {name: q3, type: revolute, origin: {xyz: [0.42426, -0.42426, 0]},
                       axis: [0, 0, 1]},
     inertial: {mass: 2.0, com: [0.15, 0, 0], inertia: {ixx: 0.001, iyy: 0.02, izz: 0.02}}}
loops:
  - name: tilt
    type: A
    base: l1
    link: l2
    lk1: {name: k1, joint: {name: qk1, type: revolute, origin: {xyz: [-0.28284, 0.28284, 0.3]},
                            axis: *a},
          inertial: {mass: 0.5, com: [0.03536, -0.03536, 0], inertia: {ixx: 0.001, iyy: 0.001,
                                                                         izz: 0.001}}}
    lk2: {name: k2, joint: {name: qk2, type: revolute, origin: {xyz: [0.07071, -0.07071, 0]},
                            axis: *a},
          inertial: {mass: 1.0, com: [0.12374, -0.12374, 0], inertia: {ixx: 0.01, iyy: 0.01,
                                                                         izz: 0.015}}}
    closure: {joint: mk, kind: point, axis: *a,
              predecessor: {xyz: [0.24749, -0.24749, 0]}, successor: {xyz: [0.21213, -0.21213, 0]}}
    assembly_mode: 1
"""
#: Pinocchio's KKT derivatives against central differences of its own constraintDynamics on
#: the tilted loop (measured 3.6e-3 for ddq_dv R, 3.5e-5 for ddq_dtau): far above round-off
PINOCCHIO_TILTED_GAP = 1e-6


def test_pinocchio_kkt_derivatives_miss_a_tilted_planar_loop():
    """Why the KKT comparison above keeps to loops whose pin axis is a coordinate axis of C:
    on a planar loop whose axis is [1, 1, 1]/√3 in C (a rank-deficient CONTACT_3D whose
    redundant direction is no axis of its frame), Pinocchio's ∂q̈/∂v R and ∂q̈/∂τ differ from
    central differences of its own constraintDynamics, while ours agree with them. If a
    Pinocchio release fixes it, this test says so."""
    import yaml

    from hybrid_pin import build_robot, spec_from_dict

    raw = yaml.safe_load(TILTED)
    del raw["a"]  # (the axis' anchor)
    robot = build_robot(spec_from_dict(raw))
    dyn = ReducedDynamics(robot)
    rng = np.random.default_rng(3)
    u, du, tau = np.array([0.3, 1.0, 0.2]), rng.normal(size=3), 20.0 * rng.normal(size=3)
    f = dyn.forward_dynamics_derivatives(u, du, tau)
    st = dyn.inverse_dynamics(u, du, np.zeros(3), guess=f.s)
    ui, R = robot.u_idx, dyn.compute_terms(st.s, st.ds).R
    _, _, ddq_dv, ddq_dtau, _ = kkt(robot, st.s, st.ds, tau)
    by_v = central_differences(lambda x: kkt(robot, st.s, R @ x, tau)[0][ui], du)
    by_tau = central_differences(lambda x: kkt(robot, st.s, st.ds, x)[0][ui], tau)
    assert rel_norm(f.dddu_ddu, by_v) <= FD_TOL and rel_norm(f.dddu_dtau, by_tau) <= FD_TOL
    assert rel_norm((ddq_dv @ R)[ui], by_v) > PINOCCHIO_TILTED_GAP
    assert rel_norm(ddq_dtau[np.ix_(ui, ui)], by_tau) > PINOCCHIO_TILTED_GAP
