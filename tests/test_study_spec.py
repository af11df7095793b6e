"""Study files (``hybrid_pin.study``): validation before any work, parameter paths, sampling.

References: the grid's size is the product of the counts and its values are the linspace of
each range; a Latin hypercube has exactly one sample per stratum of every parameter (checked
by counting); random/LHS draws are reproducible from the seed; a parameter path is checked
against the description it was written for (the YAML read independently with PyYAML).
"""

from __future__ import annotations

import copy
import itertools

import numpy as np
import pytest
import yaml
from _arms import ROOT

from hybrid_pin.exceptions import HybridPinError, InertiaError, StudyError
from hybrid_pin.study import candidate_count, candidates, study_from_dict
from hybrid_pin.study.paths import parse_path, plain_copy, resolve_path, set_path
from hybrid_pin.study.sampling import MAX_CANDIDATES

EXCAVATOR = ROOT / "robots" / "examples" / "mini_excavator" / "mini_excavator.yaml"
FOOT_X = "loops[boom_cyl].lk1.joint.origin.xyz[0]"


def _study(**changes) -> dict:
    raw = {"name": "t", "base": str(EXCAVATOR),
           "parameters": [{"name": "foot_x", "path": FOOT_X, "range": [0.4, 0.6], "count": 3}],
           "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0, "q4": 0.0}}}}
    raw.update(changes)
    return raw


@pytest.fixture(scope="module")
def base_yaml() -> dict:
    return yaml.safe_load(EXCAVATOR.read_text())


def test_path_resolves_the_written_value(base_yaml):
    loop = next(lp for lp in base_yaml["loops"] if lp["name"] == "boom_cyl")
    want = loop["lk1"]["joint"]["origin"]["xyz"][0]
    steps = parse_path(FOOT_X, "p")
    assert resolve_path(base_yaml, steps, FOOT_X, "p") == want
    data = plain_copy(base_yaml)
    set_path(data, steps, 0.123, FOOT_X, "p")
    loop2 = next(lp for lp in data["loops"] if lp["name"] == "boom_cyl")
    assert loop2["lk1"]["joint"]["origin"]["xyz"][0] == 0.123
    assert loop["lk1"]["joint"]["origin"]["xyz"][0] == want  # the base is untouched


def test_plain_copy_breaks_yaml_aliases():
    doc = yaml.safe_load("a: &v [1.0, 2.0]\nb: *v\n")
    assert doc["a"] is doc["b"]  # PyYAML shares an aliased node
    data = plain_copy(doc)
    set_path(data, parse_path("a[0]", "p"), 5.0, "a[0]", "p")
    assert data["b"][0] == 1.0  # setting one field never changes the other


@pytest.mark.parametrize("path, words", [
    ("loops[boom_cyl].lk1.joint.orgin.xyz[0]", ["orgin", "origin"]),
    ("loops[nope].lk1.joint.origin.xyz[0]", ["nope", "boom_cyl", "stick_cyl"]),
    ("loops[boom_cyl].lk1.joint.origin.xyz[7]", ["xyz", "3 items"]),
    ("loops[boom_cyl].lk1.joint.name", ["number", "str"]),
    ("loops[boom_cyl].lk1", ["number", "dict"]),
    ("gravity.x", ["list", "mapping"]),
    ("a..b", ["bad segment"]),
    ("main_links[boom].joint.limits.efort", ["efort", "effort"]),  # limits left at defaults
    ("main_links[boom].joint.origin.rpy[0]", ["rpy", "default"]),
    ("", ["path"]),
])
def test_a_path_that_names_no_number_is_refused_before_work(path, words):
    raw = _study(parameters=[{"path": path, "values": [1.0]}])
    with pytest.raises(StudyError) as err:
        study_from_dict(raw)
    assert err.value.field == "parameters[0].path"
    for w in words:
        assert w in str(err.value)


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
    ({"base": str(EXCAVATOR.with_suffix(".urdf"))}, "base", "YAML"),
])
def test_bad_studies_are_typed_errors_naming_the_field(changes, field, word):
    with pytest.raises(StudyError) as err:  # a trajectory is relative to the study's folder
        study_from_dict(_study(**changes), here=EXCAVATOR.parent)
    assert err.value.field == field
    assert word in str(err.value)


def test_a_huge_grid_is_refused_without_building_it():
    params = [{"name": f"p{k}", "path": "gravity[2]", "range": [0.0, 1.0], "count": 1000}
              for k in range(3)]
    params = [dict(p, path=path) for p, path in zip(params, ("gravity[0]", "gravity[1]",
                                                            "gravity[2]"))]
    with pytest.raises(StudyError, match=str(MAX_CANDIDATES)):
        study_from_dict(_study(parameters=params))


def test_an_invalid_base_is_the_description_error():
    with pytest.raises(HybridPinError, match="nonexistent"):
        study_from_dict(_study(base="nonexistent.yaml"), here=ROOT)
    bad = yaml.safe_load(EXCAVATOR.read_text())
    bad["main_links"][1]["inertial"]["mass"] = -1.0
    with pytest.raises(InertiaError):
        study_from_dict(_study(base=bad))


def test_grid_is_the_product_of_the_axes():
    params = [{"name": "a", "path": FOOT_X, "range": [0.4, 0.6], "count": 3},
              {"name": "b", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.1]},
              {"name": "c", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
               "range": [-0.35, -0.25], "count": 2}]
    study = study_from_dict(_study(parameters=params))
    cands = candidates(study)
    want = list(itertools.product(np.linspace(0.4, 0.6, 3), [0.9, 1.1], [-0.35, -0.25]))
    assert [c.values for c in cands] == [tuple(map(float, w)) for w in want]
    assert [c.index for c in cands] == list(range(12))
    assert candidate_count(study) == 12
    assert len({c.key for c in cands}) == 12


@pytest.mark.parametrize("method", ["lhs", "random"])
def test_lhs_and_random_are_seeded_and_in_range(method):
    params = [{"name": "a", "path": FOOT_X, "range": [0.4, 0.6]},
              {"name": "b", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.0, 1.1, 1.2]},
              {"name": "c", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
               "distribution": {"type": "normal", "mean": -0.3, "std": 0.01}}]
    n = 40
    raw = _study(parameters=params, sampling={"method": method, "samples": n, "seed": 7})
    v1 = np.array([c.values for c in candidates(study_from_dict(raw))])
    v2 = np.array([c.values for c in candidates(study_from_dict(copy.deepcopy(raw)))])
    v3 = np.array([c.values for c in candidates(study_from_dict(
        dict(raw, sampling={"method": method, "samples": n, "seed": 8})))])
    assert v1.shape == (n, 3)
    assert candidate_count(study_from_dict(raw)) == n
    assert np.array_equal(v1, v2)
    assert not np.array_equal(v1, v3)
    assert np.all((0.4 <= v1[:, 0]) & (v1[:, 0] <= 0.6))
    assert set(v1[:, 1]) <= {0.9, 1.0, 1.1, 1.2}
    assert abs(np.mean(v1[:, 2]) + 0.3) < 0.01  # 40 draws of std 0.01: mean within 6 sigma
    if method == "lhs":  # one sample per stratum of each parameter
        strata = np.floor((v1[:, 0] - 0.4) / 0.2 * n).astype(int)
        assert sorted(strata) == list(range(n))
        counts = [int(np.sum(v1[:, 1] == v)) for v in (0.9, 1.0, 1.1, 1.2)]
        assert counts == [10, 10, 10, 10]


def test_keys_follow_the_study_not_the_file():
    s1 = study_from_dict(_study())
    s2 = study_from_dict(copy.deepcopy(_study()))
    assert [c.key for c in candidates(s1)] == [c.key for c in candidates(s2)]
    s3 = study_from_dict(_study(evaluation={"workspace": {"grid": 4, "fix": {"q1": 0.0,
                                                                               "q4": 0.0}}}))
    assert not {c.key for c in candidates(s1)} & {c.key for c in candidates(s3)}
    s4 = study_from_dict(_study(sampling={"method": "grid"}, name="other"))
    assert [c.key for c in candidates(s4)] == [c.key for c in candidates(s1)]


def test_the_shipped_study_loads():
    from hybrid_pin.study import load_study

    study = load_study(EXCAVATOR.parent / "studies" / "boom_mounts.yaml")
    assert len(candidates(study)) == 27
    assert study.evaluation.trajectory is not None
    assert "push:boom_stroke" in study.columns()


def test_equal_values_are_separate_candidates():
    """LHS over a list draws repeated values: each draw is its own candidate and key."""
    params = [{"name": "lug_x", "path": "loops[boom_cyl].closure.successor.xyz[0]",
               "values": [0.9, 1.1]}]
    cands = candidates(study_from_dict(_study(parameters=params, sampling={
        "method": "lhs", "samples": 6, "seed": 1})))
    assert len({c.values for c in cands}) == 2
    assert len({c.key for c in cands}) == 6


def test_a_changed_range_or_sampling_is_another_study():
    s1 = study_from_dict(_study())
    s2 = study_from_dict(_study(parameters=[{"name": "foot_x", "path": FOOT_X,
                                             "range": [0.4, 0.6], "count": 4}]))
    s3 = study_from_dict(_study(parameters=[{"name": "foot_x", "path": FOOT_X,
                                             "range": [0.4, 0.6]}],
                                sampling={"method": "random", "samples": 3, "seed": 1}))
    assert len({s1.digest, s2.digest, s3.digest}) == 3


def test_default_metrics_follow_the_evaluation():
    study = study_from_dict(_study(evaluation={"workspace": {"grid": 3, "fix": {"q1": 0.0}}}))
    assert "workspace_area" not in study.metrics and "peak_force" in study.metrics
    two = study_from_dict(_study())
    assert "workspace_area" in two.metrics


def test_a_dotted_name_is_one_selector():
    from hybrid_pin.study.paths import PathStep

    steps = parse_path("loops[cyl.left].lk1.joint.origin.xyz[0]", "p")
    assert steps[:2] == (PathStep(key="loops"), PathStep(name="cyl.left"))
    assert steps[-1] == PathStep(index=0)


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
        study_from_dict(_study(**changes))
    assert err.value.field == field
    assert word in str(err.value)


def test_a_non_string_key_is_a_study_error():
    raw = _study()
    raw["evaluation"] = {"workspace": {"grid": 3, 1: 2}}
    with pytest.raises(StudyError, match="fields"):
        study_from_dict(raw)


def test_a_field_that_holds_no_number_is_refused_before_work(base_yaml):
    base = plain_copy(base_yaml)
    base.pop("gravity", None)
    with pytest.raises(StudyError, match="holds a number") as err:
        study_from_dict(_study(base=base, parameters=[{"path": "gravity", "values": [9.8]}]))
    assert err.value.field == "parameters[0].path"


def test_pipes_are_refused_without_blocking(tmp_path):
    import os

    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    with pytest.raises(StudyError, match="regular"):  # a trajectory inside the study's folder
        study_from_dict(_study(evaluation={"trajectory": {"file": "pipe.csv"}}), here=tmp_path)
    base = tmp_path / "pipe.yaml"
    os.mkfifo(base)
    with pytest.raises(HybridPinError, match="regular"):  # "a regular YAML file"
        study_from_dict(_study(base=str(base)))


def test_a_trajectory_beside_the_base_description_is_allowed():
    """The shipped study's ``../dig.csv`` is outside the study's folder but inside its base
    description's: a trajectory may lie in either (tests/test_hostile_study.py: nowhere else)."""
    here = EXCAVATOR.parent / "studies"
    raw = _study(evaluation={"trajectory": {"file": "../dig.csv"}}, metrics=["peak_force"])
    study = study_from_dict(raw, here=here)
    assert study.evaluation.trajectory_file == str((EXCAVATOR.parent / "dig.csv").resolve())
    assert study.evaluation.trajectory[0].shape[1] == 4


def test_a_study_file_that_is_a_pipe_is_refused_without_blocking(tmp_path):
    import os

    from hybrid_pin.study import load_study

    fifo = tmp_path / "study.yaml"
    os.mkfifo(fifo)
    with pytest.raises(HybridPinError, match="regular"):
        load_study(fifo)
