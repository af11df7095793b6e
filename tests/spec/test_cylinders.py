"""Tests of hybrid_pin.spec.cylinders: a ``cylinders:`` entry expanded into a type-A loop.

Oracles: the same arm with its two cylinders written out by hand as type-A loops
(``tests/_cylinder_arm.py``: barrel angle from atan2 of the pins, steel masses from the tube and
rod volumes, push = relief · π bore²/4), compared structurally (every link and joint of the two
URDFs) and numerically (assembled states, tool positions, τ_u); the pin-to-pin length
closed + stroke from the frames; one error per bad field, naming ``cylinders[NAME].FIELD``.
"""

from __future__ import annotations

import copy
import math
import re

import numpy as np
import pinocchio as pin
import pytest
from _cylinder_arm import FOLD, LIFT, described, hand_written
from lxml import etree

from hybrid_pin import build_robot, spec_from_dict
from hybrid_pin.exceptions import MissingReferenceError, SpecError, UnitError
from hybrid_pin.reduction import ReducedDynamics

#: two descriptions of one arm give the same floats up to the rpy round trip of the barrel
#: frame (atan2 → matrix → rpy) [m, rad, kg, N]
SAME_TOL = 1e-12
#: assembled states of the two arms (same equations, same seeds) agree to round-off [rad, m]
STATE_TOL = 1e-10
#: τ_u of the two arms (same masses, same states) agree to round-off, relative
TAU_RTOL = 1e-9
U_SAMPLES = ([0.0, 0.1, 0.1], [0.4, 0.3, 0.2], [-1.0, 0.5, 0.35])


@pytest.fixture(scope="module")
def pair():
    return build_robot(spec_from_dict(described())), build_robot(spec_from_dict(hand_written()))


def _elements(urdf_text: str) -> dict[str, dict]:
    """Every link and joint of a URDF: name -> its attributes and numbers, as floats."""
    root = etree.fromstring(urdf_text.encode())
    out: dict[str, dict] = {}
    for el in root:
        if not isinstance(el.tag, str) or el.tag not in ("link", "joint", "loop"):
            continue
        item: dict = {"tag": el.tag, "type": el.get("type")}
        for sub in el.iter():
            if sub is el or not isinstance(sub.tag, str):
                continue
            for key, val in sub.attrib.items():
                tag = etree.QName(sub).localname
                try:
                    item[f"{tag}.{key}"] = [float(v) for v in val.split()]
                except ValueError:
                    item[f"{tag}.{key}"] = val
        out[f"{el.tag}:{el.get('name')}"] = item
    return out


def test_expanded_cylinder_urdf_equals_the_hand_written_loop(pair):
    cyl, hand = pair
    a, b = _elements(cyl.urdf_text), _elements(hand.urdf_text)
    assert sorted(a) == sorted(b)
    for name in a:
        assert sorted(a[name]) == sorted(b[name]), name
        for key, va in a[name].items():
            vb = b[name][key]
            if isinstance(va, list):
                assert np.allclose(va, vb, rtol=SAME_TOL, atol=SAME_TOL), (name, key, va, vb)
            else:
                assert va == vb, (name, key)


def test_expanded_cylinder_kinematics_and_dynamics_equal_the_hand_written_loop(pair):
    cyl, hand = pair
    assert cyl.u_names == hand.u_names and cyl.z_names == hand.z_names
    dyn_c, dyn_h = ReducedDynamics(cyl), ReducedDynamics(hand)
    for u in U_SAMPLES:
        s_c, s_h = cyl.assemble(np.array(u)), hand.assemble(np.array(u))
        assert np.max(np.abs(s_c - s_h)) < STATE_TOL
        assert np.max(np.abs(cyl.frame_position(s_c) - hand.frame_position(s_h))) < STATE_TOL
        du, ddu = np.array([0.1, -0.05, 0.08]), np.array([0.2, 0.1, -0.3])
        tau_c = dyn_c.inverse_dynamics(np.array(u), du, ddu).tau_u
        tau_h = dyn_h.inverse_dynamics(np.array(u), du, ddu).tau_u
        assert np.allclose(tau_c, tau_h, rtol=TAU_RTOL, atol=0.0)


def test_pin_to_pin_length_is_closed_length_plus_stroke_and_tau_positive_extends(pair):
    """The rod eye is closed_length + q from the barrel pin along the joint's +axis: a positive
    stroke force pushes the pins apart (extends the cylinder)."""
    robot = pair[0]
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    for u in U_SAMPLES:
        s = robot.assemble(np.array(u))
        pin.forwardKinematics(model, data, s)
        for cyl in (LIFT, FOLD):
            pivot = data.oMi[model.getJointId(f"{cyl['name']}_pivot")]
            jid = model.getJointId(f"{cyl['name']}_stroke")
            eye = data.oMi[jid]
            q = s[model.joints[jid].idx_q]
            gap = eye.translation - pivot.translation
            assert np.linalg.norm(gap) == pytest.approx(cyl["closed_length"] + q, abs=SAME_TOL)
            axis_world = eye.rotation @ np.array([1.0, 0.0, 0.0])  # the joint's axis [1, 0, 0]
            assert np.allclose(axis_world, gap / np.linalg.norm(gap), atol=SAME_TOL)


def test_cylinder_records_and_force_limits(pair):
    spec = pair[0].spec
    assert [c.name for c in spec.cylinders] == ["lift", "fold"]
    lift = spec.cylinders[0]
    assert lift.push == pytest.approx(250e5 * math.pi * 0.11**2 / 4, rel=SAME_TOL)
    assert lift.pull == pytest.approx(250e5 * math.pi * (0.11**2 - 0.07**2) / 4, rel=SAME_TOL)
    loop = next(lp for lp in spec.loops if lp.name == "lift")
    assert loop.lk2.joint.limits.effort == lift.push  # the URDF's effort: the push
    assert (loop.lk2.joint.limits.lower, loop.lk2.joint.limits.upper) == (0.0, 0.6)


def test_given_masses_names_wall_and_dead_volumes():
    arm = described()
    arm["cylinders"][0].update(mass_barrel=20.0, mass_rod=9.0, wall=0.012,
                               names={"barrel": "b1", "rod": "r1", "stroke": "lift_stroke"},
                               dead_volume={"bore": 1e-4, "rod": 2e-4})
    spec = spec_from_dict(arm)
    lp = next(lp for lp in spec.loops if lp.name == "lift")
    assert (lp.lk1.name, lp.lk2.name, lp.lk1.joint.name, lp.closure.joint) == \
        ("b1", "r1", "lift_pivot", "lift_pin")
    assert (lp.lk1.inertial.mass, lp.lk2.inertial.mass) == (20.0, 9.0)
    assert "radius=0.067" in lp.lk1.inertial.formula  # bore/2 + wall = 0.055 + 0.012
    c = spec.cylinders[0]
    assert (c.dead_volume_bore, c.dead_volume_rod) == (1e-4, 2e-4)


def _bad(field: str, value, *, cyl: int = 0):
    arm = described()
    if value is _DELETE:
        del arm["cylinders"][cyl][field]
    else:
        arm["cylinders"][cyl][field] = value
    return arm


_DELETE = object()


@pytest.mark.hostile
@pytest.mark.parametrize(("field", "value", "match"), [
    ("rod", 0.11, r"cylinders\[lift\]\.rod.*less than bore"),
    ("rod", 0.2, r"cylinders\[lift\]\.rod"),
    ("bore", -0.11, r"cylinders\[lift\]\.bore.*positive"),
    ("bore", 110, r"cylinders\[lift\]\.bore.*mm\?"),
    ("stroke", 0.0, r"cylinders\[lift\]\.stroke.*positive"),
    ("stroke", 1.2, r"cylinders\[lift\]\.stroke.*less than closed_length"),
    ("closed_length", _DELETE, r"cylinders\[lift\]\.closed_length"),
    ("relief_pressure", 250, r"cylinders\[lift\]\.relief_pressure.*bar\?"),
    ("wall", 0.0, r"cylinders\[lift\]\.wall"),
    ("mass_rod", -1.0, r"cylinders\[lift\]\.mass_rod"),
    ("velocity", 0.0, r"cylinders\[lift\]\.velocity"),
    ("dead_volume", {"bore": -1e-3}, r"cylinders\[lift\]\.dead_volume\.bore"),
    ("dead_volume", {"piston": 1e-3}, r"cylinders\[lift\]\.dead_volume\.piston"),
    ("link_pin", [0.25, 0.0, -1.0], r"cylinders\[lift\]\.link_pin.*distinct from base_pin"),
    ("link_pin", [1.0, 0.2, -0.25], r"cylinders\[lift\]\.link_pin.*along the axis"),
    ("base_pin", [0.35, 0.0], r"cylinders\[lift\]\.base_pin"),
    # a base listed after its link (was refused as a link_pin off the base pin's plane)
    ("base", "outer", r"cylinders\[lift\]\.base: got 'outer'; expected a body that link "
     r"'boom' hangs from \('outer' comes after it"),
    # a cylinder from a body to itself (was refused as a link_pin off the base pin's plane)
    ("link", "column", r"cylinders\[lift\]\.link: got 'column'; expected a link other than "
     r"base 'column'"),
    ("colour", "red", r"cylinders\[lift\]\.colour.*known key"),
    ("names", {"pivot": "q2"}, r"main_links\[boom\]\.joint\.name|lift.*q2"),
    ("names", {"pivot": "x", "stroke": "x"}, r"cylinders\[lift\]\.names.*distinct"),
])
def test_bad_cylinder_fields_are_named(field, value, match):
    with pytest.raises(SpecError, match=match):
        spec_from_dict(_bad(field, value))


@pytest.mark.hostile
def test_bad_references_are_named():
    with pytest.raises(MissingReferenceError, match=r"cylinders\[lift\]\.link.*'boom'"):
        spec_from_dict(_bad("link", "bom"))
    with pytest.raises(SpecError, match=r"cylinders\[fold\]\.base.*'boom' hangs from|"
                                        r"cylinders\[fold\]\.base"):
        spec_from_dict(_bad("base", "column", cyl=1))  # outer hangs from boom, not column
    arm = described()
    arm["cylinders"][1]["name"] = "lift"
    with pytest.raises(SpecError, match=r"cylinders\[lift\]\.name.*used once"):
        spec_from_dict(arm)
    arm = described()
    arm["loops"] = [copy.deepcopy(hand_written()["loops"][0])]
    with pytest.raises(SpecError, match=r"cylinders\[lift\]\.name.*used once"):
        spec_from_dict(arm)
    with pytest.raises(SpecError, match=r"cylinders"):
        spec_from_dict({**described(), "cylinders": {"name": "lift"}})


def test_the_stroke_may_be_passive_and_the_hint_passes_through():
    arm = described()
    arm["actuated"] = ["q1", "q2", "fold_stroke"]  # the lift cylinder follows the boom
    spec = spec_from_dict(arm)
    assert "lift_stroke" in spec.dependent
    arm = described()
    del arm["cylinders"][1]["assembly_mode"]
    arm["cylinders"][1]["assembly_hint"] = {"joint": "q3", "value": -1.2}
    lp = next(lp for lp in spec_from_dict(arm).loops if lp.name == "fold")
    assert lp.assembly_hint is not None and lp.assembly_hint.joint == "q3"
    robot = build_robot(spec_from_dict(arm))  # the hint picks the branch the sign picks
    assert [lp.assembly_mode for lp in robot.spec.loops] == [LIFT["assembly_mode"],
                                                             FOLD["assembly_mode"]]
    assert len(robot.spec.cylinders) == len(robot.records.cylinders) == 2


def _length_and_axis_errors(robot, cyl: dict, u_samples) -> float:
    """Largest |pin-to-pin − (closed + q)| and |stroke axis − pin line| over the samples."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    worst = 0.0
    for u in u_samples:
        s = robot.assemble(np.array(u))
        pin.forwardKinematics(model, data, s)
        pivot = data.oMi[model.getJointId(f"{cyl['name']}_pivot")]
        jid = model.getJointId(f"{cyl['name']}_stroke")
        gap = data.oMi[jid].translation - pivot.translation
        q = s[model.joints[jid].idx_q]
        worst = max(worst, abs(float(np.linalg.norm(gap)) - cyl["closed_length"] - q),
                    float(np.max(np.abs(data.oMi[jid].rotation[:, 0]
                                        - gap / np.linalg.norm(gap)))))
    return worst


def test_a_pin_axis_along_the_base_x_gets_the_general_barrel_frame():
    """The link turns about the base's x axis: the barrel frame is x = pin line, z = pin axis
    (not a turn about the axis); the cylinder still spans closed + q along its stroke axis."""
    cyl = {"name": "tilt", "base": "post", "link": "arm", "base_pin": [0.0, 0.4, 0.0],
           "link_pin": [0.0, 0.6, -0.15], "closed_length": 0.5, "stroke": 0.3, "bore": 0.05,
           "rod": 0.03, "relief_pressure": 200e5, "assembly_mode": 1}
    arm = {"name": "tilt_arm", "actuated": ["tilt_stroke"],
           "end_effector": {"name": "tip", "link": "arm", "xyz": [0.0, 1.0, 0.0]},
           "main_links": [
               {"name": "post", "joint": {"name": "q0", "type": "revolute", "axis": [0, 0, 1],
                                          "limits": {"lower": 0.0, "upper": 0.1}},
                "inertial": {"mass": 10.0, "shape": {"type": "sphere", "radius": 0.1}}},
               {"name": "arm", "joint": {"name": "qa", "type": "revolute",
                                         "origin": {"xyz": [0.0, 0.0, 0.5]}, "axis": [1, 0, 0]},
                "inertial": {"mass": 5.0, "com": [0.0, 0.5, 0.0],
                             "shape": {"type": "box", "size": [0.1, 1.0, 0.1]}}}],
           "cylinders": [cyl]}
    arm["actuated"] = ["q0", "tilt_stroke"]
    spec = spec_from_dict(arm)
    lp = spec.loops[0]
    assert lp.lk1.joint.axis == pytest.approx((0.0, 0.0, 1.0), abs=SAME_TOL)
    assert lp.closure.axis == pytest.approx((0.0, 0.0, 1.0), abs=SAME_TOL)
    robot = build_robot(spec)
    assert _length_and_axis_errors(robot, cyl, ([0.05, 0.1], [0.0, 0.2])) < SAME_TOL


def _dh(theta: float, d: float, a: float, alpha: float) -> np.ndarray:
    """The paper's standard DH matrix Rot_z(θ) Trans_z(d) Trans_x(a) Rot_x(α)."""
    ct, st, ca, sa = math.cos(theta), math.sin(theta), math.cos(alpha), math.sin(alpha)
    return np.array([[ct, -st * ca, st * sa, a * ct], [st, ct * ca, -ct * sa, a * st],
                     [0.0, sa, ca, d], [0.0, 0.0, 0.0, 1.0]])


#: the DH rows (θ, d, a, α) of a slewing column and a boom, and the cylinder between them
DH_COLUMN, DH_BOOM = (0.0, 0.8, 0.3, math.pi / 2), (0.4, 0.0, 2.2, 0.0)
DH_CYLINDER = {"name": "lift", "base": "l1", "link": "l2", "base_pin": [-0.1, -0.3, 0.0],
               "link_pin": [-1.3, -0.15, 0.0], "closed_length": 1.0, "stroke": 0.6,
               "bore": 0.1, "rod": 0.06, "relief_pressure": 25.0e6, "assembly_mode": 1}
#: DH products and Pinocchio's placements of the same points, 2 m arm [m]
DH_POINT_TOL = 1e-12


def test_cylinder_on_dh_links_takes_its_pins_in_the_paper_frames():
    """On DH links both pins are in the paper's frames O_i (as loops' origins are): the
    barrel pivot sits at H_1(q1) · base_pin and the rod eye at H_1(q1) H_2(q2) · link_pin, by
    the DH products written here, and the pin-to-pin length is closed_length + stroke. Before,
    the barrel's origin and axis on a DH base were mapped into O_1 twice (the expansion worked
    in the link frame, the loop parser then applied D_1 again), so the loop was refused as
    non-planar."""
    links = [{"name": f"l{i}", "joint": {"name": f"q{i}", "type": "revolute",
                                          "dh": dict(zip(("theta", "d", "a", "alpha"), row))},
              "inertial": {"mass": 20.0, "com": [-row[2] / 2, 0.0, 0.0],
                           "shape": {"type": "sphere", "radius": 0.1}}}
             for i, row in enumerate((DH_COLUMN, DH_BOOM), start=1)]
    robot = build_robot(spec_from_dict({
        "name": "dh_lift", "main_links": links, "cylinders": [DH_CYLINDER],
        "actuated": ["q1", "lift_stroke"],
        "end_effector": {"name": "tip", "link": "l2", "xyz": [0.0, 0.0, 0.0]}}))
    model = robot.model
    data = model.createData()
    for q1, stroke in ((0.0, 0.1), (0.7, 0.2), (-1.2, 0.05)):
        s = robot.assemble(np.array([q1, stroke]))
        pin.computeJointJacobians(model, data, s)
        q2 = s[model.joints[model.getJointId("q2")].idx_q]
        h1 = _dh(DH_COLUMN[0] + q1, *DH_COLUMN[1:])
        h2 = h1 @ _dh(DH_BOOM[0] + q2, *DH_BOOM[1:])
        pivot = (h1 @ np.array([*DH_CYLINDER["base_pin"], 1.0]))[:3]
        eye = (h2 @ np.array([*DH_CYLINDER["link_pin"], 1.0]))[:3]
        got_pivot = data.oMi[model.getJointId("lift_pivot")].translation
        assert np.max(np.abs(got_pivot - pivot)) < DH_POINT_TOL
        assert abs(np.linalg.norm(eye - pivot) - (1.0 + stroke)) < DH_POINT_TOL
        axis = data.J[3:, model.joints[model.getJointId("lift_pivot")].idx_v]  # world axis
        assert abs(abs(float(axis @ h1[:3, 2])) - 1.0) < DH_POINT_TOL  # parallel to q2's axis


@pytest.mark.hostile
def test_a_cylinder_on_a_link_that_does_not_hang_from_its_base_says_what_to_do():
    """A designer's upside-down cylinder (barrel pinned on the child link) cannot be a part:
    the refusal names the field and says how to describe it."""
    with pytest.raises(SpecError, match=r"cylinders\[fold\]\.base.*other way round.*"
                                        r"hand-written type-A loop with the rod as lk1"):
        spec_from_dict(_bad("base", "column", cyl=1))


@pytest.mark.hostile
@pytest.mark.parametrize(("key", "index"), [("closed_length", None), ("stroke", None),
                                            ("base_pin", 0), ("link_pin", 0)])
def test_a_length_in_millimetres_is_named_at_the_cylinders_own_field(key, index):
    """``closed_length: 1300`` (mm) used to be refused as
    ``loops[lift].lk1.inertial.com[0]`` (650), a field of the loop the cylinder expands into,
    which the designer never wrote; now the cylinder's own field and the conversion."""
    data = described()
    cyl = next(c for c in data["cylinders"] if c["name"] == "lift")
    mm = 1000.0 * (cyl[key] if index is None else cyl[key][index])
    if index is None:
        cyl[key] = mm
    else:
        cyl[key][index] = mm
    field = f"cylinders[lift].{key}" + ("" if index is None else f"[{index}]")
    with pytest.raises(UnitError, match=re.escape(field) + r".*mm\? "):
        spec_from_dict(data)
