"""Tests of hybrid_pin.reduction.trajectory: the dynamics of many states at once.

The compiled walk (:func:`inverse_dynamics_walked`: the compiled engine over all samples, one
rnea per sample) against the minimal-form oracle at the walk's own states
(tests/_minimal_oracle.py: rnea and the closure oracle's R and Ṙu̇), and against the per-state
stepper (:func:`inverse_dynamics_stepped`) for its errors, on the forging robot, chain arms
and, by property (hypothesis), random arms and smooth motions: the same τ_u (relative 1e-9) at
states that close, or the same typed error for the same loop;
the forward dynamics of many states against Pinocchio's constrained dynamics, the per-state
call and the compiled-off route. Arms the compiled walk does not serve (coupled, 6d or spatial
loops: no structural det-sign monitor) take the stepped route on both sides. Property examples are
derandomized and no example database is written."""

from __future__ import annotations

import contextlib
import functools
import traceback

import _closure_oracle as closure_oracle
import _minimal_oracle as minimal
import numpy as np
import pytest
from _arms import arm, random_u, robot_by_name, stepped_route
from _dynamics import constraint_dynamics, random_u_assembling, reduced_named, rel_err, robot_named
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import hybrid_pin
from hybrid_pin import AssemblyModeError, HybridPinError, build_robot, examples, spec_from_dict
from hybrid_pin.assembly import ASSEMBLY_TOL, compute_assembly_modes
from hybrid_pin.assembly.trajectory import walks
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics, inverse_dynamics_stepped
from hybrid_pin.reduction.trajectory import inverse_dynamics_walked, walks_states

#: same quantities by two algorithms in double precision; both assemble to 1e-12 residual,
#: which moves z by ~1e-12 and τ_u by ~1e-12 relative
AGREE_RTOL = 1e-9
#: the tests of the compiled walk itself (without numba the public route is the stepped one)
needs_walk = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

#: fewest samples of a property example (the walk serves any length; 32 keeps the derandomized
#: examples of the former batch-kernel tests, MIN_ERRORS of which reach an error)
MIN_SAMPLES = 32


def walked(robot, U, dU, ddU):
    """τ_u, S by the compiled walk (asserting that it serves ``robot``)."""
    assert walks(robot)
    rd = ReducedDynamics(robot)
    return inverse_dynamics_walked(robot, U, dU, ddU, rd.model, rd.data)


def stepped(robot, U, dU, ddU):
    """τ_u, S by the per-state stepper (the warm step of each sample: the second route whose
    errors the walk's must equal)."""
    return inverse_dynamics_stepped(ReducedDynamics(robot.copy()).engine, U, dU, ddU, None)


def oracle_tau(robot, S, dU, ddU):
    """τ_u of each sample at the walk's own states by the minimal-form oracle (rnea and the
    closure oracle's R and Ṙu̇, tests/_minimal_oracle.py), each state checked closed."""
    return np.array([minimal.inverse_dynamics(robot, s, du, ddu)[0]
                     for s, du, ddu in zip(S, dU, ddU)])


@needs_walk
def test_walked_inverse_dynamics_equals_the_pinocchio_stepper_forging():
    robot = robot_by_name("forging")
    t = np.linspace(0.0, 15.0, 600)
    U, dU, ddU = paper_input(t)
    tau_b, S_b = walked(robot, U, dU, ddU)
    tau_o = oracle_tau(robot, S_b, dU, ddU)
    assert np.abs(tau_b - tau_o).max() <= AGREE_RTOL * np.abs(tau_o).max()
    assert np.array_equal(S_b[:, list(robot.u_idx)], U)
    assert max(np.abs(closure_oracle.residual(robot, s)).max() for s in S_b) < ASSEMBLY_TOL
    wanted = {lp.name: lp.assembly_mode for lp in robot.loops}
    assert all(compute_assembly_modes(robot, s) == wanted for s in S_b[::25])


@needs_walk
@pytest.mark.parametrize("m", [1, 3, 8])
def test_walk_on_chain_arms(m):
    robot = build_robot(spec_from_dict(examples.chain_arm(m)))
    t = np.linspace(0.0, 2.0, 120)
    U = np.zeros((len(t), robot.n_u))
    dU = np.zeros_like(U)
    ddU = np.zeros_like(U)
    U[:, 0], dU[:, 0] = 0.3 * t, 0.3
    for k in range(1, m + 1):
        U[:, k] = 0.05 + 0.03 * np.sin(t + k)
        dU[:, k] = 0.03 * np.cos(t + k)
        ddU[:, k] = -0.03 * np.sin(t + k)
    tau_b, S_b = walked(robot, U, dU, ddU)
    tau_o = oracle_tau(robot, S_b, dU, ddU)
    assert np.abs(tau_b - tau_o).max() <= AGREE_RTOL * max(1.0, np.abs(tau_o).max())


@needs_walk
@pytest.mark.filterwarnings("error")
def test_walk_jump_between_held_poses_no_warning():
    """u held, then a jump to another held pose (the walk stops at the sample its Newton does
    not close and hands it to the robust solver, then goes on): the stepper's branch, the
    oracle's τ_u, and no numpy warning (found in review of the former batch kernel)."""
    robot = robot_by_name("forging")
    ua, ub = np.array([0.3, 0.05, 0.05, 0.4]), np.array([0.3, 0.3, 0.28, 0.4])
    U = np.vstack([np.tile(ua, (20, 1)), np.tile(ub, (20, 1))])
    zero = np.zeros_like(U)
    tau_b, S_b = walked(robot, U, zero, zero)
    tau_s, S_s = stepped(robot, U, zero, zero)
    assert np.allclose(S_b, S_s, rtol=0.0, atol=1e-9)  # (the same branch after the jump)
    tau_o = oracle_tau(robot, S_b, zero, zero)
    assert np.abs(tau_b - tau_o).max() <= AGREE_RTOL * max(1.0, np.abs(tau_o).max())


T_END = 2.0  # [s]

#: examples per property in the slow study (pytest -m slow); the default run has 25
SLOW_EXAMPLES = 400
SETTINGS = settings(max_examples=25, deadline=None, derandomize=True, database=None,
                    suppress_health_check=[HealthCheck.too_slow])


@functools.cache
def chain(m: int, length: float):
    return build_robot(spec_from_dict(examples.chain_arm(m, link_length=length)))


def sine_motion(n_samples: int, mid: np.ndarray, amp: np.ndarray, rate: np.ndarray,
                phase: np.ndarray):
    """u = mid + amp sin(rate t + phase) and its two time derivatives, (N, n) each."""
    t = np.linspace(0.0, T_END, n_samples)[:, None]
    arg = rate * t + phase
    return (mid + amp * np.sin(arg), amp * rate * np.cos(arg), -amp * rate ** 2 * np.sin(arg))


#: examples run, examples where both routes raised, and of those the ones the compiled walk
#: stopped at (decided by the stepper's verdict on the sample it did not close)
TALLY = {"examples": 0, "errors": 0, "walked": 0}
#: the default run's arm property must reach at least this many error cases (of 25)
MIN_ERRORS = 3


def outcome(fn):
    """(result, None) or (None, (error type, loop/joint named, message, raised where the
    compiled walk stopped))."""
    try:
        return fn(), None
    except HybridPinError as exc:
        own = any(fr.name == "_verdict" for fr in traceback.extract_tb(exc.__traceback__))
        return None, (type(exc).__name__, getattr(exc, "loop", None), str(exc), own)


def assert_same(robot, U, dU, ddU):
    """The public trajectory route (the compiled walk where it serves) against the oracle and
    the per-state stepper: the same τ_u, or the same error for the same loop."""
    rd = ReducedDynamics(robot)
    batch, err_b = outcome(lambda: rd.inverse_dynamics_trajectory(U, dU, ddU,
                                                                  check_limits=False))
    single, err_s = outcome(lambda: stepped(robot, U, dU, ddU))
    TALLY["examples"] += 1
    if err_s is not None or err_b is not None:
        assert err_b is not None and err_s is not None, (err_b, err_s)
        assert err_b[:2] == err_s[:2], (err_b, err_s)
        TALLY["errors"] += 1
        TALLY["walked"] += bool(err_b[3])
        return False
    (tau_b, S_b), (tau_s, _) = batch, single
    tau_o = oracle_tau(robot, S_b, dU, ddU)
    scale = max(1.0, float(np.abs(tau_o).max()))
    assert np.abs(tau_b - tau_o).max() <= AGREE_RTOL * scale
    assert np.abs(tau_s - tau_o).max() <= AGREE_RTOL * scale
    assert max(float(np.abs(closure_oracle.residual(robot, s)).max()) for s in S_b) < ASSEMBLY_TOL
    return True


CHAIN_ARGS = dict(m=st.integers(1, 4), length=st.sampled_from([0.25, 0.3, 0.4]),
                  n_samples=st.integers(MIN_SAMPLES, 400),
                  seed=st.integers(0, 2 ** 32 - 1), stroke_amp=st.floats(0.0, 0.06))
ARM_ARGS = dict(name=st.sampled_from(["A", "B", "C", "D", "A_cylinder", "mixed"]),
                n_samples=st.integers(MIN_SAMPLES, 300), seed=st.integers(0, 2 ** 32 - 1),
                scale=st.floats(0.0, 3.0))


def chain_property(m, length, n_samples, seed, stroke_amp):
    """Random chain arms (m cylinders) and motions; strokes up to ±6 cm about 5 cm."""
    robot = chain(m, length)
    rng = np.random.default_rng(seed)
    n = robot.n_u
    strokes = np.array([name.startswith("qr") for name in robot.u_names])
    mid = np.where(strokes, 0.05, rng.uniform(-1.0, 1.0, n))
    amp = np.where(strokes, stroke_amp, rng.uniform(0.0, 1.5, n))
    U, dU, ddU = sine_motion(n_samples, mid, amp, rng.uniform(0.1, 3.0, n),
                             rng.uniform(0.0, 2 * np.pi, n))
    assert_same(robot, U, dU, ddU)


def arm_property(name, n_samples, seed, scale):
    """The single-loop arms and the mixed arm over random motions about a random assembled
    configuration; ``scale`` above ~1 reaches dead centres and unclosable strokes, where both
    routes must raise the same error for the same loop."""

    robot = arm(name)
    rng = np.random.default_rng(seed)
    n = robot.n_u
    mid = random_u(name, rng)
    amp = scale * np.where(robot.model.upperPositionLimit[robot.u_idx] < 1.0, 0.1, 1.0)
    U, dU, ddU = sine_motion(n_samples, mid, amp * rng.uniform(0.0, 1.0, n),
                             rng.uniform(0.1, 3.0, n), rng.uniform(0.0, 2 * np.pi, n))
    assert_same(robot, U, dU, ddU)


@pytest.mark.property
@SETTINGS
@given(**CHAIN_ARGS)
def test_chain_arms_walk_equals_pinocchio_stepper(**kw):
    chain_property(**kw)


@SETTINGS
@given(**ARM_ARGS)
def _example_arms_property(**kw):
    arm_property(**kw)


@pytest.mark.property
def test_example_arms_walk_equals_pinocchio_stepper():
    """The arm property over the default examples; errors must be among them."""
    before = dict(TALLY)
    _example_arms_property()
    runs, errors, own = (TALLY[k] - before[k] for k in ("examples", "errors", "walked"))
    print(f"arm property: {runs} examples, {errors} reached an error on both routes, "
          f"{own} of them where the compiled walk stopped")
    assert errors >= MIN_ERRORS


@pytest.mark.property
@pytest.mark.slow
@settings(SETTINGS, max_examples=SLOW_EXAMPLES)
@given(**CHAIN_ARGS)
def test_chain_arms_walk_equals_pinocchio_stepper_long(**kw):
    """The same property over SLOW_EXAMPLES examples (``pytest -m slow``)."""
    chain_property(**kw)


@pytest.mark.property
@pytest.mark.slow
@settings(SETTINGS, max_examples=SLOW_EXAMPLES)
@given(**ARM_ARGS)
def test_example_arms_walk_equals_pinocchio_stepper_long(**kw):
    arm_property(**kw)


@pytest.mark.property
def test_unclosable_stroke_raises_the_same_error_on_both_routes():
    """A stroke driven past the cylinder's closable range: the compiled walk raises the same
    LoopClosureError, for the same loop, as the per-state stepper (not a wrong number)."""
    robot = chain(2, 0.3)
    n = robot.n_u
    strokes = np.array([name.startswith("qr") for name in robot.u_names])
    U, dU, ddU = sine_motion(60, np.where(strokes, 0.05, 0.2), np.where(strokes, 2.0, 0.0),
                             np.ones(n), np.zeros(n))
    assert not assert_same(robot, U, dU, ddU)
    with pytest.raises(HybridPinError, match="cyl1"):  # past the stroke limit on purpose:
        # this tests the closure error beyond the closable range, not the limit check
        ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU, check_limits=False)


@pytest.mark.property
def test_motion_through_a_dead_centre_raises_on_both_routes():
    """Arm B's parallelogram driven through flat (q2 = 0): continuing the motion flips its
    assembly mode. Both routes raise AssemblyModeError naming it (before, the robust solver
    jumped to the antiparallelogram and the dynamics went on with a wrong state)."""
    robot = arm("B")
    U, dU, ddU = sine_motion(120, np.array([0.0, 0.0, 0.2]), np.array([0.0, 0.6, 0.0]),
                             np.full(3, 2.0), np.full(3, np.pi / 2))
    assert not assert_same(robot, U, dU, ddU)
    # through q2 = 0, below q2's lower limit (0.2) on purpose: a test of the branch check at
    # the dead centre, not of the limit check
    with pytest.raises(AssemblyModeError, match="parallelogram.*dead centre"):
        ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU, check_limits=False)
    with pytest.raises(AssemblyModeError, match="parallelogram"):
        ReducedDynamics(robot).simulate(np.array([0.0, 0.6, 0.0]), np.array([0.0, -20.0, 0.0]),
                                        np.zeros(3), 0.3, 1e-2, stop_at_limits=False)


#: s̈ from Eq. (15) and ü from Eq. (17) vs Pinocchio's constrained dynamics (a different
#: algorithm, regularized by mu = 1e-12; measured ≤ 2.6e-12, mixed arm): relative, max norm
DDS_REL_TOL = 3e-10

#: forward dynamics of many states vs the per-state call and the compiled-off route: the same
#: equations through different kernels (README: 3e-13): ~300x
ROUTES_REL_TOL = 1e-10


@needs_walk
@pytest.mark.parametrize("name", ["forging", "A_cylinder", "mixed"])
def test_forward_dynamics_trajectory_matches_constraint_dynamics(name: str) -> None:
    """The forward dynamics of 40 random assembled states (random u̇ and τ_u; the compiled
    engine's at_states, which serves the mixed arm too) against Pinocchio's constrained
    dynamics under τ = [τ_u; 0], state by state, against the per-state forward_dynamics and
    against the stepped route."""
    rob, rd = robot_named(name), reduced_named(name)
    assert walks_states(rob)
    rng = np.random.default_rng(11)
    n_states = 40
    S = np.array([rob.assemble(random_u_assembling(name, rng)) for _ in range(n_states)])
    dS = np.array([rob.velocity(s, rng.normal(size=rob.n_u)) for s in S])
    TAU = rng.normal(scale=20.0, size=(n_states, rob.n_u))
    ddu = rd.forward_dynamics_trajectory(S, dS, TAU)
    with stepped_route():
        ddu_off = rd.forward_dynamics_trajectory(S, dS, TAU)
    tau = np.zeros(rob.nq)
    for k in range(n_states):
        tau[rob.u_idx] = TAU[k]
        dds_pin, _ = constraint_dynamics(rob, S[k], dS[k], tau)
        assert rel_err(ddu[k], dds_pin[rob.u_idx]) < DDS_REL_TOL, k
        assert rel_err(ddu[k], rd.forward_dynamics(S[k], dS[k], TAU[k])) < ROUTES_REL_TOL, k
        assert rel_err(ddu[k], ddu_off[k]) < ROUTES_REL_TOL, k


@pytest.mark.parametrize("field", ["s", "ds"])
def test_forward_dynamics_trajectory_refuses_bad_states(field: str) -> None:
    """A state that is not closed, or whose ṡ violates J ṡ = 0, among closed ones: both routes
    raise the per-state call's error naming the loop and the state."""
    rob, rd = robot_named("forging"), reduced_named("forging")
    rng = np.random.default_rng(4)
    S = np.array([rob.assemble(random_u_assembling("forging", rng)) for _ in range(12)])
    dS = np.array([rob.velocity(s, rng.normal(size=rob.n_u)) for s in S])
    (S if field == "s" else dS)[5, rob.z_idx[0]] += 1e-3
    error = hybrid_pin.NotAssembledError if field == "s" else hybrid_pin.IncompatibleVelocityError
    for route in (contextlib.nullcontext, stepped_route):
        with route(), pytest.raises(error, match="theta") as err:
            rd.forward_dynamics_trajectory(S, dS, np.zeros((12, rob.n_u)))
        assert err.value.sample == 5


def test_forward_dynamics_trajectory_refuses_a_dead_centre() -> None:
    """Arm B's parallelogram 1e-7 rad from flat (assembled without the conditioning check):
    the walked and the stepped route raise SingularConfigurationError naming it."""
    from hybrid_pin.assembly import solve_assembly

    rob, rd = robot_named("B"), reduced_named("B")
    S = np.array([rob.assemble(np.array([0.1, 0.5 + 0.01 * k, 0.2])) for k in range(40)])
    S[7] = solve_assembly(rob, np.array([0.0, 1e-7, 0.0]), check_conditioning=False).s
    dS, TAU = np.zeros_like(S), np.zeros((40, rob.n_u))
    for route in (contextlib.nullcontext, stepped_route):
        with route(), pytest.raises(hybrid_pin.SingularConfigurationError,
                                    match="parallelogram") as err:
            rd.forward_dynamics_trajectory(S, dS, TAU)
        assert err.value.sample == 7
