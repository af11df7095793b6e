"""Tests of hybrid_pin.simulation: RK4 in the minimal state and its energy bookkeeping.

Oracles: K + P - W constant along a run (Pinocchio's energies), RK4 on Pinocchio's ABA for a
loop-free arm, written out here."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pinocchio as pin
import pytest
from _arms import EXCAVATOR_YAML, requires
from _dynamics import reduced_named, robot_named
from _spatial import bennett, full_jacobian

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.exceptions import HybridPinError, InputLimitError, MissingReferenceError, SpecError
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_simulate_library_errors_are_typed():
    """The integrator's own checks raise SpecError (still ValueError), naming the argument."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(
        examples.single_loop_arm("A", cylinder=True)))
    rd, u, zero = ReducedDynamics(robot), np.array([0.0, 0.1, 0.0]), np.zeros(3)
    calls: dict[str, tuple[Callable[[], object], type, str]] = {
        "dt > t_end (0 steps past 1e12)": (lambda: rd.simulate(u, zero, zero, 0.01, 1e300),
                                           SpecError, "dt"),
        "t_end inf": (lambda: rd.simulate(u, zero, zero, np.inf, 1e-3), SpecError, "t_end"),
        "1e300 steps": (lambda: rd.simulate(u, zero, zero, 1.0, 1e-300), InputLimitError,
                        "steps"),
    }
    for name, (call, kind, word) in calls.items():
        with pytest.raises(kind, match=word):
            call()
        assert issubclass(kind, HybridPinError) and issubclass(kind, ValueError), name


#: RK4 drift of K + P - W over 2 s, relative to the largest energy exchanged in the run: the
#: integration error ~dt⁴ (measured ≤ 5.1e-8, arm A's fast crank; others ≤ 6e-9): 20x
DRIFT_REL_TOL = 1e-6
#: closure residual along a simulation: the README's promise, no state above ASSEMBLY_TOL
SIM_RESIDUAL_TOL = 1e-12
#: smallest singular value of the J_z loop blocks that counts as clear of a dead centre [m/rad]
#: (the loops' own scale is 0.1-0.5 m; SINGULAR_TOL of the closures is 1e-8)
SIGMA_CLEAR = 0.05

#: loop-free reduction vs rnea: identical arithmetic up to the R = E products
SERIAL_TOL = 1e-10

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
    rd = reduced_named(name, "point", gravity)
    res = rd.simulate(np.array(u0), np.array(du0), np.zeros(3), 2.0, dt)
    assert res.t[-1] == pytest.approx(2.0)
    assert np.allclose(res.work, 0.0)   # τ_u = 0 does no work
    _check_simulation(name, res, min_kinetic=0.1)


def test_simulation_conserves_energy_forging() -> None:
    """Constant τ_u = Ḡ(u0) holds the boom; a small initial velocity turns column and gripper.

    With the strokes also given a velocity (1 cm/s) the hydraulic equilibrium is unstable and
    the stroke runs out of its closable range within 2 s, so they start at rest here.
    """
    rob, rd = robot_named("forging"), reduced_named("forging")
    u0 = np.array([0.0, 0.15, 0.2, 0.0])
    g_bar = rd.compute_terms(rob.assemble(u0), np.zeros(rob.nq)).G_bar
    res = rd.simulate(u0, np.array([0.05, 0.0, 0.0, 0.3]), lambda t: g_bar, 2.0, 2e-3)
    assert np.ptp(res.U[:, 2]) > 1e-4        # the elbow cylinder moves under the rotation
    _check_simulation("forging", res, min_kinetic=0.01)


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


#: K + P - W of a 0.4 s RK4 simulation (dt = 2 ms: error ~dt⁴, θ1 in [1.5, 1.86], clear of
#: the folded poses) relative to the gross energy flow ptp(K + P) + max|W| (measured 4.5e-11)
BENNETT_ENERGY_REL_TOL = 5e-9


def test_bennett_simulation_conserves_energy() -> None:
    """A 0.4 s simulation under gravity and constant τ_u: K + P - W stays constant."""
    rob = bennett()
    res = ReducedDynamics(rob).simulate([0.4, 1.5], [0.5, 0.8], np.array([0.3, 0.0]),
                                        t_end=0.4, dt=0.002)
    total = res.kinetic + res.potential
    flow = float(np.ptp(total) + np.max(np.abs(res.work)))
    err = res.energy_drift / flow
    print(f"Bennett simulation: energy drift {res.energy_drift:.1e} J, rel {err:.1e}, "
          f"θ1 in [{res.U[:, 1].min():.2f}, {res.U[:, 1].max():.2f}]")
    from hybrid_pin.assembly import ASSEMBLY_TOL

    # every state of the run closes all six weld components, not only the rows
    assert max(float(np.max(np.abs(full_jacobian(rob, s)[0]))) for s in res.S) < ASSEMBLY_TOL
    assert np.max(res.residual) < ASSEMBLY_TOL
    assert err < BENNETT_ENERGY_REL_TOL


# ------------------------------------------------------------- held actuators (issue 26, 7)
#: the mini excavator's drawn pose [rad, m, m, rad] (its limits' middles, bucket curled)
EXC_U0 = np.array([0.0, 0.3, 0.225, -0.9])
#: the holding force of a locked valve vs the same mixed solve on M̄ and b recovered from n + 1
#: inverse dynamics: both are round-off of O(1e4 N) forces through solves with M̄'s condition
#: number (~1e3): 1e-8 relative leaves a 1e4 margin and still sees any term left out
HOLD_RTOL = 1e-8
#: the oil column's swing 2δ = -2 F/K vs the simulated one: F and M̄ vary over the ~1 mm swing
#: (measured 1.1e-4 relative at K = 1e7 N/m)
SWING_RTOL = 1e-3


@pytest.fixture(scope="module")
def excavator():
    robot = hybrid_pin.build_robot(hybrid_pin.load_spec(EXCAVATOR_YAML))
    return robot, ReducedDynamics(robot)


def _inverse_terms(dyn: ReducedDynamics, u: np.ndarray, du: np.ndarray, **loads
                   ) -> tuple[np.ndarray, np.ndarray]:
    """(M̄, b) at (u, u̇) from the inverse dynamics alone (one rnea each): τ(ü) = M̄ ü + b is
    affine in ü, so b = τ(0) and M̄ e_j = τ(e_j) - b exactly up to round-off (``loads``: the
    keywords loads/payload of the run)."""
    n = len(u)
    b = dyn.inverse_dynamics(u, du, np.zeros(n), **loads).tau_u
    m_bar = np.column_stack([dyn.inverse_dynamics(u, du, e, **loads).tau_u - b
                             for e in np.eye(n)])
    return m_bar, b


#: the loads of the locked-valve runs: none, a 500 N tool force down, a 50 kg payload
LOCKED_LOADS = {"unloaded": {}, "tool-force": {"loads": [ExternalLoad("bucket_tip",
                                                                      (0.0, 0.0, -500.0))]},
                "payload": {"payload": 50.0}}


@pytest.mark.parametrize("case", list(LOCKED_LOADS))
def test_a_locked_valve_holds_its_stroke_and_reports_the_inverse_dynamics_force(excavator,
                                                                                case):
    """The boom valve shut, the bucket let go (its force 0): the boom stroke stays put to the
    last bit while the bucket swings, and the boom's reported force at every 10th sample is
    the one the inverse dynamics (with the same loads) needs for ü_boom = 0 with the others'
    input forces (solved here from M̄ and b of n + 1 inverse dynamics). Without the hold the
    same forces let the boom creep."""
    robot, dyn = excavator
    loads = LOCKED_LOADS[case]
    k = list(robot.u_names).index("boom_stroke")
    tau = dyn.inverse_dynamics(EXC_U0, np.zeros(4), np.zeros(4), **loads).tau_u  # holding
    tau[3] = 0.0  # the bucket let go
    held = dyn.simulate(EXC_U0, np.zeros(4), tau, 0.2, 2e-3, hold={"boom_stroke": None},
                        **loads)
    free = dyn.simulate(EXC_U0, np.zeros(4), tau, 0.2, 2e-3, **loads)
    assert np.all(held.U[:, k] == EXC_U0[k]) and np.all(held.dU[:, k] == 0.0)
    assert np.ptp(held.U[:, 3]) > 0.1  # the bucket swung: the held force had work to do
    assert np.ptp(free.U[:, k]) > 1e-3  # a force source creeps (measured 4.6 mm in 0.2 s)
    others = [j for j in range(4) if j != k]
    np.testing.assert_array_equal(held.tau[:, others], np.tile(tau[others], (len(held.t), 1)))
    f = others
    for row in range(0, len(held.t), 10):
        m_bar, b = _inverse_terms(dyn, held.U[row], held.dU[row], **loads)
        ddu_f = np.linalg.solve(m_bar[np.ix_(f, f)], tau[f] - b[f])
        expected = m_bar[k, f] @ ddu_f + b[k]
        assert held.tau[row, k] == pytest.approx(expected, rel=HOLD_RTOL), row
    assert held.energy_drift < 1e-6  # the locked joint does no work


def test_an_oil_column_swings_by_twice_its_static_deflection(excavator):
    """Every other actuator locked, the boom on an oil column of K = 1e7 N/m with no input
    force: from rest at u0 it sinks to the static deflection δ = -F/K (F its holding force at
    u0) and swings, undamped, between u0 and u0 + 2δ, reached after half the period
    T = 2π sqrt(M̄_bb / K) of the one-dof oscillator (M̄ and F from the inverse dynamics)."""
    robot, dyn = excavator
    k = list(robot.u_names).index("boom_stroke")
    m_bar, b = _inverse_terms(dyn, EXC_U0, np.zeros(4))
    stiffness = 1e7
    delta, period = -b[k] / stiffness, 2 * np.pi * np.sqrt(m_bar[k, k] / stiffness)
    tau = b.copy()
    tau[k] = 0.0
    hold = {name: None for name in robot.u_names if name != "boom_stroke"}
    hold["boom_stroke"] = stiffness
    res = dyn.simulate(EXC_U0, np.zeros(4), tau, period, period / 200, hold=hold)
    swing = res.U[:, k] - EXC_U0[k]
    assert swing.max() == pytest.approx(0.0, abs=SWING_RTOL * abs(delta))
    assert swing.min() == pytest.approx(2 * delta, rel=SWING_RTOL)
    assert res.t[int(np.argmin(swing))] == pytest.approx(period / 2, abs=2 * period / 200)
    np.testing.assert_allclose(res.tau[:, k], -stiffness * swing, rtol=0, atol=1e-9)


@pytest.mark.hostile
def test_hold_errors_name_the_joint(excavator):
    robot, dyn = excavator
    z = np.zeros(4)
    with pytest.raises(MissingReferenceError, match=r"hold\[nope\].*boom_stroke"):
        dyn.simulate(EXC_U0, z, z, 0.01, 1e-3, hold={"nope": None})
    with pytest.raises(SpecError, match=r"hold\[boom_stroke\].*stiffness K > 0"):
        dyn.simulate(EXC_U0, z, z, 0.01, 1e-3, hold={"boom_stroke": -1.0})
    with pytest.raises(SpecError, match=r"hold: .*at least one actuated joint not locked"):
        dyn.simulate(EXC_U0, z, z, 0.01, 1e-3, hold=dict.fromkeys(robot.u_names))
    with pytest.raises(SpecError, match=r"du0.*0 for the locked joints \['boom_stroke'\]"):
        dyn.simulate(EXC_U0, np.array([0, 0.1, 0, 0]), z, 0.01, 1e-3,
                     hold={"boom_stroke": None})


#: the boom stroke's travel in one 2 ms step near the end of that run is below this [m]
STEP_TRAVEL = 2e-3


def wide_excavator() -> hybrid_pin.HybridRobot:
    """The mini excavator with its boom stroke declared [0.5, 1.5] m: its loop closes only up to
    ~0.809 m, so a push past that ends the motion inside the declared range."""
    from _descriptions import excavator_with_boom_stroke

    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(excavator_with_boom_stroke(0.5, 1.5)))


def test_a_step_past_a_loops_closable_end_stops_with_its_time_and_the_run_before():
    """A constant push on the boom cylinder (the other joints held) extends it to the end of its
    closable stroke, inside the declared range: the loop's error carries the step's time and
    the run before it (as an end stop does), every recorded state closed, the last stroke short
    of the end by at most one step's travel. Oracles: the closure residual by Pinocchio's
    placements; the end from the closed form of the cylinder's triangle (``check``'s, ~0.809 m),
    not from the solver that failed. Before, the error had neither and the run was lost."""
    from _closure_oracle import residual

    from hybrid_pin.assembly.robust import closable_stroke_range

    robot = wide_excavator()
    dyn = ReducedDynamics(robot)
    u0 = np.array([0.0, 0.75, 0.225, 0.0])
    k = robot.u_names.index("boom_stroke")
    tau = dyn.inverse_dynamics(u0, np.zeros(4), np.zeros(4)).tau_u
    tau[k] += 1e5
    with pytest.raises(HybridPinError, match="boom_cyl") as info:
        dyn.simulate(u0, np.zeros(4), tau, 2.0, 0.002,
                     hold={"q1": None, "stick_stroke": None, "q4": None})
    exc = info.value
    res = exc.result
    assert 0.0 < exc.time < 2.0 and len(res.t) >= 2 and res.t[-1] < exc.time
    assert any("the run up to there is the error's .result" in n for n in exc.__notes__)
    assert all(np.abs(residual(robot, s)).max() < 1e-9 for s in res.S)
    _, _, end = closable_stroke_range(robot, robot.loop("boom_cyl"), res.S[-1])
    assert 0.8 < end < 0.82 and end - STEP_TRAVEL < res.U[-1, k] < end
    assert np.all(np.diff(res.U[:, k]) > 0)  # (pushed out all the way)
