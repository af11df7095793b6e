"""Tests of hybrid_pin.study.paths: parameter paths into a description.

Reference: a path is checked against the description it was written for (the YAML read
independently with PyYAML)."""

from __future__ import annotations

import pytest
import yaml
from _arms import EXCAVATOR_YAML
from _studies import FOOT_X, foot_x_study_raw

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import study_from_dict
from hybrid_pin.study.paths import parse_path, plain_copy, resolve_path, set_path


@pytest.fixture(scope="module")
def base_yaml() -> dict:
    return yaml.safe_load(EXCAVATOR_YAML.read_text())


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
    raw = foot_x_study_raw(parameters=[{"path": path, "values": [1.0]}])
    with pytest.raises(StudyError) as err:
        study_from_dict(raw)
    assert err.value.field == "parameters[0].path"
    for w in words:
        assert w in str(err.value)


def test_a_dotted_name_is_one_selector():
    from hybrid_pin.study.paths import PathStep

    steps = parse_path("loops[cyl.left].lk1.joint.origin.xyz[0]", "p")
    assert steps[:2] == (PathStep(key="loops"), PathStep(name="cyl.left"))
    assert steps[-1] == PathStep(index=0)


def test_a_field_that_holds_no_number_is_refused_before_work(base_yaml):
    base = plain_copy(base_yaml)
    base.pop("gravity", None)
    with pytest.raises(StudyError, match="holds a number") as err:
        study_from_dict(foot_x_study_raw(base=base, parameters=[{"path": "gravity", "values": [9.8]}]))
    assert err.value.field == "parameters[0].path"
