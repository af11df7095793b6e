"""Tests of hybrid_pin.topology: the loops on the tree, their rows and blocks of J_z."""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pytest
from _spatial import BIPOD_POSES, bennett, bipod, bipod_state

import hybrid_pin
from hybrid_pin.exceptions import HybridPinError, UrdfLoopError


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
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


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_block_triangular_robot_keeps_one_loop_per_group(loaded_forging) -> None:
    """The forging robot's solve order is unchanged: one loop per group, its own z."""
    assert loaded_forging.sequential
    assert [lps for lps, _ in loaded_forging.assembly_blocks] == [(lp,) for lp in loaded_forging.loop_order]
    for (lp,), cols in loaded_forging.assembly_blocks:
        assert tuple(cols) == lp.own_z


def test_bennett_arm_keeps_the_angular_rows_and_checks_the_rest() -> None:
    """The spatial weld keeps [0 | I3] (3 rows for its 3 dependent joints), is flagged for the
    full check (the compiled engine evaluates it per state, but walks no trajectory of it) and
    stays out of the symbolic model."""
    from hybrid_pin.assembly.trajectory import walks

    rob = bennett()
    (lp,) = rob.loops
    assert not lp.planar and lp.full_check and rob.full_check_loops == (lp,)
    np.testing.assert_array_equal(lp.rows, np.hstack([np.zeros((3, 3)), np.eye(3)]))
    assert rob.n_constraints == len(rob.z_idx) == 3 and rob.sequential
    assert not walks(rob)
    assert rob.kernel.compiled is not None and rob.kernel.full_check
    from hybrid_pin.symbolic import build_symbolic_model

    with pytest.raises(HybridPinError, match="bennett"):
        build_symbolic_model(rob.spec)


def test_bipod_loops_share_their_dependent_joints() -> None:
    """Both loops' rows involve q2, q3 and a barrel angle: no loop can be solved alone."""
    rob = bipod()
    assert not rob.sequential
    s = bipod_state(*BIPOD_POSES[0])
    _, jz = rob.split_jacobian(s)
    shared = [rob.z_names.index(n) for n in ("q2", "q3")]
    for lp in rob.loops:
        assert np.linalg.matrix_rank(jz[lp.row_slice][:, shared]) == 2, lp.name
        assert np.count_nonzero(np.abs(jz[lp.row_slice]).max(axis=0) > 1e-9) == 3, lp.name


def _offset_arm(dy: float, kind: str):
    """Arm A with a cylinder, its rod eye ``dy`` [m] from the lug along the pin axis (y)."""
    from hybrid_pin import build_robot, examples, spec_from_dict

    arm = examples.single_loop_arm("A", cylinder=True)
    if kind == "6d":
        arm = examples.set_closure_kind(arm, "6d")
    arm["loops"][0]["closure"]["successor"]["xyz"][1] += dy
    return build_robot(spec_from_dict(arm))


#: the two descriptions give the same constraint: their states and torques agree to round-off
SAME_PIN_TOL = 1e-12
#: central differences of f with step 1e-6: truncation ~1e-12, round-off ~1e-10
FD_JAC_TOL = 1e-7
#: s̈ against constraintDynamics (regularised by mu = 1e-12, another algorithm), relative
KKT_TOL = 1e-9


@pytest.mark.hostile
@pytest.mark.parametrize("kind", ["point", "6d"])
def test_cut_points_apart_along_the_pin_close_the_same_pin(kind, caplog) -> None:
    """The rod eye 0.15 m beside the lug along the pin axis (a cylinder on a side bracket).
    Before, J = P R_Cᵀ (J_succ - J_pred) missed the turn of C out of the plane (the slew q1
    entered the loop's rows: τ_q1 9.5 instead of 0.34 N·m, the per-state and batch routes
    disagreeing), and a 6d loop took its own pin joint as the pivot of its mode label (a flat
    mode: every assembly refused as a dead centre). Oracles: central differences of the
    closure oracle's f (J to 1e-7); Pinocchio's constraintDynamics (s̈); the closed form
    τ_q1 = 0 at rest (q1 is a vertical axis under vertical gravity); for a point loop, the
    description with the point moved onto the plane by hand, the same pin (states and τ_u to
    1e-12; a 6d loop's pin joint moves with the point, another mechanism); the batch route."""
    import logging

    import _closure_oracle as oracle
    from _arms import kkt_dynamics

    from hybrid_pin.reduction import ReducedDynamics

    with caplog.at_level(logging.INFO, logger="hybrid_pin.topology"):
        apart = _offset_arm(0.15, kind)
    assert "0.15 m along the pin" in caplog.text and "'cyl'" in caplog.text
    assert apart.loops[0].kind == kind
    assert abs(abs(apart.loops[0].pin_offset) - 0.15) < 1e-12
    plane = _offset_arm(0.0, kind)
    assert plane.loops[0].pin_offset == 0.0
    # the pivots A, B of the mode label: not the pin joint of a 6d loop beside its weld point
    assert [(lp.pivot_pred, lp.pivot_succ) for lp in apart.loops] == \
        [(lp.pivot_pred, lp.pivot_succ) for lp in plane.loops]
    rd_apart, rd_plane = ReducedDynamics(apart), ReducedDynamics(plane)
    t = np.linspace(0.0, 1.0, 25)[:, None]
    U = np.array([0.3, 0.1, 0.2]) + 0.05 * np.sin(3 * t)
    dU, ddU = 0.15 * np.cos(3 * t) + 0 * U, -0.45 * np.sin(3 * t) + 0 * U
    tau_walk, _ = rd_apart.inverse_dynamics_trajectory(U, dU, ddU)
    for k in range(0, 25, 6):
        tau_k = rd_apart.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u
        assert np.max(np.abs(tau_walk[k] - tau_k)) < SAME_PIN_TOL * np.abs(tau_k).max()
    rng = np.random.default_rng(5)
    for _ in range(5):
        u = np.array([rng.uniform(-2, 2), rng.uniform(0.05, 0.2), rng.uniform(-1, 1)])
        du, ddu = rng.normal(size=3), rng.normal(size=3)
        a = rd_apart.inverse_dynamics(u, du, ddu)
        if kind == "point":
            b = rd_plane.inverse_dynamics(u, du, ddu)
            assert np.max(np.abs(a.s - b.s)) < SAME_PIN_TOL
            assert np.max(np.abs(a.tau_u - b.tau_u)) < SAME_PIN_TOL * max(1.0, np.abs(b.tau_u).max())
        tau = np.zeros(apart.nq)
        tau[apart.u_idx] = a.tau_u
        dds, _, _ = kkt_dynamics(apart, a.s, a.ds, tau)
        assert np.max(np.abs(dds - a.dds)) < KKT_TOL * max(1.0, np.abs(dds).max())
        rest = rd_apart.inverse_dynamics(u, 0 * du, 0 * ddu).tau_u
        assert abs(rest[0]) < SAME_PIN_TOL * np.abs(rest).max()
        h, jac = 1e-6, oracle.jacobian(apart, a.s)
        for i in range(apart.nq):
            e = np.zeros(apart.nq)
            e[i] = h
            fd = (oracle.residual(apart, a.s + e) - oracle.residual(apart, a.s - e)) / (2 * h)
            assert np.max(np.abs(jac[:, i] - fd)) < FD_JAC_TOL, i


#: crank, coupler, rocker and ground of the type-D wrist below [m]: Grashof crank-rocker
#: (0.1 + 0.4 < 0.35 + 0.3), so each branch closes at every crank angle with no dead centre
D_CRANK, D_COUPLER, D_ROCKER = 0.1, 0.35, 0.3
#: the rocker's ground pin G on l1 (|G - C| = 0.4 from the crank pivot C = (0.4, 0, 0)) [m]
D_GROUND_PIN = (0.4 - 0.4 * np.cos(np.pi / 6), 0.4 * np.sin(np.pi / 6), 0.0)
#: an assembled point against the circle-intersection closed form [m] (closure tol 1e-12)
D_POINT_TOL = 1e-9


def _type_d_on_a_link(crank: float = D_CRANK, coupler: float = D_COUPLER,
                      rocker: float = D_ROCKER, ground_pin=D_GROUND_PIN) -> dict:
    """A type-D four-bar in the x-y plane on l1, whose own joint q1 (the loops' common
    ancestor) lies off the loop at l1's origin, beside the crank pivot (0.4, 0, 0) and the
    rocker's pin ``ground_pin``."""
    z = [0, 0, 1]

    def rod(name, joint, xyz, length, parent=None):
        out = {"name": name, "joint": {"name": joint, "type": "revolute", "axis": z,
                                       "origin": {"xyz": list(xyz)}},
               "inertial": {"mass": 0.5, "com": [length / 2, 0, 0],
                            "shape": {"type": "rod", "radius": 0.01, "length": length,
                                      "axis": "x"}}}
        return out | ({"parent": parent} if parent else {})

    return {"name": "d_on_link", "actuated": ["q1", "qd1", "q3"],
            "end_effector": {"name": "tool", "link": "l3", "xyz": [0.1, 0, 0]},
            "main_links": [rod("l1", "q1", (0, 0, 0), 0.5), rod("l2", "q2", (crank, 0, 0),
                                                                coupler, parent="kd1"),
                           rod("l3", "q3", (rocker, 0, 0), 0.1, parent="kd2")],
            "loops": [{"name": "wrist", "type": "D", "base": "l1", "link": "l2",
                       "lk1": rod("kd1", "qd1", (0.4, 0, 0), crank),
                       "lk2": rod("kd2", "qd2", (coupler, 0, 0), rocker),
                       "closure": {"joint": "md", "kind": "point", "axis": z,
                                   "predecessor": {"xyz": [rocker, 0, 0]},
                                   "successor": {"xyz": list(ground_pin)}},
                       "assembly_mode": 1}]}


def _joint_hits(a: np.ndarray, g: np.ndarray, coupler: float, rocker: float) -> list:
    """The two places of the coupler-rocker joint in the x-y plane: the intersections of the
    circles of radius ``coupler`` about the crank tip ``a`` and ``rocker`` about the pin ``g``."""
    e = (g - a) / np.linalg.norm(g - a)
    x = (np.linalg.norm(g - a) ** 2 + coupler**2 - rocker**2) / (2 * np.linalg.norm(g - a))
    h = np.sqrt(coupler**2 - x**2)
    normal = np.array([-e[1], e[0], 0.0])
    return [a + x * e + side * h * normal for side in (1, -1)]


@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("mode", [1, -1])
def test_type_d_branch_label_holds_over_a_crank_turn(mode, kind) -> None:
    """A type-D loop's cut pin is on its base, the common ancestor: the label's pivot on that
    side is the base's other pivot (the crank's), not the base's own joint off the loop (with
    it, the label flipped where the rocker crossed the line from G to l1's origin: mode +1
    was refused at 8 of 13 crank angles, and -1 jumped between the two branches). Oracle:
    per crank angle the two circle intersections for the coupler-rocker joint P; one mode
    keeps P on one side of the line crank tip -> G over a whole turn, the other mode on the
    other side (a Grashof crank-rocker has no dead centre to change side at). A 6d weld's
    base side holds only the pin: the same pivot."""
    import pinocchio as pin

    import hybrid_pin
    from hybrid_pin import examples

    arm = examples.set_closure_kind(_type_d_on_a_link(), kind)
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    rob = rob.with_assembly_modes({"wrist": mode})
    m, d = rob.model, rob.model.createData()
    g = np.array(D_GROUND_PIN)
    sides = set()
    for qd1 in np.linspace(-np.pi, np.pi, 25):
        s = rob.assemble([0.0, qd1, 0.0])
        pin.forwardKinematics(m, d, s)
        p = d.oMi[m.getJointId("qd2")].translation
        a = np.array([0.4 + D_CRANK * np.cos(qd1), D_CRANK * np.sin(qd1), 0.0])  # crank tip
        errs = [float(np.linalg.norm(p - hit)) for hit in _joint_hits(a, g, D_COUPLER, D_ROCKER)]
        assert min(errs) < D_POINT_TOL, (qd1, errs)
        sides.add(int(np.argmin(errs)))
    assert len(sides) == 1, f"mode {mode} jumps between the branches over a crank turn"


@pytest.mark.hostile
def test_a_urdfplus_pin_axis_written_rounded_says_why_the_loop_is_spatial(tmp_path) -> None:
    """A plain URDF+ four-bar whose loop axis is 1e-5 rad off its joints' axes (written
    rounded) is a spatial loop with too few dependent joints: the refusal said only "does the
    cut close a cycle through the loop's own members?". It now names the planarity rule."""
    from _descriptions import urdfplus_path

    import hybrid_pin
    from hybrid_pin.exceptions import UrdfLoopError

    text = urdfplus_path("four_bar").read_text()
    head, loop = text.split("<loop ", 1)
    assert loop.count('<axis xyz="0 0 1"/>') == 1
    path = tmp_path / "rounded.urdf"
    path.write_text(head + "<loop " + loop.replace('<axis xyz="0 0 1"/>', '<axis xyz="0 1e-5 1"/>'))
    with pytest.raises(UrdfLoopError, match=r"spatial loop.*parallel to its pin axis to 1e-09.*"
                                            r"written rounded"):
        hybrid_pin.load(path)


#: a type-D four-bar whose rocker swings across the line from its ground pin G to the crank
#: pivot C = (0.4, 0, 0): crank 0.1, coupler 0.15, rocker 0.3, |G - C| = 0.4 (non-Grashof:
#: it closes while |P - G| <= coupler + rocker, P the crank tip). The rocker points at C when
#: the coupler-rocker joint is 0.1 from C, a regular pose (coupler and rocker not aligned)
D_CROSSING = (0.1, 0.15, 0.3, (0.0, 0.0, 0.0))
#: crank angles kept this far inside the closable range [rad] (its ends are dead centres)
D_RANGE_MARGIN = 0.05


def test_type_d_branch_label_holds_where_the_rocker_crosses_the_pivot_line() -> None:
    """The label's two pivots are the joints the loop solves (the coupler-rocker joint and
    the crank tip), so it flips only at a dead centre: with the crank's ground pivot C as the
    second pivot, the label flipped where the rocker crossed the line G -> C, a regular pose,
    and a cold assembly in mode +1 returned the mirror branch on one side of it (or refused
    it). Oracle as above: the two circle intersections per crank angle; a mode keeps the
    coupler-rocker joint on one side of the line crank tip -> G at every closable angle."""
    import pinocchio as pin

    import hybrid_pin

    crank, coupler, rocker, pin_g = D_CROSSING
    g, c = np.array(pin_g), np.array([0.4, 0.0, 0.0])
    spec = hybrid_pin.spec_from_dict(_type_d_on_a_link(crank, coupler, rocker, pin_g))
    base = hybrid_pin.build_robot(spec)
    # closable crank angles: |P - G| <= coupler + rocker, P = C + crank (cos, sin)
    angles = np.linspace(0.0, 2.0 * np.pi, 721)  # (the closable arc is around pi)
    reach = np.array([np.linalg.norm(c + crank * np.array([np.cos(a), np.sin(a), 0]) - g)
                      for a in angles])
    inside = angles[reach < coupler + rocker]
    lo, hi = inside.min() + D_RANGE_MARGIN, inside.max() - D_RANGE_MARGIN
    for mode in (1, -1):
        rob = base.with_assembly_modes({"wrist": mode})
        m, d = rob.model, rob.model.createData()
        sides, crossed = set(), set()
        for qd1 in np.linspace(lo, hi, 15):
            s = rob.assemble([0.0, qd1, 0.0])
            pin.forwardKinematics(m, d, s)
            p = d.oMi[m.getJointId("qd2")].translation
            a = c + crank * np.array([np.cos(qd1), np.sin(qd1), 0.0])
            errs = [float(np.linalg.norm(p - hit)) for hit in _joint_hits(a, g, coupler, rocker)]
            assert min(errs) < D_POINT_TOL, (mode, qd1, errs)
            sides.add(int(np.argmin(errs)))
            crossed.add(bool(np.cross(p - g, c - g)[2] > 0))  # the side of the line G -> C
        assert len(sides) == 1, f"mode {mode} jumps between the branches"
        assert crossed == {True, False}  # (the geometry does cross the old label's line)


@pytest.mark.hostile
def test_a_urdfplus_file_without_independent_attributes_is_told_how_to_mark_passive_joints(
        tmp_path):
    """Another tool writes the four-bar's joints with no ``independent`` attribute: URDF+ reads
    that as actuated, so the loop has no dependent joint. The refusal names the loop and says
    what to write (before: only "does the cut close a cycle through the loop's own members?")."""
    src = Path(__file__).parent / "data" / "urdfplus" / "four_bar.urdf"
    text = re.sub(r'\s+independent="[^"]*"', "", src.read_text(encoding="utf-8"))
    path = tmp_path / "no_attributes.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UrdfLoopError, match=r"loop '[^']+'.*holds 0 dependent joint\(s\).*"
                       r'a passive joint needs independent="false" or hp:actuated'):
        hybrid_pin.load(path)


def _welded_four_bar(tmp_path: Path, axis: bool) -> Path:
    """The project's URDF+ four-bar with its cut pin in the tree (j4 on the coupler, link
    ``eye``) and the cut a weld ``type="fixed"``, with or without ``<axis>``."""
    text = (Path(__file__).parent / "data" / "urdfplus" / "four_bar.urdf").read_text()
    head, _ = text.split("  <!-- the cut:", 1)
    path = tmp_path / f"weld_{axis}.urdf"
    path.write_text(head + f"""
  <joint name="j4" type="continuous" independent="false">
    <parent link="coupler"/><child link="eye"/><origin xyz="0.372259253137 0 0"/>
    <axis xyz="0 0 1"/>
  </joint>
  <link name="eye"><inertial><mass value="0.01"/>
    <inertia ixx="1e-6" iyy="1e-6" izz="1e-6" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <loop name="cut_w" type="fixed">
    <predecessor link="eye"><origin xyz="0 0 0"/></predecessor>
    <successor link="rocker"><origin xyz="0.304138126515 0 0"/></successor>
    {'<axis xyz="0 0 1"/>' if axis else ''}
  </loop>
</robot>
""")
    return path


@pytest.mark.hostile
def test_a_planar_weld_without_an_axis_is_told_to_give_one(tmp_path) -> None:
    """A hand-written planar four-bar closed by a weld (``type="fixed"``, ``<axis>`` optional
    there) without ``<axis>`` is taken as spatial (6 rows, 3 dependent joints) and refused:
    the refusal now says a weld is planar only with an <axis>. With it, the loop has 3 rows and
    the linkage one degree of freedom (oracle: Grübler's count for a planar four-bar, 3 (4 - 1)
    - 2 · 4 = 1 = nq - rank J at an assembled state)."""
    with pytest.raises(UrdfLoopError, match=r"loop 'cut_w'.*6 closure rows.*a weld is planar "
                                            r"only with an <axis>"):
        hybrid_pin.load(_welded_four_bar(tmp_path, axis=False))
    robot = hybrid_pin.load(_welded_four_bar(tmp_path, axis=True))
    assert robot.loops[0].rank == 3 and robot.n_u == 1
    s = robot.assemble(np.array([0.3]))
    J = robot.constraint_jacobian(s)
    assert robot.nq - np.linalg.matrix_rank(J) == 1


#: crank r and coupler L of the slider-crank below, its slider's line at height e above the
#: crank pivot O = (0, 0, H) and its zero at x0 [m]: the pin M = (x0 + q, e + H) closes while
#: L - r <= |M - O| <= L + r, i.e. for strokes q in SLIDE_RANGE (closed form)
S_CRANK, S_COUPLER, S_OFFSET, S_X0, S_H = 0.15, 0.4, 0.1, 0.3, 0.3
SLIDE_RANGE = (np.sqrt((S_COUPLER - S_CRANK) ** 2 - S_OFFSET**2) - S_X0,
               np.sqrt((S_COUPLER + S_CRANK) ** 2 - S_OFFSET**2) - S_X0)
#: the closable range's ends against the closed form [m] (two square roots in double)
SLIDE_RANGE_TOL = 1e-9


#: per loop type of the slider-crank below: its slide joint (the actuated one) and the joint at
#: the crank's tip
SLIDER_JOINTS = {"B": ("qk1", "qk2"), "C": ("qk2", "q2")}


def _slider_on_a_turntable(mode: int, loop_type: str = "B") -> dict:
    """A slider-crank driven at its slider on a turntable l1 (q1 about z, its origin off the
    loop), the crank's pivot O = (0, 0, H), cut at the slider's pin; the loop's plane is x-z.
    Type B: crank l2 (q2), coupler k2 (qk2 at the crank tip), slider k1 (qk1). Type C: crank k1
    (qk1), coupler l2 (q2 at the crank tip), slider k2 (qk2)."""
    y = [0, -1, 0]

    def rod(name, joint, xyz, length):
        return {"name": name, "joint": {"name": joint, "type": "revolute", "axis": y,
                                        "origin": {"xyz": list(xyz)}},
                "inertial": {"mass": 1.0, "com": [length / 2, 0, 0],
                             "shape": {"type": "rod", "radius": 0.01, "length": length,
                                       "axis": "x"}}}

    def slider(name, joint):
        return {"name": name, "joint": {
            "name": joint, "type": "prismatic", "axis": [1, 0, 0],
            "origin": {"xyz": [S_X0, 0, S_H + S_OFFSET]}, "limits": {"lower": -0.3, "upper": 0.3}},
            "inertial": {"mass": 1.0, "com": [0, 0, 0],
                         "shape": {"type": "box", "size": [0.1, 0.05, 0.05]}}}

    turntable = rod("l1", "q1", (0, 0, 0), 0.3)
    turntable["joint"]["axis"] = [0, 0, 1]
    if loop_type == "B":
        l2, lk1, lk2 = (rod("l2", "q2", (0, 0, S_H), S_CRANK), slider("k1", "qk1"),
                        rod("k2", "qk2", (S_CRANK, 0, 0), S_COUPLER))
    else:
        l2 = rod("l2", "q2", (S_CRANK, 0, 0), S_COUPLER) | {"parent": "k1"}
        lk1, lk2 = rod("k1", "qk1", (0, 0, S_H), S_CRANK), slider("k2", "qk2")
    return {"name": "slider_on_turntable", "actuated": ["q1", SLIDER_JOINTS[loop_type][0], "q3"],
            "end_effector": {"name": "tool", "link": "l3", "xyz": [0.1, 0, 0]},
            "main_links": [turntable, l2, rod("l3", "q3", (S_COUPLER, 0, 0), 0.1)],
            "loops": [{"name": "slide", "type": loop_type, "base": "l1", "link": "l2",
                       "lk1": lk1, "lk2": lk2,
                       "closure": {"joint": "mk", "kind": "point", "axis": y,
                                   "predecessor": {"xyz": [0, 0, 0]},
                                   "successor": {"xyz": [S_COUPLER, 0, 0]}},
                       "assembly_mode": mode}]}


@pytest.mark.parametrize("loop_type", ["B", "C"])
@pytest.mark.parametrize("kind", ["point", "6d"])
@pytest.mark.parametrize("mode", [1, -1])
def test_slider_driven_loop_label_holds_over_the_stroke(mode, kind, loop_type) -> None:
    """A loop whose predecessor side is a slide on the base has no pivot on that side: its
    label's pivots are the two joints the loop solves (crank and coupler), not the base's own
    joint off the loop. With that joint (q1, at l1's origin) the label was the same in both
    branches: mode +1 was refused at every stroke. Oracle: per stroke the two circle
    intersections for the crank tip (radius r about O, L about the pin M); each mode keeps one
    of them over the closable stroke range (types B and C, point and 6d). The closable range
    the loop's error quotes is the closed form's (it was [-0.3, 0.317] m, from q1's origin).
    Closed by a 6d weld, the successor side holds the pin joint, away from the predecessor's
    cut at s = 0: it is the pin, not the coupler's pivot (both modes were refused as a dead
    centre at every stroke when it was taken for one)."""
    import pinocchio as pin

    from hybrid_pin import examples

    arm = examples.set_closure_kind(_slider_on_a_turntable(mode, loop_type), kind)
    rob = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(arm))
    m, d = rob.model, rob.model.createData()
    o = np.array([0.0, S_H])
    sides = set()
    for q in np.linspace(SLIDE_RANGE[0] + 0.01, SLIDE_RANGE[1] - 0.01, 13):
        s = rob.assemble([0.0, q, 0.0])
        pin.forwardKinematics(m, d, s)
        tip = d.oMi[m.getJointId(SLIDER_JOINTS[loop_type][1])].translation[[0, 2]]
        pin_m = np.array([S_X0 + q, S_H + S_OFFSET])
        hits = _joint_hits(np.r_[o, 0.0], np.r_[pin_m, 0.0], S_CRANK, S_COUPLER)
        errs = [float(np.linalg.norm(tip - hit[:2])) for hit in hits]
        assert min(errs) < D_POINT_TOL, (q, errs)
        sides.add(int(np.argmin(errs)))
    assert len(sides) == 1, f"mode {mode} jumps between the branches over the stroke"
    with pytest.raises(HybridPinError, match="closes for a stroke") as info:
        rob.assemble([0.0, SLIDE_RANGE[1] + 0.03, 0.0])
    _, lo, hi = info.value.closable_range
    assert (lo, hi) == pytest.approx(SLIDE_RANGE, abs=SLIDE_RANGE_TOL)
