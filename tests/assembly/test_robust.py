"""Tests of hybrid_pin.assembly.robust: z from u by the damped Newton over seeds.

Closable ranges and typed errors naming the loop, never an unclosed state; the coupled groups
of the theta3 B -> C mutation of the forging robot within the budget; the mini excavator's boom
and stick against the law of cosines; the Bennett arm and the coupled bipod against closed
forms and hand-built states. Oracles: pin distances recomputed from Pinocchio's frames, a
dense random search with a damped Newton written here, closed forms."""

from __future__ import annotations

import math
from pathlib import Path

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import EXCAVATOR_POSES, forging, joint_value, residual_from_frames, robot_by_name
from _spatial import BIPOD_POSES, bennett_cases, bipod, bipod_state, wrapped

import hybrid_pin
from hybrid_pin import LoopClosureError, assembly, examples, tolerances
from hybrid_pin.assembly import ASSEMBLY_TOL
from hybrid_pin.closures import check_jz_conditioning, compute_assembly_modes
from hybrid_pin.exceptions import AssemblyModeError, SolverBudgetError


def test_stroke_outside_closable_range_names_loop_and_range():
    """Θ1 closes only for |B M| in [L1 - (L2-b2), L1 + (L2-b2)] (Eq. 38, |cos q2| <= 1)."""
    robot = forging()
    l1, l2_b2, l11 = 0.7, 0.4, 0.4
    with pytest.raises(LoopClosureError, match="theta1") as err:
        robot.assemble([0.0, 0.8, 0.15, 0.0])
    joint, lo, hi = err.value.closable_range
    assert joint == "q12"
    assert lo == pytest.approx(l1 - l2_b2 - l11, abs=1e-9)
    assert hi == pytest.approx(l1 + l2_b2 - l11, abs=1e-9)
    assert err.value.residual > ASSEMBLY_TOL
    with pytest.raises(LoopClosureError, match="theta2"):
        robot.assemble([0.0, 0.1, -0.3, 0.0])


#: random states of test_never_returns_an_unclosed_state, and how many of them may be
#: refused: strokes are drawn a few % beyond the closable ranges (measured: 7 of 30)
N_RANDOM_STATES, MAX_REFUSED = 30, 10


def _pin_gap(robot, s) -> float:
    """Largest distance [m] between the two copies of a cut pin, from Pinocchio's link frames
    and the URDF records alone (not from our closure frames or rows)."""
    import pinocchio as pin

    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, s)
    gaps = []
    for lp in robot.loops:
        rec = lp.record
        p = data.oMf[robot.model.getFrameId(rec.predecessor)].act(rec.pred_origin.matrix()[:3, 3])
        q = data.oMf[robot.model.getFrameId(rec.successor)].act(rec.succ_origin.matrix()[:3, 3])
        gaps.append(float(np.linalg.norm(p - q)))
    return max(gaps)


def test_never_returns_an_unclosed_state():
    """Whatever u: either a typed error or every pin closed below ASSEMBLY_TOL (checked with
    an independent distance); a refused u lies outside the stroke range the error reports, and
    refusals stay few (counted, not skipped silently)."""
    robot = forging()
    rng = np.random.default_rng(5)
    # closable strokes (Eq. 38 and its elbow twin): q12 in [-0.1, 0.7], q22 in about [-0.1, 0.5]
    refused = 0
    for _ in range(N_RANDOM_STATES):
        u = np.array([rng.uniform(-3, 3), rng.uniform(-0.12, 0.72), rng.uniform(-0.08, 0.48),
                      rng.uniform(-3, 3)])
        try:
            s = robot.assemble(u)
        except LoopClosureError as err:
            refused += 1
            joint, lo, hi = err.closable_range
            stroke = u[list(robot.u_names).index(joint)]
            assert not lo <= stroke <= hi, (u, err)
            continue
        assert _pin_gap(robot, s) < ASSEMBLY_TOL
        assert np.max(np.abs(robot.residual(s))) < ASSEMBLY_TOL
        assert np.allclose(s[robot.u_idx], u)
    print(f"forging: {refused} of {N_RANDOM_STATES} random u refused (LoopClosureError)")
    assert 0 < refused <= MAX_REFUSED


#: closure residual of an assembled state and the solver's default tolerance leave ~1e-10 [rad]
ANGLE_TOL = 1e-8

# the cylinder triangles, read off mini_excavator.yaml (x-z plane of the parent link) [m]
BOOM_BASE_PIN = (0.50, -0.30)    # boom_pivot in the turntable
BOOM_FOOT = (0.30, 0.25)         # q2 in the turntable
BOOM_LUG = (1.0, -0.22)          # boom_pin on the boom
BOOM_RETRACTED = 0.80            # pin-to-pin at boom_stroke = 0
STICK_BASE_PIN = (0.75, 0.22)    # stick_pivot on the boom
STICK_PIVOT = (1.8, 0.0)         # q3 on the boom
STICK_HEEL = (-0.30, 0.05)       # stick_pin on the stick
STICK_RETRACTED = 0.85


def _driven_angle(base_pin, pivot, lug, length: float, side: int) -> float:
    """The angle of the driven link from the cylinder length, by the law of cosines on the
    triangle (base pin A, pivot B, lug M): the link's x axis turns toward z by the returned
    value [rad]; ``side`` +1: M counter-clockwise from BA (the boom), -1: clockwise (the
    stick, whose cylinder sits above the boom)."""
    ax, az = base_pin[0] - pivot[0], base_pin[1] - pivot[1]
    ab, bm = math.hypot(ax, az), math.hypot(*lug)
    beta = math.acos((ab ** 2 + bm ** 2 - length ** 2) / (2 * ab * bm))
    return math.atan2(az, ax) + side * beta - math.atan2(lug[1], lug[0])


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


@pytest.mark.parametrize("u", EXCAVATOR_POSES)
def test_boom_and_stick_angles_by_the_law_of_cosines(excavator, u):
    s = excavator.assemble(np.array(u))
    assert np.abs(excavator.residual(s)).max() < 1e-9
    q2 = _driven_angle(BOOM_BASE_PIN, BOOM_FOOT, BOOM_LUG, BOOM_RETRACTED + u[1], +1)
    q3 = _driven_angle(STICK_BASE_PIN, STICK_PIVOT, STICK_HEEL, STICK_RETRACTED + u[2], -1)
    assert abs(_wrap(joint_value(excavator, s, "q2") - q2)) < ANGLE_TOL
    assert abs(_wrap(joint_value(excavator, s, "q3") - q3)) < ANGLE_TOL
    # the drawn branch: boom above -20 deg, stick folded under it
    assert -0.35 < joint_value(excavator, s, "q2") < 1.2 and -2.6 < joint_value(excavator, s, "q3") < -0.6


def test_reach_is_a_mini_excavators():
    """Max reach at ground level of 1.5 t machines is ~3.8 m from the swing axis; the
    straight-line model reaches 0.30 + 1.8 + 1.0 + 0.45 = 3.55 m at most."""
    assert 3.3 < BOOM_FOOT[0] + 1.8 + 1.0 + 0.45 < 4.0


@pytest.mark.hostile
@pytest.mark.parametrize("q2", [0.0, 1e-9, 2 * np.pi])
def test_cold_assembly_at_a_dead_centre_names_the_loop(q2):
    """Arm B's parallelogram exactly flat, from the neutral configuration: the damped Newton
    meets an exactly singular system; the typed error names the loop (was a bare LinAlgError)."""
    with pytest.raises(hybrid_pin.SingularConfigurationError, match="parallelogram"):
        robot_by_name("B").assemble([0.2, q2, 0.1])


#: a closed loop: the library's own closure tolerance is 1e-12; 1e-10 leaves round-off room
#: for the residual recomputed here from the frame placements
CLOSED_TOL = 1e-10
#: random starts of the test's own search for a closed state of the theta3 B -> C mutation
#: (5x the solver's 64 seeds)
ORACLE_STARTS = 300
#: iterations per start of that search
LM_ITERS = 80
SEED = 11


def _mid_u(robot: hybrid_pin.HybridRobot) -> np.ndarray:
    lo = robot.model.lowerPositionLimit[robot.u_idx]
    hi = robot.model.upperPositionLimit[robot.u_idx]
    return lo + 0.5 * (hi - lo)


def _bipod() -> dict:
    """Two cylinders from the turntable to the forearm: both loops close through the shoulder
    q2 and the elbow q3, so neither can be solved alone (J_z not block-triangular)."""
    y = [0.0, -1.0, 0.0]

    def rod(name, length, joint, com_x=None):
        return {"name": name, "joint": joint,
                "inertial": {"mass": 1.0, "com": [length / 2 if com_x is None else com_x, 0, 0],
                             "shape": {"type": "rod", "radius": 0.02, "length": length,
                                       "axis": "x"}}}

    def rev(name, xyz, axis=None, limits=None):
        j = {"name": name, "type": "revolute", "origin": {"xyz": list(xyz)}, "axis": axis or y}
        if limits:
            j["limits"] = {"lower": limits[0], "upper": limits[1]}
        return j

    def cylinder(tag, pivot, pin_xyz):
        return {"name": tag, "type": "A", "base": "l1", "link": "l3",
                "lk1": rod(f"b_{tag}", 0.4, rev(f"qb_{tag}", pivot)),
                "lk2": rod(f"r_{tag}", 0.4, {"name": f"s_{tag}", "type": "prismatic",
                                             "origin": {"xyz": [0.4, 0, 0]}, "axis": [1, 0, 0],
                                             "limits": {"lower": 0.0, "upper": 0.7}},
                           com_x=-0.2),
                "closure": {"joint": f"m_{tag}", "kind": "point", "axis": y,
                            "predecessor": {"xyz": [0, 0, 0]}, "successor": {"xyz": pin_xyz}},
                "assembly_mode": -1}

    return {
        "name": "bipod",
        "main_links": [rod("l1", 0.3, rev("q1", (0, 0, 0), axis=[0, 0, 1], limits=(-3.1, 3.1))),
                       rod("l2", 0.6, rev("q2", (0, 0, 0.3))),
                       rod("l3", 0.5, rev("q3", (0.6, 0, 0)))],
        "loops": [cylinder("lift", (-0.25, 0, 0.25), [0.15, 0, 0]),
                  cylinder("reach", (0.25, 0, 0.05), [0.5, 0, 0])],
        "actuated": ["q1", "s_lift", "s_reach"],
        "end_effector": {"name": "tool", "link": "l3", "xyz": [0.5, 0, 0]},
    }


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_theta3_type_c_gives_a_typed_error_within_budget(theta3_c) -> None:
    """Once a >60 s hang (12^8 starts): at mid-range u the coupled group closes only with
    theta1 in the mirror branch (AssemblyModeError naming it); at the lowest tenth of the
    range a loop cannot close (LoopClosureError naming it and the starts, which the budget
    bounds)."""
    with pytest.raises(AssemblyModeError, match=r"loop 'theta1' closed in assembly mode -1"):
        theta3_c.assemble(_mid_u(theta3_c))
    lo = theta3_c.model.lowerPositionLimit[theta3_c.u_idx]
    hi = theta3_c.model.upperPositionLimit[theta3_c.u_idx]
    with pytest.raises(LoopClosureError, match=r"loop 'theta\d'.*from \d+ starts") as info:
        theta3_c.assemble(lo + 0.1 * (hi - lo))
    starts = int(str(info.value).split(" from ")[1].split()[0])
    assert starts <= 1 + max(assembly.MAX_COUPLED_STARTS, assembly.MAX_GRID_STARTS)


def _mode_from_frames(robot: hybrid_pin.HybridRobot, s: np.ndarray) -> dict[str, int]:
    """The README's label sign(n . ((A - M) x (B - M))), recomputed from frame placements."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, s)
    out = {}
    for lp in robot.loops:
        m = data.oMf[lp.succ_frame].translation
        a, b = data.oMi[lp.pivot_pred].translation, data.oMi[lp.pivot_succ].translation
        n = data.oMf[lp.pred_frame].rotation @ np.asarray(lp.record.axis, float)
        out[lp.name] = int(np.sign(n @ np.cross(a - m, b - m)))
    return out


def _plain_levenberg_marquardt(rob, s: np.ndarray, cols: np.ndarray, rows: np.ndarray
                               ) -> np.ndarray:
    """The textbook damped Newton on |f_rows|² over the coordinates ``cols`` (the test's own
    solver)."""
    f = rob.residual(s)[rows]
    lam = 1e-3
    for _ in range(LM_ITERS):
        jac = rob.constraint_jacobian(s)[np.ix_(rows, cols)]
        step = np.linalg.solve(jac.T @ jac + lam * np.eye(len(cols)), -jac.T @ f)
        trial = s.copy()
        trial[cols] += step
        f_t = rob.residual(trial)[rows]
        if f_t @ f_t < f @ f:
            s, f, lam = trial, f_t, max(lam / 3.0, 1e-12)
        else:
            lam *= 4.0
        if np.max(np.abs(f)) < 1e-13 or lam > 1e8:
            break
    return s


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.no_cpu_budget  # (an oracle of 300 fixed starts: its cost is the test's, not the package's)
def test_theta3_type_c_verdict_matches_a_dense_search(theta3_c) -> None:
    """Independent oracle for the verdict above: 300 random starts of a plain damped Newton
    (written here) over the four coordinates of theta1 and theta3 (their cycles hold no
    other dependent joint) close these two loops, but never with both in the modes the
    description asks for."""
    rob = theta3_c
    _, (_, c13), _ = rob.assembly_blocks
    rows = {lp.name: np.arange(lp.row_slice.start, lp.row_slice.stop) for lp in rob.loops}
    for name in ("theta1", "theta3"):
        assert set(rob.loop(name).cycle_q) & set(rob.z_idx.tolist()) <= set(c13.tolist())
    s0 = pin.neutral(rob.model)
    s0[rob.u_idx] = _mid_u(rob)
    r13 = np.concatenate([rows["theta1"], rows["theta3"]])
    rng = np.random.default_rng(SEED)
    closed = 0
    for _ in range(ORACLE_STARTS):
        s = s0.copy()
        s[c13] = rng.uniform(-np.pi, np.pi, len(c13))
        s = _plain_levenberg_marquardt(rob, s, c13, r13)
        if residual_from_frames(rob, s, ["theta1", "theta3"]) < CLOSED_TOL:
            closed += 1
            modes = _mode_from_frames(rob, s)
            assert (modes["theta1"], modes["theta3"]) != (1, 1)
    assert closed > 0


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_time_budget_raises_solver_budget_error_naming_the_loops(theta3_c, monkeypatch) -> None:
    """With the safety cap spent (patched to 0 s: the shipped 60 s is 25x what the counts
    allow), the search stops between seeds and names its loops; only the cap raises it."""
    monkeypatch.setattr(tolerances, "ASSEMBLY_TIME_BUDGET", 0.0)
    with pytest.raises(SolverBudgetError, match=r"theta\d.*after 0 s") as info:
        theta3_c.assemble(_mid_u(theta3_c))
    assert set(info.value.loop.split(", ")) <= {"theta1", "theta2", "theta3", "theta4"}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_coupled_bipod_is_solved_by_the_group_newton() -> None:
    """A closable arm whose J_z is not block-triangular: both loops are one group, closed
    together from the neutral configuration, in the modes the description asks for."""
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(_bipod()))
    assert not rob.sequential
    assert [sorted(lp.name for lp in lps) for lps, _ in rob.assembly_blocks] == [
        ["lift", "reach"]]
    wanted = {lp.name: lp.assembly_mode for lp in rob.loops}
    for u in ([0.82, 0.19, 0.03], [0.64, 0.51, 0.38], [2.14, 0.02, 0.51]):
        s = rob.assemble(u)
        assert residual_from_frames(rob, s) < CLOSED_TOL
        assert assembly.compute_assembly_modes(rob, s) == wanted
        np.testing.assert_array_equal(s[rob.u_idx], u)
        # R exists there: J_z is invertible (this is a regular state, not a dead centre)
        _, jz = rob.split_jacobian(s)
        assert np.linalg.matrix_rank(jz) == jz.shape[0] == jz.shape[1]


#: the closed-form Bennett state closes the weld to round-off (O(1) lengths and angles)
CLOSED_FORM_TOL = 1e-13

#: assembly (Newton polished to round-off) vs the closed form [rad] (measured 1.3e-15: ~80x)
ASSEMBLY_CF_TOL = 1e-13


def test_bennett_assembly_reproduces_the_closed_form() -> None:
    """robot.assemble from a perturbed guess and from no guess (the seed search, which meets
    the open-position branch of the orientation rows) returns the closed-form state."""
    worst = 0.0
    for rob, s_cf, _, _ in bennett_cases():
        u = s_cf[rob.u_idx]
        for guess in (s_cf + 1e-3, s_cf - 0.2, None):
            s = rob.assemble(u, guess=guess)
            worst = max(worst, float(np.max(np.abs(wrapped(s - s_cf)))))
    print(f"Bennett assembly vs closed form: {worst:.1e} rad")
    assert worst < ASSEMBLY_CF_TOL


def test_spatial_4r_that_is_not_a_bennett_linkage_cannot_close() -> None:
    """Opposite sides unequal (a = 0.3 and 0.31): the 4R is rigid. Its orientation rows still
    close (the spherical four-bar), its position never: LoopClosureError naming the loop."""
    from hybrid_pin.exceptions import LoopClosureError

    arm = examples.bennett_arm()
    joint = arm["loops"][0]["lk2"]["joint"]
    joint["origin"]["xyz"] = [-0.31, 0.0, 0.0]
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    assert rob.loops[0].full_check
    with pytest.raises(LoopClosureError, match="bennett") as err:
        rob.assemble([0.4, 1.0])
    assert err.value.residual > 1e-3


def test_bipod_hand_states_are_closed_and_assembled_back() -> None:
    """The hand-built states close to round-off (an independent residual: pin distance), and
    robot.assemble returns them from a nearby guess (the global assembly branch)."""
    rob = bipod()
    data = rob.model.createData()
    for pose in BIPOD_POSES:
        s = bipod_state(*pose)
        pin.framesForwardKinematics(rob.model, data, s)
        for lp in rob.loops:
            gap = data.oMf[lp.succ_frame].translation - data.oMf[lp.pred_frame].translation
            assert np.linalg.norm(gap) < CLOSED_FORM_TOL
        got = rob.assemble(s[rob.u_idx], guess=s + 1e-3)
        np.testing.assert_allclose(got, s, atol=1e-10)
        assert np.max(np.abs(closure_oracle.residual(rob, got))) < 1e-12


@pytest.mark.parametrize("name", ["forging", "A", "A_cylinder", "mixed"])
def test_cold_result_reports_the_modes_and_sigma_of_its_state(name):
    """A cold assembly's modes and σ_min (from its block solves and one kernel pass at the end)
    are those measured at the state it returns: the geometric modes of every loop
    (closures.compute_assembly_modes) and the SVD of the J_z blocks (check_jz_conditioning on
    closures.compute_jacobian); its residual is the one recomputed from the state."""
    robot = robot_by_name(name)
    rng = np.random.default_rng(7)
    mid = 0.5 * (robot.model.lowerPositionLimit + robot.model.upperPositionLimit)[robot.u_idx]
    for _ in range(3):
        u = mid + rng.uniform(-0.02, 0.02, robot.n_u)
        res = assembly.solve_assembly(robot, u)
        assert res.modes == compute_assembly_modes(robot, res.s)
        assert res.modes == {lp.name: lp.assembly_mode for lp in robot.loops}
        sigma = check_jz_conditioning(robot, closure_oracle.jacobian(robot, res.s)[:, robot.z_idx])
        assert res.sigma_min == pytest.approx(sigma, rel=SIGMA_REL)
        assert res.residual == pytest.approx(float(np.abs(closure_oracle.residual(robot, res.s)).max()),
                                             abs=ASSEMBLY_TOL)


#: σ_min of a 2x2 block in closed form vs numpy's SVD: round-off of either
SIGMA_REL = 1e-9


#: arms written for the QA of unseen descriptions (tests/data/arms/)
ARMS_DATA = Path(__file__).resolve().parent.parent / "data" / "arms"
#: per arm and loop, the loop's triangle: the two points known once the actuated joints are
#: set (A, B: a joint origin, or "P"/"S" the cut frame on the predecessor/successor side), the
#: unknown M, and the stroke whose change lengthens |A M| (None: |A M| rigid); a "slide" loop
#: has M on the line through A along the slider's x axis instead of a circle about A
UNSEEN_TRIANGLES = {
    "rail_cyl": {"lift": ("qk1", "q2", "P", "qk2")},
    "d_last": {"wrist": ("q3", "S", "qk2", None)},
    "shared": {"lift": ("lift_p", "q2", "P", "lift_s"), "elbow": ("q3", "qc2", "S", None)},
    "b_unequal": {"follower": ("qb1", "qb2", "P", None)},
    "knuckle": {"lift": ("lift_pivot", "q2", "P", "lift_stroke"),
                "fold": ("fold_pivot", "q3", "P", "fold_stroke"),
                "jib": ("jib_pivot", "q4", "P", "jib_stroke")},
    "dh_twist": {"crank": ("q2", "qk2", "S", None)},
    "slider_b": {"slider": ("xb1", "qb2", "P", "slide")},
}
#: M against the closed-form root: the assembly closes to 1e-12 m and the sampled poses keep
#: the triangles away from flat (σ_min(J_z) > 0.1), so the root moves ~1e-11 m at most
ROOT_TOL = 1e-10
#: random u per arm (seeded), drawn 5 %-95 % inside the actuated limits (one turn if none)
N_UNSEEN_U = 3


def _triangle_roots(a, b, n, refs, n_ref, stretch, slide_dir):
    """The two closed-form positions [m] of M: circle about A (in-plane radius |A M| at the
    reference state, ``refs`` = (A, B, M) there with its normal ``n_ref``, plus ``stretch``)
    meets the circle about B (radius |B M| there), in the plane through A normal to n; for a
    slide, the line A + t d meets the circle about B."""
    def perp(v, axis):
        return v - axis * (axis @ v)

    a_ref, b_ref, m_ref = refs
    r_b = np.linalg.norm(perp(m_ref - b_ref, n_ref))
    if slide_dir is not None:
        w = a - b
        half = np.sqrt((w @ slide_dir) ** 2 - (w @ w - r_b**2))
        return [a + (-(w @ slide_dir) + sign * half) * slide_dir for sign in (1.0, -1.0)]
    r_a = np.linalg.norm(perp(m_ref - a_ref, n_ref)) + stretch
    d = perp(b - a, n)
    length = np.linalg.norm(d)
    ex = d / length
    ey = np.cross(n, ex)
    x = (r_a**2 - r_b**2 + length**2) / (2 * length)
    h = np.sqrt(max(r_a**2 - x**2, 0.0))
    return [a + x * ex + h * ey, a + x * ex - h * ey]


@pytest.mark.property
@pytest.mark.parametrize("arm", sorted(UNSEEN_TRIANGLES))
def test_each_assembly_mode_keeps_one_root_of_the_loops_triangle_on_unseen_arms(arm):
    """Both modes of every loop at seeded random u: the cut point M of the assembled state
    (Pinocchio's frames) is one of the two closed-form intersections of its triangle, and a
    mode takes the same root at every u, the other mode the other root (the branch label
    never flips inside a branch: type A-D, a cylinder either way round, a DH crane, a slide)."""
    robot = hybrid_pin.load(ARMS_DATA / f"{arm}.yaml")
    model, data = robot.model, robot.model.createData()
    lo = np.maximum(model.lowerPositionLimit[robot.u_idx], -math.pi)
    hi = np.minimum(model.upperPositionLimit[robot.u_idx], math.pi)
    rng = np.random.default_rng(7)
    us = [lo + (hi - lo) * rng.uniform(0.05, 0.95, robot.n_u) for _ in range(N_UNSEEN_U)]
    for loop, (ka, kb, km, stroke) in UNSEEN_TRIANGLES[arm].items():
        lp = robot.loop(loop)

        def point(s, key, lp=lp):
            pin.framesForwardKinematics(model, data, s)
            if key in ("P", "S"):
                return data.oMf[lp.pred_frame if key == "P" else lp.succ_frame].translation.copy()
            return data.oMi[model.getJointId(key)].translation.copy()

        def normal(s, lp=lp):
            pin.framesForwardKinematics(model, data, s)
            n = data.oMf[lp.pred_frame].rotation @ np.asarray(lp.record.axis, float)
            return n / np.linalg.norm(n)

        s_ref = robot.assemble(0.5 * (lo + hi))
        refs, n_ref = [point(s_ref, k) for k in (ka, kb, km)], normal(s_ref)
        iq = None if stroke in (None, "slide") else \
            model.joints[model.getJointId(stroke)].idx_q
        roots_by_mode: dict[int, set[int]] = {}
        for mode in (1, -1):
            branch = robot.with_assembly_modes({loop: mode})
            for u in us:
                s = branch.assemble(u)
                a, b, m = (point(s, k) for k in (ka, kb, km))
                slide = None
                if stroke == "slide":
                    pin.framesForwardKinematics(model, data, s)
                    slide = data.oMi[model.getJointId(ka)].rotation @ np.array([1.0, 0.0, 0.0])
                stretch = 0.0 if iq is None else s[iq] - s_ref[iq]
                n = normal(s)
                roots = _triangle_roots(a, b, n, refs, n_ref, stretch, slide)
                gaps = [np.linalg.norm((m - r) - n * (n @ (m - r))) for r in roots]
                k = int(np.argmin(gaps))
                assert gaps[k] < ROOT_TOL, (arm, loop, mode, u, gaps)
                roots_by_mode.setdefault(mode, set()).add(k)
        assert all(len(v) == 1 for v in roots_by_mode.values()), (arm, loop, roots_by_mode)
        assert roots_by_mode[1] != roots_by_mode[-1], (arm, loop, roots_by_mode)
