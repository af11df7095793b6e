"""Tests of hybrid_pin.reduction.fast (the per-state checks) and of the one per-state path of
ReducedDynamics they serve (issue 24, items 2 and 3): the stepper's warm step
(compiled where it serves, the robust solver once where it does not decide) and Pinocchio's tree
dynamics, with or without guess, loads or payload, for the dynamics, a tracker and a simulator.

Oracles: the minimal-form oracle (tests/_minimal_oracle.py: rnea, crba, the closure oracle's
R and Ṙu̇, an RK4 on its forward dynamics); Pinocchio's constraintDynamics; a cold robust
assembly; spies that count the engine calls. The input
checks are compared with the errors of the full path (the same typed error, nothing changed in
the warm start).

Tolerance: dynamics along a motion 1e-9 relative (as tests/test_compiled: the same quantities
by two evaluations whose Newton iterates stop at different round-off).
"""

from __future__ import annotations

import _closure_oracle as closure_oracle
import _minimal_oracle as minimal
import numpy as np
import pinocchio as pin
import pytest
from _arms import (
    DATA_ARMS,
    forging,
    kkt_dynamics,
    mirror_state,
    model_with_point_mass,
    rel,
)
from _closure_oracle import r_map as compute_R

import hybrid_pin
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.exceptions import HybridPinError, JointLimitError
from hybrid_pin.kernels import compiled, stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

pytestmark = pytest.mark.skipif(not compiled_available(), reason="numba is not installed")

DYN_TOL = 1e-9


def scaled_inertias(robot, factor: float) -> None:
    model = robot.model
    for j in range(1, model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                        inertia.inertia * factor)


def test_a_new_dynamics_reads_edited_inertias(monkeypatch):
    """Inertias and gravity edited in place after the robot was used: a new ReducedDynamics
    gives the τ_u of the Pinocchio path on the same edit (not the stale compiled copy)."""
    robot = forging().copy()
    U, dU, ddU = paper_input(np.arange(5) * 1e-3)
    first = ReducedDynamics(robot)
    for k in range(3):
        first.inverse_dynamics(U[k], dU[k], ddU[k])
    scaled_inertias(robot, 1.25)
    robot.model.gravity.linear = np.array([0.5, 0.0, -9.0])
    fast = ReducedDynamics(robot)
    for k in range(U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        assert rel(a.tau_u, minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])[0]) < DYN_TOL


def engine_spy(monkeypatch, stepper) -> dict[str, int]:
    """Counts of the engine calls of ``stepper``: compiled warm steps, geometric verdicts on a
    state a step closed but left UNDECIDED, and robust solves (the Newton is the compiled
    one only: the stepper has no other)."""
    from hybrid_pin.assembly import robust as robust_module
    from hybrid_pin.assembly import stepper as stepper_module

    counts = {"compiled": 0, "verdict": 0, "robust": 0}
    inner = stepper._compiled_step

    def compiled(*args):
        counts["compiled"] += 1
        return inner(*args)

    def counted(name, fn, mine):
        def spy(*args, **kwargs):
            counts[name] += mine(args)  # (only this stepper's calls: the oracle's run too)
            return fn(*args, **kwargs)
        return spy

    monkeypatch.setattr(stepper, "_compiled_step", compiled)
    monkeypatch.setattr(stepper_module, "undecided",
                        counted("verdict", stepper_module.undecided,
                                lambda args: args[0] is stepper.kern))
    monkeypatch.setattr(stepper_module, "solve_assembly",
                        counted("robust", stepper_module.solve_assembly,
                                lambda args: args[0] is stepper.robot))
    monkeypatch.setattr(robust_module, "solve_assembly",  # (robust_step's, in assembly.robust)
                        counted("robust", robust_module.solve_assembly,
                                lambda args: args[0] is stepper.robot))
    return counts


@pytest.mark.parametrize("option", ["none", "guess", "loads", "payload"])
def test_every_option_takes_the_one_compiled_step(monkeypatch, option):
    """Along the Fig. 10 motion every warm call after the first takes one compiled step (no
    quick Newton, no robust solve) with or without guess, loads or payload, and its τ_u and
    lifted state are those of the Pinocchio path with the same option."""
    from hybrid_pin.reduction import ExternalLoad

    robot = forging().copy()
    fast = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(30) * 1e-3)
    first = fast.inverse_dynamics(U[0], dU[0], ddU[0])
    counts = engine_spy(monkeypatch, fast.engine.stepper)
    prev = first.s
    for k in range(1, U.shape[0]):
        kw = {"none": {}, "guess": {"guess": prev},
              "loads": {"loads": [ExternalLoad("E", force=(0.0, 0.0, -500.0))]},
              "payload": {"payload": 50.0}}[option]
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k], **kw)
        minimal.check_assembled(robot, a.s, U[k])
        assert rel(a.s, prev) < 0.05  # (the same branch: 1 ms of a smooth motion)
        want = minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k], loads=kw.get("loads", ()),
                                        payload=kw.get("payload", 0.0))
        for x, y in zip((a.tau_u, a.ds, a.dds), want):
            assert rel(x, y) < DYN_TOL
        prev = a.s
    assert counts == {"compiled": U.shape[0] - 1, "verdict": 0, "robust": 0}


def undecided_arm(name: str) -> hybrid_pin.HybridRobot:
    """An arm whose det signs do not decide its branch (``CompiledKernel.quick_ok`` False): a
    6d closure, a Bennett loop (spatial, full gap), a coupled J_z, a pivot-and-slide loop."""
    from hybrid_pin import examples

    if name == "forging6d":
        return forging("6d")
    if name in ("bennett", "coupled"):
        arm = examples.bennett_arm() if name == "bennett" else examples.coupled_arm()
        return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    return hybrid_pin.load(DATA_ARMS / f"{name}.yaml")


@pytest.mark.parametrize("name", ["forging6d", "bennett", "coupled", "slider_b"])
def test_arms_without_a_deciding_det_sign_take_the_compiled_newton(monkeypatch, name):
    """On arms whose det signs do not decide the branch, every warm call after the first is one
    compiled step, whose closed state gets one geometric verdict; no robust solve, and no other
    Newton (there is none: issue 24, item 1). τ_u, ṡ and s̈ are those of the minimal-form
    oracle (1e-9 relative) along a smooth motion of 30 ms."""
    robot = undecided_arm(name)
    assert not stacked_kernel(robot).compiled.quick_ok
    lo, hi = (robot.model.lowerPositionLimit[robot.u_idx],
              robot.model.upperPositionLimit[robot.u_idx])
    t, w = np.arange(30) * 1e-3, 2.0 * np.pi
    d = np.linspace(0.5, 1.0, robot.n_u)
    U = 0.05 * (1.0 - np.cos(w * t))[:, None] * d + 0.5 * (lo + hi) + 0.1 * (hi - lo)
    dU, ddU = 0.05 * w * np.sin(w * t)[:, None] * d, 0.05 * w * w * np.cos(w * t)[:, None] * d
    rd = ReducedDynamics(robot)
    rd.inverse_dynamics(U[0], dU[0], ddU[0])
    counts = engine_spy(monkeypatch, rd.engine.stepper)
    for k in range(1, t.size):
        a = rd.inverse_dynamics(U[k], dU[k], ddU[k])
        for x, y in zip((a.tau_u, a.ds, a.dds), minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])):
            assert rel(x, y) < DYN_TOL
    assert counts == {"compiled": t.size - 1, "verdict": t.size - 1, "robust": 0}


@pytest.mark.parametrize("name", ["forging6d", "coupled", "slider_b"])
def test_a_guess_in_the_mirror_branch_is_not_accepted_where_det_signs_do_not_decide(name):
    """The compiled Newton closes from a guess in another branch of one loop (the mirror
    state, by the robust solver on a copy asking for that branch); the geometric verdict
    refuses it and the robust solver closes the described branch: its modes are the described
    ones (compute_assembly_modes on Pinocchio's placements), it is closed (the closure oracle)
    and, for sequential loops, it is the state of a cold assembly."""
    robot = undecided_arm(name)
    lo, hi = (robot.model.lowerPositionLimit[robot.u_idx],
              robot.model.upperPositionLimit[robot.u_idx])
    u = lo + (hi - lo) * np.random.default_rng(0).uniform(0.1, 0.9, robot.n_u)
    want = robot.assemble(u)
    wanted = {lp.name: lp.assembly_mode for lp in robot.loops}
    flipped = 0
    for lp in robot.loops:
        try:
            mirror = mirror_state(robot, u, lp.name)
        except HybridPinError:  # (this loop has no other branch at u)
            continue
        assert compute_assembly_modes(robot, mirror) != wanted
        flipped += 1
        got = ReducedDynamics(robot).inverse_dynamics(u, np.zeros(robot.n_u),
                                                      np.zeros(robot.n_u), guess=mirror)
        assert compute_assembly_modes(robot, got.s) == wanted
        assert np.abs(closure_oracle.residual(robot, got.s)).max() < 1e-12
        if robot.sequential:  # (coupled loops: the modes do not single out one closed state)
            assert rel(got.s, want) < 1e-9
    assert flipped


def test_a_state_the_warm_step_cannot_close_runs_the_robust_solver_once(monkeypatch):
    """A start the warm step cannot close (a guess whose z is 1 rad off: its residual is beyond
    what the quick Newton takes on): one compiled step, then the robust solver once; no fast
    path is tried a second time (issue 24, item 3). The state is that of a cold assembly."""
    robot = forging().copy()
    rd = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(3) * 1e-3)
    for k in range(2):
        last = rd.inverse_dynamics(U[k], dU[k], ddU[k])
    counts = engine_spy(monkeypatch, rd.engine.stepper)
    guess = last.s.copy()
    guess[robot.z_idx] += 1.0
    got = rd.inverse_dynamics(U[2], dU[2], ddU[2], guess=guess)
    assert counts == {"compiled": 1, "verdict": 0, "robust": 1}
    want = forging().copy().assemble(U[2])
    assert rel(got.s, want) < DYN_TOL


def warm_dynamics(robot=None):
    """A ReducedDynamics warm after two Fig. 10 ticks, and the third tick's (u, u̇, ü)."""
    rd = ReducedDynamics(robot if robot is not None else forging().copy())
    U, dU, ddU = paper_input(np.arange(3) * 1e-3)
    for k in range(2):
        rd.inverse_dynamics(U[k], dU[k], ddU[k], check_limits=False)
    return rd, U[2], dU[2], ddU[2]


@pytest.mark.parametrize("which", [0, 1, 2])
@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_refused_inputs_raise_and_change_nothing(which, bad):
    """A non-finite u, u̇ or ü from a warm start: the full path's ValueError naming it, and
    the warm start as it was."""
    rd, *args = warm_dynamics()
    prev = rd.engine.stepper.prev.copy()
    args[which] = args[which].copy()
    args[which][1] = bad
    with pytest.raises(ValueError, match=("u", "du", "ddu")[which] + " has non-finite"):
        rd.inverse_dynamics(*args)
    assert np.array_equal(rd.engine.stepper.prev, prev)


def test_limits_from_a_warm_start():
    """u beyond an actuated limit: JointLimitError naming the joint (nothing changed); with
    check_limits=False the same τ_u as a robot without that limit."""
    robot = forging().copy()
    rd, u, du, ddu = warm_dynamics()
    name = robot.u_names[0]
    jid = robot.model.getJointId(name)
    robot.model.upperPositionLimit[robot.model.joints[jid].idx_q] = u[0] - 0.01
    limited, _, _, _ = warm_dynamics(robot)
    prev = limited.engine.stepper.prev.copy()
    with pytest.raises(JointLimitError, match=name):
        limited.inverse_dynamics(u, du, ddu)
    assert np.array_equal(limited.engine.stepper.prev, prev)
    free = limited.inverse_dynamics(u, du, ddu, check_limits=False)
    assert rel(free.tau_u, rd.inverse_dynamics(u, du, ddu).tau_u) < DYN_TOL


def test_other_input_types_take_the_full_path():
    """Lists, float32 and a strided view give the same τ_u as float64 arrays."""
    rd, u, du, ddu = warm_dynamics()
    want = warm_dynamics()[0].inverse_dynamics(u, du, ddu).tau_u
    for conv in (lambda x: x.tolist(), lambda x: x.astype(np.float32).astype(np.float64),
                 lambda x: np.repeat(x, 2)[::2]):
        rd2, *_ = warm_dynamics()
        got = rd2.inverse_dynamics(conv(u), conv(du), conv(ddu)).tau_u
        assert rel(got, want) < 1e-6  # (float32 rounds u to 6e-8 relative)
    with pytest.raises(ValueError, match="u has shape"):
        rd.inverse_dynamics(u[:-1], du, ddu)


@pytest.mark.filterwarnings("ignore:invalid value encountered:RuntimeWarning")
def test_overflowing_forces_raise():
    """u̇ so large that τ_u overflows: HybridPinError, not an inf or a NaN returned."""
    rd, u, du, ddu = warm_dynamics()
    with pytest.raises(HybridPinError, match="tau_u is not finite"):
        rd.inverse_dynamics(u, np.array([1.2e154, 0.0, 0.0, 0.0]), ddu)


def test_simulator_stages_are_one_compiled_step(monkeypatch):
    """Every RK4 stage of a forging simulation takes one compiled step (the robust solver
    never): the first one's closed state is UNDECIDED (the new stepper's det signs are not
    calibrated: the geometric check decides and calibrates them), every later one CLOSED; and
    the run is that of the minimal-form oracle (0.1 s, state by state)."""
    from hybrid_pin.assembly import stepper as stepper_module

    robot = forging().copy()
    U, dU, ddU = paper_input(np.array([0.0]))
    fast = ReducedDynamics(robot)
    tau = fast.inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
    taken: list[bool] = []
    inner = stepper_module.TrajectoryStepper._compiled_step

    def spy(self, *args):
        out = inner(self, *args)
        taken.append(out[1] == 0)
        return out

    monkeypatch.setattr(stepper_module.TrajectoryStepper, "_compiled_step", spy)
    a = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3)
    monkeypatch.undo()
    assert len(taken) == 1 + 4 * 100 and not taken[0] and all(taken[1:])
    want_u, want_du = minimal.simulate_rk4(forging().copy(), U[0], dU[0], tau, 1e-3, 100)
    assert rel(a.U, want_u) < DYN_TOL and rel(a.dU, want_du) < DYN_TOL


def test_payload_runs_on_the_loaded_tree(monkeypatch):
    """A payload is a loaded copy of the tree model (Pinocchio's dynamics on it): simulate and
    inverse dynamics with a payload are those of the Pinocchio path on the same payload and,
    state by state, Rᵀ rnea of a model with the point mass built here, while the unloaded run
    differs from them."""
    robot = forging().copy()
    fast = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(3) * 1e-3)
    tau = fast.inverse_dynamics(U[0], dU[0], ddU[0]).tau_u
    a = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3, payload=50.0)
    bare = fast.simulate(U[0], dU[0], tau, 0.1, 1e-3)
    want_u, want_du = minimal.simulate_rk4(forging().copy(), U[0], dU[0], tau, 1e-3, 100,
                                           payload=50.0)
    assert rel(a.U, want_u) < DYN_TOL and rel(a.dU, want_du) < DYN_TOL
    assert rel(bare.dU, want_du) > 1e-4  # (the payload matters: the comparison can fail)
    loaded = model_with_point_mass(robot, 50.0)  # (the oracle's own payload model)
    loaded_data = loaded.createData()
    for k in range(U.shape[0]):
        x = fast.inverse_dynamics(U[k], dU[k], ddU[k], payload=50.0)
        want = compute_R(robot, x.s).T @ pin.rnea(loaded, loaded_data, x.s, x.ds, x.dds)
        assert rel(x.tau_u, want) < DYN_TOL


def test_an_edit_in_place_is_seen_by_the_next_call(monkeypatch):
    """Inertias and gravity edited in place on a robot a ReducedDynamics already uses: its next
    τ_u is that of the Pinocchio path on the same edit (the tree dynamics are Pinocchio's, read
    at every call: nothing to refresh)."""
    robot = forging().copy()
    fast = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(6) * 1e-3)
    for k in range(3):
        fast.inverse_dynamics(U[k], dU[k], ddU[k])
    scaled_inertias(robot, 3.0)
    robot.model.gravity.linear = np.array([0.0, 0.0, -1.62])
    for k in range(3, U.shape[0]):
        a = fast.inverse_dynamics(U[k], dU[k], ddU[k])
        assert rel(a.tau_u, minimal.inverse_dynamics(robot, a.s, dU[k], ddU[k])[0]) < DYN_TOL


@pytest.mark.hostile
def test_a_strided_u_is_copied_not_compiled_again(forging_robot):
    """A strided (non-contiguous) u would make numba compile its kernel again for that layout
    (2-4 s once inside a control loop); it is copied instead: the kernel keeps one signature."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    from hybrid_pin.kernels import compiled_calls

    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    zero = np.zeros(4)
    first = dyn.inverse_dynamics(u, zero, zero).tau_u
    before = len(compiled_calls.step.signatures)
    wide = np.zeros((4, 3))
    wide[:, 1] = u + 1e-4
    strided = wide[:, 1]
    assert not strided.flags.c_contiguous
    second = dyn.inverse_dynamics(strided, zero[::1], zero).tau_u
    assert len(compiled_calls.step.signatures) == before
    expected = hybrid_pin.ReducedDynamics(forging_robot.copy()).inverse_dynamics(
        np.ascontiguousarray(strided), zero, zero).tau_u
    np.testing.assert_allclose(second, expected, rtol=1e-9, atol=1e-9 * np.abs(expected).max())
    assert not np.allclose(first, second)


def _compiled_signatures() -> int:
    """How many specialisations numba holds over every compiled kernel of the package."""
    from hybrid_pin.kernels import compiled_calls, compiled_math, compiled_terms

    return sum(len(obj.signatures) for mod in (compiled_calls, compiled_math, compiled_terms)
               for obj in vars(mod).values() if hasattr(obj, "signatures"))


@pytest.mark.hostile
def test_read_only_and_broadcast_inputs_are_copied_not_compiled_again(forging_robot):
    """A read-only array or a broadcast view is another numba type: copied, never compiled
    for (each first call took 4-5 s before); the answers equal those of plain arrays."""
    if not compiled.compiled_available():
        pytest.skip("the compiled kernel is off (numba not installed or switched off)")
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u = np.array([0.5, 0.1, 0.15, 0.0])
    s = forging_robot.assemble(u)
    ds = forging_robot.velocity(s, np.array([0.1, 0.01, 0.0, 0.0]))
    tau = dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4)).tau_u
    plain = dyn.forward_dynamics(s, ds, tau)
    dyn.inverse_dynamics(u, np.zeros(4), np.zeros(4))
    before = _compiled_signatures()
    ro_s, ro_ds = s.copy(), ds.copy()
    ro_s.flags.writeable = ro_ds.flags.writeable = False
    zero_b = np.broadcast_to(0.0, (4,))
    np.testing.assert_array_equal(dyn.forward_dynamics(ro_s, ro_ds, tau), plain)
    dyn.forward_dynamics(s, np.broadcast_to(0.0, ds.shape), tau)
    dyn.inverse_dynamics(u, zero_b, zero_b)
    ro_u = u.copy()
    ro_u.flags.writeable = False
    dyn.inverse_dynamics(ro_u, np.zeros(4), np.zeros(4))
    assert _compiled_signatures() == before


def given_state_spy(monkeypatch) -> dict[str, int]:
    """Counts of the compiled kernel's state evaluations (the checked one of the lean path and
    the plain one of the full path)."""
    counts = {"checked": 0, "plain": 0}
    for name, key in (("at_state_checked", "checked"), ("at_state", "plain")):
        orig = getattr(compiled.CompiledKernel, name)

        def spy(self, *args, _orig=orig, _key=key):
            counts[_key] += 1
            return _orig(self, *args)

        monkeypatch.setattr(compiled.CompiledKernel, name, spy)
    return counts


def test_given_states_take_one_compiled_call(monkeypatch):
    """forward_dynamics and compute_terms at given Fig. 10 states: one checked compiled call
    each (no second evaluation), the same ü as constraintDynamics and the same terms as the
    robot with the compiled kernel switched off."""
    robot = forging().copy()
    rd = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.arange(0, 40, 13) * 1e-2)
    states = [rd.inverse_dynamics(U[k], dU[k], ddU[k]) for k in range(U.shape[0])]
    counts = given_state_spy(monkeypatch)
    for st in states:
        tau_u = st.tau_u + 10.0  # (not the inverse dynamics' own: ü differs from the input)
        ddu = rd.forward_dynamics(st.s, st.ds, tau_u)
        terms = rd.compute_terms(st.s, st.ds)
        tau = np.zeros(robot.nq)
        tau[robot.u_idx] = tau_u
        dds, _, _ = kkt_dynamics(robot, st.s, st.ds, tau)
        assert rel(ddu, dds[robot.u_idx]) < DYN_TOL
        want = minimal.terms(robot, st.s, st.ds)
        for name in ("R", "Rdot_du", "M_bar", "C_bar_du", "G_bar"):
            assert rel(getattr(terms, name), getattr(want, name)) < DYN_TOL, name
    assert counts == {"checked": 2 * len(states), "plain": 0}


@pytest.mark.hostile
def test_given_states_failing_a_compiled_check_get_the_full_paths_error():
    """A velocity off the closures and an unassembled configuration, of the plain type the
    lean path takes: the full path's typed errors, naming the loop."""
    robot = forging().copy()
    rd = ReducedDynamics(robot)
    U, dU, ddU = paper_input(np.array([0.1]))
    st = rd.inverse_dynamics(U[0], dU[0], ddU[0])
    bad_ds = st.ds.copy()
    bad_ds[robot.z_idx[0]] += 0.1
    loop = "|".join(lp.name for lp in robot.loops)
    with pytest.raises(hybrid_pin.IncompatibleVelocityError, match=f"loop '({loop})'"):
        rd.forward_dynamics(st.s, bad_ds, st.tau_u)
    bad_s = st.s.copy()
    bad_s[robot.z_idx[0]] += 0.01
    with pytest.raises(hybrid_pin.NotAssembledError, match=f"loop '({loop})'"):
        rd.compute_terms(bad_s, st.ds)
    with pytest.raises(ValueError, match="tau_u"):
        rd.forward_dynamics(st.s, st.ds, np.full(robot.n_u, np.nan))
