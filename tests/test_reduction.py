"""Tests of hybrid_pin.reduction (Eq. 17 through R) and hybrid_pin.paper (Fig. 10).

Oracles are independent of the reduction: Pinocchio's constrained dynamics
(``constraintDynamics`` on the closed tree), finite differences of R at assembled states,
Pinocchio's kinetic/potential energies, ``rnea``/``aba`` on loop-free and mimic models, and the
identities J R = 0, M̄ = M̄ᵀ ≻ 0.

Robots are built here (module scope, cached) so this file does not depend on conftest fixtures.
"""

from __future__ import annotations

import csv
import functools
import importlib.metadata
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import compiled_switched_off

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.closures import compute_jacobian, compute_R
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.paper import DYNAMICS_HEADER, paper_input, run_dynamics
from hybrid_pin.reduction import (
    ReducedDynamics,
    compute_projected_inverse_dynamics,
    compute_projected_terms,
)
from hybrid_pin.robot import load_reduced

ROOT = Path(__file__).resolve().parent.parent
FORGING_YAML = ROOT / "robots" / "forging" / "forging.yaml"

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
#: central differences of R along ṡ with steps h and 2h (h = FD_STEP) and one Richardson
#: step: truncation ~h⁴ (the plain h-difference leaves h²|∂³R| ≈ 3e-6 on fast forging
#: states) and assembly noise <= ASSEMBLY_TOL / h ≈ 1e-8 (in practice round-off: measured
#: ≤ 4.8e-11, forging); relative to max(|Ṙ u̇|, |u̇|²): ~100x
FD_REL_TOL = 5e-9
FD_STEP = 1e-4
#: ∫ τ_u·u̇ dt (composite Simpson, h = 10 ms) vs Δ(K + P), relative to the gross energy flow
#: ∫ |τ_u·u̇| dt; Fig. 10's input is linear in t and the power so smooth that Simpson is exact
#: to round-off (measured 7e-16): ~150x
ENERGY_REL_TOL = 1e-13
#: RK4 drift of K + P - W over 2 s, relative to the largest energy exchanged in the run: the
#: integration error ~dt⁴ (measured ≤ 5.1e-8, arm A's fast crank; others ≤ 6e-9): 20x
DRIFT_REL_TOL = 1e-6
#: closure residual along a simulation: the README's promise, no state above ASSEMBLY_TOL
SIM_RESIDUAL_TOL = 1e-12
#: smallest singular value of the J_z loop blocks that counts as clear of a dead centre [m/rad]
#: (the loops' own scale is 0.1-0.5 m; SINGULAR_TOL of the closures is 1e-8)
SIGMA_CLEAR = 0.05
#: the same mechanism closed by a point or a 6d constraint: same τ_u up to rounding (measured
#: ≤ 5.4e-15, mixed arm): ~200x
KIND_REL_TOL = 1e-12
#: batched vs per-state forward dynamics: the same equations through different kernels
#: (README: 3e-13): ~300x
ROUTES_REL_TOL = 1e-10
#: loop-free reduction vs rnea: identical arithmetic up to the R = E products
SERIAL_TOL = 1e-10
#: UR5 projected through R vs Pinocchio's reduced model: rounding (measured ~1e-16): ~1000x
SERIAL_REL_TOL = 1e-13
#: closed parallelogram vs Pinocchio's mimic model: the loop is exactly consistent, so only
#: rounding and the assembly tolerance (1e-12 rad in qk1, qk2) remain (measured 1.7e-16)
MIMIC_REL_TOL = 1e-12

#: Pinocchio's proximal solver: mu = 0 returns NaN silently because a planar loop closed by a
#: 3D point (or 6D) constraint has redundant rows (the axial one is zero); mu = 1e-12 keeps the
#: Delassus matrix invertible and perturbs the answer far below the tolerances above
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-14, 1e-12, 50

ARM_NAMES = ("A", "B", "C", "D", "A_cylinder", "mixed")
ALL_NAMES = ("forging",) + ARM_NAMES
N_STATES = 4


def _arm_dict(name: str) -> dict:
    if name == "mixed":
        return examples.mixed_arm()
    if name == "A_cylinder":
        return examples.single_loop_arm("A", cylinder=True)
    return examples.single_loop_arm(name)


def _forging_dict(kind: str = "point") -> dict:
    data = yaml.safe_load(FORGING_YAML.read_text(encoding="utf-8"))
    for lp in data["loops"]:
        lp["closure"]["kind"] = kind
    return data


@functools.cache
def robot(name: str, kind: str = "point", gravity: tuple | None = None) -> hybrid_pin.HybridRobot:
    """A robot by name (forging or an example arm), closure kind and optional gravity [m/s²]."""
    if name == "forging" and kind == "point" and gravity is None:
        return hybrid_pin.load(FORGING_YAML)
    spec = _forging_dict(kind) if name == "forging" else _arm_dict(name)
    if kind != "point" and name != "forging":
        spec = examples.set_closure_kind(spec, kind)
    if gravity is not None:
        spec["gravity"] = list(gravity)
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))


@functools.cache
def reduced(name: str, kind: str = "point", gravity: tuple | None = None) -> ReducedDynamics:
    return ReducedDynamics(robot(name, kind, gravity))


def random_u(name: str, rng: np.random.Generator) -> np.ndarray:
    """A random u where the robot assembles (away from dead centres)."""
    if name == "forging":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3),
                         rng.uniform(-3, 3)])
    if name == "B":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.4, 2.7), rng.uniform(-3, 3)])
    if name == "A_cylinder":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.02, 0.23), rng.uniform(-3, 3)])
    if name == "mixed":
        return np.array([0.1, 0.1, -1.0, 0.5, 0.5]) + rng.uniform(-0.05, 0.05, 5)
    return rng.uniform(-3, 3, 3)  # crank-rocker loops driven at the crank close everywhere


def random_states(name: str, kind: str = "point", seed: int = 0):
    """N_STATES tuples (u, du, ddu, s) at assembled configurations, seeded."""
    rng = np.random.default_rng(seed)
    rob = robot(name, kind)
    out = []
    for _ in range(N_STATES):
        u = random_u(name, rng)
        du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
        out.append((u, du, ddu, rob.assemble(u)))
    return out


def rel_err(a: np.ndarray, b: np.ndarray, floor: float = 1e-300) -> float:
    """max |a - b| / max(max |b|, floor) (max norms)."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), floor))


# ---------------------------------------------------------------------- identities
@pytest.mark.parametrize("name", ALL_NAMES)
def test_jr_zero_and_m_bar_spd(name: str) -> None:
    """J R = 0; M̄ = Rᵀ M R with M from columns of rnea (not crba), positive definite, and
    its kinetic energy ½ u̇ᵀ M̄ u̇ equals Pinocchio's of the lifted velocity ṡ = R u̇."""
    rob, rd = robot(name), reduced(name)
    worst_jr, worst_m = 0.0, 0.0
    for _, du, _, s in random_states(name):
        ds = rob.velocity(s, du)
        terms = rd.compute_terms(s, ds)
        jac = compute_jacobian(rob, s)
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


# ---------------------------------------------------------------------- vs constraintDynamics
def _constraint_dynamics(rob, s, ds, tau):
    model = rob.model
    data = model.createData()
    pin.initConstraintDynamics(model, data, rob.constraint_models, rob.constraint_datas)
    prox = pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)
    dds = pin.constraintDynamics(model, data, s, ds, tau, rob.constraint_models,
                                 rob.constraint_datas, prox)
    return dds.copy(), data.lambda_c.copy()


CD_CASES = [(n, "point") for n in ALL_NAMES] + [("A", "6d"), ("B", "6d"), ("forging", "6d")]


@pytest.mark.parametrize("kernel", ["default", "pinocchio"])
@pytest.mark.parametrize(("name", "kind"), CD_CASES)
def test_acceleration_and_multipliers_match_constraint_dynamics(name: str, kind: str, kernel: str,
                                                                request) -> None:
    """R ü + Ṙ u̇ and λ equal Pinocchio's constrained forward dynamics under τ = [τ_u; 0].

    Pinocchio's ``lambda_c`` for a RigidConstraintModel (joint1 = predecessor, joint2 =
    successor, LOCAL) is the force (and moment) that the constraint applies to joint1's body,
    expressed in joint1's closure placement (our frame C): its generalized force is
    ``+J_pinᵀ lambda_c``. Ours enters Eq. (10) as ``-Jᵀ λ`` with J = P R_Cᵀ (J_succ - J_pred),
    so ``λ @ P`` is that same force on the predecessor, and ``reaction_forces`` (on the
    successor) equals ``-P @ lambda_c``.
    """
    rob, rd = robot(name, kind), reduced(name, kind)
    if kernel == "pinocchio":  # the compiled kernel and projections off for this whole test
        request.getfixturevalue("compiled_off")
        rob = rob.copy()
        rd = ReducedDynamics(rob)
    worst_a, worst_l, worst_fwd = 0.0, 0.0, 0.0
    for u, du, ddu, s in random_states(name, kind, seed=1):
        res = rd.inverse_dynamics(u, du, ddu, guess=s)
        tau = np.zeros(rob.nq)
        tau[rob.u_idx] = res.tau_u
        dds_pin, lam_pin = _constraint_dynamics(rob, res.s, res.ds, tau)
        assert np.all(np.isfinite(dds_pin))
        worst_a = max(worst_a, rel_err(res.dds, dds_pin))
        # forward dynamics of Eq. (17) recovers ü (and Pinocchio's u part)
        worst_fwd = max(worst_fwd, rel_err(rd.forward_dynamics(res.s, res.ds, res.tau_u),
                                           dds_pin[rob.u_idx]))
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
          f"λ rel {worst_l:.1e}")
    assert worst_a < DDS_REL_TOL
    assert worst_fwd < DDS_REL_TOL
    assert worst_l < LAMBDA_REL_TOL


@pytest.mark.parametrize("name", ["forging", "A_cylinder", "mixed"])
def test_forward_dynamics_trajectory_matches_constraint_dynamics(name: str) -> None:
    """The batched forward dynamics (40 random assembled states, random u̇ and τ_u: the batch
    path) against Pinocchio's constrained dynamics under τ = [τ_u; 0], state by state, and
    against the per-sample forward_dynamics."""
    from hybrid_pin.kernels import BATCH_MIN_SAMPLES

    rob, rd = robot(name), reduced(name)
    rng = np.random.default_rng(11)
    n_states = BATCH_MIN_SAMPLES + 8
    S = np.array([rob.assemble(random_u(name, rng)) for _ in range(n_states)])
    dS = np.array([rob.velocity(s, rng.normal(size=rob.n_u)) for s in S])
    TAU = rng.normal(scale=20.0, size=(n_states, rob.n_u))
    ddu = rd.forward_dynamics_trajectory(S, dS, TAU)
    tau = np.zeros(rob.nq)
    for k in range(n_states):
        tau[rob.u_idx] = TAU[k]
        dds_pin, _ = _constraint_dynamics(rob, S[k], dS[k], tau)
        assert rel_err(ddu[k], dds_pin[rob.u_idx]) < DDS_REL_TOL, k
        assert rel_err(ddu[k], rd.forward_dynamics(S[k], dS[k], TAU[k])) < ROUTES_REL_TOL, k


def test_dynamics_refuse_states_that_are_not_assembled() -> None:
    """A configuration off the constraint manifold gives a typed error naming the loop (and
    the state of a batch), not a wrong acceleration."""
    rob, rd = robot("forging"), reduced("forging")
    rng = np.random.default_rng(12)
    S = np.array([rob.assemble(random_u("forging", rng)) for _ in range(40)])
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
    rob, rd = robot("forging"), reduced("forging")
    rng = np.random.default_rng(13)
    S = np.array([rob.assemble(random_u("forging", rng)) for _ in range(40)])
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


def test_forward_dynamics_trajectory_refuses_a_dead_centre() -> None:
    """Arm B's parallelogram 1e-7 rad from flat (assembled without the conditioning check):
    the batch and the per-sample routes raise SingularConfigurationError naming it."""
    from hybrid_pin.assembly import solve_assembly

    rob, rd = robot("B"), reduced("B")
    S = np.array([rob.assemble(np.array([0.1, 0.5 + 0.01 * k, 0.2])) for k in range(40)])
    S[7] = solve_assembly(rob, np.array([0.0, 1e-7, 0.0]), check_conditioning=False).s
    dS, TAU = np.zeros_like(S), np.zeros((40, rob.n_u))
    for count in (40, 10):  # batch path, per-sample path
        with pytest.raises(hybrid_pin.SingularConfigurationError, match="parallelogram") as err:
            rd.forward_dynamics_trajectory(S[:count], dS[:count], TAU[:count])
        assert err.value.sample == 7


def test_reaction_force_sign_on_the_boom_cylinder() -> None:
    """Physical sign: the boom's weight compresses cylinder θ1, so its rod pushes l2 outward."""
    rob, rd = robot("forging"), reduced("forging")
    u = np.array([0.0, 0.15, 0.2, 0.0])
    s = rob.assemble(u)
    f = rd.reaction_forces(s, np.zeros(rob.nq), np.zeros(4))["theta1"]
    lp = rob.loop("theta1")
    force_c = f @ lp.rows                 # in C = rod-tip frame, x along the rod
    assert force_c[0] > 100.0             # on l2, along +x_C: pushed away from the barrel
    tau = rd.inverse_dynamics(u, np.zeros(4), np.zeros(4)).tau_u
    assert tau[1] > 100.0                 # F12 pushes the rod out


# ---------------------------------------------------------------------- Ṙ u̇ by differences
def _central_rdot(rob, u: np.ndarray, du: np.ndarray, s: np.ndarray, h: float) -> np.ndarray:
    """(R(s(u + h u̇)) - R(s(u - h u̇))) u̇ / 2h at assembled neighbours of s."""
    s_plus, s_minus = rob.assemble(u + h * du, s), rob.assemble(u - h * du, s)
    return (compute_R(rob, s_plus) @ du - compute_R(rob, s_minus) @ du) / (2 * h)


@pytest.mark.parametrize("kernel", ["default", "pinocchio"])
@pytest.mark.parametrize("name", ALL_NAMES)
def test_rdot_du_matches_central_difference(name: str, kernel: str, monkeypatch) -> None:
    """Ṙu̇ of compute_terms against a central difference of R u̇, on the default kernel (the
    compiled one where it serves) and on the Pinocchio kernel (the compiled one switched off)."""
    rob, rd = robot(name), reduced(name)
    if kernel == "pinocchio":
        with compiled_switched_off(monkeypatch):
            rob = rob.copy()
            assert stacked_kernel(rob).compiled is None  # (built now, while switched off)
        rd = ReducedDynamics(rob)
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


# ---------------------------------------------------------------------- energy along Fig. 10
def _simpson(y: np.ndarray, h: float) -> float:
    if (y.size - 1) % 2:
        raise ValueError("Simpson's rule needs an even number of intervals")
    return float(h / 3 * (y[0] + y[-1] + 4 * y[1:-1:2].sum() + 2 * y[2:-1:2].sum()))


@functools.cache
def fig10_motion(n_samples: int = 1501, kind: str = "point"):
    t = np.linspace(0.0, 15.0, n_samples)
    U, dU, ddU = paper_input(t)
    tau, S = reduced("forging", kind).inverse_dynamics_trajectory(U, dU, ddU)
    return t, U, dU, ddU, tau, S


def test_work_equals_energy_change_along_fig10() -> None:
    rob = robot("forging")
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


# ---------------------------------------------------------------------- simulation
#: name -> (gravity override, u0, du0, dt). Arms A, C, D (crank-rocker driven at the crank,
#: no dead centre for any crank angle) start 0.2-0.3 rad from their hanging equilibrium. For B
#: and A_cylinder the hanging equilibrium lies on the other assembly branch, and under -z
#: gravity the boom falls through the change point / collinear dead centre at q2 = 0 within 2 s;
#: they run under +z gravity so they swing about q2 = π/2 on their own branch.
SIM_CASES = {
    "A": (None, [0.0, -1.9, 2.0], [0.3, 0.0, 0.0], 1e-3),   # fast crank (≈10 rad/s): dt 1 ms
    "B": ((0.0, 0.0, 9.81), [0.0, 1.2, 1.0], [0.3, 0.0, 0.0], 2e-3),
    "C": (None, [0.0, -0.5, 2.2], [0.3, 0.0, 0.0], 2e-3),
    "D": (None, [0.0, -1.6, 2.7], [0.3, 0.0, 0.0], 2e-3),
    "A_cylinder": ((0.0, 0.0, 9.81), [0.0, 0.1, 0.5], [0.3, 0.0, 0.0], 2e-3),
}


def _check_simulation(name: str, res, min_kinetic: float) -> None:
    scale = max(res.kinetic.max(), np.ptp(res.potential), np.abs(res.work).max())
    drift = res.energy_drift / scale
    print(f"{name}: drift {res.energy_drift:.2e} J (rel {drift:.1e}), residual "
          f"{res.residual.max():.1e}, min sigma {res.sigma_min.min():.3f}, K max "
          f"{res.kinetic.max():.3f} J")
    assert res.kinetic.max() > min_kinetic   # it really moved
    assert drift < DRIFT_REL_TOL
    assert res.residual.max() < SIM_RESIDUAL_TOL
    assert res.sigma_min.min() > SIGMA_CLEAR
    assert np.all(np.isfinite(res.S))


@pytest.mark.parametrize("name", list(SIM_CASES))
def test_simulation_conserves_energy_single_loop_arms(name: str) -> None:
    gravity, u0, du0, dt = SIM_CASES[name]
    rd = reduced(name, "point", gravity)
    res = rd.simulate(np.array(u0), np.array(du0), np.zeros(3), 2.0, dt)
    assert res.t[-1] == pytest.approx(2.0)
    assert np.allclose(res.work, 0.0)   # τ_u = 0 does no work
    _check_simulation(name, res, min_kinetic=0.1)


def test_simulation_conserves_energy_forging() -> None:
    """Constant τ_u = Ḡ(u0) holds the boom; a small initial velocity turns column and gripper.

    With the strokes also given a velocity (1 cm/s) the hydraulic equilibrium is unstable and
    the stroke runs out of its closable range within 2 s, so they start at rest here.
    """
    rob, rd = robot("forging"), reduced("forging")
    u0 = np.array([0.0, 0.15, 0.2, 0.0])
    g_bar = rd.compute_terms(rob.assemble(u0), np.zeros(rob.nq)).G_bar
    res = rd.simulate(u0, np.array([0.05, 0.0, 0.0, 0.3]), lambda t: g_bar, 2.0, 2e-3)
    assert np.ptp(res.U[:, 2]) > 1e-4        # the elbow cylinder moves under the rotation
    _check_simulation("forging", res, min_kinetic=0.01)


# ---------------------------------------------------------------------- point vs 6d closures
def test_6d_and_point_closures_give_the_same_tau_forging() -> None:
    _, _, _, _, tau_p, _ = fig10_motion(151, "point")
    _, _, _, _, tau_6, _ = fig10_motion(151, "6d")
    err = rel_err(tau_6, tau_p)
    print(f"forging 6d vs point along Fig. 10: rel {err:.1e}")
    assert err < KIND_REL_TOL


@pytest.mark.parametrize("name", ARM_NAMES)
def test_6d_and_point_closures_give_the_same_tau_arms(name: str) -> None:
    rd_p, rd_6 = reduced(name, "point"), reduced(name, "6d")
    worst = 0.0
    for u, du, ddu, _ in random_states(name, seed=3):
        tau_p = rd_p.inverse_dynamics(u, du, ddu).tau_u
        tau_6 = rd_6.inverse_dynamics(u, du, ddu).tau_u
        worst = max(worst, rel_err(tau_6, tau_p))
    print(f"{name} 6d vs point: rel {worst:.1e}")
    assert worst < KIND_REL_TOL


# ---------------------------------------------------------------------- loop-free limit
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


def test_serial_arm_simulation_is_rk4_on_aba() -> None:
    """Loop-free: simulate() must be RK4 on Pinocchio's ABA (written out here, same steps)."""
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(examples.serial_arm(3)))
    rd = ReducedDynamics(rob)
    data = rob.model.createData()
    u0, du0, tau, h, steps = np.array([0.3, -0.5, 1.0]), np.array([0.2, 0.0, -0.4]), \
        np.array([1.0, -2.0, 0.5]), 1e-3, 100

    def f(x: np.ndarray) -> np.ndarray:
        return np.concatenate([x[3:], pin.aba(rob.model, data, x[:3], x[3:], tau)])

    x = np.concatenate([u0, du0])
    for _ in range(steps):
        k1 = f(x)
        k2 = f(x + h / 2 * k1)
        k3 = f(x + h / 2 * k2)
        k4 = f(x + h * k3)
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    res = rd.simulate(u0, du0, tau, steps * h, h)
    np.testing.assert_allclose(res.U[-1], x[:3], rtol=0, atol=SERIAL_TOL)
    np.testing.assert_allclose(res.dU[-1], x[3:], rtol=0, atol=SERIAL_TOL)


def _ur5_urdf() -> Path:
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        pytest.skip("example-robot-data is not installed (pip install example-robot-data)")
    path = Path(str(dist.locate_file(
        "cmeel.prefix/share/example-robot-data/robots/ur_description/urdf/ur5_robot.urdf")))
    if not path.exists():
        pytest.skip(f"UR5 URDF not found at {path}")
    return path


def test_ur5_projection_onto_locked_joints_is_the_reduced_model() -> None:
    """UR5 (no hybrid_pin records): projecting its dynamics with R = the columns of three free
    joints (the other three locked, ṡ = R u̇, Ṙ = 0) equals Pinocchio's own
    ``buildReducedModel`` with those joints locked: another model, another rnea."""
    model = pin.buildModelFromUrdf(str(_ur5_urdf()))
    data = model.createData()
    rng = np.random.default_rng(5)
    free = [1, 2, 4]                      # joint ids kept; 3, 5, 6 locked
    locked = [j for j in range(1, model.njoints) if j not in free]
    R = np.zeros((model.nv, len(free)))
    for k, j in enumerate(free):
        R[model.joints[j].idx_v, k] = 1.0
    zero = np.zeros(model.nv)
    worst = 0.0
    for _ in range(N_STATES):
        q = pin.randomConfiguration(model)
        reduced_model = pin.buildReducedModel(model, locked, q)
        rdata = reduced_model.createData()
        u = np.array([q[model.joints[j].idx_q] for j in free])
        du, ddu = rng.normal(size=3), rng.normal(size=3)
        expected = pin.rnea(reduced_model, rdata, u, du, ddu)
        tau_u = compute_projected_inverse_dynamics(model, data, q, R @ du, R @ ddu, R)
        _, m_bar, c_bar, g_bar, _ = compute_projected_terms(model, data, q, R @ du, R, zero)
        scale = float(np.max(np.abs(expected)))
        worst = max(worst, float(np.max(np.abs(tau_u - expected))) / scale,
                    float(np.max(np.abs(m_bar @ ddu + c_bar + g_bar - expected))) / scale)
    print(f"UR5 projection vs reduced model: rel {worst:.1e}")
    assert worst < SERIAL_REL_TOL


# ---------------------------------------------------------------------- parallelogram = mimic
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
    rob, rd = robot("B"), reduced("B")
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


# ---------------------------------------------------------------------- misc API
def test_load_reduced_and_shape_errors() -> None:
    rd = load_reduced(FORGING_YAML)
    assert rd.n == 4 and rd.nq == 12
    with pytest.raises(ValueError, match=r"q1.*q12"):
        rd.inverse_dynamics(np.zeros(3), np.zeros(4), np.zeros(4))
    assert load_reduced(robot("A")).robot is robot("A")


def test_paper_input_derivatives() -> None:
    u, du, ddu = paper_input(np.array([0.0, 15.0]))
    np.testing.assert_allclose(u[-1], [np.pi, 0.25, 0.225, np.pi])
    np.testing.assert_allclose(du[0], [np.pi / 15, 0.01, 0.005, np.pi / 15])
    assert not ddu.any()
    u1, du1, _ = paper_input(3.0)
    assert u1.shape == du1.shape == (4,)


def test_run_dynamics_writes_csv_and_figure(tmp_path: Path) -> None:
    seen = []
    summary = run_dynamics(tmp_path / "out", t_end=15.0, n_samples=11, progress=seen.append,
                           robot=robot("forging"))
    assert seen == list(range(22))
    with summary["csv"].open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    lam_cols = [f"lambda_theta{k}_{ax}" for k in range(1, 5) for ax in ("x", "y")]
    assert rows[0] == list(DYNAMICS_HEADER) + lam_cols
    assert ",".join(rows[0]).startswith(
        "t,q1,q12,q22,q4,dq1,dq12,dq22,dq4,ddq1,ddq12,ddq22,ddq4,tau1,F12,F22,tau4,")
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (11, len(rows[0]))
    assert np.all(np.isfinite(table))
    # the CSV τ columns are the reduction's τ_u along the same input
    _, _, _, _, tau, _ = fig10_motion(11)
    np.testing.assert_allclose(table[:, 13:17], tau, rtol=1e-12, atol=1e-9)
    png = summary["png"]
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["max_abs"]["F22"] == pytest.approx(np.max(np.abs(tau[:, 2])))
