"""Tests of hybrid_pin.study.metrics and the per-item metrics of hybrid_pin.study.evaluate.

Oracles: the boom cylinder's transmission angle by the law of cosines on the description's
numbers (pivot, foot, lug, closed length + stroke); the per-actuator effort ratio from the
row's push/pull and the description's effort limit; the rated capacity from holding forces by
virtual work at the chart's states (tests/_virtual_work.py); the loader crane's peak lift
pressure from the holding force by virtual work over the cylinder's areas written out here."""

from __future__ import annotations

import math

import numpy as np
import pytest
from _arms import ROOT
from _studies import small_study_raw
from _virtual_work import virtual_work_tau

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import build_candidate, candidates, evaluate_candidate, study_from_dict
from hybrid_pin.study.capacity import compute_candidate_chart
from hybrid_pin.workspace import compute_sweep_ranges, compute_workspace

#: the law of cosines against the assembled pivots (closures to ~1e-12 m on ~1 m sides)
ANGLE_TOL_DEG = 1e-8
#: virtual work against the chart's rnea route
CAPACITY_RTOL = 1e-9
# the boom cylinder of robots/examples/mini_excavator (turntable frame / boom frame) [m]
PIVOT, FOOT, LUG, CLOSED = (0.50, -0.30), (0.30, 0.25), (1.0, -0.22), 0.80
BOOM_EFFORT = 60000.0  # [N], limits.effort of boom_stroke
CHART = {"radius": [2.0, 2.5], "height": [0.0, 0.5], "fix": {"q4": 0.0}}


def _study(**changes):
    return study_from_dict(small_study_raw(**changes))


def test_per_loop_transmission_is_the_law_of_cosines():
    study = _study(metrics=["min_transmission_deg", "min_transmission_deg:boom_cyl",
                            "min_transmission_deg:stick_cyl"])
    cand = candidates(study)[1]  # foot_x = 0.5: the description's own pivot
    row = evaluate_candidate(study, cand)
    robot = build_candidate(study, cand)
    strokes = compute_sweep_ranges(robot, 2, {"q1": 0.0, "q4": -0.5})["boom_stroke"]
    ab = math.dist(PIVOT, FOOT)
    bm = math.hypot(*LUG)
    margins = []
    for stroke in strokes:
        am = CLOSED + stroke
        mu = math.degrees(math.acos((am**2 + bm**2 - ab**2) / (2 * am * bm)))
        margins.append(min(mu, 180.0 - mu))
    assert row["min_transmission_deg:boom_cyl"] == pytest.approx(min(margins),
                                                                 abs=ANGLE_TOL_DEG)
    assert row["min_transmission_deg"] == min(row["min_transmission_deg:boom_cyl"],
                                              row["min_transmission_deg:stick_cyl"])


def test_per_actuator_effort_ratio_from_push_pull_and_the_limit():
    study = _study(metrics=["peak_effort_ratio:boom_stroke"])
    assert "push:boom_stroke" in study.metric_columns()  # the forces come with the ratio
    row = evaluate_candidate(study, candidates(study)[0])
    want = max(row["push:boom_stroke"], row["pull:boom_stroke"]) / BOOM_EFFORT
    assert row["peak_effort_ratio:boom_stroke"] == pytest.approx(want, rel=1e-15)


def test_rated_capacity_by_virtual_work_at_the_chart_states():
    raw = small_study_raw(metrics=["reachable_fraction"])
    raw["evaluation"]["load_chart"] = CHART
    study = study_from_dict(raw)
    assert "rated_capacity:2.5" in study.metric_columns()
    cand = candidates(study)[2]
    row = evaluate_candidate(study, cand)
    robot = build_candidate(study, cand)
    chart = compute_candidate_chart(study.evaluation.load_chart, robot)  # (for its IK states)
    lower, upper = effort_bounds(robot)
    for j, r in enumerate(CHART["radius"]):
        caps = []
        for i in range(len(CHART["height"])):
            if not chart.reachable[i, j]:
                continue
            t0 = virtual_work_tau(robot, chart.S[i, j])
            t1 = virtual_work_tau(robot, chart.S[i, j], 1.0) - t0
            with np.errstate(divide="ignore"):
                bound = np.where(t1 > 0, (upper - t0) / t1, np.where(t1 < 0, (lower - t0) / t1,
                                                                     np.inf))
            caps.append(bound.min())
        assert caps, (r, chart.reachable)
        assert row[f"rated_capacity:{r!r}"] == pytest.approx(min(caps), rel=CAPACITY_RTOL)


def test_per_item_constraints_make_rows_infeasible():
    raw = small_study_raw(constraints={"min_transmission_deg": {"boom_cyl": 89.0},
                                       "max_effort_ratio": {"boom_stroke": 1e-6},
                                       "min_rated_capacity": 1e9})
    raw["evaluation"]["load_chart"] = CHART
    study = study_from_dict(raw)
    row = evaluate_candidate(study, candidates(study)[0])
    assert row["status"] == "infeasible"
    for col in ("min_transmission_deg:boom_cyl", "peak_effort_ratio:boom_stroke",
                "rated_capacity:2.0", "rated_capacity:2.5"):
        assert col in row["violations"], row["violations"]
    # and nothing else: the stick cylinder and the other actuators are not bounded
    assert "stick" not in row["violations"]


@pytest.mark.hostile
@pytest.mark.parametrize(("changes", "chart", "match"), [
    ({"metrics": ["min_transmission_deg:nope"]}, None,
     r"metrics\[0\].*loop of the base description: one of \['boom_cyl', 'stick_cyl'\]"),
    ({"metrics": ["peak_effort_ratio:q9"]}, None, r"metrics\[0\].*'boom_stroke'"),
    ({"metrics": ["rated_capacity:2.5"]}, None, r"metrics\[0\].*evaluation.load_chart"),
    ({"metrics": ["rated_capacity:3.0"]}, CHART, r"metrics\[0\].*one of \['2.0', '2.5'\]"),
    ({"metrics": ["bogus:x"]}, None, r"metrics\[0\].*<metric>:<item>"),
    ({"constraints": {"max_effort_ratio": {"q9": 0.5}}}, None,
     r"constraints.max_effort_ratio.q9.*'boom_stroke'"),
    ({"constraints": {"min_rated_capacity": 100.0}}, None,
     r"constraints.min_rated_capacity.*evaluation.load_chart"),
    ({"constraints": {"min_transmission_deg": {}}}, None, r"constraints.min_transmission_deg"),
    ({}, {**CHART, "fix": {}}, r"evaluation.load_chart.fix.*redundant"),
    ({}, {**CHART, "radius": [2.5, 2.0]}, r"evaluation.load_chart.radius.*increasing"),
    ({}, {**CHART, "footprint": {"corners": [[0, 0], [1, 0]], "carrier_mass": 1.0,
                                 "carrier_com": [0, 0, 0]}},
     r"evaluation.load_chart.footprint.*at least 3 corners"),
    ({}, {**CHART, "safety": 0.5}, r"evaluation.load_chart.safety"),
])
def test_bad_items_are_named_before_any_work(changes, chart, match):
    raw = small_study_raw(**changes)
    if chart is not None:
        raw["evaluation"]["load_chart"] = chart
    with pytest.raises(StudyError, match=match):
        study_from_dict(raw)


@pytest.mark.hostile
def test_a_chart_only_study_records_capacities_only():
    raw = small_study_raw(evaluation={"load_chart": CHART}, metrics=["peak_force"])
    with pytest.raises(StudyError, match=r"metrics.*workspace or evaluation.trajectory"):
        study_from_dict(raw)
    raw.pop("metrics")
    study = study_from_dict(raw)
    assert study.metric_columns() == ("rated_capacity:2.0", "rated_capacity:2.5")


# --- peak_pressure:<cylinder>, on the loader crane (robots/examples/loader_crane) ---------
CRANE_YAML = ROOT / "robots" / "examples" / "loader_crane" / "loader_crane.yaml"
#: the lift cylinder, bore 110 / rod 70 mm: its areas written out here [m²]
LIFT_BORE_AREA = math.pi * 0.110**2 / 4
LIFT_RING_AREA = math.pi * (0.110**2 - 0.070**2) / 4
#: virtual work against the statics' rnea route, relative (forces ~1e5 N, round-off)
PRESSURE_RTOL = 1e-9
CRANE_FIX = {"q_slew": 0.0, "q_tele": 0.75}


def _crane_raw(**changes) -> dict:
    raw = {"name": "crane_pressure", "base": str(CRANE_YAML),
           "parameters": [{"name": "pin_x", "path": "cylinders[lift].base_pin[0]",
                           "values": [0.25]}],
           "evaluation": {"workspace": {"grid": 2, "fix": CRANE_FIX}, "payload": 500.0},
           "metrics": ["peak_pressure:lift", "peak_pressure:fold"], "chunk_size": 1}
    raw.update(changes)
    return raw


def test_peak_pressure_is_the_statics_force_over_the_chamber_area():
    study = study_from_dict(_crane_raw())
    assert study.metric_columns() == ("peak_pressure:lift", "peak_pressure:fold")
    cand = candidates(study)[0]
    row = evaluate_candidate(study, cand)
    robot = build_candidate(study, cand)
    ws = compute_workspace(robot, 2, CRANE_FIX)  # the study's poses (its states)
    k = robot.u_names.index("lift_stroke")
    pressures = []
    for s in ws.S[ws.reachable]:
        force = virtual_work_tau(robot, s, 500.0)[k]  # [N], > 0 pushes
        pressures.append(force / LIFT_BORE_AREA if force >= 0 else -force / LIFT_RING_AREA)
    assert len(pressures) == 4
    assert row["status"] == "ok", row
    assert row["peak_pressure:lift"] == pytest.approx(max(pressures) / 1e5, rel=PRESSURE_RTOL)
    assert 0 < row["peak_pressure:lift"] < 250  # [bar]: 500 kg well within the relief


def test_max_pressure_bar_bounds_one_cylinder():
    study = study_from_dict(_crane_raw(metrics=["reachable_fraction"],
                                       constraints={"max_pressure_bar": {"lift": 1.0}}))
    assert "peak_pressure:lift" in study.metric_columns()
    row = evaluate_candidate(study, candidates(study)[0])
    assert row["status"] == "infeasible"
    assert "peak_pressure:lift" in row["violations"] and "fold" not in row["violations"]
    loose = study_from_dict(_crane_raw(constraints={"max_pressure_bar": 250.0}))
    assert {"peak_pressure:lift", "peak_pressure:fold"} <= set(loose.metric_columns())
    assert evaluate_candidate(loose, candidates(loose)[0])["status"] == "ok"


@pytest.mark.hostile
@pytest.mark.parametrize(("changes", "match"), [
    ({"metrics": ["peak_pressure:boom"]}, r"metrics\[0\].*cylinder.*one of \['lift', 'fold'\]"),
    ({"constraints": {"max_pressure_bar": {"tele": 200}}},
     r"constraints.max_pressure_bar.tele.*one of \['lift', 'fold'\]"),
])
def test_unknown_cylinders_are_named_with_the_valid_ones(changes, match):
    with pytest.raises(StudyError, match=match):
        study_from_dict(_crane_raw(**changes))


@pytest.mark.hostile
@pytest.mark.parametrize("changes", [{"metrics": ["peak_pressure:boom_cyl"]},
                                     {"constraints": {"max_pressure_bar": 250.0}}])
def test_peak_pressure_without_described_cylinders_is_refused(changes):
    with pytest.raises(StudyError, match=r"described cylinder.*cylinders:"):
        study_from_dict(small_study_raw(**changes))
