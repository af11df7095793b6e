"""Tests of hybrid_pin.spec.limits: the input limits and the name rule.

Oracles: the limits stated in :mod:`hybrid_pin.spec.limits` (inclusive) and the field paths of
the description format."""

from __future__ import annotations

import copy
import math
import re
from collections.abc import Callable
from typing import Any

import pytest
from _arms import forging_yaml_path
from _descriptions import check_message, forging_copy, set_at

from hybrid_pin import InertiaError, InputLimitError, SpecError, examples, load_spec, spec_from_dict
from hybrid_pin.spec import limits


def _given_inertia(path: tuple, **tensor: float) -> Callable[[dict], None]:
    return set_at(path, {"mass": 1.0, "com": [0.0, 0.0, 0.0], "inertia": dict(tensor)})


L2_INERTIAL = ("main_links", 1, "inertial")

NUMBERS = [
    ("mass_400_digits", set_at(("main_links", 0, "inertial", "mass"), 10**400),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("mass_1e308", set_at(("main_links", 0, "inertial", "mass"), 1e308),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("mass_long_text", set_at(("main_links", 0, "inertial", "mass"), "1" * 5000),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("radius_1e308", set_at(("main_links", 0, "inertial", "shape", "radius"), 1e308),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.radius"),
    ("length_400_digits", set_at(("main_links", 0, "inertial", "shape", "length"), 10**400),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.length"),
    ("box_size_1e308", set_at(L2_INERTIAL + ("shape", "size"), [1e308, 0.1, 0.1]),
     InertiaError, r"main_links\[l2\]\.inertial\.shape\.size\[0\]"),
    ("inertia_1e308", _given_inertia(L2_INERTIAL, ixx=1e308, iyy=1e308, izz=1e308),
     InputLimitError, r"main_links\[l2\]\.inertial\.inertia\.ixx"),
    ("inertia_400_digits", _given_inertia(L2_INERTIAL, ixx=10**400, iyy=1.0, izz=1.0),
     InputLimitError, r"main_links\[l2\]\.inertial\.inertia\.ixx"),
    ("limits_1e308", set_at(("main_links", 0, "joint", "limits"), {"lower": -1e308, "upper": 1e308}),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.lower"),
    ("limit_upper_1e308", set_at(("main_links", 0, "joint", "limits"), {"lower": 0, "upper": 1e308}),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.upper"),
    ("stroke_1e12", set_at(("loops", 0, "lk2", "joint", "limits"), {"lower": 0, "upper": 1e12}),
     InputLimitError, r"loops\[theta1\]\.lk2\.joint\.limits\.upper"),
    ("origin_1e308", set_at(("main_links", 1, "joint", "origin", "xyz"), [1e308, 0, 0]),
     InputLimitError, r"main_links\[l2\]\.joint\.origin\.xyz\[0\]"),
    ("com_huge_int", set_at(L2_INERTIAL + ("com",), [10**400, 0, 0]),
     InputLimitError, r"main_links\[l2\]\.inertial\.com\[0\]"),
    ("gravity_1e308", set_at(("gravity",), [0, 0, -1e308]), InputLimitError, r"gravity\[2\]"),
    ("effort_1e308", set_at(("main_links", 0, "joint", "limits", "effort"), 1e308),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.effort"),
    ("closure_xyz_1e308", set_at(("loops", 0, "closure", "successor", "xyz"), [1e308, 0, 0]),
     InputLimitError, r"loops\[theta1\]\.closure\.successor\.xyz\[0\]"),
]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "mutate", "error", "field"),
                         [pytest.param(*c, id=c[0]) for c in NUMBERS])
def test_absurd_numbers_raise_typed_errors(label, mutate, error, field):
    """Non-finite or beyond MAX_MAGNITUDE: a typed error naming the field (no OverflowError,
    LinAlgError or ValueError)."""
    data = forging_copy()
    mutate(data)
    before = copy.deepcopy(data)
    with pytest.raises(error, match=field) as info:
        spec_from_dict(data)
    assert type(info.value) is error
    assert re.search(field, info.value.field)
    assert data == before, "the input was mutated"
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_largest_magnitudes_are_accepted():
    """A 1e9 kg body, the stated limit, still validates (limits are inclusive)."""
    data = forging_copy()
    data["main_links"][3]["inertial"]["mass"] = limits.MAX_MAGNITUDE
    spec = spec_from_dict(data)
    assert spec.main_links[3].inertial.mass == limits.MAX_MAGNITUDE


def _star(n: int) -> dict[str, Any]:
    """n main links, all hanging from l1."""
    d = examples.serial_arm(3)
    for i in range(4, n + 1):
        lk = copy.deepcopy(d["main_links"][1])
        lk["name"], lk["joint"]["name"], lk["parent"] = f"l{i}", f"q{i}", "l1"
        d["main_links"].append(lk)
    d["actuated"] = [f"q{i}" for i in range(1, n + 1)]
    return d


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "build"), [
    ("chain_990", lambda: examples.serial_arm(990)),
    ("star_2000", lambda: _star(2000)),
    ("chain_one_over", lambda: examples.serial_arm(limits.MAX_LINKS + 1)),
])
def test_too_many_links_is_refused(label, build):
    """A 990-link chain (RecursionError) or a 2000-link star (MemoryError): InputLimitError."""
    with pytest.raises(InputLimitError, match=r"^main_links: .*links") as info:
        spec_from_dict(build())
    assert info.value.limit == limits.MAX_LINKS


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_links_at_the_limit_validate():
    """MAX_LINKS links exactly still validate (the limit is inclusive)."""
    spec = spec_from_dict(examples.serial_arm(limits.MAX_LINKS))
    assert len(spec.links) == limits.MAX_LINKS


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_too_many_loops_is_refused():
    """More than MAX_LOOPS loops: InputLimitError naming ``loops``."""
    with pytest.raises(InputLimitError, match=r"^loops: .*loops") as info:
        spec_from_dict(examples.chain_arm(limits.MAX_LOOPS + 1))
    assert info.value.limit == limits.MAX_LOOPS


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_loops_with_members_count_as_links():
    """Main links plus two members per loop are bounded together."""
    data = examples.chain_arm(limits.MAX_LOOPS, n_main=limits.MAX_LINKS - 2 * limits.MAX_LOOPS + 1)
    with pytest.raises(InputLimitError, match=r"^main_links: .*2 per loop"):
        spec_from_dict(data)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_too_many_visuals_is_refused():
    data = forging_copy()
    data["main_links"][0]["visual"] = [{"shape": "sphere", "radius": 0.1}] * (limits.MAX_VISUALS + 1)
    with pytest.raises(InputLimitError, match=r"main_links\[l1\]\.visual"):
        spec_from_dict(data)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_long_mesh_name_is_refused():
    data = forging_copy()
    data["main_links"][0]["visual"] = {"shape": "mesh", "mesh": "m" * (limits.MAX_MESH_LENGTH + 1)}
    with pytest.raises(InputLimitError, match=r"main_links\[l1\]\.visual\[0\]\.mesh"):
        spec_from_dict(data)


#: where names go, as (description path, field path in the error)
NAME_FIELDS = {
    "robot": (("name",), r"^name"),
    "main_link": (("main_links", 1, "name"), r"main_links\[1\]\.name"),
    "joint": (("main_links", 1, "joint", "name"), r"main_links\[l2\]\.joint\.name"),
    "loop": (("loops", 0, "name"), r"loops\[0\]\.name"),
    "member": (("loops", 0, "lk1", "name"), r"loops\[theta1\]\.lk1\.name"),
    "member_joint": (("loops", 0, "lk2", "joint", "name"), r"loops\[theta1\]\.lk2\.joint\.name"),
    "cut": (("loops", 0, "closure", "joint"), r"loops\[theta1\]\.closure\.joint"),
    "end_effector": (("end_effector", "name"), r"end_effector\.name"),
}

BAD_NAMES = {
    "tab": "q\t2",
    "newline": "q\n2",
    "carriage_return": "q\r2",
    "space": "q 2",
    "nbsp": "q\u00a02",
    "nul": "q\x002",
    "escape": "q\x1b[31m",
    "empty": "",
    "blank": " ",
    "world": "world",
}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("where", list(NAME_FIELDS))
@pytest.mark.parametrize("bad", list(BAD_NAMES))
def test_bad_names_are_refused(where, bad):
    """Whitespace, control characters, empty and reserved names: SpecError naming the field."""
    path, field = NAME_FIELDS[where]
    data = forging_copy()
    set_at(path, BAD_NAMES[bad])(data)
    with pytest.raises(SpecError, match=field):
        spec_from_dict(data)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("where", list(NAME_FIELDS))
def test_100k_character_name_is_refused(where):
    """A 100k-character name: InputLimitError at MAX_NAME_LENGTH, message bounded."""
    path, field = NAME_FIELDS[where]
    data = forging_copy()
    set_at(path, "n" * 100_000)(data)
    with pytest.raises(InputLimitError, match=field) as info:
        spec_from_dict(data)
    assert info.value.limit == limits.MAX_NAME_LENGTH
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_name_at_the_length_limit_validates():
    data = forging_copy()
    data["name"] = "r" * limits.MAX_NAME_LENGTH
    assert spec_from_dict(data).name == data["name"]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_name_rule_is_reported_with_the_character():
    data = forging_copy()
    data["main_links"][1]["joint"]["name"] = "q\t2"
    with pytest.raises(SpecError, match=r"no whitespace \(character '\\t' at index 1\)"):
        spec_from_dict(data)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_shipped_names_follow_the_rule():
    """Every name of the shipped descriptions is valid under the name rule."""
    specs = [load_spec(forging_yaml_path()),
             *(spec_from_dict(examples.single_loop_arm(t)) for t in "ABCD"),
             spec_from_dict(examples.single_loop_arm("A", cylinder=True)),
             spec_from_dict(examples.mixed_arm()),
             spec_from_dict(examples.set_closure_kind(examples.mixed_arm(), "6d"))]
    for spec in specs:
        names = [spec.name, spec.end_effector.name, *(lk.name for lk in spec.links),
                 *spec.joint_names, *(lp.name for lp in spec.loops),
                 *(lp.closure.joint for lp in spec.loops)]
        for name in names:
            assert limits.check_name(name, "name") == name


@pytest.mark.hostile
@pytest.mark.parametrize(("path", "text", "si"), [
    (("loops", 0, "lk2", "joint", "limits", "upper"), "350 mm", "= 0.35 m"),
    (("main_links", 0, "joint", "limits", "lower"), "-180 deg", f"= {math.radians(-180):.6g} rad"),
    (("main_links", 1, "joint", "origin", "xyz", 2), "0.9m", "write 0.9 (m is implied)"),
    (("main_links", 1, "inertial", "mass"), "0.25 t", "= 250 kg"),
    (("main_links", 1, "inertial", "mass"), "5kg", "write 5 (kg is implied)"),
])
def test_a_number_with_a_unit_is_refused_with_its_si_value(path, text, si):
    """A designer writes ``bore: 110 mm``; the description is SI without unit strings, and the
    refusal names the field and the SI number to write (oracle: the conversion done here)."""
    data = forging_copy()
    set_at(path, text)(data)
    with pytest.raises(SpecError, match=re.escape(f"got {text!r}") + r".* in SI units .*"
                       + re.escape(si) + "$") as info:
        spec_from_dict(data)
    assert info.value.field.endswith(".xyz[2]" if path[-1] == 2 else f".{path[-1]}")
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.parametrize("text", ["12 furlongs", "abc", "mm 12", "1 2 mm"])
def test_text_that_is_no_number_with_a_known_unit_gets_no_conversion(text):
    with pytest.raises(SpecError, match=r"expected a finite number$"):
        limits.check_number(text, "f")
