"""Tests of hybrid_pin.study.derived: a parameter that follows others by a formula.

Oracle: the candidate's Pinocchio model (the rod joint's placement, where the closed length
sits) against the formula worked out here in Python on the candidate's sampled value."""

from __future__ import annotations

import pytest
from _studies import small_study_raw

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import build_candidate, candidates, evaluate_candidate, study_from_dict

CLOSED = "loops[boom_cyl].lk2.joint.origin.xyz[0]"  # the rod eye at closed length [m]
LUG_X = "loops[boom_cyl].closure.successor.xyz[0]"


def _raw(*derived: dict) -> dict:
    raw = small_study_raw()
    raw["parameters"] = raw["parameters"] + list(derived)
    return raw


def test_a_derived_closed_length_follows_the_moved_pin():
    study = study_from_dict(_raw(
        {"name": "closed", "path": CLOSED, "expr": "0.8 + 0.5*(foot_x - 0.5)"},
        {"name": "lug", "path": LUG_X, "expr": "closed + 0.2"}))
    assert study.param_names == ("foot_x", "closed", "lug")
    for cand in candidates(study):
        foot_x = cand.values[0]
        robot = build_candidate(study, cand)
        model = robot.model
        closed = model.jointPlacements[model.getJointId("boom_stroke")].translation[0]
        assert closed == pytest.approx(0.8 + 0.5 * (foot_x - 0.5), abs=1e-15)
        lug = [f for f in model.frames if f.name.startswith("boom_pin")]
        assert lug  # the closure's successor frame carries the chained formula
        assert any(f.placement.translation[0] == pytest.approx(closed + 0.2, abs=1e-15)
                   for f in lug)
    row = evaluate_candidate(study, candidates(study)[0])
    assert row["status"] == "ok" and row["closed"] == pytest.approx(0.8 + 0.5 * (0.45 - 0.5))


def test_the_order_of_the_list_does_not_matter():
    a = study_from_dict(_raw({"name": "closed", "path": CLOSED, "expr": "0.8 + foot_x / 10"},
                             {"name": "lug", "path": LUG_X, "expr": "2 * closed"}))
    raw = _raw({"name": "lug", "path": LUG_X, "expr": "2 * closed"},
               {"name": "closed", "path": CLOSED, "expr": "0.8 + foot_x / 10"})
    b = study_from_dict(raw)
    # derived values come in dependency order (closed, then the lug that reads it)
    assert b.param_names == a.param_names == ("foot_x", "closed", "lug")
    assert [c.values for c in candidates(a)] == [c.values for c in candidates(b)]


@pytest.mark.hostile
@pytest.mark.parametrize(("derived", "match"), [
    ([{"name": "closed", "path": CLOSED, "expr": "0.8 + pin_x"}],
     r"parameters\[1\]\.expr.*'pin_x' is none of \['closed', 'foot_x'\]"),
    ([{"name": "closed", "path": CLOSED, "expr": "lug"},
      {"name": "lug", "path": LUG_X, "expr": "closed"}], r"closed -> lug -> closed"),
    ([{"name": "closed", "path": CLOSED, "expr": "1 / (foot_x - 0.5)"}],
     r"parameters\[1\]\.expr.*finite value at \{foot_x=0.5\}"),  # the base's value
    ([{"name": "closed", "path": CLOSED, "expr": "0.8", "values": [1.0]}],
     r"parameters\[1\].*exactly one of"),
    ([{"name": "closed", "path": CLOSED, "expr": "eval('1')"}], r"parameters\[1\]\.expr.*'eval'"),
    ([{"name": "again", "path": "loops[boom_cyl].lk1.joint.origin.xyz[0]", "expr": "foot_x"}],
     "each field varied by one parameter"),
])
def test_bad_formulas_are_named_before_any_work(derived, match):
    with pytest.raises(StudyError, match=match):
        study_from_dict(_raw(*derived))


@pytest.mark.hostile
def test_a_formula_without_a_value_at_a_candidate_names_it():
    # finite at the base's foot_x = 0.5, not at the first candidate's 0.45
    study = study_from_dict(_raw({"name": "closed", "path": CLOSED,
                                  "expr": "0.8 + sqrt(foot_x - 0.5)"}))
    with pytest.raises(StudyError, match=r"parameters\[1\]\.expr.*math domain.*candidate 0"):
        candidates(study)


@pytest.mark.hostile
def test_only_derived_parameters_are_refused():
    raw = small_study_raw(parameters=[{"name": "closed", "path": CLOSED, "expr": "0.8"}])
    with pytest.raises(StudyError, match="parameters.*at least one sampled parameter"):
        study_from_dict(raw)
