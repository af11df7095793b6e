"""Tests of hybrid_pin.study.expressions: the safe formula evaluator of derived parameters.

Oracle: Python's own arithmetic and math module on the same numbers, written in the test."""

from __future__ import annotations

import math

import pytest

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study.expressions import (
    MAX_EXPRESSION_CHARS,
    evaluate_expression,
    order_derived,
    parse_expression,
)

VALUES = {"pin_x": 0.3, "a": 2.0, "b": -1.5}


@pytest.mark.parametrize(("text", "want"), [
    ("0.8 + 0.5*pin_x", 0.8 + 0.5 * 0.3),
    ("(a - b) / 4 ** 0.5", (2.0 - -1.5) / 4 ** 0.5),
    ("-a + +b * 3", -2.0 + -1.5 * 3),
    ("sqrt(a) + hypot(a, b) - atan2(b, a)", math.sqrt(2.0) + math.hypot(2.0, -1.5)
     - math.atan2(-1.5, 2.0)),
    ("max(a, b, pin_x) + min(a, b) + abs(b)", 2.0 + -1.5 + 1.5),
    ("radians(30) + cos(pi) + log(e)", math.radians(30) + math.cos(math.pi) + 1.0),
    ("2 ** 3 ** 2", 2.0 ** 9.0),  # right-associative, as written
    (0.25, 0.25),  # a plain number is a constant formula
])
def test_formulas_match_python_arithmetic(text, want):
    expr = parse_expression(text, "parameters[1].expr")
    assert evaluate_expression(expr, VALUES, "parameters[1].expr") == pytest.approx(
        want, rel=1e-15, abs=1e-15)


def test_the_names_read_exclude_constants_and_functions():
    assert parse_expression("sqrt(pin_x) * pi + a", "f").names == {"pin_x", "a"}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("text", "match"), [
    ("__import__('os').system('true')", "__import__"),
    ("pin_x.real", "Attribute"),
    ("VALUES[0]", "Subscript"),
    ("'0.8'", "not '0.8'"),
    ("1 if a else 2", "IfExp"),
    ("lambda: 1", "Lambda"),
    ("a < b", "Compare"),
    ("a % 2", "Mod"),
    ("max(a, key=b)", "positional"),
    ("open('x')", "'open'"),
    ("sqrt()", "positional"),
    ("a +", "syntax error"),
    ("", "a formula"),
    (True, "a formula"),
    (["a"], "a formula"),
    ("a" + "+a" * MAX_EXPRESSION_CHARS, f"at most {MAX_EXPRESSION_CHARS} characters"),
    ("+".join(["a"] * 120), "at most 200 terms"),
])
def test_constructs_outside_the_grammar_are_refused(text, match):
    with pytest.raises(StudyError, match=r"parameters\[2\]\.expr.*" + match):
        parse_expression(text, "parameters[2].expr")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("text", "match"), [
    ("1 / (a - 2)", "finite value at {a=2}.*division"),
    ("sqrt(b)", "finite value at {b=-1.5}.*math domain"),
    ("10.0 ** 400", "finite value.*Numerical result out of range|finite value.*overflow"),
    ("exp(1000)", "finite value.*math range"),
    ("b ** 0.5", "a finite number.*j"),  # a complex power
    ("nope + 1", "'nope' has no value"),
])
def test_values_without_a_finite_number_are_named(text, match):
    expr = parse_expression(text, "parameters[3].expr")
    with pytest.raises(StudyError, match=r"parameters\[3\]\.expr.*" + match):
        evaluate_expression(expr, VALUES, "parameters[3].expr")


def _order(formulas: dict[str, str]) -> list[str]:
    exprs = {n: parse_expression(t, f"{n}.expr") for n, t in formulas.items()}
    return order_derived(exprs, ["x"], {n: f"{n}.expr" for n in formulas})


def test_derived_parameters_follow_what_they_read():
    order = _order({"c": "b + 1", "b": "a * 2", "a": "x + 1"})
    assert order == ["a", "b", "c"]


@pytest.mark.hostile
@pytest.mark.parametrize(("formulas", "match"), [
    ({"a": "b + 1", "b": "a - 1"}, r"a\.expr.*a -> b -> a"),
    ({"a": "c", "b": "a", "c": "b"}, r"a\.expr.*a -> c -> b -> a"),
    ({"a": "a + 1"}, "reads itself"),
    ({"a": "x + y"}, r"a\.expr.*'y' is none of \['a', 'x'\]"),
])
def test_unknown_names_and_cycles_are_named(formulas, match):
    with pytest.raises(StudyError, match=match):
        _order(formulas)
