"""Tests of hybrid_pin.spec.geometry: a loop's axes and side lengths in its plane.

An axis typo in a loop is refused at load naming the joint and the angle off; the side lengths
of a cylinder on a turntable are measured in the loop plane (closed form). Oracle: angles
between axes computed here."""

from __future__ import annotations

import copy
import math
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from _descriptions import tilted_arm

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.exceptions import LoopGeometryError, SpecError
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.spec.geometry import four_bar_sides

#: point vs 6d closure of one arm: two exact formulations, round-off of a few-kg arm apart
FORMULATIONS_RTOL = 1e-9


def test_an_axis_typo_in_a_loop_is_a_spec_error_at_load_naming_the_joint():
    """The issue's typo: the barrel pivot's axis [0, 0, 1] among [0, -1, 0]. Refused when the
    description is read (no solver runs), naming loops[cyl].lk1.joint.axis and 90 deg."""
    t0 = time.perf_counter()
    with pytest.raises(LoopGeometryError, match=r"loops\[cyl\]\.lk1\.joint\.axis") as err:
        hybrid_pin.spec_from_dict(tilted_arm([0.0, 0.0, 1.0]))
    elapsed = time.perf_counter() - t0
    assert isinstance(err.value, SpecError)
    assert "'qk1'" in str(err.value) and "90 deg" in str(err.value)
    print(f"axis typo refused in {elapsed * 1e3:.1f} ms")


@pytest.mark.parametrize("degrees", [0.5, 5.0, 30.0])
def test_the_angle_off_is_reported(degrees):
    a = math.radians(degrees)
    axis = [0.0, -math.cos(a), math.sin(a)]
    angle = math.degrees(math.acos(abs(np.dot(axis, [0.0, -1.0, 0.0]))))  # the test's own
    with pytest.raises(LoopGeometryError, match=r"loops\[cyl\]\.lk1\.joint\.axis") as err:
        hybrid_pin.spec_from_dict(tilted_arm(axis))
    assert f"{angle:.3g} deg off" in str(err.value)


def test_an_odd_pin_axis_is_named_as_the_closure_axis():
    arm = examples.single_loop_arm("A", cylinder=True)
    arm["loops"][0]["closure"]["axis"] = [1.0, 0.0, 0.0]
    with pytest.raises(LoopGeometryError, match=r"loops\[cyl\]\.closure\.axis"):
        hybrid_pin.spec_from_dict(arm)


def test_a_turned_origin_counts_in_the_common_frame():
    """The barrel's origin turned 90 deg about x: its own z (and that of the rod it carries)
    is the world's [0, -1, 0], so barrel and pin axes [0, 0, 1] are parallel to the others and
    the arm loads; the turned origin with the pin axis left at [0, -1, 0] names the pin."""
    arm = tilted_arm([0.0, 0.0, 1.0])
    arm["loops"][0]["lk1"]["joint"]["origin"]["rpy"] = [math.pi / 2, 0.0, 0.0]
    bad = copy.deepcopy(arm)
    arm["loops"][0]["closure"]["axis"] = [0.0, 0.0, 1.0]
    hybrid_pin.spec_from_dict(arm)
    with pytest.raises(LoopGeometryError, match=r"loops\[cyl\]\.closure\.axis.*90 deg off"):
        hybrid_pin.spec_from_dict(bad)


def test_spatial_welds_and_cylinders_still_load():
    """A Bennett linkage (6d weld, axes skew by design) and every example arm load; a
    cylinder's prismatic axis is perpendicular to its pin, which is right."""
    hybrid_pin.spec_from_dict(examples.bennett_arm())
    for name in examples.EXAMPLE_NAMES:
        examples.example_spec(name)
    hybrid_pin.load_spec("robots/forging/forging.yaml")


# an arm whose cylinder base pivot sits straight below the shoulder on a turntable: the
# loop's common ancestor (the turntable) turns about z, the loop plane's normal is -y
_VERTICAL_BASE_ARM = """
name: arm3
actuated: [q1, qk2, q3]
end_effector: {name: tool, link: l3, xyz: [0.4, 0, 0]}
main_links:
  - name: l1
    joint: {name: q1, type: revolute, origin: {xyz: [0, 0, 0]}, axis: [0, 0, 1]}
    inertial: {mass: 10.0, com: [0, 0, 0.15], shape: {type: cylinder, radius: 0.08,
               length: 0.3, axis: z}}
  - name: l2
    joint: {name: q2, type: revolute, origin: {xyz: [0, 0, 0.3]}, axis: [0, -1, 0]}
    inertial: {mass: 4.0, com: [0.25, 0, 0], shape: {type: box, size: [0.5, 0.06, 0.06]}}
  - name: l3
    joint: {name: q3, type: revolute, origin: {xyz: [0.5, 0, 0]}, axis: [0, -1, 0]}
    inertial: {mass: 2.0, com: [0.2, 0, 0], shape: {type: rod, radius: 0.02, length: 0.4,
               axis: x}}
loops:
  - name: lift
    type: A
    base: l1
    link: l2
    lk1: {name: barrel, joint: {name: qk1, type: revolute, origin: {xyz: [0, 0, 0]},
          axis: [0, -1, 0]}, inertial: {mass: 1.5, com: [0.14, 0, 0],
          shape: {type: rod, radius: 0.03, length: 0.28, axis: x}}}
    lk2: {name: rod, joint: {name: qk2, type: prismatic, origin: {xyz: [0.28, 0, 0]},
          axis: [1, 0, 0], limits: {lower: 0.0, upper: 0.2}},
          inertial: {mass: 0.8, com: [-0.14, 0, 0],
          shape: {type: rod, radius: 0.015, length: 0.28, axis: x}}}
    closure: {joint: mlift, kind: point, axis: [0, -1, 0],
              predecessor: {xyz: [0, 0, 0]}, successor: {xyz: [0.25, 0, 0]}}
    assembly_mode: -1
"""


def test_cylinder_sides_on_a_turntable_are_measured_in_the_loop_plane():
    """Closed form: base side 0.3 m (barrel pivot to shoulder), arm side 0.25 m, cylinder
    0.28 + stroke in [0, 0.2] m. The turntable's own axis (z) is not the loop's normal; taking
    it as one measured the base side as 0 and refused this arm (found by a newcomer test)."""
    spec = hybrid_pin.spec_from_dict(yaml.safe_load(_VERTICAL_BASE_ARM))
    sides = four_bar_sides(spec, spec.loops[0])
    assert sides is not None and len(sides) == 3
    constant = sorted(float(s[0]) for s in sides if s.size == 1)
    stroke = next(s for s in sides if s.size > 1)
    np.testing.assert_allclose(constant, [0.25, 0.3], atol=1e-12)
    np.testing.assert_allclose([stroke.min(), stroke.max()], [0.28, 0.48], atol=1e-12)
    # and it assembles: the triangle B (barrel pivot), S (shoulder), M (cut point) with
    # |BS| = 0.3, |SM| = 0.25, |BM| = 0.28 + 0.1 gives -sin q2 = (0.3² + 0.25² - 0.38²) / (2 0.3 0.25)
    robot = hybrid_pin.build_robot(spec)
    s = robot.assemble(np.array([0.2, 0.1, 0.3]))
    q2 = s[robot.model.joints[robot.model.getJointId("q2")].idx_q]
    cos_s = (0.3 ** 2 + 0.25 ** 2 - 0.38 ** 2) / (2 * 0.3 * 0.25)
    assert abs(-np.sin(q2) - cos_s) < 1e-12


@pytest.mark.hostile
def test_an_axis_off_by_a_rounded_angle_says_so() -> None:
    """A designer's rpy of 1.5708 for pi/2 turns a loop joint's axis 3.7e-6 rad out of the
    loop's plane: refused (the axes must agree to 1e-9), and the message now says the angle
    is a rounded number and how to write it. Oracle: the angle is |1.5708 - pi/2| [deg]."""
    arm = examples.single_loop_arm("A", cylinder=True)
    loop = arm["loops"][0]
    loop["lk1"]["joint"]["origin"]["rpy"] = [1.5708, 0.0, 0.0]   # barrel turned about x
    loop["lk1"]["joint"]["axis"] = [0.0, 0.0, 1.0]               # its z is then the arm's -y
    loop["closure"]["axis"] = [0.0, 0.0, 1.0]                    # the rod's frame turns with it
    off = f"{math.degrees(abs(1.5708 - math.pi / 2)):.3g} deg off"
    with pytest.raises(LoopGeometryError, match=rf"{off} \(so small an angle is a rounded "
                                                r"number.*1\.5707963267948966\)"):
        hybrid_pin.spec_from_dict(arm)
    loop["lk1"]["joint"]["origin"]["rpy"] = [math.pi / 2, 0.0, 0.0]
    hybrid_pin.spec_from_dict(arm)  # to full precision it is the planar loop it was meant to be


def _turned_cut_arm(kind: str, successor_rpy) -> dict:
    """The type-C example with its cut frame C turned 0.7 rad about z on the predecessor (the
    pin axis written in C accordingly), closed by ``kind``."""
    arm = examples.set_closure_kind(examples.single_loop_arm("C"), kind)
    clo = arm["loops"][0]["closure"]
    clo["predecessor"]["rpy"] = [0.0, 0.0, 0.7]
    clo["successor"]["rpy"] = list(successor_rpy)
    clo["axis"] = [-math.sin(0.7), -math.cos(0.7), 0.0]  # Rz(0.7)ᵀ [0, -1, 0]
    return arm


@pytest.mark.hostile
def test_a_weld_whose_successor_copy_of_c_is_turned_off_the_pin_names_the_successor_rpy():
    """A point closure never reads the successor's rpy; a 6d weld builds its pin joint in the
    successor's copy of C. Left at 0 while C is turned on the predecessor, that pin turned 40
    deg off the loop's axis and the loop was refused as spatial (J_z not square), naming none
    of the fields; now the field is named with the rotation to write."""
    hybrid_pin.spec_from_dict(_turned_cut_arm("point", (0.0, 0.0, 0.0)))  # the point loop is fine
    with pytest.raises(LoopGeometryError, match=r"loops\[fourbar\]\.closure\.successor\.rpy"
                       r".*40.1 deg off.*rpy \[0.0, 0.0, 0.7\]"):
        hybrid_pin.spec_from_dict(_turned_cut_arm("6d", (0.0, 0.0, 0.0)))


def test_a_weld_with_the_successor_rpy_written_equals_the_point_closure():
    """With the successor's rpy written as the message says, the 6d loop's τ_u equals the
    point loop's (a second formulation of the same arm) at a moving state."""
    point = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(
        _turned_cut_arm("point", (0.0, 0.0, 0.0))))
    weld = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(
        _turned_cut_arm("6d", (0.0, 0.0, 0.7))))
    u, du, ddu = np.array([0.3, 1.1, -0.6]), np.array([0.4, -0.8, 0.5]), np.array([1.0, 0.3, -2.0])
    taus = [ReducedDynamics(r).inverse_dynamics(u, du, ddu).tau_u for r in (point, weld)]
    np.testing.assert_allclose(taus[1], taus[0], rtol=FORMULATIONS_RTOL, atol=FORMULATIONS_RTOL)


#: arms written for the QA of unseen descriptions (tests/data/arms/)
ARMS_DATA = Path(__file__).resolve().parent.parent / "data" / "arms"


def _dh_weld_arm(successor_rpy=None) -> dict:
    """tests/data/arms/dh_twist.yaml (DH rows with twists; a crank-rocker whose successor is
    the DH link l2, twisted 0.3 rad about x_2) closed by a 6d weld."""
    arm = yaml.safe_load((ARMS_DATA / "dh_twist.yaml").read_text())
    clo = arm["loops"][0]["closure"]
    clo["kind"] = "6d"
    if successor_rpy is not None:
        clo["successor"]["rpy"] = list(successor_rpy)
    return arm


@pytest.mark.hostile
def test_a_weld_on_a_dh_successor_states_the_rpy_in_its_paper_frame():
    """The successor point of a DH link is written in its paper frame O_i. The refusal gave as
    'got' the rpy of D_i (never written: [0.3, -0.0, 0.2]) and as the fix the predecessor's
    rpy [0.0, 0.0, 0.0], which is refused again; it now gives what was written and the
    rotation to write in O_i, and that rotation builds (next test)."""
    with pytest.raises(LoopGeometryError,
                       match=r"loops\[crank\]\.closure\.successor\.rpy: got \[0\.0, 0\.0, 0\.0\]"
                       r".*17.2 deg off.*write rpy \[-0\.2943626\d*, -0\.0587445\d*, "
                       r"-0\.1912884\d*\].*paper frame O_i of the DH link 'l2'"):
        hybrid_pin.spec_from_dict(_dh_weld_arm())


def test_a_weld_on_a_dh_successor_with_the_stated_rpy_equals_the_point_closure():
    """Oracle: the same arm closed at a point (a second formulation): τ_u at a moving state.
    The rpy is the one the refusal states, to its 12 digits."""
    try:
        hybrid_pin.spec_from_dict(_dh_weld_arm())
    except LoopGeometryError as exc:
        text = str(exc).split("write rpy [")[1].split("]")[0]
    rpy = [float(v) for v in text.split(",")]
    weld = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(_dh_weld_arm(rpy)))
    point = hybrid_pin.load(ARMS_DATA / "dh_twist.yaml")
    u, du = np.array([0.3, 1.1, -0.6, 0.2]), np.array([0.4, -0.8, 0.5, 0.1])
    ddu = np.array([1.0, 0.3, -2.0, 0.5])
    taus = [ReducedDynamics(r).inverse_dynamics(u, du, ddu).tau_u for r in (point, weld)]
    np.testing.assert_allclose(taus[1], taus[0], rtol=FORMULATIONS_RTOL, atol=FORMULATIONS_RTOL)
