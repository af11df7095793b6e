"""Tests of hybrid_pin.robot: loading (YAML or URDF) and the HybridRobot facade.

Oracle: the robot built from the spec itself; every argument of the facade is checked."""

from __future__ import annotations

import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
from _arms import EXAMPLE_BUILDERS, EXCAVATOR_DIR, EXCAVATOR_POSES, FORGING_YAML
from _descriptions import spec_of_case
from _dynamics import robot_named

import hybrid_pin
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.robot import HybridRobot, load_reduced

URDF = EXCAVATOR_DIR / "mini_excavator.urdf"

#: same poses from the YAML and from its generated URDF: the same numbers up to the solver [-]
SAME_TOL = 1e-9


def test_generated_urdf_loads_and_agrees(excavator):
    from_urdf = hybrid_pin.load(URDF)
    assert from_urdf.u_names == excavator.u_names and from_urdf.z_names == excavator.z_names
    U = np.array(EXCAVATOR_POSES)
    np.testing.assert_allclose(from_urdf.assemble_trajectory(U), excavator.assemble_trajectory(U),
                               atol=SAME_TOL)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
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
    (lambda r, s, ds: r.assemble(np.array([0.1, np.nan, 0.1, 0.0]), s), "u has non-finite"),
    (lambda r, s, ds: r.assemble(np.array([0.1, 0.15, np.inf, 0.0]), s), "u has non-finite"),
    (lambda r, s, ds: r.assemble(np.zeros(4) + 0.1, np.where(np.arange(12) == 5, np.nan, s)),
     "guess has non-finite"),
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
        "residual text", "jacobian 2-D", "assemble None", "assemble short",
        "warm assemble u NaN", "warm assemble u inf", "warm assemble guess NaN", "trajectory text",
        "IK u0 short", "IK target None", "IK tol", "velocity du", "acc s None", "acc ds short",
        "acc ddu NaN"])
def test_api_arguments_are_checked(loaded_forging, forging_state, call, match) -> None:
    s, ds = forging_state
    with pytest.raises(ValueError, match=match):
        call(loaded_forging, s, ds)


def test_load_reduced_and_shape_errors() -> None:
    rd = load_reduced(FORGING_YAML)
    assert rd.n == 4 and rd.nq == 12
    with pytest.raises(ValueError, match=r"q1.*q12"):
        rd.inverse_dynamics(np.zeros(3), np.zeros(4), np.zeros(4))
    assert load_reduced(robot_named("A")).robot is robot_named("A")
    on_model = load_reduced(robot_named("A").hybrid_model).robot  # a new robot of the model
    assert on_model.hybrid_model is robot_named("A").hybrid_model
    assert on_model.hybrid_data is not robot_named("A").hybrid_data


#: a thread's answers equal the serial ones bit for bit: the same code on the same inputs in
#: the same order (another robot's writes into shared buffers would show)
THREAD_TOL = 0.0
#: the end effector from Pinocchio's own placements at the state a thread assembled [m]
PLACEMENT_TOL = 1e-15


def _walk(robot: HybridRobot, samples: range) -> list[np.ndarray]:
    """Assembly (warm, from the robot's last state), the end effector and τ_u along the
    Fig. 10 input at ``samples``, all on ``robot``'s own data."""
    U, dU, ddU = paper_input(np.linspace(0.0, 4.0, 48))
    dyn = ReducedDynamics(robot)
    out = []
    for k in samples:
        s = robot.assemble(U[k])
        res = dyn.inverse_dynamics(U[k], dU[k], ddU[k])
        out += [s, robot.frame_position(s), res.tau_u.copy(), res.dds.copy()]
    return out


def test_robots_on_one_model_in_two_threads_give_the_serial_answers(forging_robot) -> None:
    """Two robots on one shared HybridModel, each in its own thread on its own states (the
    even and the odd samples, the interpreter switching threads every microsecond): each gets
    exactly what it gets alone, and every assembled state puts the end effector where
    Pinocchio's placements on a fresh data put it."""
    model = forging_robot.hybrid_model
    halves = (range(0, 48, 2), range(1, 48, 2))
    serial = [_walk(HybridRobot(model), half) for half in halves]
    robots = [HybridRobot(model), HybridRobot(model)]
    assert robots[0].hybrid_model is robots[1].hybrid_model
    assert robots[0].data is not robots[1].data
    interval = sys.getswitchinterval()
    sys.setswitchinterval(1e-6)
    try:
        with ThreadPoolExecutor(max_workers=2) as pool:
            threaded = list(pool.map(_walk, robots, halves))
    finally:
        sys.setswitchinterval(interval)
    fresh = model.model.createData()
    for alone, together in zip(serial, threaded, strict=True):
        for a, b in zip(alone, together, strict=True):
            assert np.max(np.abs(a - b)) <= THREAD_TOL
        for s, p in zip(together[0::4], together[1::4], strict=True):
            pin.framesForwardKinematics(model.model, fresh, s)
            assert np.max(np.abs(fresh.oMf[model.ee_frame].translation - p)) <= PLACEMENT_TOL


def test_copy_and_branches_keep_their_meaning(forging_robot) -> None:
    """``copy`` shares nothing (its own model and ``pin.Model``); ``with_assembly_modes`` is a
    new robot on a new model with the loop's branch flipped (its closed state mirrors the
    loop's assembly-mode sign, from Pinocchio's placements)."""
    other = forging_robot.copy()
    assert other.hybrid_model is not forging_robot.hybrid_model
    assert other.model is not forging_robot.model and other.data is not forging_robot.data
    np.testing.assert_array_equal(other.model.gravity.vector, forging_robot.model.gravity.vector)
    loop = forging_robot.loops[0].name
    mode = forging_robot.loop(loop).assembly_mode
    flipped = forging_robot.with_assembly_modes({loop: -mode})
    assert isinstance(flipped, HybridRobot) and flipped.loop(loop).assembly_mode == -mode
    assert forging_robot.loop(loop).assembly_mode == mode  # the original is unchanged


#: assembled states close to ~1e-12 (ASSEMBLY_TOL); the same state in the URDF-loaded robot
#: must close to the same order [m]
CLOSURE_TOL = 1e-10

LOAD_CASES = ["A", "B", "C", "D", "A_cylinder",
              "mixed", "forging"]


def _both(case: str, tmp_path: Path):
    spec = spec_of_case(case)
    from_spec = hybrid_pin.build_robot(spec)
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "x.urdf")
    return from_spec, hybrid_pin.load(urdf)


@pytest.mark.parametrize("case", [*EXAMPLE_BUILDERS, "forging", "mixed_6d"])
def test_load_urdf_has_the_same_coordinates_as_the_spec(case, tmp_path):
    """Loaded from its URDF, a robot has the spec-loaded robot's nq, u, z set and loops."""
    ref, got = _both(case, tmp_path)
    assert got.nq == ref.nq
    assert got.u_names == ref.u_names
    assert np.array_equal(got.u_idx, ref.u_idx)
    assert sorted(got.z_names) == sorted(ref.z_names)
    assert sorted(lp.name for lp in got.loops) == sorted(lp.name for lp in ref.loops)
    assert got.n_constraints == ref.n_constraints
    assert got.ee_name == ref.ee_name


@pytest.mark.parametrize("case", LOAD_CASES)
def test_load_urdf_keeps_the_order_of_z_and_loops(case, tmp_path):
    """... and the same order of z and of the loops (s[z_idx] is the same vector)."""
    ref, got = _both(case, tmp_path)
    assert got.z_names == ref.z_names
    assert [lp.name for lp in got.loops] == [lp.name for lp in ref.loops]


def test_load_urdf_closes_where_the_spec_robot_closes(forging_robot, tmp_path):
    """An assembled state of the spec-loaded robot closes every loop of the URDF-loaded one."""
    urdf, _ = hybrid_pin.write_urdf(forging_robot.spec, tmp_path / "f.urdf")
    got = hybrid_pin.load(urdf)
    s_ref = forging_robot.assemble(np.array([0.3, 0.15, 0.15, 0.5]))
    names = list(forging_robot.model.names)
    s = np.zeros(got.nq)
    for j in range(1, got.model.njoints):
        name = got.model.names[j]
        s[got.model.joints[j].idx_q] = s_ref[forging_robot.model.joints[names.index(name)].idx_q]
    res = got.residual(s)
    assert np.max(np.abs(res)) < CLOSURE_TOL


def test_assembly_modes_option_wins_over_an_assembly_hint(tmp_path) -> None:
    """``load(yaml, assembly_modes=...)`` (the CLI's ``--assembly-mode``) on a loop whose
    branch is an ``assembly_hint``, beside another hinted loop: the hints were derived again
    at build, over the option, which was silently dropped. The arm is the mini excavator with
    both cylinders hinted at their shipped pose. Oracle: the geometric label measured at the
    assembled state."""
    import yaml
    from _descriptions import excavator_description, with_hint

    from hybrid_pin.branch_hint import drawn_u
    from hybrid_pin.closures import compute_assembly_modes

    shipped = hybrid_pin.load(EXCAVATOR_DIR / "mini_excavator.yaml")
    data = excavator_description()
    u_mid = drawn_u(shipped, shipped.spec.loops[0])
    s_mid = shipped.assemble(u_mid)
    for loop, joint in (("boom_cyl", "q2"), ("stick_cyl", "q3")):
        value = float(s_mid[shipped.model.joints[shipped.model.getJointId(joint)].idx_q])
        data = with_hint(data, loop, {"joint": joint, "value": value})
    path = tmp_path / "hinted.yaml"
    path.write_text(yaml.safe_dump(data))
    assert hybrid_pin.load(path).loop("boom_cyl").assembly_mode == -1  # the shipped sign
    robot = hybrid_pin.load(path, {"boom_cyl": 1})
    assert robot.loop("boom_cyl").assembly_mode == 1
    assert compute_assembly_modes(robot, robot.assemble(u_mid))["boom_cyl"] == 1


@pytest.mark.hostile
def test_load_of_a_xacro_file_says_to_expand_it(tmp_path):
    """A hand-written ``.urdf.xacro`` is refused with the command that expands it."""
    path = tmp_path / "arm.urdf.xacro"
    path.write_text('<robot name="a" xmlns:xacro="http://www.ros.org/wiki/xacro"/>\n')
    with pytest.raises(hybrid_pin.HybridPinError,
                       match=r"arm\.urdf\.xacro: expected a \.yaml .* or a \.urdf file; a xacro "
                             r"file once expanded \(`xacro FILE\.urdf\.xacro -o FILE\.urdf`\)"):
        hybrid_pin.load(path)
