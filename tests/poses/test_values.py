"""Tests of hybrid_pin.poses.values: the unit parser of joint values.

Oracles: the definitions of the units (1 deg = π/180 rad, 1 mm = 1/1000 m, written by hand
here, not through the parser's table); every refusal names the field and the valid choices."""

from __future__ import annotations

import math

import pytest

from hybrid_pin import InputLimitError, MissingReferenceError, SpecError, parse_value
from hybrid_pin.poses import Quantity, joint_values, parse_assignment, parse_pose_text

#: a conversion is one correctly rounded operation: within one ulp at these magnitudes
ULP_TOL = 4e-16


@pytest.mark.parametrize(("text", "joint_type", "expected"), [
    ("45deg", "revolute", math.pi / 4), ("-30deg", "revolute", -math.pi / 6),
    ("0.5rad", "revolute", 0.5), ("0.5", "revolute", 0.5), ("0.62m", "prismatic", 0.62),
    ("620mm", "prismatic", 0.62), ("0.62", "prismatic", 0.62), (" 1.5e2mm ", "prismatic", 0.15),
    (".5rad", None, 0.5), ("+90deg", None, math.pi / 2),
])
def test_units_convert_to_si(text, joint_type, expected):
    assert parse_value(text, joint_type=joint_type) == pytest.approx(expected, abs=ULP_TOL)


def test_quantity_keeps_its_unit_and_is_a_float():
    q = parse_assignment("q2=45deg")
    assert q[0] == "q2" and q[1].unit == "deg" and q[1].joint_type == "revolute"
    assert isinstance(q[1], float) and abs(q[1] - math.pi / 4) < ULP_TOL
    assert parse_assignment("q1=0.3")[1].unit is None
    assert Quantity(0.62, "m").joint_type == "prismatic"


@pytest.mark.hostile
@pytest.mark.parametrize(("text", "words"), [
    ("45 deg", "no space"),           # a space between number and unit
    ("45degs", "a unit of"),          # unknown unit (a plural)
    ("45furlong", "a unit of"),
    ("1e400deg", "finite"),           # overflows to inf
    ("nan", "finite number"),
    ("inf", "finite number"),
    ("", "finite number"),
    ("deg", "finite number"),
    ("4 5", "finite number"),
    ("1_000", "finite number"),
])
def test_bad_values_are_refused_naming_the_field(text, words):
    with pytest.raises(SpecError, match=rf"--pose q2.*{words}"):
        parse_value(text, field="--pose q2")


@pytest.mark.hostile
def test_value_beyond_the_magnitude_bound_is_refused():
    with pytest.raises(InputLimitError, match=r"--pose q2.*at most 1e\+09"):
        parse_value("2e9rad", field="--pose q2")


@pytest.mark.hostile
@pytest.mark.parametrize(("text", "joint_type", "fits"), [
    ("620mm", "revolute", "'deg', 'rad'"), ("45deg", "prismatic", "'m', 'mm'"),
])
def test_unit_of_the_other_joint_type_is_refused(text, joint_type, fits):
    with pytest.raises(SpecError, match=rf"for a {joint_type} joint.*{fits}"):
        parse_value(text, joint_type=joint_type, field="q")


@pytest.mark.hostile
@pytest.mark.parametrize(("text", "joint_type"), [("30deg", "prismatic"), ("10mm", "revolute")])
def test_a_unit_of_the_other_joint_type_quotes_what_was_written(text, joint_type):
    """The CLI parses ``--pose`` into Quantities before it knows the joints: the refusal said
    "got 0.5235987755982988" for a stroke written 30deg; it quotes the text."""
    quantity = parse_assignment(f"q={text}")[1]
    with pytest.raises(SpecError, match=rf"q: got '{text}'; expected a value for a {joint_type}"):
        parse_value(quantity, joint_type=joint_type, field="q")


@pytest.mark.hostile
def test_unknown_joint_lists_the_tree_joints(excavator):
    with pytest.raises(MissingReferenceError, match=r"values joint.*'q_main'.*'boom_stroke'.*"
                                                    r"'q2'.*'boom_pivot'"):
        joint_values(excavator, {"q_main": "45deg"})
    with pytest.raises(SpecError, match=r"values\[boom_stroke\].*prismatic"):
        joint_values(excavator, {"boom_stroke": "10deg"})


def test_pose_text_named_and_positional(excavator):
    got = parse_pose_text(excavator, "q1=10deg, boom_stroke=300mm,q3=-20deg,q4=0")
    assert got == pytest.approx({"q1": math.pi / 18, "boom_stroke": 0.3,
                                 "q3": -math.pi / 9, "q4": 0.0}, abs=ULP_TOL)
    assert parse_pose_text(excavator, "0.1,300mm,0.2m,-5deg") == pytest.approx(
        {"q1": 0.1, "boom_stroke": 0.3, "stick_stroke": 0.2, "q4": -math.pi / 36}, abs=ULP_TOL)


@pytest.mark.hostile
@pytest.mark.parametrize(("text", "words"), [
    ("0.1,0.2", r"4 for \['q1', 'boom_stroke'"),
    ("q1=0.1,q1=0.2", r"each joint once \(\['q1'\]"),
    ("q1=0.1,=0.2", "JOINT=VALUE"),
    ("q1=0.1,0.2", "JOINT=VALUE"),
])
def test_bad_pose_text_is_refused(excavator, text, words):
    with pytest.raises(SpecError, match=rf"--pose.*{words}"):
        parse_pose_text(excavator, text)
