"""Tests of hybrid_pin.study.spec: a study file, validated before any work.

Bad studies are typed errors naming the field; a study's identity (keys, digest) follows the
study, not the file; and a seeded mutation fuzz of the shipped study file (success or a typed
error within the budget, no message quoting a file's text)."""

from __future__ import annotations

import copy
import math
import os
from pathlib import Path

import pytest
import yaml
from _arms import EXCAVATOR_YAML, ROOT
from _budget import hostile_budget
from _fuzz_runner import STUDY_OPERATORS, check_cases, operators_drawn, run_study_fuzz
from _studies import FOOT_X, foot_x_study_raw, small_study_raw

from hybrid_pin.exceptions import HybridPinError, InertiaError, StudyError
from hybrid_pin.study import candidates, study_from_dict


@pytest.mark.parametrize("changes, field, word", [
    ({"metrics": ["peak_forse"]}, "metrics[0]", "peak_force"),
    ({"metrics": ["workspace_area"],
      "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0}}}}, "metrics", "two swept"),
    ({"metrics": ["workspace_area"], "evaluation": {"trajectory": {"file": "dig.csv"}}},
     "metrics", "workspace"),
    ({"sampling": {"method": "sobol"}}, "sampling.method", "lhs"),
    ({"sampling": {"method": "lhs"}}, "sampling.samples", "integer"),
    ({"sampling": {"method": "grid", "samples": 4}}, "sampling.samples", "grid"),
    ({"parameters": [{"path": "gravity[2]", "distribution": {"type": "normal", "mean": -9.8,
                                                             "std": 0.1}}]},
     "parameters[0]", "lhs or random"),
    ({"parameters": [{"path": "gravity[2]", "range": [0.0, 1.0]}]}, "parameters[0]", "count"),
    ({"parameters": [{"path": "gravity[2]", "range": [1.0, 0.0], "count": 2}]},
     "parameters[0].range", "low < high"),
    ({"parameters": [{"path": "gravity[2]", "values": [1.0], "range": [0, 1]}]},
     "parameters[0]", "exactly one"),
    ({"parameters": [{"path": "gravity[2]", "values": [1.0]},
                     {"path": "gravity[2]", "values": [2.0]}]}, "parameters", "unique"),
    ({"parameters": [{"name": "status", "path": "gravity[2]", "values": [1.0]}]},
     "parameters", "result columns"),
    ({"evaluation": {"workspace": {"grid": 40, "fix": {"q1": 0.0}}}},
     "evaluation.workspace.grid", "10000"),
    ({"evaluation": {"workspace": {"grid": 3, "fix": {"q9": 0.0}}}},
     "evaluation.workspace.fix.q9", "fields"),
    ({"evaluation": {}}, "evaluation", "workspace and/or a trajectory"),
    ({"evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0, "q4": 3.0}}}},
     "evaluation.workspace.fix.q4", "limits"),
    ({"evaluation": {"workspace": {"grid": 3}, "tool_force": [0, 0]}},
     "evaluation.tool_force", "fx"),
    ({"constraints": {"max_mass": 3}}, "constraints.max_mass", "min_sigma_jz"),
    ({"surprise": 1}, "study.surprise", "fields"),
    ({"base": str(EXCAVATOR_YAML.with_suffix(".urdf"))}, "base", "YAML"),
])
def test_bad_studies_are_typed_errors_naming_the_field(changes, field, word):
    with pytest.raises(StudyError) as err:  # a trajectory is relative to the study's folder
        study_from_dict(foot_x_study_raw(**changes), here=EXCAVATOR_YAML.parent)
    assert err.value.field == field
    assert word in str(err.value)


def test_fixed_values_may_carry_units():
    """``fix: {q4: "-30deg"}`` is -π/6 rad (by hand); a length unit on an angle is refused."""
    raw = foot_x_study_raw(evaluation={"workspace": {"grid": 3,
                                                     "fix": {"q1": "0deg", "q4": "-30deg"}}})
    study = study_from_dict(raw, here=EXCAVATOR_YAML.parent)
    assert study.evaluation.fix == pytest.approx({"q1": 0.0, "q4": -math.pi / 6}, abs=1e-15)
    raw["evaluation"]["workspace"]["fix"]["q4"] = "300mm"
    with pytest.raises(StudyError) as err:
        study_from_dict(raw, here=EXCAVATOR_YAML.parent)
    assert err.value.field == "evaluation.workspace.fix.q4" and "revolute" in str(err.value)


def test_an_invalid_base_is_the_description_error():
    with pytest.raises(HybridPinError, match="nonexistent"):
        study_from_dict(foot_x_study_raw(base="nonexistent.yaml"), here=ROOT)
    bad = yaml.safe_load(EXCAVATOR_YAML.read_text())
    bad["main_links"][1]["inertial"]["mass"] = -1.0
    with pytest.raises(InertiaError):
        study_from_dict(foot_x_study_raw(base=bad))


def test_keys_follow_the_study_not_the_file():
    s1 = study_from_dict(foot_x_study_raw())
    s2 = study_from_dict(copy.deepcopy(foot_x_study_raw()))
    assert [c.key for c in candidates(s1)] == [c.key for c in candidates(s2)]
    s3 = study_from_dict(foot_x_study_raw(evaluation={"workspace": {"grid": 4, "fix": {"q1": 0.0,
                                                                                         "q4": 0.0}}}))
    assert not {c.key for c in candidates(s1)} & {c.key for c in candidates(s3)}
    s4 = study_from_dict(foot_x_study_raw(sampling={"method": "grid"}, name="other"))
    assert [c.key for c in candidates(s4)] == [c.key for c in candidates(s1)]


def test_the_shipped_study_loads():
    from hybrid_pin.study import load_study

    study = load_study(EXCAVATOR_YAML.parent / "studies" / "boom_mounts.yaml")
    assert len(candidates(study)) == 27
    assert study.evaluation.trajectory is not None
    assert "push:boom_stroke" in study.columns()


def test_a_changed_range_or_sampling_is_another_study():
    s1 = study_from_dict(foot_x_study_raw())
    s2 = study_from_dict(foot_x_study_raw(parameters=[{"name": "foot_x", "path": FOOT_X,
                                                       "range": [0.4, 0.6], "count": 4}]))
    s3 = study_from_dict(foot_x_study_raw(parameters=[{"name": "foot_x", "path": FOOT_X,
                                                       "range": [0.4, 0.6]}],
                                          sampling={"method": "random", "samples": 3, "seed": 1}))
    assert len({s1.digest, s2.digest, s3.digest}) == 3


def test_default_metrics_follow_the_evaluation():
    study = study_from_dict(foot_x_study_raw(evaluation={"workspace": {"grid": 3, "fix": {"q1": 0.0}}}))
    assert "workspace_area" not in study.metrics and "peak_force" in study.metrics
    two = study_from_dict(foot_x_study_raw())
    assert "workspace_area" in two.metrics


@pytest.mark.parametrize("changes, field, word", [
    ({"metrics": [["peak_force"]]}, "metrics[0]", "one of"),
    ({"sampling": {1: "a", "x": "b"}}, "sampling.1", "fields"),
    ({"constraints": {"min_workspace_area": 1.0},
      "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0}}}},
     "constraints.min_workspace_area", "two swept"),
    ({"parameters": [{"name": "a", "path": FOOT_X, "values": [0.5]},
                     {"name": "b", "path": FOOT_X, "values": [0.6]}]}, "parameters", "override"),
    ({"base": "arm\0.yaml"}, "base", "NUL"),
    ({"evaluation": {"trajectory": {"file": "x\0.csv"}}}, "evaluation.trajectory.file", "NUL"),
    ({"evaluation": {"trajectory": {"file": "/dev/zero"}}}, "evaluation.trajectory.file",
     "relative path"),
])
def test_malformed_studies_are_study_errors(changes, field, word):
    with pytest.raises(StudyError) as err:
        study_from_dict(foot_x_study_raw(**changes))
    assert err.value.field == field
    assert word in str(err.value)


def test_a_non_string_key_is_a_study_error():
    raw = foot_x_study_raw()
    raw["evaluation"] = {"workspace": {"grid": 3, 1: 2}}
    with pytest.raises(StudyError, match="fields"):
        study_from_dict(raw)


def test_a_study_file_that_is_a_pipe_is_refused_without_blocking(tmp_path):

    from hybrid_pin.study import load_study

    fifo = tmp_path / "study.yaml"
    os.mkfifo(fifo)
    with pytest.raises(HybridPinError, match="regular"):
        load_study(fifo)


#: mutations of the default run: the first 25 of seed 0's sequence, which draw every operator
#: of ``_fuzz.mutate_study`` (and the generic ones of ``mutate`` a study can take); the 100 of
#: seed 0 under ``-m slow``
DEFAULT_FUZZ_CASES = 25


@pytest.mark.hostile
@pytest.mark.parametrize("count", [DEFAULT_FUZZ_CASES, pytest.param(100, marks=pytest.mark.slow)])
def test_fuzz_study_files(tmp_path: Path, count: int) -> None:
    """``count`` mutations of the shipped study file: load and sampling end in success or a
    typed error within the budget, no message quotes a file's text, nothing else touched;
    every mutation operator drawn."""
    cases = run_study_fuzz(tmp_path, "study", count, seed=0)
    check_cases(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and "StudyError" in outcomes and len(outcomes) >= 3
    assert operators_drawn(cases, STUDY_OPERATORS) == set(STUDY_OPERATORS)


@pytest.mark.hostile
@pytest.mark.slow
def test_fuzz_study_formats_many(tmp_path: Path) -> None:
    """1,000 mutations of each study format (``-m slow``)."""
    for fmt in ("study", "results"):
        (tmp_path / fmt).mkdir()
        check_cases(run_study_fuzz(tmp_path / fmt, fmt, 1000, seed=1))


@pytest.mark.hostile
@pytest.mark.parametrize("first, second", [
    (FOOT_X, "loops[boom_cyl].lk1.joint.origin.xyz[-3]"),
    (FOOT_X, "loops[0].lk1.joint.origin.xyz[0]"),
    ("loops[0].lk1.joint.origin.xyz[2]", "loops[-2].lk1.joint.origin.xyz[-1]"),
])
def test_one_field_spelled_two_ways_is_a_duplicate(first, second):
    raw = small_study_raw(parameters=[{"name": "a", "path": first, "values": [0.45]},
                                      {"name": "b", "path": second, "values": [0.5]}])
    with hostile_budget(), pytest.raises(StudyError, match="override") as err:
        study_from_dict(raw)
    assert err.value.field == "parameters"
    assert "'a' and 'b'" in str(err.value) and "loops[0].lk1.joint.origin.xyz[" in str(err.value)


@pytest.mark.hostile
def test_two_fields_of_one_vector_are_not_duplicates():
    raw = small_study_raw(parameters=[{"name": "a", "path": FOOT_X, "values": [0.45]},
                                      {"name": "b", "path": "loops[0].lk1.joint.origin.xyz[-1]",
                                       "values": [-0.3]}])
    study = study_from_dict(raw)
    assert study.param_names == ("a", "b")
    with pytest.raises(StudyError, match="override"):  # and the same field twice is refused
        study_from_dict(small_study_raw(parameters=[{"name": "a", "path": FOOT_X, "values": [0.4]},
                                                    {"name": "b", "path": "loops[-2].lk1.joint."
                                                     "origin.xyz[0]", "values": [0.5]}]))
