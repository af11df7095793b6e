"""Tests of hybrid_pin.reduction.tracker: a controller's per-state dynamics (issue 13).

The tracker and the per-state methods of ReducedDynamics against the robust path and
Pinocchio's constraintDynamics, by property on the property-test arms (planar point and 6d
closures, a cylinder, the mixed arm, the forging robot, the spatial Bennett weld and the
coupled bipod), states near (not at) dead centres included, and along the paper's Fig. 10
motion; warm starts from the mirror branch or far away give the described branch or a typed
error, never the mirror solution.

Oracles, none of which runs the fast path: the robust solver from the neutral pose
(``solve_assembly(..., quick=False)``), the closures' own R, ṡ and s̈ with one ``pin.rnea`` on
a data of its own, and ``pin.constraintDynamics``. Examples are derandomized and no database
is written; no timing is asserted."""

from __future__ import annotations

import functools

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import arm, forging, forging_and_dynamics, kkt_dynamics, mirror_state, random_u, rel
from _closure_oracle import acceleration as compute_acceleration
from _closure_oracle import r_map as compute_R
from _closure_oracle import velocity as compute_velocity
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from hybrid_pin import HybridPinError, build_robot, examples, spec_from_dict
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.assembly.quick import quick_newton
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import AssemblyModeError, LoopClosureError, SingularConfigurationError
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.tolerances import ASSEMBLY_TOL, SINGULAR_TOL

#: the issue's acceptance bound: fast and robust close the loops to round-off and run the same
#: algebra, constraintDynamics (mu = 1e-12) solves the same equations another way
REL_TOL = 1e-9
#: states of the controller's warm start before the checked one, at 1 kHz
TICK = 1e-3
WARM_TICKS = 3
SETTINGS = settings(max_examples=50, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
ARMS = ("forging", "forging", "A", "B", "C", "D", "A_cylinder", "mixed", "A:6d", "mixed:6d", "bennett",
        "bipod")


@functools.cache
def robot_of(name: str):
    if name == "bennett":
        return build_robot(spec_from_dict(examples.bennett_arm()))
    if name == "bipod":
        return build_robot(spec_from_dict(examples.coupled_arm()))
    base, _, kind = name.partition(":")
    return forging(kind or "point") if base == "forging" else arm(base, kind or "point")


@functools.cache
def dynamics_of(name: str) -> ReducedDynamics:
    return ReducedDynamics(robot_of(name))


def start_u(name: str, robot, rng: np.random.Generator) -> np.ndarray:
    """A random u where the arm closes away from dead centres (the Bennett arm in its branch
    for q2 in (0, π), the bipod with both strokes well inside their range)."""
    if name == "bennett":
        return np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.3, 2.9)])
    if name == "bipod":
        return np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5)])
    return random_u(name.partition(":")[0], rng)


def towards_a_dead_centre(robot, u0: np.ndarray, s0: np.ndarray, direction: np.ndarray,
                          back_off: float) -> np.ndarray | None:
    """u0 + t d with t a fraction ``back_off`` short of where the loops stop closing along d
    (a dead centre or the end of a closable range: σ_min of a J_z block falls towards it),
    found by bisection with the quick Newton alone; None if they close all the way."""
    kern = stacked_kernel(robot)
    lo, s_lo, hi, t = 0.0, s0, None, 0.05
    while t < 3.0:
        s, _ = quick_newton(kern, u0 + t * direction, s_lo, ASSEMBLY_TOL, SINGULAR_TOL)
        if s is None:
            hi = t
            break
        lo, s_lo, t = t, s, 2.0 * t
    if hi is None:
        return None
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        s, _ = quick_newton(kern, u0 + mid * direction, s_lo, ASSEMBLY_TOL, SINGULAR_TOL)
        if s is None:
            hi = mid
        else:
            lo, s_lo = mid, s
    return u0 + lo * (1.0 - back_off) * direction


def reference(robot, u: np.ndarray, du: np.ndarray, ddu: np.ndarray):
    """(s, ṡ, s̈, R, τ_u) by the robust solver from the neutral pose and the closures' own
    functions (no fast path)."""
    s = solve_assembly(robot, u, quick=False).s
    ds = compute_velocity(robot, s, du)
    dds = compute_acceleration(robot, s, ds, ddu)
    r_map = compute_R(robot, s)
    tau = r_map.T @ pin.rnea(robot.model, robot.model.createData(), s, ds, dds)
    return s, ds, dds, r_map, tau


def constraint_ddu(robot, s: np.ndarray, ds: np.ndarray, tau_u: np.ndarray) -> np.ndarray:
    tau = np.zeros(robot.nq)
    tau[robot.u_idx] = tau_u
    return kkt_dynamics(robot, s, ds, tau)[0][robot.u_idx]


def kkt_tol(rd, s: np.ndarray, ds: np.ndarray) -> float:
    """The bound on constraintDynamics' ü as an oracle: REL_TOL, or its own round-off where
    that is larger. Its KKT solve in floating point carries a relative error up to about
    cond(M̄)·ε; near a dead centre M̄ is ill-conditioned (cond 2e8 at σ_min 6e-4 on the forging
    robot: Pinocchio's ü then differs from the input by 1.1e-9, ours by 4e-13)."""
    cond = float(np.linalg.cond(rd.compute_terms(s, ds).M_bar))
    return max(REL_TOL, cond * float(np.finfo(float).eps))


def same_state(s: np.ndarray, s_ref: np.ndarray, sigma: float) -> bool:
    """The same closed state: both close to round-off, which near a dead centre still leaves
    z uncertain by ~1e-16 / σ_min (revolute coordinates compared modulo 2π)."""
    return float(np.max(np.abs(np.angle(np.exp(1j * (s - s_ref)))))) < 1e-12 / min(sigma, 1e-3)


def assert_fast_equals_robust(robot, rd, u, du, ddu, fast_s, fast_tau, fast_ds, s_ref, sigma):
    """The fast path's state is the robust solver's (to what closing to round-off pins down),
    and its results are the robust algebra's at that state (1e-9) and constraintDynamics'."""
    assert same_state(fast_s, s_ref, sigma), "another closed state (the mirror?)"
    _, ds, _, _, tau = reference_at(robot, fast_s, du, ddu)
    assert rel(fast_ds, ds) < REL_TOL
    assert rel(fast_tau, tau) < REL_TOL
    assert rel(constraint_ddu(robot, fast_s, fast_ds, fast_tau), ddu) < kkt_tol(rd, fast_s,
                                                                                  fast_ds)


def reference_at(robot, s, du, ddu):
    ds = compute_velocity(robot, s, du)
    dds = compute_acceleration(robot, s, ds, ddu)
    r_map = compute_R(robot, s)
    return s, ds, dds, r_map, r_map.T @ pin.rnea(robot.model, robot.model.createData(), s, ds, dds)


@pytest.mark.property
@SETTINGS
@given(name=st.sampled_from(ARMS), seed=st.integers(0, 2 ** 32 - 1),
       near=st.sampled_from([None, 1e-2, 1e-3, 1e-4]))
def test_fast_path_equals_robust_path_and_constraint_dynamics(name, seed, near):
    """Away from dead centres and near them (a fraction ``near`` short of where the loops stop
    closing along a random direction, approached at 1 kHz): the tracker, the warm per-call
    ReducedDynamics and its per-state methods against the robust path, and constraintDynamics."""
    robot, rd = robot_of(name), dynamics_of(name)
    rng = np.random.default_rng(seed)
    u = start_u(name, robot, rng)
    try:
        s_start = solve_assembly(robot, u, quick=False).s
    except HybridPinError:
        assume(False)
    du = rng.normal(size=robot.n_u) * 0.5
    if near is not None:  # towards a dead centre, then a little back (near, not at)
        direction = rng.normal(size=robot.n_u)
        direction *= np.where(robot.model.upperPositionLimit[robot.u_idx] < 1.0, 0.1, 1.0)
        direction /= np.linalg.norm(direction)
        u_near = towards_a_dead_centre(robot, u, s_start, direction, near)
        assume(u_near is not None)
        u, du = u_near, rng.uniform(0.1, 0.5) * direction  # the ticks before: further inside
    ddu = rng.normal(size=robot.n_u) * 2.0
    try:
        s_ref, ds_ref, _, r_ref, tau_ref = reference(robot, u, du, ddu)
        sigma = rd.compute_terms(s_ref, ds_ref).sigma_min
        ctrl = rd.tracker(u - WARM_TICKS * TICK * du)
    except HybridPinError:
        assume(False)
    for k in range(WARM_TICKS - 1, 0, -1):  # a controller at 1 kHz: the ticks before
        ctrl.inverse_dynamics(u - k * TICK * du, du, ddu)
    fast = ctrl.inverse_dynamics(u, du, ddu)
    assert_fast_equals_robust(robot, rd, u, du, ddu, fast.s, fast.tau_u, fast.ds, s_ref, sigma)
    ddu_fast = ctrl.forward_dynamics(u, du, fast.tau_u)
    assert rel(ddu_fast, ddu) < REL_TOL
    # the warm per-call path (its warm start: the previous example's state, anywhere)
    warm = rd.inverse_dynamics(u, du, ddu, check_limits=False)
    if robot.sequential:  # one closed state per assembly mode of each loop: the robust one
        assert_fast_equals_robust(robot, rd, u, du, ddu, warm.s, warm.tau_u, warm.ds, s_ref,
                                  sigma)
    else:  # coupled loops (the bipod): the modes do not single out one closed state, and a
        # start far away may reach another one in the described modes (so does the robust
        # solver from there): closed, in those modes, and exact at its own state
        assert np.abs(closure_oracle.residual(robot, warm.s)).max() < ASSEMBLY_TOL
        assert compute_assembly_modes(robot, warm.s) == {lp.name: lp.assembly_mode
                                                          for lp in robot.loops}
        assert_fast_equals_robust(robot, rd, u, du, ddu, warm.s, warm.tau_u, warm.ds, warm.s,
                                  sigma)
    # the per-state methods at the robust state itself
    terms = rd.compute_terms(s_ref, ds_ref)
    assert rel(terms.R, r_ref) < REL_TOL
    assert rel(terms.M_bar @ ddu + terms.C_bar_du + terms.G_bar, tau_ref) < REL_TOL
    assert rel(rd.forward_dynamics(s_ref, ds_ref, tau_ref), ddu) < REL_TOL
    assert rel(constraint_ddu(robot, s_ref, ds_ref, tau_ref), ddu) < kkt_tol(rd, s_ref, ds_ref)
    if sigma > 1e-2:  # away from dead centres the states agree to round-off: so do the results
        assert rel(fast.tau_u, tau_ref) < REL_TOL


@pytest.mark.parametrize("name", ["forging", "A", "mixed"])
def test_tracker_from_the_mirror_branch_gives_the_described_branch(name: str) -> None:
    """A tracker whose warm start is the mirror solution (its guess at construction, and its
    state before a call): the described branch, or a typed error, never the mirror."""
    robot, rd = robot_of(name), dynamics_of(name)
    rng = np.random.default_rng(7)
    u = start_u(name, robot, rng)
    s_ref = solve_assembly(robot, u, quick=False).s
    found = 0
    for lp in robot.loops:
        try:
            s_mirror = mirror_state(robot, u, lp.name)
        except (AssemblyModeError, LoopClosureError, SingularConfigurationError):
            continue
        if np.max(np.abs(s_mirror - s_ref)) < 1e-3:
            continue
        found += 1
        ctrl = rd.tracker(u, guess=s_mirror)
        assert np.max(np.abs(ctrl.s - s_ref)) < 1e-9, "the mirror solution came back"
        du = np.full(robot.n_u, 0.1)
        res = rd.inverse_dynamics(u + TICK * du, du, du, guess=s_mirror, check_limits=False)
        s_next = solve_assembly(robot, u + TICK * du, quick=False).s
        assert np.max(np.abs(res.s - s_next)) < 1e-9, "the mirror solution came back"
    assert found, "no loop closes in its mirror branch here"


@pytest.mark.parametrize("name", ["forging", "A", "B", "mixed"])
def test_tracker_jumps_beyond_a_newton_basin(name: str) -> None:
    """Calls far apart in u (the higher-order predictor extrapolates far past the basin, or
    backwards): the described branch at every call, as the robust solver from neutral, or the
    robust solver's own typed error."""
    robot, rd = robot_of(name), dynamics_of(name)
    rng = np.random.default_rng(3)
    u0 = start_u(name, robot, rng)
    du, ddu = np.full(robot.n_u, 0.3), np.zeros(robot.n_u)
    ctrl = rd.tracker(u0)
    for k in range(1, 4):  # warm ticks: the predictor now carries Ṙu̇ terms
        ctrl.inverse_dynamics(u0 + k * TICK * du, du, ddu)
    checked = 0
    for _ in range(6):
        u = start_u(name, robot, rng)  # anywhere: far from the last call
        try:
            s_ref = solve_assembly(robot, u, quick=False).s
        except HybridPinError as exc:
            with pytest.raises(type(exc)):
                ctrl.inverse_dynamics(u, du, ddu)
            continue
        got = ctrl.inverse_dynamics(u, du, ddu).s
        assert np.max(np.abs(np.angle(np.exp(1j * (got - s_ref))))) < 1e-9
        checked += 1
    assert checked


def test_tracker_near_a_dead_centre_gives_the_state_or_the_typed_error() -> None:
    """Walking the forging robot's elbow stroke into its dead centre (0.30 m) at 1 kHz: every
    call returns the described branch (as the robust solver) until the typed error, which is
    a SingularConfigurationError or a closure/branch error naming a loop, never a mirror."""
    robot, rd = robot_of("forging"), dynamics_of("forging")
    u = np.array([0.3, 0.2, 0.25, 0.1])
    du = np.array([0.0, 0.0, 0.2, 0.0])
    ctrl = rd.tracker(u)
    raised = None
    for k in range(1, 400):
        u_k = u + k * TICK * du
        try:
            s = ctrl.inverse_dynamics(u_k, du, np.zeros(4)).s
        except (SingularConfigurationError, LoopClosureError, AssemblyModeError) as exc:
            raised = exc
            break
        if k % 25 == 0:
            s_ref = solve_assembly(robot, u_k, quick=False).s
            assert np.max(np.abs(s - s_ref)) < 1e-9
    assert raised is not None and getattr(raised, "loop", None) in [lp.name for lp in robot.loops]


#: constraintDynamics is a different (regularized, mu = 1e-12) algorithm: as reduction/test_dynamics.py
CD_REL_TOL = 3e-10
#: Fig. 10 samples at 1 kHz checked one by one
N_TICKS = 200


def test_warm_inverse_dynamics_matches_robust_path_along_fig10() -> None:
    robot, rd = forging_and_dynamics()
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


@pytest.mark.parametrize("checked", [False, True])
def test_fast_forward_dynamics_matches_constraint_dynamics(checked: bool) -> None:
    """Also with ``checked`` (the action model's call: the inputs not checked again, the state
    kept) against Pinocchio's KKT dynamics."""
    robot, rd = forging_and_dynamics()
    ctrl = rd.tracker(paper_input(2.0)[0])
    rng = np.random.default_rng(13)
    worst = 0.0
    stage = rd.kept_stage() if checked else None
    for k in range(50):
        u, du, _ = paper_input(2.0 + 0.01 * k)
        tau_u = rng.normal(scale=50.0, size=robot.n_u)
        ddu = ctrl.forward_dynamics(u, du, tau_u, stage, checked).copy()
        s = ctrl.s
        ds = robot.velocity(s, du)
        tau = np.zeros(robot.nq)
        tau[robot.u_idx] = tau_u
        dds = kkt_dynamics(robot, s, ds, tau)[0]
        worst = max(worst, rel(ddu, dds[robot.u_idx]))
    print(f"tracker FD vs constraintDynamics: rel {worst:.1e}")
    assert worst < CD_REL_TOL


def test_near_dead_centre_fast_equals_robust() -> None:
    """A state near (not at) a dead centre: the fast path (or its fallback) agrees with the
    robust path, or both raise the same typed error."""
    robot, rd = forging_and_dynamics()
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
