"""Hostile and careless input against the solvers, the model build and the robot API
(issue 11, items 3, 8 and 9 on the model/assembly side).

Every input below once hung for minutes (a 12^8 grid of starts), crashed with an IndexError,
a LinAlgError, a Boost ArgumentError or "Several frames match", or returned a silent
broadcast. Each must now give a typed error naming the loop, joint or argument, within the
issue's budget of 5 s and 500 MB: an autouse fixture lowers the address-space limit to the
current size plus 500 MB and arms a 5 s alarm, and restores both after each test.

Oracles: the mutated inputs themselves (the names they carry must come back in the message),
a dense random search written here (which finds no closed state where the solver reports
none), and the closure residual and assembly-mode label recomputed from Pinocchio's frame
placements (not from the solver's own diagnostics).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _budget import budget  # noqa: F401 - autouse fixture: 5 s and 500 MB per test

import hybrid_pin
from hybrid_pin import assembly, kinematics, tolerances
from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.exceptions import (
    AssemblyModeError,
    HybridPinError,
    IncompatibleVelocityError,
    InputLimitError,
    LoopClosureError,
    MissingReferenceError,
    NotAssembledError,
    SolverBudgetError,
    SpecError,
    UnreachableTargetError,
    UrdfLoopError,
)
from hybrid_pin.model import MAX_JOINTS
from hybrid_pin.robot import HybridRobot

ROOT = Path(__file__).resolve().parent.parent
FORGING_YAML = ROOT / "robots" / "forging" / "forging.yaml"
FORGING_URDF = ROOT / "robots" / "forging" / "forging.urdf"

#: a closed loop: the library's own closure tolerance is 1e-12; 1e-10 leaves round-off room
#: for the residual recomputed here from the frame placements
CLOSED_TOL = 1e-10
#: random starts of the test's own search for a closed state of the theta3 B -> C mutation
#: (5x the solver's 64 seeds)
ORACLE_STARTS = 300
#: iterations per start of that search
LM_ITERS = 80
SEED = 11



# ---------------------------------------------------------------------------- helpers
def _forging_dict() -> dict:
    return yaml.safe_load(FORGING_YAML.read_text(encoding="utf-8"))


def _theta3_type_c() -> hybrid_pin.HybridRobot:
    """forging.yaml with one word changed: loop theta3 ``type: B`` -> ``C``."""
    data = _forging_dict()
    (lp,) = [lp for lp in data["loops"] if lp["name"] == "theta3"]
    assert lp["type"] == "B"
    lp["type"] = "C"
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))


@pytest.fixture(scope="module")
def theta3_c() -> hybrid_pin.HybridRobot:
    return _theta3_type_c()


@pytest.fixture(scope="module")
def forging() -> hybrid_pin.HybridRobot:
    return hybrid_pin.load(FORGING_YAML)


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


def _residual_from_frames(robot: hybrid_pin.HybridRobot, s: np.ndarray,
                          loops: list[str] | None = None) -> float:
    """Largest distance between the two copies of the cut pins of ``loops`` (default all)
    [m] (the test's own oracle)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, s)
    return max(float(np.linalg.norm(data.oMf[lp.succ_frame].translation
                                    - data.oMf[lp.pred_frame].translation))
               for lp in robot.loops if loops is None or lp.name in loops)


def _with_loop(records: UrdfRecords, loop: str, **changes: Any) -> UrdfRecords:
    return dataclasses.replace(records, loops=tuple(
        dataclasses.replace(r, **changes) if r.loop == loop else r for r in records.loops))


def _forging_urdf(tmp_path: Path, old: str, new: str, count: int = 1) -> Path:
    text = FORGING_URDF.read_text(encoding="utf-8")
    assert old in text
    out = tmp_path / "mutated.urdf"
    out.write_text(text.replace(old, new, count), encoding="utf-8")
    return out


# ---------------------------------------------------------------------------- item 3: budgets
def test_theta3_type_c_is_split_into_coupled_groups(theta3_c) -> None:
    """The mutation couples theta1 and theta3 (l2 now hangs from l31): one coupled group of
    two loops over four coordinates, between two single loops."""
    rob = theta3_c
    assert not rob.sequential
    groups = [sorted(lp.name for lp in lps) for lps, _ in rob.assembly_blocks]
    assert groups == [["theta2"], ["theta1", "theta3"], ["theta4"]]
    sizes = [len(cols) for _, cols in rob.assembly_blocks]
    assert sizes == [2, 4, 2]
    all_cols = np.concatenate([cols for _, cols in rob.assembly_blocks])
    assert sorted(all_cols.tolist()) == sorted(rob.z_idx.tolist())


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
        if _residual_from_frames(rob, s, ["theta1", "theta3"]) < CLOSED_TOL:
            closed += 1
            modes = _mode_from_frames(rob, s)
            assert (modes["theta1"], modes["theta3"]) != (1, 1)
    assert closed > 0


def test_time_budget_raises_solver_budget_error_naming_the_loops(theta3_c, monkeypatch) -> None:
    """With the safety cap spent (patched to 0 s: the shipped 60 s is 25x what the counts
    allow), the search stops between seeds and names its loops; only the cap raises it."""
    monkeypatch.setattr(tolerances, "ASSEMBLY_TIME_BUDGET", 0.0)
    with pytest.raises(SolverBudgetError, match=r"theta\d.*after 0 s") as info:
        theta3_c.assemble(_mid_u(theta3_c))
    assert set(info.value.loop.split(", ")) <= {"theta1", "theta2", "theta3", "theta4"}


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
        assert _residual_from_frames(rob, s) < CLOSED_TOL
        assert assembly.compute_assembly_modes(rob, s) == wanted
        np.testing.assert_array_equal(s[rob.u_idx], u)
        # R exists there: J_z is invertible (this is a regular state, not a dead centre)
        _, jz = rob.split_jacobian(s)
        assert np.linalg.matrix_rank(jz) == jz.shape[0] == jz.shape[1]


def test_block_triangular_robot_keeps_one_loop_per_group(forging) -> None:
    """The forging robot's solve order is unchanged: one loop per group, its own z."""
    assert forging.sequential
    assert [lps for lps, _ in forging.assembly_blocks] == [(lp,) for lp in forging.loop_order]
    for (lp,), cols in forging.assembly_blocks:
        assert tuple(cols) == lp.own_z


def test_inverse_kinematics_has_no_clock(forging) -> None:
    """Inverse kinematics is bounded by its iterations, not by a wall-clock budget (issue 24):
    an unreachable target ends in UnreachableTargetError naming the frame."""
    assert not hasattr(tolerances, "IK_TIME_BUDGET")
    with pytest.raises(UnreachableTargetError, match=r"'E'"):
        forging.inverse_kinematics([5.0, 0.0, 1.0], [0.0, 0.1, 0.1, 0.0])


# ---------------------------------------------------------------------------- item 3: topology
def test_urdf_actuated_joint_listed_twice(tmp_path) -> None:
    path = _forging_urdf(tmp_path, '<hp:joint name="q1"/>',
                         '<hp:joint name="q1"/>\n    <hp:joint name="q1"/>')
    with pytest.raises(HybridPinError, match=r"'q1'.*(listed twice|each joint once)"):
        hybrid_pin.load(path)
    # the model's own check, however the records were made
    forging = hybrid_pin.load(FORGING_URDF)
    recs = dataclasses.replace(forging.records, actuated=("q1", "q12", "q22", "q4", "q1"))
    with pytest.raises(SpecError, match=r"hp:actuated.*'q1'.*each joint once"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_urdf_loop_successor_world_is_rejected_at_load(tmp_path) -> None:
    """theta1's pin moved onto the world: its cycle then runs through the actuated q1 and q12
    and holds one dependent joint for three rows (it used to hang in the global search)."""
    path = _forging_urdf(tmp_path, '<successor link="l2">', '<successor link="world">')
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*successor 'world'.*\['q11'\]"):
        hybrid_pin.load(path)


def test_urdf_loop_predecessor_equal_successor_is_rejected_at_load(tmp_path) -> None:
    path = _forging_urdf(tmp_path, '<predecessor link="l12">', '<predecessor link="l2">')
    with pytest.raises(UrdfLoopError, match=r"loop '(theta1|m1)'.*same link 'l2'"):
        hybrid_pin.load(path)
    forging = hybrid_pin.load(FORGING_URDF)
    recs = _with_loop(forging.records, "theta1", predecessor="l2")
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*same link 'l2'"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_loop_on_one_rigid_body_is_rejected(forging) -> None:
    """Two different names of one body (the end effector E is fixed to l4)."""
    recs = _with_loop(forging.records, "theta4", predecessor="l4", successor="E")
    with pytest.raises(UrdfLoopError, match=r"loop 'theta4'.*same rigid body"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_loop_recorded_twice_is_rejected(forging) -> None:
    recs = dataclasses.replace(forging.records,
                               loops=forging.records.loops + forging.records.loops[:1])
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*second loop record"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_type_d_loop_on_the_world_still_builds() -> None:
    """A successor on the world is legitimate when the cycle has its dependent joints (a
    type-D four-bar grounded on the world): only degenerate cycles are refused."""
    data = hybrid_pin.examples.single_loop_arm("D")
    data["loops"][0]["base"] = "world"
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))
    assert rob.loops[0].record.successor == "world"
    s = rob.assemble([0.1, 0.5, 0.2])
    assert _residual_from_frames(rob, s) < CLOSED_TOL


# ---------------------------------------------------------------------------- item 8: model
@pytest.mark.parametrize("axis", [(0.0, 0.0, 0.0), (np.nan, 0.0, 0.0), (1e308, 0.0, 0.0)],
                         ids=["zero", "nan", "huge"])
def test_bad_loop_axis_names_the_loop(forging, axis) -> None:
    """Once `LinAlgError: SVD did not converge`; the URDF reader refuses these too (naming
    the line), the model checks records however they were made."""
    recs = _with_loop(forging.records, "theta2", axis=axis)
    with pytest.raises(UrdfLoopError, match=r"loop 'theta2'.*axis"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.parametrize("xyz", ["0 0 0", "nan 0 0", "1e308 0 0"], ids=["zero", "nan", "huge"])
def test_bad_loop_axis_in_urdf_is_typed(tmp_path, xyz) -> None:
    path = _forging_urdf(tmp_path, '<axis xyz="0.0 -1.0 0.0"/>\n  </loop>',
                         f'<axis xyz="{xyz}"/>\n  </loop>')
    with pytest.raises(UrdfLoopError, match="axis"):
        hybrid_pin.load(path)


def test_bad_loop_origin_names_the_loop(forging) -> None:
    rec = forging.loop("theta1").record
    bad = dataclasses.replace(rec.succ_origin, xyz=(np.nan, 0.0, 0.0))
    recs = _with_loop(forging.records, "theta1", succ_origin=bad)
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*successor origin"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_missing_joint_with_whitespace_is_named(forging) -> None:
    """Once an IndexError (model.py:130): a listed joint the model lacks is named."""
    recs = dataclasses.replace(forging.records, actuated=("q1", "q 12", "q22", "q4"))
    with pytest.raises(MissingReferenceError, match=r"hp:actuated.*'q 12'.*'q12'"):
        HybridRobot(forging._fresh_model(), recs, urdf_path=FORGING_URDF)


def test_joint_named_like_a_link_names_both(tmp_path) -> None:
    """Once `Several frames match the filter`; the joint q2 renamed l3 (a link's name)."""
    text = FORGING_URDF.read_text(encoding="utf-8")
    text = text.replace('name="q2"', 'name="l3"')
    path = tmp_path / "clash.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(HybridPinError, match=r"'l3'.*(link|links)"):
        hybrid_pin.load(path)
    # the model's own check (whatever built the records): names the joint and its child link
    model = pin.buildModelFromXML(text)
    recs = dataclasses.replace(hybrid_pin.load(FORGING_URDF).records,
                               dependent=(), actuated=("q1", "q12", "q22", "q4"))
    with pytest.raises(SpecError, match=r"joint 'l3'.*link 'l3'.*link 'l2'"):
        HybridRobot(model, recs, urdf_path=path)


def test_huge_inertia_is_typed(forging) -> None:
    """Once a LinAlgError in the dynamics: an inertia of 1e308 is refused at build."""
    model = forging._fresh_model()
    jid = model.getJointId("q2")
    old = model.inertias[jid]
    model.inertias[jid] = pin.Inertia(old.mass, old.lever, np.diag([1e308, 1.0, 1.0]))
    with pytest.raises(SpecError, match=r"inertial of the body of joint 'q2'"):
        HybridRobot(model, forging.records, urdf_path=FORGING_URDF)


def test_non_finite_joint_placement_is_typed(forging) -> None:
    model = forging._fresh_model()
    jid = model.getJointId("q3")
    model.jointPlacements[jid] = pin.SE3(np.eye(3), np.array([np.nan, 0.0, 0.0]))
    with pytest.raises(SpecError, match=r"joint 'q3'\.origin"):
        HybridRobot(model, forging.records, urdf_path=FORGING_URDF)


def test_too_many_joints_is_refused_before_any_data() -> None:
    """A 2000-link star (once a MemoryError in createData): InputLimitError states the limit."""
    model = pin.Model()
    for k in range(2000):
        model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), f"j{k}")
    recs = UrdfRecords(loops=(), actuated=("j0",), end_effector=None, roles={}, name="star")
    with pytest.raises(InputLimitError, match=rf"joints.*at most {MAX_JOINTS} joints"):
        HybridRobot(model, recs, urdf_path=Path("star.urdf"))


# ---------------------------------------------------------------------------- item 9: API
@pytest.fixture(scope="module")
def forging_state(forging):
    u = np.array([0.5, 0.1, 0.15, 0.0])
    s = forging.assemble(u)
    ds = forging.velocity(s, np.ones(4))
    return s, ds


def test_acceleration_on_a_non_assembled_state_raises_like_velocity(forging,
                                                                     forging_state) -> None:
    s, ds = forging_state
    bad = s.copy()
    bad[forging.loop("theta2").own_z[0]] += 1e-3
    with pytest.raises(NotAssembledError, match="theta2"):
        forging.velocity(bad, np.ones(4))
    with pytest.raises(NotAssembledError, match="theta2"):
        forging.acceleration(bad, ds, np.zeros(4))


def test_acceleration_with_an_incompatible_velocity(forging, forging_state) -> None:
    s, ds = forging_state
    bad = ds.copy()
    bad[forging.loop("theta4").own_z[0]] += 0.5
    with pytest.raises(IncompatibleVelocityError, match="theta4"):
        forging.acceleration(s, bad, np.zeros(4))


def test_acceleration_valid_state_unchanged(forging, forging_state) -> None:
    """The checks add nothing on a valid state: J s̈ + γ = 0 still holds."""
    from hybrid_pin.closures import compute_drift

    s, ds = forging_state
    dds = forging.acceleration(s, ds, np.array([0.1, -0.2, 0.3, 0.4]))
    jac = forging.constraint_jacobian(s)
    assert np.max(np.abs(jac @ dds + compute_drift(forging, s, ds))) < 1e-9


@pytest.mark.parametrize("call, match", [
    (lambda r, s, ds: r.frame_position(np.full(r.nq, np.nan)), "s has non-finite"),
    (lambda r, s, ds: r.frame_position(None), "s is None"),
    (lambda r, s, ds: r.frame_position(s[:3]), r"s has shape \(3,\); expected \(12,\)"),
    (lambda r, s, ds: r.split_jacobian(None), "s is None"),
    (lambda r, s, ds: r.residual(s[:5]), r"s has shape \(5,\)"),
    (lambda r, s, ds: r.residual("abc"), "s is not a numeric array"),
    (lambda r, s, ds: r.constraint_jacobian(np.zeros((12, 1))), r"s has shape \(12, 1\)"),
    (lambda r, s, ds: r.assemble(None), "u is None"),
    (lambda r, s, ds: r.assemble([0.1]), r"u has shape \(1,\); expected \(4,\)"),
    (lambda r, s, ds: r.assemble_trajectory("abc"), "U is not a numeric"),
    (lambda r, s, ds: r.inverse_kinematics([1.0, 0.0, 1.0], [0.1]),
     r"u0 has shape \(1,\); expected \(4,\) for \['q1', 'q12', 'q22', 'q4'\]"),
    (lambda r, s, ds: r.inverse_kinematics(None, np.zeros(4)), "target_position is None"),
    (lambda r, s, ds: r.inverse_kinematics([1.0, 0.0, 1.0], np.zeros(4), tol=-1.0), "tol"),
    (lambda r, s, ds: r.velocity(s, [1.0]), r"du has shape \(1,\)"),
    (lambda r, s, ds: r.acceleration(None, ds, np.zeros(4)), "s is None"),
    (lambda r, s, ds: r.acceleration(s, ds[:2], np.zeros(4)), r"ds has shape \(2,\)"),
    (lambda r, s, ds: r.acceleration(s, ds, [np.nan] * 4), "ddu has non-finite"),
], ids=["frame NaN", "frame None", "frame short", "split None", "residual short",
        "residual text", "jacobian 2-D", "assemble None", "assemble short", "trajectory text",
        "IK u0 short", "IK target None", "IK tol", "velocity du", "acc s None", "acc ds short",
        "acc ddu NaN"])
def test_api_arguments_are_checked(forging, forging_state, call, match) -> None:
    s, ds = forging_state
    with pytest.raises(ValueError, match=match):
        call(forging, s, ds)


def test_frame_position_unknown_frame_is_named(forging, forging_state) -> None:
    s, _ = forging_state
    with pytest.raises(HybridPinError, match="no frame 'nope'"):
        forging.frame_position(s, "nope")
    with pytest.raises(HybridPinError, match="no frame 3"):
        kinematics.compute_frame_position(forging, s, frame=3)  # not a str
