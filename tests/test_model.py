"""Tests of hybrid_pin.model: coordinates u/z, loops, constraint models and mobility.

Oracles: the spec semantics (u, z and loops written down by hand from the descriptions),
Grübler's count (mobility = nq - rank J = n at a regular assembled configuration) and
Pinocchio's own constraint Jacobian (``getConstraintsJacobian``), whose row space must equal
ours; degenerate loop records refused at load."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import EXAMPLE_BUILDERS, FORGING_URDF, forging_yaml_path, residual_from_frames
from _descriptions import mutated_forging_urdf, with_loop_record

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.exceptions import InputLimitError, SpecError, UrdfLoopError
from hybrid_pin.model import MAX_JOINTS, HybridData, HybridModel
from hybrid_pin.robot import build_robot
from hybrid_pin.spec import spec_from_dict

#: relative singular-value cut of the numerical rank: assembled states close to ~1e-12 m, so
#: rows that vanish only at closure (a planar loop's out-of-plane row) sit near 1e-12, while the
#: genuine singular values of these arms are above 1e-2
RANK_RTOL = 1e-9
#: distance of the two copies of a cut point at an assembled state (ASSEMBLY_TOL is 1e-12) [m]
CLOSURE_TOL = 1e-10
#: |J N_pin| for N_pin an orthonormal null basis of Pinocchio's Jacobian; J has O(1) entries
ROWSPACE_TOL = 1e-9

#: (nq, u, z, ((loop, type), ...)) written down from each description
EXPECTED = {
    "A": (5, ("q1", "qk1", "q3"), ("q2", "qk2"), (("fourbar", "A"),)),
    "B": (5, ("q1", "q2", "q3"), ("qk1", "qk2"), (("parallelogram", "B"),)),
    "C": (5, ("q1", "qk1", "q3"), ("q2", "qk2"), (("fourbar", "C"),)),
    "D": (5, ("q1", "qk1", "q3"), ("q2", "qk2"), (("fourbar", "D"),)),
    "A_cylinder": (5, ("q1", "qk2", "q3"), ("q2", "qk1"), (("cyl", "A"),)),
    "mixed": (13, ("q1", "qa2", "q3", "qc1", "qd1"),
              ("q2", "q4", "q5", "qa1", "qb1", "qb2", "qc2", "qd2"),
              (("A_cyl", "A"), ("B_par", "B"), ("C_fb", "C"), ("D_fb", "D"))),
    "forging": (12, ("q1", "q12", "q22", "q4"),
                ("q2", "q3", "q11", "q21", "q31", "q32", "q41", "q42"),
                (("theta1", "A"), ("theta2", "A"), ("theta3", "B"), ("theta4", "B"))),
}
#: cut joints (pins), which a 6d closure keeps in the tree as extra dependent coordinates
CUTS = {"A": ("mk",), "B": ("mk",), "C": ("mk",), "D": ("mk",), "A_cylinder": ("mk",),
        "mixed": ("ma", "mb", "mc", "md"), "forging": ("m1", "m2", "m3", "m4")}
#: moderate actuated coordinates (u order) where every loop assembles away from dead centres;
#: arm B keeps q2 in (0.3, 2.8), away from the parallelogram's change points 0 and pi
U_SAMPLES = {
    "A": ((0.3, 0.7, -0.4), (-1.0, 2.0, 0.8)),
    "B": ((0.3, 1.0, -0.4), (-0.5, 2.2, 0.6)),
    "C": ((0.3, 0.7, -0.4), (1.2, -1.5, 0.3)),
    "D": ((0.3, 0.7, -0.4), (-0.7, 2.5, 1.0)),
    "A_cylinder": ((0.3, 0.12, -0.4), (1.0, 0.05, 0.5)),
    "mixed": ((0.2, 0.1, -1.0, 0.4, 0.3), (-0.3, 0.15, -1.4, -0.5, 1.1)),
    "forging": ((0.3, 0.15, 0.15, 0.5), (-0.8, 0.25, 0.05, -1.0)),
}
CASES = tuple(EXPECTED)


def _description(case: str) -> dict:
    if case == "forging":
        with forging_yaml_path().open(encoding="utf-8") as fh:
            return yaml.safe_load(fh)
    return EXAMPLE_BUILDERS[case]()


@pytest.fixture(scope="module")
def robots_6d() -> dict[str, hybrid_pin.HybridRobot]:
    """Every case with all loops closed by a 6D weld, built once for this module."""
    return {
        case: hybrid_pin.build_robot(hybrid_pin.spec_from_dict(
            examples.set_closure_kind(_description(case), "6d")))
        for case in CASES
    }


@pytest.fixture
def robot_of(example_robots, forging_robot, robots_6d):
    """robot_of(case, kind) -> the session's robot."""

    def get(case: str, kind: str = "point") -> hybrid_pin.HybridRobot:
        if kind == "6d":
            return robots_6d[case]
        return forging_robot if case == "forging" else example_robots[case]

    return get


def _rank(mat: np.ndarray) -> int:
    sig = np.linalg.svd(mat, compute_uv=False)
    return int(np.sum(sig > RANK_RTOL * sig[0])) if sig.size else 0


def _null_space(mat: np.ndarray) -> np.ndarray:
    """Orthonormal basis (columns) of the null space of ``mat``."""
    _, sig, vt = np.linalg.svd(mat)
    rank = int(np.sum(sig > RANK_RTOL * sig[0]))
    return vt[rank:].T


def _pinocchio_jacobian(robot: hybrid_pin.HybridRobot, s: np.ndarray) -> np.ndarray:
    """Pinocchio's stacked constraint Jacobian at s, on fresh data (no hybrid_pin kernels)."""
    model = robot.model
    data = model.createData()
    datas = pin.StdVec_RigidConstraintData()
    for cm in robot.constraint_models:
        datas.append(cm.createData())
    pin.forwardKinematics(model, data, s)
    pin.computeJointJacobians(model, data, s)
    for cm, cd in zip(robot.constraint_models, datas, strict=True):
        cm.calc(model, data, cd)
    return pin.getConstraintsJacobian(model, data, robot.constraint_models, datas)


@pytest.mark.parametrize("case", CASES)
def test_coordinates_and_loops(case, robot_of):
    """nq, u, z and the loops (name, type) are those of the description."""
    robot = robot_of(case)
    nq, u, z, loops = EXPECTED[case]
    assert robot.nq == robot.model.nv == nq
    assert robot.u_names == u
    assert robot.z_names == z
    assert tuple((lp.name, lp.loop_type) for lp in robot.loops) == loops
    assert all(lp.kind == "point" for lp in robot.loops)
    assert robot.n_u == len(u)
    assert nq == len(u) + 2 * len(loops)  # Class III: n + 2m


@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("case", CASES)
def test_u_and_z_index_the_configuration(case, kind, robot_of):
    """u_idx and z_idx partition the configuration and point at the named joints."""
    robot = robot_of(case, kind)
    model = robot.model
    assert sorted([*robot.u_idx, *robot.z_idx]) == list(range(robot.nq))
    for names, idx in ((robot.u_names, robot.u_idx), (robot.z_names, robot.z_idx)):
        assert [model.joints[model.getJointId(n)].idx_q for n in names] == list(idx)
    u = np.arange(robot.n_u, dtype=float) + 1.0
    z = -np.arange(len(robot.z_names), dtype=float) - 1.0
    s = robot.s_from(u, z)
    assert np.array_equal(s[robot.u_idx], u) and np.array_equal(s[robot.z_idx], z)


@pytest.mark.parametrize("case", CASES)
def test_one_contact_3d_per_point_loop(case, robot_of):
    """One RigidConstraintModel CONTACT_3D per loop, between the cut's two bodies."""
    robot = robot_of(case)
    model = robot.model
    assert len(robot.constraint_models) == len(robot.loops) == len(robot.constraint_datas)
    spec_loops = {lp.name: lp for lp in robot.spec.loops}
    for lp, cm in zip(robot.loops, robot.constraint_models, strict=True):
        assert cm.type == pin.ContactType.CONTACT_3D
        assert cm.name == lp.name
        sp = spec_loops[lp.name]
        assert cm.joint1_id == model.frames[model.getFrameId(sp.predecessor)].parentJoint
        assert cm.joint2_id == model.frames[model.getFrameId(sp.successor)].parentJoint
        assert lp.cut == sp.closure.joint
        assert lp.rank == 2  # planar loops: two independent rows
    assert robot.n_constraints == 2 * len(robot.loops)


@pytest.mark.parametrize("case", CASES)
def test_6d_variant_has_one_more_coordinate_per_loop(case, robot_of):
    """A 6d closure keeps the pin (one more z per loop) and welds with CONTACT_6D."""
    robot = robot_of(case, "6d")
    nq, u, z, loops = EXPECTED[case]
    assert robot.nq == nq + len(loops)
    assert robot.u_names == u
    assert robot.z_names[: len(z)] == z
    assert sorted(robot.z_names[len(z):]) == sorted(CUTS[case])
    assert tuple((lp.name, lp.loop_type) for lp in robot.loops) == loops
    assert len(robot.constraint_models) == len(loops)
    for lp, cm in zip(robot.loops, robot.constraint_models, strict=True):
        assert lp.kind == "6d"
        assert cm.type == pin.ContactType.CONTACT_6D
        assert cm.name == lp.name
        assert lp.rank == 3  # planar weld: two translations and the rotation about the axis


@pytest.mark.parametrize(
    "case", [c if c != "forging" else pytest.param(c) for c in CASES])
def test_6d_cut_coordinates_follow_loop_order(case, robot_of):
    """The pins kept by 6d closures come last in z, in the order of the loops."""
    robot = robot_of(case, "6d")
    assert robot.z_names[-len(CUTS[case]):] == CUTS[case]


@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("case", CASES)
def test_mobility_equals_number_of_actuated_joints(case, kind, robot_of):
    """nq - rank J(s) = len(u) at assembled states (ours and Pinocchio's Jacobian alike)."""
    robot = robot_of(case, kind)
    for u in U_SAMPLES[case]:
        s = robot.assemble(np.array(u))
        assert np.array_equal(s[robot.u_idx], u)
        jac = robot.constraint_jacobian(s)
        assert jac.shape == (robot.n_constraints, robot.nq)
        assert robot.nq - _rank(jac) == robot.n_u
        assert robot.nq - _rank(_pinocchio_jacobian(robot, s)) == robot.n_u


@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("case", CASES)
def test_jacobian_row_space_equals_pinocchio(case, kind, robot_of):
    """Our J and Pinocchio's constraint Jacobian span the same rows at assembled states."""
    robot = robot_of(case, kind)
    for u in U_SAMPLES[case]:
        s = robot.assemble(np.array(u))
        jac = robot.constraint_jacobian(s)
        jac_pin = _pinocchio_jacobian(robot, s)
        null_pin = _null_space(jac_pin)
        assert null_pin.shape[1] == robot.n_u
        assert np.max(np.abs(jac @ null_pin)) < ROWSPACE_TOL
        assert _rank(jac) == _rank(jac_pin)  # so the inclusion of row spaces is an equality


@pytest.mark.parametrize("case", CASES)
def test_pinocchio_constraint_is_satisfied_at_assembly(case, robot_of):
    """Pinocchio's own constraint residual vanishes where hybrid_pin says the loops close."""
    robot = robot_of(case)
    s = robot.assemble(np.array(U_SAMPLES[case][0]))
    model = robot.model
    data = model.createData()
    pin.framesForwardKinematics(model, data, s)
    for cm in robot.constraint_models:
        o1 = data.oMi[cm.joint1_id] * cm.joint1_placement
        o2 = data.oMi[cm.joint2_id] * cm.joint2_placement
        assert np.linalg.norm(o1.translation - o2.translation) < CLOSURE_TOL


def test_end_effector_frame(robot_of):
    """The end-effector frame exists and is attached to its spec link."""
    for case in CASES:
        robot = robot_of(case)
        frame = robot.model.frames[robot.ee_frame]
        assert frame.name == robot.spec.end_effector.name == robot.ee_name
        parent_link = robot.model.frames[robot.model.getFrameId(robot.spec.end_effector.link)]
        assert frame.parentJoint == parent_link.parentJoint


#: a closed loop: the library's own closure tolerance is 1e-12; 1e-10 leaves round-off room
#: for the residual recomputed here from the frame placements
CLOSED_TOL = 1e-10


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_urdf_loop_successor_world_is_rejected_at_load(tmp_path) -> None:
    """theta1's pin moved onto the world: its cycle then runs through the actuated q1 and q12
    and holds one dependent joint for three rows (it used to hang in the global search)."""
    path = mutated_forging_urdf(tmp_path, '<successor link="l2">', '<successor link="world">')
    with pytest.raises(UrdfLoopError, match=r"loop 'theta1'.*successor 'world'.*\['q11'\]"):
        hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_loop_on_one_rigid_body_is_rejected(loaded_forging) -> None:
    """Two different names of one body (the end effector E is fixed to l4)."""
    recs = with_loop_record(loaded_forging.records, "theta4", predecessor="l4", successor="E")
    with pytest.raises(UrdfLoopError, match=r"loop 'theta4'.*same rigid body"):
        HybridModel(loaded_forging.hybrid_model._fresh_model(), recs, urdf_path=FORGING_URDF)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_type_d_loop_on_the_world_still_builds() -> None:
    """A successor on the world is legitimate when the cycle has its dependent joints (a
    type-D four-bar grounded on the world): only degenerate cycles are refused."""
    data = hybrid_pin.examples.single_loop_arm("D")
    data["loops"][0]["base"] = "world"
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))
    assert rob.loops[0].record.successor == "world"
    s = rob.assemble([0.1, 0.5, 0.2])
    assert residual_from_frames(rob, s) < CLOSED_TOL


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_too_many_joints_is_refused_before_any_data() -> None:
    """A 2000-link star (once a MemoryError in createData): InputLimitError states the limit."""
    model = pin.Model()
    for k in range(2000):
        model.addJoint(0, pin.JointModelRZ(), pin.SE3.Identity(), f"j{k}")
    recs = UrdfRecords(loops=(), actuated=("j0",), end_effector=None, roles={}, name="star")
    with pytest.raises(InputLimitError, match=rf"joints.*at most {MAX_JOINTS} joints"):
        HybridModel(model, recs, urdf_path=Path("star.urdf"))


@pytest.mark.hostile
def test_a_dependent_joint_on_no_loop_is_refused_naming_it() -> None:
    """Arm A with its last main joint q3 left out of ``actuated``: q3 lies on no loop's cycle,
    nothing sets it (J_z 2 x 3, no R). Refused at build, naming q3 and both ways out; before,
    every solve failed later with a misleading dead-centre error. The field is the
    description's ``actuated`` (it was named ``hp:actuated``, the URDF's, for a YAML)."""
    desc = examples.single_loop_arm("A")
    desc["actuated"] = ["q1", "qk1"]
    with pytest.raises(SpecError, match=r"^actuated.*nothing sets \['q3'\].*list them, or close "
                                        r"a loop through them"):
        build_robot(spec_from_dict(desc))


@pytest.mark.hostile
def test_more_dependent_joints_than_closure_rows_are_refused_naming_them() -> None:
    """Arm A with the loop's actuator qk1 left out of ``actuated`` (q1, q3 only): every
    dependent joint lies on the four-bar's cycle, but its 2 rows cannot set the 3 of them
    (J_z 2 x 3, the mechanism has one unactuated freedom). Refused at build, naming the
    joints, the loop and how many more to actuate; before, every solve said "dead centre"."""
    desc = examples.single_loop_arm("A")
    desc["actuated"] = ["q1", "q3"]
    with pytest.raises(SpecError, match=r"actuated.*1 more of the dependent joints "
                                        r"\['q2', 'qk1', 'qk2'\] actuated.*loops \['fourbar'\]"
                                        r".*J_z 2 x 3"):
        build_robot(spec_from_dict(desc))


#: placements written into one data and read back from it: Pinocchio's own arithmetic on the
#: same inputs, so bit for bit (any other data's writes would show as a difference) [m]
SAME_PLACEMENT_TOL = 0.0


def test_a_model_holds_no_data_and_is_immutable(loaded_forging) -> None:
    """Pinocchio's split: the HybridModel carries no buffers, and nothing of it can be set."""
    model = loaded_forging.hybrid_model
    for name in ("data", "hybrid_data", "constraint_datas", "zero_v"):
        assert not hasattr(model, name), name
    with pytest.raises(AttributeError, match=r"HybridModel is immutable: 'loops' cannot be set"):
        model.loops = ()
    assert isinstance(loaded_forging.hybrid_data, HybridData)
    assert loaded_forging.data is loaded_forging.hybrid_data.pin


def test_create_data_gives_independent_buffers(loaded_forging, forging_state) -> None:
    """Two datas of one model share no buffer: kinematics written into the second leave the
    first at the placements a fresh ``pin.Data`` computes for its own state (the oracle)."""
    model = loaded_forging.hybrid_model
    first, second = model.create_data(), model.create_data()
    assert first.pin is not second.pin and first.kernels is not second.kernels
    assert not np.shares_memory(first.zero_v, second.zero_v)
    assert all(a is not b for a, b in zip(first.constraint_datas, second.constraint_datas,
                                          strict=True))
    assert len(first.constraint_datas) == len(model.loops)
    s1 = forging_state[0]
    s2 = loaded_forging.assemble([0.2, 0.12, 0.17, 0.3])
    pin.framesForwardKinematics(model.model, first.pin, s1)
    pin.framesForwardKinematics(model.model, second.pin, s2)
    fresh = model.model.createData()
    pin.framesForwardKinematics(model.model, fresh, s1)
    for fid in (model.ee_frame, *(lp.succ_frame for lp in model.loops)):
        gap = np.max(np.abs(first.pin.oMf[fid].homogeneous - fresh.oMf[fid].homogeneous))
        assert gap <= SAME_PLACEMENT_TOL, model.model.frames[fid].name
