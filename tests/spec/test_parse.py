"""Tests of hybrid_pin.spec.parse: validating a description into an ArmSpec.

Oracles: the error table of the description format (every bad field is named by its path),
messages that quote at most a bounded value, and inputs left unchanged by validation."""

from __future__ import annotations

import copy
import re
from typing import Any

import pytest
from _arms import EXAMPLE_BUILDERS
from _descriptions import (
    BASE_DESCRIPTIONS,
    base_description,
    check_message,
    dh_arm_description,
    forging_copy,
    readme_arm,
    set_at,
    with_hint,
)

import hybrid_pin
from hybrid_pin import InertiaError, LoopGeometryError, UnknownLoopTypeError, examples
from hybrid_pin.exceptions import MissingReferenceError, SpecError
from hybrid_pin.spec import spec_from_dict


def _delete(path: tuple):
    def mutate(d: dict) -> None:
        node = d
        for key in path[:-1]:
            node = node[key]
        del node[path[-1]]

    return mutate


def _given_inertia(path: tuple, **tensor: float):
    """Replace a link's inertial block by a given mass 1 kg tensor."""
    return set_at(path, {"mass": 1.0, "com": [0.0, 0.0, 0.0], "inertia": dict(tensor)})


def _rename_main(index: int, name: str):
    return set_at(("main_links", index, "name"), name)


def _case(label, base, mutate, error, field, marks=()):
    """One bad description: (label, base arm, mutation, expected error type, field regex)."""
    return pytest.param(label, base, mutate, error, field, id=label, marks=marks)


MUTATIONS = [
    _case("unknown_loop_type", "forging", set_at(("loops", 0, "type"), "E"),
     UnknownLoopTypeError, r"loops\[theta1\]\.type"),
    _case("unknown_loop_type_mixed", "mixed", set_at(("loops", 2, "type"), "Z"),
     UnknownLoopTypeError, r"loops\[C_fb\]\.type"),
    _case("loop_base_missing", "forging", set_at(("loops", 0, "base"), "no_such_link"),
                 MissingReferenceError, r"loops\[theta1\]\.base"),
    _case("loop_link_not_main", "forging", set_at(("loops", 0, "link"), "l11"),
     MissingReferenceError, r"loops\[theta1\]\.link"),
    _case("loop_link_missing", "A", set_at(("loops", 0, "link"), "ghost"),
     MissingReferenceError, r"loops\[fourbar\]\.link"),
    _case("mass_negative", "forging", set_at(("main_links", 1, "inertial", "mass"), -50.6),
     InertiaError, r"main_links\[l2\]\.inertial\.mass"),
    _case("mass_nan", "forging", set_at(("main_links", 1, "inertial", "mass"), float("nan")),
     InertiaError, r"main_links\[l2\]\.inertial\.mass"),
    _case("mass_zero", "A", set_at(("loops", 0, "lk2", "inertial", "mass"), 0.0),
     InertiaError, r"loops\[fourbar\]\.lk2\.inertial\.mass"),
    _case("mass_bool", "forging", set_at(("main_links", 1, "inertial", "mass"), True),
     InertiaError, r"main_links\[l2\]\.inertial\.mass"),
    # eigenvalues of [[1, 2], [2, 1]] are -1 and 3: not positive definite
    _case("inertia_not_pd", "forging",
     _given_inertia(("main_links", 1, "inertial"), ixx=1.0, iyy=1.0, izz=1.0, ixy=2.0),
     InertiaError, r"main_links\[l2\]\.inertial\.inertia"),
    _case("inertia_triangle", "forging",
     _given_inertia(("main_links", 1, "inertial"), ixx=1.0, iyy=1.0, izz=3.0),
     InertiaError, r"main_links\[l2\]\.inertial\.inertia"),
    _case("shape_radius_negative", "forging",
     set_at(("main_links", 0, "inertial", "shape", "radius"), -0.05),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.radius"),
    _case("shape_key_of_another_shape", "forging",
     set_at(("main_links", 1, "inertial", "shape", "radius"), 0.05),
     InertiaError, r"main_links\[l2\]\.inertial\.shape\.radius"),
    _case("tube_inner_radius_too_big", "forging",
     set_at(("loops", 0, "lk1", "inertial", "shape", "inner_radius"), 0.06),
     InertiaError, r"loops\[theta1\]\.lk1\.inertial\.shape\.inner_radius"),
    _case("actuated_missing", "forging", set_at(("actuated", 1), "q99"),
     MissingReferenceError, r"actuated\[1\]"),
    _case("axis_zero", "forging", set_at(("main_links", 1, "joint", "axis"), [0, 0, 0]),
     SpecError, r"main_links\[l2\]\.joint\.axis"),
    _case("axis_zero_loop_member", "mixed", set_at(("loops", 3, "lk2", "joint", "axis"), [0, 0, 0]),
     SpecError, r"loops\[D_fb\]\.lk2\.joint\.axis"),
    _case("axis_not_unit", "forging", set_at(("main_links", 1, "joint", "axis"), [0, -2, 0]),
     SpecError, r"main_links\[l2\]\.joint\.axis"),
    _case("joint_type_unknown", "forging", set_at(("main_links", 1, "joint", "type"), "continuous"),
     SpecError, r"main_links\[l2\]\.joint\.type"),
    _case("duplicate_link_loop_member", "forging", set_at(("loops", 0, "lk1", "name"), "l2"),
     SpecError, r"loops\[theta1\]\.lk1\.name"),
    _case("duplicate_link_two_loops", "forging", set_at(("loops", 1, "lk1", "name"), "l11"),
     SpecError, r"loops\[theta2\]\.lk1\.name"),
    _case("duplicate_link_main", "forging", _rename_main(3, "l2"),
                 SpecError, r"main_links\[(l2|3)\]\.name"),
    _case("duplicate_joint", "forging", set_at(("main_links", 3, "joint", "name"), "q2"),
     SpecError, r"links\[l4\]\.joint\.name"),
    _case("duplicate_loop", "forging", set_at(("loops", 1, "name"), "theta1"),
     SpecError, r"loops\[theta1\]\.name"),
    _case("limits_equal", "forging",
     set_at(("main_links", 0, "joint", "limits"), {"lower": 1.0, "upper": 1.0}),
     SpecError, r"main_links\[l1\]\.joint\.limits\.upper"),
    _case("limits_reversed", "B", set_at(("main_links", 1, "joint", "limits"), {"lower": 2.9,
                                                                           "upper": 0.2}),
     SpecError, r"main_links\[l2\]\.joint\.limits\.upper"),
    # the coupler pin 5 m along a 0.35 m rocker: 5 > 0.1 + 0.4 + 0.3, the four-bar cannot form
    _case("fourbar_side_too_long", "A", set_at(("loops", 0, "closure", "predecessor", "xyz"),
                                        [5.0, 0.0, 0.0]),
     LoopGeometryError, r"loops\[fourbar\]"),
    _case("fourbar_side_too_long_C", "C", set_at(("loops", 0, "closure", "predecessor", "xyz"),
                                          [5.0, 0.0, 0.0]),
     LoopGeometryError, r"loops\[fourbar\]"),
    # stroke [2, 2.5] m gives 2.4..2.9 m between pins 0.7 m and 0.4 m from the shoulder
    _case("cylinder_stroke_unreachable", "forging",
     set_at(("loops", 0, "lk2", "joint", "limits"), {"lower": 2.0, "upper": 2.5}),
     LoopGeometryError, r"loops\[theta1\]"),
    _case("unknown_key_joint", "forging", set_at(("main_links", 1, "joint", "orign"), {}),
     SpecError, r"main_links\[l2\]\.joint\.orign"),
    _case("unknown_key_loop_member", "forging", set_at(("loops", 0, "lk1", "inertal"), {}),
     SpecError, r"loops\[theta1\]\.lk1\.inertal"),
    _case("unknown_key_main_link", "forging", set_at(("main_links", 1, "parnet"), "l1"),
                 SpecError, r"main_links\[l2\]\.parnet"),
    _case("unknown_key_root", "forging", set_at(("gravty",), [0, 0, -9.81]),
     SpecError, r"<root>\.gravty"),
    _case("assembly_mode_zero", "forging", set_at(("loops", 0, "assembly_mode"), 0),
     SpecError, r"loops\[theta1\]\.assembly_mode"),
    _case("assembly_mode_two", "mixed", set_at(("loops", 1, "assembly_mode"), 2),
     SpecError, r"loops\[B_par\]\.assembly_mode"),
    _case("end_effector_link_missing", "forging", set_at(("end_effector", "link"), "l9"),
     MissingReferenceError, r"end_effector\.link"),
    _case("end_effector_link_absent", "A", _delete(("end_effector", "link")),
     MissingReferenceError, r"end_effector\.link"),
    _case("closure_kind_unknown", "forging", set_at(("loops", 0, "closure", "kind"), "weld"),
     SpecError, r"loops\[theta1\]\.closure\.kind"),
    _case("loop_member_parent_given", "forging", set_at(("loops", 0, "lk1", "parent"), "l1"),
     SpecError, r"loops\[theta1\]\.lk1\.parent"),
    _case("main_parent_missing", "forging", set_at(("main_links", 2, "parent"), "nope"),
     MissingReferenceError, r"main_links\[l3\]\.parent"),
    _case("cut_joint_clash", "forging", set_at(("loops", 0, "closure", "joint"), "q2"),
                 SpecError, r"loops\[theta1\]\.closure\.joint"),
]


@pytest.mark.parametrize(("label", "base", "mutate", "error", "field"), MUTATIONS)
def test_bad_description_names_the_field(label, base, mutate, error, field):
    """Each bad value raises the documented error type, naming its field path."""
    data = base_description(base)
    mutate(data)
    with pytest.raises(error, match=field) as info:
        hybrid_pin.spec_from_dict(data)
    exc = info.value
    assert type(exc) is error, f"{label}: {type(exc).__name__} is not {error.__name__}"
    assert re.search(field, exc.field), f"{label}: field {exc.field!r}"


def test_enough_mutations():
    """The suite keeps at least 18 distinct bad descriptions."""
    assert len(MUTATIONS) >= 18


def test_missing_reference_lists_valid_choices():
    """A MissingReferenceError carries the valid names (here: the main links)."""
    data = base_description("forging")
    data["loops"][0]["link"] = "l11"
    with pytest.raises(MissingReferenceError, match=r"loops\[theta1\]\.link") as info:
        hybrid_pin.spec_from_dict(data)
    assert info.value.valid == ["l1", "l2", "l3", "l4"]
    assert info.value.value == "l11"


@pytest.mark.parametrize("base", ["forging", *EXAMPLE_BUILDERS])
def test_spec_from_dict_does_not_mutate_its_input(base):
    """Validation leaves the input mapping exactly as it was."""
    data = base_description(base) if base in BASE_DESCRIPTIONS else EXAMPLE_BUILDERS[base]()
    before = copy.deepcopy(data)
    hybrid_pin.spec_from_dict(data)
    assert data == before


def test_spec_from_dict_does_not_mutate_6d_or_dh_input():
    """Same for the 6d closure variant and a DH arm (the code paths that rewrite origins)."""
    for data in (examples.set_closure_kind(examples.mixed_arm(), "6d"), dh_arm_description()):
        before = copy.deepcopy(data)
        hybrid_pin.spec_from_dict(data)
        assert data == before


def test_both_fields_is_a_spec_error_naming_both():
    data = with_hint(readme_arm(), "lift", {"joint": "q2", "value": 0.5})
    data["loops"][0]["assembly_mode"] = -1
    with pytest.raises(SpecError, match=r"loops\[lift\]\.assembly_mode.*loops\[lift\]"
                                        r"\.assembly_hint"):
        spec_from_dict(data)


@pytest.mark.parametrize(("hint", "field"), [
    ({"joint": "q3", "value": 0.1}, r"loops\[lift\]\.assembly_hint\.joint"),  # not in the loop
    ({"joint": "nope", "value": 0.1}, r"loops\[lift\]\.assembly_hint\.joint"),  # unknown
    ({"joint": "qk2", "value": 0.1}, r"loops\[lift\]\.assembly_hint\.joint"),  # actuated
    ({"joint": "q2", "value": 0.1, "u": {"q2": 0.0}}, r"loops\[lift\]\.assembly_hint\.u\.q2"),
])
def test_bad_hint_reference_names_the_field(hint, field):
    with pytest.raises(MissingReferenceError, match=field):
        spec_from_dict(with_hint(readme_arm(), "lift", hint))


@pytest.mark.parametrize("hint", [{"joint": "q2"}, {"joint": "q2", "value": "x"},
                                  {"joint": "q2", "value": 0.1, "extra": 1}])
def test_malformed_hint_is_a_spec_error(hint):
    with pytest.raises(SpecError, match=r"loops\[lift\]\.assembly_hint"):
        spec_from_dict(with_hint(readme_arm(), "lift", hint))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("name", ["name", "mass", "unknown_key"])
def test_error_messages_quote_a_bounded_value(name):
    """A shared-reference bomb built in Python (no YAML) is quoted in O(1): message bounded."""
    bomb: Any = "lol"
    for _ in range(9):
        bomb = [bomb] * 9
    data = forging_copy()
    if name == "name":
        data["name"] = bomb
        error, field = SpecError, r"^name"
    elif name == "mass":
        data["main_links"][0]["inertial"]["mass"] = bomb
        error, field = InertiaError, r"main_links\[l1\]\.inertial\.mass"
    else:
        data["bomb"] = bomb
        error, field = SpecError, r"<root>\.bomb"
    with pytest.raises(error, match=field) as info:
        spec_from_dict(data)
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_huge_unknown_key_is_quoted_bounded():
    """A 100k-character unknown key appears cut in the field path."""
    data = forging_copy()
    data["k" * 100_000] = 1
    with pytest.raises(SpecError, match=r"<root>\.'k+'\.\.\.") as info:
        spec_from_dict(data)
    check_message(info.value)


REFERENCES = [
    ("base_list", set_at(("loops", 0, "base"), ["l1"]), SpecError, r"loops\[theta1\]\.base"),
    ("base_mapping", set_at(("loops", 0, "base"), {"a": 1}), SpecError, r"loops\[theta1\]\.base"),
    ("link_list", set_at(("loops", 0, "link"), ["l2"]), MissingReferenceError,
     r"loops\[theta1\]\.link"),
    ("parent_list", set_at(("main_links", 2, "parent"), ["l2"]), SpecError,
     r"main_links\[l3\]\.parent"),
    ("shape_axis_list", set_at(("main_links", 0, "inertial", "shape", "axis"), ["x"]),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.axis"),
    ("shape_type_list", set_at(("main_links", 0, "inertial", "shape", "type"), ["box"]),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.type"),
    ("end_effector_link_list", set_at(("end_effector", "link"), ["l4"]), MissingReferenceError,
     r"end_effector\.link"),
    ("actuated_entry_list", set_at(("actuated", 0), ["q1"]), MissingReferenceError,
     r"actuated\[0\]"),
    ("limits_list", set_at(("main_links", 0, "joint", "limits"), [1]), SpecError,
     r"main_links\[l1\]\.joint\.limits"),
]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "mutate", "error", "field"),
                         [pytest.param(*c, id=c[0]) for c in REFERENCES])
def test_unhashable_references_raise_typed_errors(label, mutate, error, field):
    """A list or mapping where a name goes: SpecError naming the field (no TypeError)."""
    data = forging_copy()
    mutate(data)
    with pytest.raises(error, match=field) as info:
        spec_from_dict(data)
    assert type(info.value) is error


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_hostile_failures_leave_the_input_unchanged():
    """A description refused for a name or a size is not modified by validation."""
    for mutate in (set_at(("main_links", 1, "joint", "name"), "l1"),
                   set_at(("loops", 0, "base"), ["l1"]),
                   set_at(("name",), "x" * 1000)):
        data = forging_copy()
        mutate(data)
        before = copy.deepcopy(data)
        with pytest.raises(SpecError):
            spec_from_dict(data)
        assert data == before
