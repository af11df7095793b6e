"""Tests of hybrid_pin.reduction.dynamics: ReducedDynamics (Eq. 17 through R).

Oracles independent of the reduction: Pinocchio's constrained dynamics (``constraintDynamics`` on
the closed tree), Pinocchio's kinetic/potential energies, ``rnea`` on loop-free and mimic
models, the identities J R = 0, M̄ = M̄ᵀ ≻ 0, the Bennett arm's closed form and the work-energy
balance of the coupled bipod; hostile inputs raise typed errors naming the field."""

from __future__ import annotations

import xml.etree.ElementTree as ET
from pathlib import Path

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import ARM_NAMES, kkt_dynamics, robot_by_name
from _dynamics import (
    ALL_NAMES,
    N_STATES,
    constraint_dynamics,
    fig10_motion,
    random_states,
    random_u_assembling,
    reduced_named,
    rel_err,
    robot_named,
)
from _spatial import BIPOD_POSES, bennett_cases, bipod, bipod_state

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.reduction import ReducedDynamics

NAN = float("nan")


@pytest.fixture(scope="module")
def arm_a():
    robot = robot_by_name("A")
    return robot, ReducedDynamics(robot), robot.assemble(np.array([0.1, 0.5, 0.2]))


def _cases(robot, rd, s):
    u = [0.1, 0.5, 0.2]
    z0 = np.zeros(3)
    U = np.tile(u, (100, 1))
    ddU = np.zeros_like(U)
    ddU[40, 0] = NAN
    S, dS = np.tile(s, (100, 1)), np.zeros((100, robot.nq))
    dS[40, 0] = np.inf
    s_nan = s.copy()
    s_nan[robot.z_idx[0]] = NAN
    return [
        ("velocity NaN du", lambda: robot.velocity(s, [NAN, 0, 0]), ValueError, "du"),
        ("velocity NaN s", lambda: robot.velocity(s_nan, z0), ValueError, "s has non-finite"),
        ("ID NaN ddu", lambda: rd.inverse_dynamics(u, z0, [NAN, 0, 0]), ValueError, "ddu"),
        ("ID inf du", lambda: rd.inverse_dynamics(u, [np.inf, 0, 0], z0), ValueError, "du"),
        ("ID huge du", lambda: rd.inverse_dynamics(u, [1e200, 0, 0], z0),
         hybrid_pin.HybridPinError, "tau_u is not finite"),
        ("FD huge tau", lambda: rd.forward_dynamics(s, np.zeros(robot.nq), [1e308, 0, 0]),
         hybrid_pin.HybridPinError, "ddu is not finite"),
        ("FD NaN tau", lambda: rd.forward_dynamics(s, np.zeros(robot.nq), [NAN, 0, 0]),
         ValueError, "tau_u"),
        ("ID traj NaN ddU[40]", lambda: rd.inverse_dynamics_trajectory(U, np.zeros_like(U), ddU),
         ValueError, "ddU has non-finite entries at sample 40"),
        ("FD traj inf dS[40]", lambda: rd.forward_dynamics_trajectory(S, dS, np.zeros((100, 3))),
         ValueError, "dS has non-finite entries at sample 40"),
        ("guess wrong length", lambda: robot.assemble(u, np.zeros(3)), ValueError, "guess"),
        ("trajectory guess NaN", lambda: robot.assemble_trajectory(U[:5], np.full(robot.nq, NAN)),
         ValueError, "guess"),
        ("simulate t_end inf", lambda: rd.simulate(u, z0, z0, np.inf, 1e-3), ValueError, "t_end"),
        ("simulate dt tiny", lambda: rd.simulate(u, z0, z0, 1.0, 1e-300), ValueError, "steps"),
        ("simulate tau shape", lambda: rd.simulate(u, z0, lambda t: np.zeros(2), 0.01, 1e-3),
         ValueError, r"tau_of_t\(0\)"),
        ("simulate NaN tau", lambda: rd.simulate(u, z0, [NAN, 0, 0], 0.01, 1e-3), ValueError,
         "tau_of_t"),
        ("simulate huge tau", lambda: rd.simulate(u, z0, [1e300, 0, 0], 0.01, 1e-3),
         hybrid_pin.HybridPinError, "diverged"),
    ]


@pytest.mark.hostile
@pytest.mark.filterwarnings("ignore::RuntimeWarning")  # overflow on the way to "diverged"
def test_hostile_inputs_raise_named_errors(arm_a):
    robot, rd, s = arm_a
    for label, call, error, match in _cases(robot, rd, s):
        with pytest.raises(error, match=match):
            call()
        print("ok:", label)


#: J R = 0 holds to rounding: J and R are O(1) at these arm sizes (measured ≤ 1e-15): ~100x
JR_TOL = 1e-13
#: M̄ against Rᵀ M R with M from rnea columns, and ½ u̇ᵀ M̄ u̇ against Pinocchio's kinetic
#: energy: rounding of O(1) products (measured ≤ 1e-14)
M_REL_TOL = 1e-12
#: s̈ from Eq. (15) and ü from Eq. (17) vs Pinocchio's constrained dynamics (a different
#: algorithm, regularized by mu = 1e-12; measured ≤ 2.6e-12, mixed arm): relative, max norm
DDS_REL_TOL = 3e-10
#: multipliers vs Pinocchio's lambda_c (in-plane rows; the axial row is left to the
#: regularization): relative to the largest force; measured ≤ 3.2e-15 (~300x)
LAMBDA_REL_TOL = 1e-12

#: ∫ τ_u·u̇ dt (composite Simpson, h = 10 ms) vs Δ(K + P), relative to the gross energy flow
#: ∫ |τ_u·u̇| dt; Fig. 10's input is linear in t and the power so smooth that Simpson is exact
#: to round-off (measured 7e-16): ~150x
ENERGY_REL_TOL = 1e-13

#: the same mechanism closed by a point or a 6d constraint: same τ_u up to rounding (measured
#: ≤ 5.4e-15, mixed arm): ~200x
KIND_REL_TOL = 1e-12
#: M̄ ü + C̄u̇ + Ḡ of compute_terms against the τ_u whose s̈ Pinocchio's constrained dynamics
#: reproduces in the same test: the same products in another grouping (measured ≤ 2.3e-14)
TERMS_REL_TOL = 1e-12

#: loop-free reduction vs rnea: identical arithmetic up to the R = E products
SERIAL_TOL = 1e-10

#: closed parallelogram vs Pinocchio's mimic model: the loop is exactly consistent, so only
#: rounding and the assembly tolerance (1e-12 rad in qk1, qk2) remain (measured 1.7e-16)
MIMIC_REL_TOL = 1e-12


@pytest.mark.parametrize("name", ALL_NAMES)
def test_jr_zero_and_m_bar_spd(name: str) -> None:
    """J R = 0; M̄ = Rᵀ M R with M from columns of rnea (not crba), positive definite, and
    its kinetic energy ½ u̇ᵀ M̄ u̇ equals Pinocchio's of the lifted velocity ṡ = R u̇."""
    rob, rd = robot_named(name), reduced_named(name)
    worst_jr, worst_m = 0.0, 0.0
    for _, du, _, s in random_states(name):
        ds = rob.velocity(s, du)
        terms = rd.compute_terms(s, ds)
        jac = closure_oracle.jacobian(rob, s)
        worst_jr = max(worst_jr, float(np.max(np.abs(jac @ terms.R))))
        assert np.linalg.eigvalsh(terms.M_bar).min() > 0.0
        data = rob.model.createData()
        cols = np.column_stack([pin.rnea(rob.model, data, s, np.zeros(rob.nq), e) - terms.g
                                for e in np.eye(rob.nq)])
        worst_m = max(worst_m, rel_err(terms.M_bar, terms.R.T @ cols @ terms.R))
        kinetic = pin.computeKineticEnergy(rob.model, data, s, ds)
        assert 0.5 * du @ terms.M_bar @ du == pytest.approx(kinetic, rel=M_REL_TOL)
        assert 0.0 < terms.sigma_min < np.inf
    print(f"{name}: max |J R| {worst_jr:.1e}, M̄ vs Rᵀ M_rnea R rel {worst_m:.1e}")
    assert worst_jr < JR_TOL, f"{name}: max |J R| = {worst_jr:.2e}"
    assert worst_m < M_REL_TOL


CD_CASES = [(n, "point") for n in ALL_NAMES] + [("A", "6d"), ("B", "6d"), ("forging", "6d")]


@pytest.mark.parametrize(("name", "kind"), CD_CASES)
def test_acceleration_and_multipliers_match_constraint_dynamics(name: str, kind: str) -> None:
    """R ü + Ṙ u̇ and λ equal Pinocchio's constrained forward dynamics under τ = [τ_u; 0].

    Pinocchio's ``lambda_c`` for a RigidConstraintModel (joint1 = predecessor, joint2 =
    successor, LOCAL) is the force (and moment) that the constraint applies to joint1's body,
    expressed in joint1's closure placement (our frame C): its generalized force is
    ``+J_pinᵀ lambda_c``. Ours enters Eq. (10) as ``-Jᵀ λ`` with J = P R_Cᵀ (J_succ - J_pred),
    so ``λ @ P`` is that same force on the predecessor, and ``reaction_forces`` (on the
    successor) equals ``-P @ lambda_c``.
    """
    rob, rd = robot_named(name, kind), reduced_named(name, kind)
    worst_a, worst_l, worst_fwd, worst_t = 0.0, 0.0, 0.0, 0.0
    for u, du, ddu, s in random_states(name, kind, seed=1):
        res = rd.inverse_dynamics(u, du, ddu, guess=s)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = res.tau_u
        dds_pin, lam_pin = constraint_dynamics(rob, res.s, res.ds, tau)
        assert np.all(np.isfinite(dds_pin))
        worst_a = max(worst_a, rel_err(res.dds, dds_pin))
        # forward dynamics of Eq. (17) recovers ü (and Pinocchio's u part)
        worst_fwd = max(worst_fwd, rel_err(rd.forward_dynamics(res.s, res.ds, res.tau_u),
                                           dds_pin[rob.u_idx]))
        # the terms of Eq. (17) at that state give back the τ_u Pinocchio just checked
        terms = rd.compute_terms(res.s, res.ds)
        worst_t = max(worst_t, rel_err(terms.M_bar @ ddu + terms.C_bar_du + terms.G_bar,
                                       res.tau_u))
        forces = rd.reaction_forces(res.s, res.ds, ddu)
        ours, theirs = [], []
        start = 0
        for lp in rob.loops:
            size = 3 if lp.kind == "point" else 6
            ours.append(forces[lp.name])
            theirs.append(-(lp.rows @ lam_pin[start:start + size]))
            start += size
        assert start == lam_pin.size
        worst_l = max(worst_l, rel_err(np.concatenate(ours), np.concatenate(theirs)))
    print(f"{name}/{kind}: s̈ rel {worst_a:.1e}, ü fwd rel {worst_fwd:.1e}, "
          f"λ rel {worst_l:.1e}, terms rel {worst_t:.1e}")
    assert worst_a < DDS_REL_TOL
    assert worst_fwd < DDS_REL_TOL
    assert worst_l < LAMBDA_REL_TOL
    assert worst_t < TERMS_REL_TOL


def test_dynamics_refuse_states_that_are_not_assembled() -> None:
    """A configuration off the constraint manifold gives a typed error naming the loop (and
    the state of a batch), not a wrong acceleration."""
    rob, rd = robot_named("forging"), reduced_named("forging")
    rng = np.random.default_rng(12)
    S = np.array([rob.assemble(random_u_assembling("forging", rng)) for _ in range(40)])
    dS = np.zeros_like(S)
    TAU = np.zeros((40, rob.n_u))
    last = rob.loop_order[-1]  # no later loop uses its coordinates
    S[17, last.own_z[0]] += 1e-3  # opens that loop only
    for fn in (lambda: rd.forward_dynamics_trajectory(S, dS, TAU),
               lambda: rd.forward_dynamics_trajectory(S[:20], dS[:20], TAU[:20])):
        with pytest.raises(hybrid_pin.NotAssembledError, match=last.name) as err:
            fn()
        assert err.value.sample == 17 and err.value.residual > 1e-5
    with pytest.raises(hybrid_pin.NotAssembledError, match=last.name):
        rd.forward_dynamics(S[17], dS[17], TAU[17])
    with pytest.raises(hybrid_pin.NotAssembledError, match=last.name):
        rd.compute_terms(S[17], dS[17])


def test_dynamics_refuse_velocities_that_violate_the_closures() -> None:
    """ṡ with J ṡ ≠ 0 is not R u̇ for any u̇: a typed error naming the loop (and the state),
    on the batch and the per-state routes; the first offending state is the one reported."""
    rob, rd = robot_named("forging"), reduced_named("forging")
    rng = np.random.default_rng(13)
    S = np.array([rob.assemble(random_u_assembling("forging", rng)) for _ in range(40)])
    dS = np.array([rob.velocity(s, rng.normal(size=rob.n_u)) for s in S])
    TAU = np.zeros((40, rob.n_u))
    last = rob.loop_order[-1]
    dS[21, last.own_z[0]] += 0.5   # breaks J ṡ = 0 of that loop only
    S[30, last.own_z[0]] += 1e-3   # a later state that is not assembled either
    for count in (40, 25):  # batch route, per-state route
        with pytest.raises(hybrid_pin.IncompatibleVelocityError, match=last.name) as err:
            rd.forward_dynamics_trajectory(S[:count], dS[:count], TAU[:count])
        assert err.value.sample == 21
    with pytest.raises(hybrid_pin.IncompatibleVelocityError, match=last.name):
        rd.forward_dynamics(S[21], dS[21], TAU[21])
    with pytest.raises(hybrid_pin.IncompatibleVelocityError):
        rd.compute_multipliers(S[21], dS[21], np.zeros(rob.n_u))


def _simpson(y: np.ndarray, h: float) -> float:
    if (y.size - 1) % 2:
        raise ValueError("Simpson's rule needs an even number of intervals")
    return float(h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum()))


def test_work_equals_energy_change_along_fig10() -> None:
    rob = robot_named("forging")
    t, U, dU, _, tau, S = fig10_motion()
    data = rob.model.createData()
    energy = np.empty(t.size)
    for k in range(t.size):
        ds = rob.velocity(S[k], dU[k])
        energy[k] = (pin.computeKineticEnergy(rob.model, data, S[k], ds)
                     + pin.computePotentialEnergy(rob.model, data, S[k]))
    power = np.einsum("ij,ij->i", tau, dU)
    h = t[1] - t[0]
    work = _simpson(power, h)
    gross = _simpson(np.abs(power), h)
    err = abs(work - (energy[-1] - energy[0])) / gross
    print(f"Fig. 10: W = {work:.6f} J, ΔE = {energy[-1] - energy[0]:.6f} J, rel {err:.1e}")
    assert err < ENERGY_REL_TOL


def test_6d_and_point_closures_give_the_same_tau_forging() -> None:
    _, _, _, _, tau_p, _ = fig10_motion(151, "point")
    _, _, _, _, tau_6, _ = fig10_motion(151, "6d")
    err = rel_err(tau_6, tau_p)
    print(f"forging 6d vs point along Fig. 10: rel {err:.1e}")
    assert err < KIND_REL_TOL


@pytest.mark.parametrize("name", ARM_NAMES)
def test_6d_and_point_closures_give_the_same_tau_arms(name: str) -> None:
    rd_p, rd_6 = reduced_named(name, "point"), reduced_named(name, "6d")
    worst = 0.0
    for u, du, ddu, _ in random_states(name, seed=3):
        tau_p = rd_p.inverse_dynamics(u, du, ddu).tau_u
        tau_6 = rd_6.inverse_dynamics(u, du, ddu).tau_u
        worst = max(worst, rel_err(tau_6, tau_p))
    print(f"{name} 6d vs point: rel {worst:.1e}")
    assert worst < KIND_REL_TOL


def test_serial_arm_reduction_is_rnea() -> None:
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(examples.serial_arm(3)))
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(4)
    data = rob.model.createData()
    for _ in range(N_STATES):
        u, du, ddu = rng.uniform(-3, 3, 3), rng.normal(size=3), rng.normal(size=3)
        res = rd.inverse_dynamics(u, du, ddu)
        q, v, a = (np.zeros(rob.nq) for _ in range(3))
        q[rob.u_idx], v[rob.u_idx], a[rob.u_idx] = u, du, ddu
        np.testing.assert_allclose(res.tau_u, pin.rnea(rob.model, data, q, v, a)[rob.u_idx],
                                   rtol=0, atol=SERIAL_TOL)
        np.testing.assert_allclose(rd.forward_dynamics(q, v, res.tau_u), ddu, atol=SERIAL_TOL)
        terms = rd.compute_terms(q, v)
        assert terms.sigma_min == np.inf and not np.any(terms.Rdot_du)
        assert rd.reaction_forces(q, v, ddu) == {}


HP_NS = "https://hybrid-pin.github.io/ns/hybrid-arm/1"


def mimic_urdf(urdf_text: str, mimics: dict[str, tuple[str, float, float]]) -> str:
    """The tree URDF without <loop>/<hp:*> elements, with <mimic> on the given joints.

    Args:
        mimics: joint name -> (primary joint, multiplier, offset).
    """
    ET.register_namespace("hp", HP_NS)
    root = ET.fromstring(urdf_text)
    for el in list(root):
        if el.tag == "loop" or el.tag.startswith("{" + HP_NS + "}"):
            root.remove(el)
    for joint in root.findall("joint"):
        if joint.get("name") in mimics:
            primary, mult, off = mimics[joint.get("name")]
            ET.SubElement(joint, "mimic", {"joint": primary, "multiplier": repr(mult),
                                           "offset": repr(off)})
    return ET.tostring(root, encoding="unicode")


def _mimic_model(tmp_path: Path, rob, mult_k2: float = -1.0):
    path = tmp_path / f"arm_B_mimic_{mult_k2}.urdf"
    path.write_text(mimic_urdf(rob.urdf_text, {"qk1": ("q2", 1.0, 0.0),
                                               "qk2": ("q2", mult_k2, 0.0)}))
    model = pin.buildModelFromUrdf(str(path), mimic=True)
    model.gravity = rob.model.gravity
    return model


def test_parallelogram_is_a_mimic_model(tmp_path: Path) -> None:
    """Arm B's loop as Pinocchio mimic joints qk1 = q2, qk2 = -q2 (pinocchio >= 3.4).

    A mimic joint closes the loop only kinematically: the mimic tree still carries k1 and k2,
    k2 hanging from l2 at the angle the relation gives. Its dynamics equal the closed loop's
    only if the relation keeps the two copies of the pin together for every q2; this holds
    for an exact parallelogram (checked below, and broken by a wrong multiplier).
    """
    rob, rd = robot_named("B"), reduced_named("B")
    model = _mimic_model(tmp_path, rob)
    assert model.nv == rob.n_u == 3
    data = model.createData()
    i_q = {n: rob.model.joints[rob.model.getJointId(n)].idx_q for n in ("q2", "qk1", "qk2")}
    rec = rob.loop("parallelogram").record

    def pin_gap(m: pin.Model, q: np.ndarray) -> float:
        """Distance [m] between the two copies of the cut pin in a mimic model at q."""
        d = m.createData()
        pin.framesForwardKinematics(m, d, q)
        p_pred = d.oMf[m.getFrameId(rec.predecessor)].act(rec.pred_origin.matrix()[:3, 3])
        p_succ = d.oMf[m.getFrameId(rec.successor)].act(rec.succ_origin.matrix()[:3, 3])
        return float(np.linalg.norm(p_pred - p_succ))

    wrong = _mimic_model(tmp_path, rob, mult_k2=-1.01)   # not a parallelogram relation
    worst_tau, worst_branch = 0.0, 0.0
    for u, du, ddu, s in random_states("B", seed=6):
        worst_branch = max(worst_branch, abs(s[i_q["qk1"]] - u[1]), abs(s[i_q["qk2"]] + u[1]))
        tau_u = rd.inverse_dynamics(u, du, ddu, guess=s).tau_u
        q, v, a = np.zeros(model.nq), np.zeros(model.nv), np.zeros(model.nv)
        for k, jname in enumerate(rob.u_names):
            joint = model.joints[model.getJointId(jname)]
            q[joint.idx_q], v[joint.idx_v], a[joint.idx_v] = u[k], du[k], ddu[k]
        tau_mimic = pin.rnea(model, data, q, v, a)
        order = [model.joints[model.getJointId(n)].idx_v for n in rob.u_names]
        worst_tau = max(worst_tau, rel_err(tau_u, tau_mimic[order]))
        assert pin_gap(model, q) < 1e-12      # the mimic relation closes the loop exactly
        assert pin_gap(wrong, q) > 1e-4       # a wrong relation does not
    print(f"parallelogram: |qk1 - q2|, |qk2 + q2| ≤ {worst_branch:.1e}; τ_u vs mimic rnea "
          f"rel {worst_tau:.1e}")
    assert worst_branch < 1e-10
    assert worst_tau < MIMIC_REL_TOL


#: s̈ of the reduction vs constraintDynamics (mu = 1e-12) and λ vs lambda_c, relative
#: (measured ≤ 4e-15 and ≤ 1e-15: ~250x)
SPATIAL_DDS_REL_TOL = 1e-12
FORCE_REL_TOL = 1e-12
#: ∫ τ_u·u̇ dt by Simpson (h = 10 ms, smooth motion: error ~h⁴) vs Δ(K + P), relative to the
#: gross energy flow (measured 2.8e-10: ~100x)
SPATIAL_ENERGY_REL_TOL = 3e-8

#: ü of the reduction vs s̈ of constraintDynamics (mu = 1e-12, redundant weld rows) and the
#: generalized constraint forces Jᵀ F vs J_cᵀ lambda_c, relative (measured 2.5e-15 and
#: 1.2e-15: ~100x)
BENNETT_DDS_REL_TOL = 3e-13
BENNETT_FORCE_REL_TOL = 1e-13


def test_bennett_forward_dynamics_and_forces_match_constraint_dynamics() -> None:
    """ü of the reduction (Eq. 17) = s̈[u] of constraintDynamics under τ = [τ_u; 0], the lifted
    s̈ = R ü + Ṙ u̇ = its s̈, and the generalized constraint force of the reaction moments,
    Jᵀ F (F on the successor, angular rows), = J_cᵀ lambda_c of all six weld rows (λ itself
    is not unique: the six rows have rank 3, the proximal solver returns its own split)."""
    rng = np.random.default_rng(17)
    worst_u, worst_s, worst_f = 0.0, 0.0, 0.0
    for rob, s_cf, ds_cf, _ in bennett_cases():
        rd = ReducedDynamics(rob)
        s = rob.assemble(s_cf[rob.u_idx], guess=s_cf)
        ds = rob.velocity(s, ds_cf[rob.u_idx])
        tau_u = rng.normal(size=rob.n_u) * 5.0
        ddu = rd.forward_dynamics(s, ds, tau_u)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = tau_u
        dds_pin, lam_c, jc = kkt_dynamics(rob, s, ds, tau)
        gen_pin = jc.T @ lam_c
        scale = np.max(np.abs(dds_pin))
        worst_u = max(worst_u, float(np.max(np.abs(ddu - dds_pin[rob.u_idx])) / scale))
        dds = rob.acceleration(s, ds, ddu)
        worst_s = max(worst_s, float(np.max(np.abs(dds - dds_pin)) / scale))
        forces = rd.reaction_forces(s, ds, ddu)
        gen = rob.constraint_jacobian(s)[rob.loops[0].row_slice].T @ forces["bennett"]
        worst_f = max(worst_f, float(np.max(np.abs(gen - gen_pin)) / np.max(np.abs(gen_pin))))
    print(f"Bennett: ü rel {worst_u:.1e}, s̈ rel {worst_s:.1e}, Jᵀ F vs J_cᵀ λ_c rel "
          f"{worst_f:.1e}")
    assert worst_u < BENNETT_DDS_REL_TOL
    assert worst_s < BENNETT_DDS_REL_TOL
    assert worst_f < BENNETT_FORCE_REL_TOL


def test_bipod_dynamics_match_constraint_dynamics() -> None:
    """s̈ of the reduction and λ (in C, on the successor) equal constraintDynamics."""
    rob = bipod()
    rd = ReducedDynamics(rob)
    rng = np.random.default_rng(31)
    worst_a, worst_l = 0.0, 0.0
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        du, ddu = rng.normal(size=3), rng.normal(size=3)
        res = rd.inverse_dynamics(s[rob.u_idx], du, ddu, guess=s)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = res.tau_u
        dds_pin, lambda_c, _ = kkt_dynamics(rob, res.s, res.ds, tau)
        worst_a = max(worst_a, float(np.max(np.abs(res.dds - dds_pin)) / np.max(np.abs(dds_pin))))
        forces = rd.reaction_forces(res.s, res.ds, ddu)
        ours, theirs = [], []
        for k, lp in enumerate(rob.loops):
            n = np.asarray(lp.record.axis, float) / np.linalg.norm(lp.record.axis)
            lam = lambda_c[3 * k:3 * k + 3]
            ours.append(forces[lp.name] @ lp.rows)
            theirs.append(-(lam - n * (n @ lam)))
        a, b = np.concatenate(ours), np.concatenate(theirs)
        worst_l = max(worst_l, float(np.max(np.abs(a - b)) / np.max(np.abs(b))))
    print(f"bipod: s̈ vs constraintDynamics rel {worst_a:.1e}, λ rel {worst_l:.1e}")
    assert worst_a < SPATIAL_DDS_REL_TOL
    assert worst_l < FORCE_REL_TOL


def test_bipod_work_equals_energy_change() -> None:
    """A 2 s motion of both strokes and the turntable: ∫ τ_u·u̇ dt = Δ(K + P)."""
    rob = bipod()
    rd = ReducedDynamics(rob)
    t = np.linspace(0.0, 2.0, 201)[:, None]
    s0 = bipod_state(*BIPOD_POSES[0])
    u0, amp, w = s0[rob.u_idx], np.array([0.5, 0.03, 0.04]), np.array([1.0, 2.0, 1.5])
    U, dU, ddU = u0 + amp * np.sin(w * t), amp * w * np.cos(w * t), -amp * w ** 2 * np.sin(w * t)
    data = rob.model.createData()
    power, energy = np.empty(len(t)), np.empty(len(t))
    s = s0
    for k in range(len(t)):
        res = rd.inverse_dynamics(U[k], dU[k], ddU[k], guess=s)
        s = res.s
        power[k] = res.tau_u @ dU[k]
        energy[k] = (pin.computeKineticEnergy(rob.model, data, s, res.ds)
                     + pin.computePotentialEnergy(rob.model, data, s))
    h = float(t[1, 0] - t[0, 0])

    def simpson(y: np.ndarray) -> float:
        return float(h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum()))

    err = abs(simpson(power) - (energy[-1] - energy[0])) / simpson(np.abs(power))
    print(f"bipod: work vs energy rel {err:.1e}")
    assert err < SPATIAL_ENERGY_REL_TOL


#: arms written for the QA of unseen descriptions (tests/data/arms/)
ARMS_DATA = Path(__file__).resolve().parent.parent / "data" / "arms"
#: Newton's second law for the whole arm against the reduction: sums of O(10) kg masses, a
#: few ulps of the force [N]
NEWTON_TOL = 1e-10


@pytest.mark.parametrize(("arm", "u", "axis"), [
    ("b_unequal", [0.3, 1.5, 0.2], 2),   # a vertical mast z0 carrying a type-B four-bar
    ("b_unequal", [0.9, 2.5, -1.0], 2),
    ("rail_cyl", [0.1, 0.1, 0.3], 0),    # a horizontal rail x0 carrying a cylinder-lifted boom
])
def test_a_first_prismatic_joint_carries_the_whole_arm_by_newtons_law(arm, u, axis):
    """The first joint slides the whole arm (its loops closed and the other u held, u̇ = 0):
    its force is m_total (a - g)·e, the sum of the bodies' masses read from the model, for
    any pose and with or without an acceleration a along the slide."""
    robot = hybrid_pin.load(ARMS_DATA / f"{arm}.yaml")
    dyn = ReducedDynamics(robot)
    mass = sum(inertia.mass for inertia in robot.model.inertias)
    g_along = float(robot.model.gravity.linear[axis])
    for acc in (0.0, 1.5):
        ddu = np.zeros(robot.n_u)
        ddu[0] = acc
        tau = dyn.inverse_dynamics(np.array(u), np.zeros(robot.n_u), ddu).tau_u
        assert abs(tau[0] - mass * (acc - g_along)) < NEWTON_TOL
