"""Budgets decide by counts, not by the clock (issue 24, item 4).

* A loop that provably cannot close is refused from its closed form before any seed
  (:mod:`hybrid_pin.assembly.ranges`): a cylinder's stroke range and a four-bar's pivot-distance
  range, on both sides, naming the loop and the range; a range end keeps the search's verdict.
* The closed form agrees with the search (its oracle here) at random u on every example arm
  with such loops, and with the geometry worked out by hand for a four-bar.
* A clock that jumps 10 s per reading changes no outcome (it gave SolverBudgetError before).
* The search is bounded by its counts: evaluations counted by a spy, starts by the error.
"""

from __future__ import annotations

import math
import re
import time
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import FORGING_YAML

import hybrid_pin
from hybrid_pin import examples, kinematics, tolerances
from hybrid_pin.assembly import closable_stroke_range, robust
from hybrid_pin.assembly.ranges import compute_pivot_distance_range, has_pivot_distance_range
from hybrid_pin.exceptions import (
    HybridPinError,
    LoopClosureError,
    SingularConfigurationError,
    SolverBudgetError,
    UnreachableTargetError,
)

#: how far beyond a closable range the refused inputs lie [m]
OUTSIDE = 1e-3
#: random u per arm checked against the search, and their seed
N_RANDOM_U, SEED = 20, 24
#: the "busy machine": each reading of the clock is this much later than the last [s]
CLOCK_JUMP = 10.0
#: two inverse kinematics of one target agree to round-off (warm starts differ) [rad, m]
IK_U_TOL = 1e-12
#: the issue's failing input: stroke q12 = 0.8 m beyond theta1's range [-0.1, 0.7] m
ISSUE_U = [0.0, 0.8, 0.15, 0.0]
#: the long-crank arm (type A four-bar, crank 0.42 m): ground G = (-0.4, 0, H) to O, coupler
#: 0.35 m, output radius 0.3 m at O, so it closes for |A O| in [0.05, 0.65] m while the crank
#: tip A sweeps |A O| over [0.02, 0.82] m (law of cosines, worked out here by hand)
CRANK, GROUND, COUPLER, OUTPUT = 0.42, 0.4, 0.35, 0.3


def _long_crank_spec() -> dict:
    spec = examples.single_loop_arm("A")
    (loop,) = spec["loops"]
    loop["lk2"]["joint"]["origin"]["xyz"] = [CRANK, 0, 0]
    loop["lk1"]["inertial"]["shape"]["length"] = CRANK
    loop["lk1"]["inertial"]["com"] = [CRANK / 2, 0, 0]
    return spec


@pytest.fixture(scope="module")
def long_crank() -> hybrid_pin.HybridRobot:
    """single_loop_arm("A") with a 0.42 m crank (0.1 m there): its tip sweeps |A O| beyond the
    distances where the four-bar closes, near qk1 = 0 (too close) and near qk1 = ±π (too far)."""
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(_long_crank_spec()))


@pytest.fixture(scope="module")
def arms(example_robots, forging_robot, long_crank) -> dict[str, hybrid_pin.HybridRobot]:
    """Every example arm with a loop of closed-form range, by name."""
    return {"A": example_robots["A"], "B": example_robots["B"], "C": example_robots["C"],
            "A_cylinder": example_robots["A_cylinder"], "mixed": example_robots["mixed"],
            "forging": forging_robot, "long_crank": long_crank}


class _Spy:
    """Counts the evaluations of a group's residual and Jacobian inside the damped Newton
    (``robust.compute_group_rows``: the compiled engine's rows, or Pinocchio's)."""

    def __init__(self, monkeypatch: pytest.MonkeyPatch) -> None:
        self.calls = 0
        real = robust.compute_group_rows

        def spy(*args, **kwargs):
            self.calls += 1
            return real(*args, **kwargs)

        monkeypatch.setattr(robust, "compute_group_rows", spy)


class _BusyClock:
    """A stand-in for robust's ``time`` module on a machine so busy that every seed takes
    10 s: each reading of a wall clock (``perf_counter``, ``monotonic``, ``time``) is
    CLOCK_JUMP later than the last; the calling thread's CPU time (``thread_time``) is what
    it is, or jumps too with ``cpu=True`` (a machine 1000x slower)."""

    def __init__(self, cpu: bool = False) -> None:
        self.now, self.readings, self.cpu = 0.0, 0, cpu

    def _jump(self) -> float:
        self.now += CLOCK_JUMP
        self.readings += 1
        return self.now

    perf_counter = monotonic = time = _jump

    def thread_time(self) -> float:
        return self._jump() if self.cpu else time.thread_time()


def _outcome(rob, u) -> tuple[str, str | None, HybridPinError | None]:
    try:
        rob.assemble(u)
    except HybridPinError as exc:
        return type(exc).__name__, getattr(exc, "loop", None), exc
    return "closed", None, None


def _starts(exc: LoopClosureError) -> int:
    return int(re.search(r"from (\d+) starts", str(exc)).group(1))


# ---------------------------------------------------------------------------- closed form
@pytest.mark.parametrize("side", ["below", "above"])
def test_cylinder_stroke_outside_range_is_refused_before_any_seed(forging_robot, monkeypatch,
                                                                  side) -> None:
    """theta1 closes for q12 in [L1 - (L2-b2) - L11, L1 + (L2-b2) - L11] (Eq. 38): a stroke
    1 mm beyond is refused at once, naming the loop and the range, with no evaluation; the
    residual is the 1 mm the pin misses by."""
    rob = forging_robot
    joint, lo, hi = closable_stroke_range(rob, rob.loop("theta1"), pin.neutral(rob.model))
    assert (joint, lo, hi) == ("q12", pytest.approx(0.7 - 0.4 - 0.4), pytest.approx(0.7))
    stroke = lo - OUTSIDE if side == "below" else hi + OUTSIDE
    spy = _Spy(monkeypatch)
    with pytest.raises(LoopClosureError, match=(
            rf"loop 'theta1' cannot close.*joint 'q12' closes for a stroke in "
            rf"\[{lo:.6g}, {hi:.6g}\] m.*decided from the closed form before any seed")) as info:
        rob.assemble([0.0, stroke, 0.15, 0.0])
    assert spy.calls == 0
    assert info.value.loop == "theta1"
    assert info.value.closable_range == (joint, pytest.approx(lo), pytest.approx(hi))
    assert info.value.residual == pytest.approx(OUTSIDE, rel=1e-6)


def test_cylinder_arm_stroke_outside_range_is_refused(example_robots, monkeypatch) -> None:
    rob = example_robots["A_cylinder"]
    lp = rob.loop("cyl")
    joint, lo, hi = closable_stroke_range(rob, lp, pin.neutral(rob.model))
    spy = _Spy(monkeypatch)
    for stroke in (lo - OUTSIDE, hi + OUTSIDE):
        with pytest.raises(LoopClosureError, match=rf"loop 'cyl'.*'{joint}'.*closed form"):
            rob.assemble([0.3, stroke, 0.0])
    assert spy.calls == 0


@pytest.mark.parametrize(("qk1", "distance"), [(0.0, CRANK - GROUND), (np.pi, CRANK + GROUND)])
def test_fourbar_pivot_distance_outside_range_is_refused(long_crank, monkeypatch, qk1,
                                                         distance) -> None:
    """Below (crank tip 0.02 m from O) and above (0.82 m) the closable [0.05, 0.65] m."""
    lo, hi = COUPLER - OUTPUT, COUPLER + OUTPUT
    lp = long_crank.loop("fourbar")
    assert has_pivot_distance_range(long_crank, lp)
    s = pin.neutral(long_crank.model)
    s[long_crank.u_idx] = [0.0, qk1, 0.0]
    assert compute_pivot_distance_range(long_crank, lp, s) == pytest.approx((distance, lo, hi))
    spy = _Spy(monkeypatch)
    with pytest.raises(LoopClosureError, match=(
            rf"loop 'fourbar' cannot close.*decided from the closed form before any seed: the "
            rf"in-plane distance {distance:.6g} m of its pivots 'qk2' and 'q2' lies outside "
            rf"\[{lo:.6g}, {hi:.6g}\] m")) as info:
        long_crank.assemble([0.0, qk1, 0.0])
    assert spy.calls == 0
    assert info.value.closable_range is None
    assert info.value.residual == pytest.approx(max(lo - distance, distance - hi))


def test_range_end_keeps_the_searchs_verdict(forging_robot, monkeypatch) -> None:
    """At the range end the loop closes at a dead centre (SingularConfigurationError, as
    before); 10 ASSEMBLY_TOL beyond, inside CLOSED_FORM_TOL, the search still decides."""
    rob = forging_robot
    _, _, hi = closable_stroke_range(rob, rob.loop("theta1"), pin.neutral(rob.model))
    with pytest.raises(SingularConfigurationError, match="theta1"):
        rob.assemble([0.0, hi, 0.15, 0.0])
    beyond = 10 * tolerances.ASSEMBLY_TOL
    assert beyond < tolerances.CLOSED_FORM_TOL
    spy = _Spy(monkeypatch)
    with pytest.raises(LoopClosureError, match=r"theta1.*damped Newton from \d+ starts"):
        rob.assemble([0.0, hi + beyond, 0.15, 0.0])
    assert spy.calls > 0


def test_only_loops_whose_own_z_are_their_pivots_have_a_closed_form(example_robots,
                                                                   forging_robot) -> None:
    """Type D's own z are not its two pivots (one pivot is the actuated crank's): no closed
    form, the search decides; every loop of the forging robot has one."""
    assert not has_pivot_distance_range(example_robots["D"], example_robots["D"].loops[0])
    mixed = example_robots["mixed"]
    assert {lp.name: has_pivot_distance_range(mixed, lp) for lp in mixed.loops} == {
        "A_cyl": True, "B_par": True, "C_fb": True, "D_fb": False}
    assert all(has_pivot_distance_range(forging_robot, lp) for lp in forging_robot.loops)


def _random_u(rob, rng: np.random.Generator) -> np.ndarray:
    """u over the actuated limits, a stroke's span widened by itself on each side (so that
    some strokes lie outside the closable ranges), a revolute's clipped to a full turn."""
    lo = rob.model.lowerPositionLimit[rob.u_idx]
    hi = rob.model.upperPositionLimit[rob.u_idx]
    prismatic = np.array([rob.joint_types[n] == "prismatic" for n in rob.u_names])
    span = hi - lo
    lo = np.where(prismatic, lo - span, np.maximum(lo, -np.pi))
    hi = np.where(prismatic, hi + span, np.minimum(hi, np.pi))
    return rng.uniform(lo, hi)


@pytest.mark.parametrize("name", ["A", "B", "C", "A_cylinder", "mixed", "forging",
                                  "long_crank"])
def test_closed_form_agrees_with_the_search(arms, monkeypatch, name) -> None:
    """At 20 random u: a refusal from the closed form is a LoopClosureError of the search
    too (closed form switched off), naming the same loop, whose residual is no smaller than
    the gap the closed form proves (max-abs of a 2-vector >= its norm / sqrt 2); where the
    closed form allows closure, no loop with a closed form fails to close. For a cylinder the
    refusal is exactly a stroke outside closable_stroke_range."""
    rob = arms[name]
    rng = np.random.default_rng(SEED)
    refused = 0
    for _ in range(N_RANDOM_U):
        u = _random_u(rob, rng)
        kind, loop, exc = _outcome(rob, u)
        if kind == "LoopClosureError" and "closed form" in str(exc):
            refused += 1
            with monkeypatch.context() as m:
                m.setattr(robust, "check_closable", lambda *args: None)
                s_kind, s_loop, s_exc = _outcome(rob, u)
            assert (s_kind, s_loop) == (kind, loop), (u, exc, s_exc)
            assert s_exc.residual >= exc.residual / np.sqrt(2) * (1 - 1e-9)
            if exc.closable_range is not None:
                joint, lo, hi = exc.closable_range
                stroke = u[list(rob.u_names).index(joint)]
                assert not lo <= stroke <= hi
        elif kind == "LoopClosureError":
            assert not has_pivot_distance_range(rob, rob.loop(loop)), (u, exc)
    if name in ("A_cylinder", "mixed", "forging", "long_crank"):
        assert refused > 0  # the comparison is not vacuous where refusals are possible


# ---------------------------------------------------------------------------- the clock
def test_a_busy_clock_changes_no_outcome(forging_robot, example_robots, monkeypatch) -> None:
    """With the wall clocks jumping 10 s per reading (before issue 24 the budget was 2 s of
    wall time per call, and the issue's input gave SolverBudgetError after one start), the
    issue's input still gives LoopClosureError naming theta1 and its range, and inputs that
    close through the search give the same state as on an idle machine."""
    rob = forging_robot
    closable = {"forging": (rob, [0.4, 0.2, 0.15, -0.3]),
                "mixed": (example_robots["mixed"], [0.2, 0.1, -1.5, 0.3, -0.4])}
    idle = {name: r.assemble(u) for name, (r, u) in closable.items()}
    clock = _BusyClock()
    monkeypatch.setattr(robust, "time", clock)
    with pytest.raises(LoopClosureError, match=r"theta1.*'q12'.*closed form") as info:
        rob.assemble(ISSUE_U)
    assert info.value.closable_range[0] == "q12"
    for name, (r, u) in closable.items():
        np.testing.assert_array_equal(r.assemble(u), idle[name], err_msg=name)
    with pytest.raises(LoopClosureError, match="theta2"):  # test_assembly's second input
        rob.assemble([0.0, 0.1, -0.3, 0.0])
    # a hopeless search (closed form off) runs all its starts on the busy machine too
    monkeypatch.setattr(robust, "check_closable", lambda *args: None)
    with pytest.raises(LoopClosureError, match=r"theta1.*damped Newton from \d+ starts"):
        rob.assemble(ISSUE_U)
    assert clock.readings == 0  # no wall clock is read at all


def test_only_the_cpu_time_cap_raises_solver_budget_error(forging_robot, monkeypatch) -> None:
    """SolverBudgetError comes from the safety cap alone: with this thread's CPU time jumping
    10 s per reading (a machine 1000x slower), a search stops after the cap / 10 s + 2 starts
    (the clock is read from the second start on) naming its loop, while a refusal from the
    closed form, which reads no clock, is unchanged."""
    clock = _BusyClock(cpu=True)
    monkeypatch.setattr(robust, "time", clock)
    with pytest.raises(LoopClosureError, match="closed form"):
        forging_robot.assemble(ISSUE_U)
    assert clock.readings == 0
    monkeypatch.setattr(robust, "check_closable", lambda *args: None)
    starts = int(tolerances.ASSEMBLY_TIME_BUDGET / CLOCK_JUMP) + 2
    with pytest.raises(SolverBudgetError, match=(
            rf"loop 'theta1' gave up after {tolerances.ASSEMBLY_TIME_BUDGET:g} s of CPU time: "
            rf"the safety cap, after {starts} "
            "damped-Newton starts")) as info:
        forging_robot.assemble(ISSUE_U)
    assert info.value.loop == "theta1"


def test_inverse_kinematics_is_bounded_by_iterations_not_the_clock(forging_robot,
                                                                  monkeypatch) -> None:
    """The whole inverse kinematics with every module's wall clocks jumping 10 s per reading:
    the same u as on an idle machine; an unreachable target is UnreachableTargetError after at
    most max_iter + 1 assemblies (IK_TIME_BUDGET is gone)."""
    rob = forging_robot
    target = rob.frame_position(rob.assemble([0.3, 0.2, 0.15, 0.1]))
    u0 = np.array([0.2, 0.18, 0.12, 0.1])
    idle = rob.inverse_kinematics(target, u0)
    assemblies = 0
    real = kinematics.solve_assembly

    def spy(*args, **kwargs):
        nonlocal assemblies
        assemblies += 1
        return real(*args, **kwargs)

    monkeypatch.setattr(kinematics, "solve_assembly", spy)
    clock = _BusyClock()
    for name in ("perf_counter", "monotonic"):
        monkeypatch.setattr(time, name, getattr(clock, name))
    busy = rob.inverse_kinematics(target, u0)
    max_iter = 40
    assemblies = 0
    with pytest.raises(UnreachableTargetError, match="'E'"):
        rob.inverse_kinematics([5.0, 0.0, 1.0], [0.0, 0.1, 0.1, 0.0], max_iter=max_iter)
    monkeypatch.undo()
    np.testing.assert_allclose(busy, idle, rtol=0.0, atol=IK_U_TOL)
    assert 0 < assemblies <= max_iter + 1
    assert not hasattr(tolerances, "IK_TIME_BUDGET")


# ---------------------------------------------------------------------------- the counts
@pytest.mark.parametrize("stall", [True, False])
def test_a_hopeless_search_is_bounded_by_its_counts(forging_robot, monkeypatch, stall) -> None:
    """The issue's input with the closed form switched off (the search decides): at most
    1 + MAX_GRID_STARTS starts, each at most MAX_ITER + 1 evaluations; without the stall rule
    (every seed runs all its iterations, the worst case of tolerances.ASSEMBLY_TIME_BUDGET)
    the bound holds too and the verdict is the same."""
    monkeypatch.setattr(robust, "check_closable", lambda *args: None)
    if not stall:
        monkeypatch.setattr(robust, "STALL_ITER", 10**9)
    spy = _Spy(monkeypatch)
    with pytest.raises(LoopClosureError, match=r"theta1.*damped Newton from \d+ starts") as info:
        forging_robot.assemble(ISSUE_U)
    starts = _starts(info.value)
    assert starts <= 1 + tolerances.MAX_GRID_STARTS
    # theta1 is the first group: every evaluation counted is one of its starts'
    assert spy.calls <= starts * (tolerances.MAX_ITER + 1)
    if not stall:
        assert spy.calls > starts * tolerances.MAX_ITER // 2  # the worst case was exercised


def test_a_coupled_search_is_bounded_by_its_counts(monkeypatch) -> None:
    """forging.yaml with theta3 of type C couples theta1 and theta3 into one group (Halton
    seeds): at the lowest tenth of u's range every group together stays within its starts."""
    data = yaml.safe_load(FORGING_YAML.read_text(encoding="utf-8"))
    (lp,) = [lp for lp in data["loops"] if lp["name"] == "theta3"]
    lp["type"] = "C"
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))
    groups = [len(lps) for lps, _ in rob.assembly_blocks]
    assert 2 in groups
    lo = rob.model.lowerPositionLimit[rob.u_idx]
    hi = rob.model.upperPositionLimit[rob.u_idx]
    spy = _Spy(monkeypatch)
    with pytest.raises(LoopClosureError, match=r"from \d+ starts"):
        rob.assemble(lo + 0.1 * (hi - lo))
    per_group = [(1 + (tolerances.MAX_GRID_STARTS if n == 1 else tolerances.MAX_COUPLED_STARTS))
                 * (tolerances.MAX_ITER + 1) * n for n in groups]
    assert 0 < spy.calls <= sum(per_group)


# ------------------------------------------------- the rod axis and the pin axis, every sign
#: the cylinder of single_loop_arm("A", cylinder=True), by hand: barrel pivot A = (-0.4, 0, H)
#: and boom foot B = (0, 0, H) on l1 (d = 0.4 m), pin M 0.3 m out on l2 (r = 0.3 m), the rod eye
#: 0.35 m from A along the barrel at zero stroke: the pin-to-pin length 0.35 + σ q (σ = the rod
#: axis sign) closes for [d - r, d + r] = [0.1, 0.7] m
CYL_D, CYL_R, CYL_L0 = 0.4, 0.3, 0.35
#: a closed-form range end vs the hand one: norms of O(1 m) positions, round-off only
RANGE_ATOL = 1e-12
#: strokes this far [m] inside a range end close (clear of the dead centre at the end itself)
INSIDE = 1e-2
#: the pin-axis directions: the loop normal ±y (the arm in the world's x-z plane), or ±z (the
#: same arm turned by a roll of π/2 at the turntable, so its plane is the world's x-y)
NORMALS = {"-y": ([0.0, -1.0, 0.0], 0.0), "+y": ([0.0, 1.0, 0.0], 0.0),
           "+z": ([0.0, -1.0, 0.0], np.pi / 2), "-z": ([0.0, 1.0, 0.0], np.pi / 2)}


def _signed_cylinder_arm(rod: int, normal: str) -> dict:
    """single_loop_arm("A", cylinder=True) with its rod axis σ x (σ = ``rod``), stroke limits
    ±[-0.24, 0.34] m (wider than the closable range on the side the cylinder is drawn) and
    every revolute axis of the arm plane along the pin-axis direction ``normal``."""
    arm = examples.single_loop_arm("A", cylinder=True)
    axis, roll = NORMALS[normal]
    arm["main_links"][0]["joint"]["origin"]["rpy"] = [roll, 0.0, 0.0]
    for lk in arm["main_links"][1:]:
        lk["joint"]["axis"] = list(axis)
    (loop,) = arm["loops"]
    loop["closure"]["axis"] = list(axis)
    loop["lk1"]["joint"]["axis"] = list(axis)
    rod_joint = loop["lk2"]["joint"]
    rod_joint["axis"] = [float(rod), 0.0, 0.0]
    lo, hi = (-0.24, 0.34) if rod > 0 else (-0.34, 0.24)
    rod_joint["limits"] = {"lower": lo, "upper": hi}
    return arm


def _hand_stroke_range(rod: int) -> tuple[float, float]:
    """Strokes q with |d - r| <= L0 + σ q <= d + r (the circle about B of radius r meets the
    circle about A of radius L0 + σ q), solved for q by hand."""
    ends = sorted(rod * (length - CYL_L0) for length in (abs(CYL_D - CYL_R), CYL_D + CYL_R))
    return ends[0], ends[1]


@pytest.mark.parametrize("normal", sorted(NORMALS))
@pytest.mark.parametrize("rod", [1, -1], ids=["rod+x", "rod-x"])
def test_closable_stroke_range_for_every_sign_of_rod_and_pin_axis(rod, normal) -> None:
    """The reported range is the hand circle intersection for both rod-axis signs and every
    pin-axis direction, and the robust solver agrees: strokes INSIDE the ends close, strokes
    OUTSIDE beyond them are refused naming the loop and the same range (issue 26, item 6: a
    rod axis -x reported the range of +x, its sign flipped)."""
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(_signed_cylinder_arm(rod, normal)))
    lp = rob.loop("cyl")
    joint, lo, hi = closable_stroke_range(rob, lp, pin.neutral(rob.model))
    hand_lo, hand_hi = _hand_stroke_range(rod)
    assert joint == "qk2"
    assert lo == pytest.approx(hand_lo, abs=RANGE_ATOL)
    assert hi == pytest.approx(hand_hi, abs=RANGE_ATOL)
    k = list(rob.u_names).index("qk2")
    for stroke in (lo + INSIDE, hi - INSIDE):
        u = np.zeros(rob.n_u)
        u[k] = stroke
        rob.assemble(u)  # closes
    for stroke in (lo - OUTSIDE, hi + OUTSIDE):
        u = np.zeros(rob.n_u)
        u[k] = stroke
        with pytest.raises(LoopClosureError, match=r"loop 'cyl' cannot close") as info:
            rob.assemble(u)
        assert info.value.closable_range[0] == "qk2"
        assert info.value.closable_range[1:] == (pytest.approx(hand_lo, abs=RANGE_ATOL),
                                                 pytest.approx(hand_hi, abs=RANGE_ATOL))


#: arms written for the QA of unseen descriptions (tests/data/arms/)
ARMS_DATA = Path(__file__).resolve().parent.parent / "data" / "arms"
#: the solver's best residual against the slider-crank's closed-form gap (a lower bound):
#: the search reports its best start, not the exact minimum (measured 5e-4 above it) [-]
GAP_RTOL = 1e-2


def test_a_slider_on_the_loops_base_gets_the_crank_circle_range() -> None:
    """tests/data/arms/slider_b.yaml: a passive slider xb1 on l1 (no revolute pivot before it
    on the loop), pinned through a coupler to the crank l2. The range took the turntable q1,
    off the loop, as the barrel pivot A: with a 0.02 m coupler the refusal said "joint 'xb1'
    closes for a stroke in [0, 0] m (rod tip beyond the barrel pivot)", a wrong number about
    a joint nobody drives. Now A is the crank's pivot q2 (topology.loop_pivots). Oracles: the
    slider's pin at (x, 0.35 m) is within crank 0.1 m ± coupler 0.3 m of the crank pivot at
    (0, 0.3 m): x² + 0.05² in [0.2², 0.4²]; and at q2 = 0 the crank tip lies 0.05 m below the
    slide's line, so a 0.02 m coupler misses it by 0.03 m: no state is closer to closing, and
    the refusal names no stroke of the passive slider."""
    arm = yaml.safe_load((ARMS_DATA / "slider_b.yaml").read_text())
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    joint, lo, hi = closable_stroke_range(robot, robot.loop("slider"),
                                          robot.assemble([0.0, 0.5, 0.0]))
    assert joint == "xb1"
    assert lo == pytest.approx(math.sqrt(0.2**2 - 0.05**2), abs=RANGE_ATOL)
    assert hi == pytest.approx(math.sqrt(0.4**2 - 0.05**2), abs=RANGE_ATOL)
    arm["loops"][0]["closure"]["successor"]["xyz"] = [0.02, 0.0, 0.0]
    short = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    with pytest.raises(LoopClosureError, match=r"loop 'slider' cannot close") as err:
        short.assemble([0.0, 0.0, 0.0])
    assert err.value.closable_range is None and "stroke" not in str(err.value)
    gap = 0.35 - 0.3 - 0.02
    assert gap - 1e-12 <= err.value.residual <= gap * (1.0 + GAP_RTOL)
