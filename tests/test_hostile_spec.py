"""Hostile and careless arm descriptions (issue 11, items 4 and 8, the YAML side).

Every input below once gave a traceback, a hang or gigabytes of memory; each must now raise a
typed :class:`~hybrid_pin.SpecError` subclass whose field names the offending item, within the
issue's budget of 5 s and 500 MB. The budget is enforced, not measured: an autouse fixture
lowers the address-space limit (``resource.setrlimit(RLIMIT_AS)``) to the current size plus
500 MB and arms a 5 s alarm, and restores both after each test.

Oracles: the limits stated in :mod:`hybrid_pin.spec.limits` and the field paths of the
description format.
"""

from __future__ import annotations

import copy
import os
import re
import resource
import signal
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest
import yaml
from _budget import (  # noqa: F401 - budget: autouse fixture, 5 s and 500 MB per test
    MEMORY_BUDGET_BYTES,
    address_space_bytes,
    budget,
    hostile_budget,
)
from conftest import forging_yaml_path

import hybrid_pin
from hybrid_pin import (
    InertiaError,
    InputLimitError,
    MissingReferenceError,
    SpecError,
    examples,
    load_spec,
    spec_from_dict,
)
from hybrid_pin.exceptions import MAX_QUOTED
from hybrid_pin.spec import limits

#: longest error message accepted: the field, the quoted value (MAX_QUOTED) and the expectation
MAX_MESSAGE_CHARS = 1200



_FORGING: dict[str, Any] = {}


def _forging() -> dict[str, Any]:
    """A fresh copy of the forging robot's description (parsed once)."""
    if not _FORGING:
        _FORGING.update(yaml.safe_load(forging_yaml_path().read_text(encoding="utf-8")))
    return copy.deepcopy(_FORGING)


def _write(tmp_path: Path, text: str | bytes, name: str = "hostile.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


def _check_message(exc: BaseException) -> None:
    assert len(str(exc)) <= MAX_MESSAGE_CHARS, f"message of {len(str(exc))} characters"


# ---------------------------------------------------------------------------- item 4: YAML bombs
def _alias_bomb(levels: int = 9, width: int = 9) -> str:
    """A flow list of nested anchors: a_k holds ``width`` aliases of a_(k-1) (9⁹ = 387M
    leaves once expanded), the issue's "billion laughs" in one YAML value."""
    items = ['&a0 "lol"']
    for k in range(1, levels + 1):
        items.append(f"&a{k} [" + ", ".join([f"*a{k - 1}"] * width) + "]")
    return "[" + ", ".join(items) + "]"


def _bomb_in(field: str) -> str:
    """The forging description with the bomb as the value of ``field``."""
    text = forging_yaml_path().read_text(encoding="utf-8")
    if field == "name":
        return text.replace("name: forging", "name: " + _alias_bomb(), 1)
    if field == "mass":
        return text.replace("mass: 81.3", "mass: " + _alias_bomb(), 1)
    return text + "\nunknown_key: " + _alias_bomb() + "\n"


@pytest.mark.parametrize("field", ["name", "mass", "unknown_key"])
def test_alias_bomb_is_refused_by_node_budget(tmp_path, field):
    """Nine nested anchors of nine aliases: refused while parsing, naming the file and line."""
    path = _write(tmp_path, _bomb_in(field))
    with pytest.raises(InputLimitError, match=r"line \d+ in .*hostile\.yaml.*YAML nodes") as info:
        load_spec(path)
    assert info.value.limit == limits.MAX_YAML_NODES
    _check_message(info.value)


def test_alias_bomb_through_load_and_write(tmp_path):
    """``hybrid_pin.load`` (what ``check`` runs) stops at the same limit."""
    path = _write(tmp_path, _bomb_in("name"))
    with pytest.raises(InputLimitError, match=r"YAML nodes"):
        hybrid_pin.load(path)


def test_small_aliases_still_work(tmp_path):
    """Anchors and aliases within the budget (a shared inertial block) stay valid YAML."""
    text = forging_yaml_path().read_text(encoding="utf-8")
    text = text.replace("    inertial: {mass: 81.3,", "    inertial: &col {mass: 81.3,", 1)
    spec = load_spec(_write(tmp_path, text))
    assert spec.main_links[0].inertial.mass == 81.3


def test_recursive_alias_is_refused(tmp_path):
    """``&a [*a]`` would expand forever."""
    path = _write(tmp_path, "name: forging\nmain_links: &a [*a]\n")
    with pytest.raises(InputLimitError, match=r"line 2 .*recursive alias"):
        load_spec(path)


@pytest.mark.parametrize("name", ["name", "mass", "unknown_key"])
def test_error_messages_quote_a_bounded_value(name):
    """A shared-reference bomb built in Python (no YAML) is quoted in O(1): message bounded."""
    bomb: Any = "lol"
    for _ in range(9):
        bomb = [bomb] * 9
    data = _forging()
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
    _check_message(info.value)


def test_huge_unknown_key_is_quoted_bounded():
    """A 100k-character unknown key appears cut in the field path."""
    data = _forging()
    data["k" * 100_000] = 1
    with pytest.raises(SpecError, match=r"<root>\.'k+'\.\.\.") as info:
        spec_from_dict(data)
    _check_message(info.value)


def test_file_larger_than_limit_is_refused(tmp_path):
    """A regular file over MAX_FILE_BYTES is refused before it is read."""
    path = _write(tmp_path, "#" * (limits.MAX_FILE_BYTES + 1))
    with pytest.raises(InputLimitError, match=r"^file in .*hostile\.yaml.*bytes") as info:
        load_spec(path)
    assert info.value.limit == limits.MAX_FILE_BYTES


def test_dev_zero_is_refused_without_reading(tmp_path):
    """``/dev/zero`` (endless, no size) is refused as a device before a byte is read, also as
    ``zero.yaml``; a FIFO is refused without waiting for a writer."""
    with pytest.raises(SpecError, match=r"^file: got '/dev/zero'.*it is a device"):
        load_spec("/dev/zero")
    link = tmp_path / "zero.yaml"
    link.symlink_to("/dev/zero")
    with pytest.raises(SpecError, match=r"zero\.yaml.*it is a device"):
        hybrid_pin.load(link)
    fifo = tmp_path / "pipe.yaml"
    os.mkfifo(fifo)
    with pytest.raises(SpecError, match=r"pipe\.yaml.*a pipe"):
        load_spec(fifo)


def test_deep_nesting_is_refused(tmp_path):
    """3000 nested flow lists: refused at MAX_YAML_DEPTH (no RecursionError)."""
    path = _write(tmp_path, "name: " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(InputLimitError, match=r"line 1 .*levels of nesting"):
        load_spec(path)


def test_deep_block_nesting_is_refused(tmp_path):
    """The same in block style (3000 compact nested block sequences: ``- - - ... x``)."""
    text = "name:\n  " + "- " * 3000 + "x\n"
    with pytest.raises(InputLimitError, match=r"levels of nesting"):
        load_spec(_write(tmp_path, text))


def test_5000_digit_integer_is_refused(tmp_path):
    """Python refuses to parse ints of more than 4300 digits (ValueError); we name the line."""
    text = forging_yaml_path().read_text(encoding="utf-8").replace("mass: 81.3", "mass: "
                                                                   + "7" * 5000, 1)
    with pytest.raises(InputLimitError, match=r"line \d+ in .*characters of a number") as info:
        load_spec(_write(tmp_path, text))
    _check_message(info.value)


def test_non_utf8_file_is_a_spec_error(tmp_path):
    """Latin-1 bytes: SpecError naming the line, not UnicodeDecodeError."""
    path = _write(tmp_path, b"name: forging\n# caf\xe9\n")
    with pytest.raises(SpecError, match=r"^line 2 in .*UTF-8"):
        load_spec(path)


def test_bad_timestamp_is_a_spec_error(tmp_path):
    """A scalar YAML reads as a date with month 13: SpecError, not ValueError."""
    with pytest.raises(SpecError, match=r"valid YAML"):
        load_spec(_write(tmp_path, "name: 2020-13-45\n"))


# ---------------------------------------------------------------------------- item 8: numbers
def _set(path: tuple, value: Any) -> Callable[[dict], None]:
    def mutate(d: dict) -> None:
        node = d
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value

    return mutate


def _given_inertia(path: tuple, **tensor: float) -> Callable[[dict], None]:
    return _set(path, {"mass": 1.0, "com": [0.0, 0.0, 0.0], "inertia": dict(tensor)})


L2_INERTIAL = ("main_links", 1, "inertial")

NUMBERS = [
    ("mass_400_digits", _set(("main_links", 0, "inertial", "mass"), 10**400),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("mass_1e308", _set(("main_links", 0, "inertial", "mass"), 1e308),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("mass_long_text", _set(("main_links", 0, "inertial", "mass"), "1" * 5000),
     InertiaError, r"main_links\[l1\]\.inertial\.mass"),
    ("radius_1e308", _set(("main_links", 0, "inertial", "shape", "radius"), 1e308),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.radius"),
    ("length_400_digits", _set(("main_links", 0, "inertial", "shape", "length"), 10**400),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.length"),
    ("box_size_1e308", _set(L2_INERTIAL + ("shape", "size"), [1e308, 0.1, 0.1]),
     InertiaError, r"main_links\[l2\]\.inertial\.shape\.size\[0\]"),
    ("inertia_1e308", _given_inertia(L2_INERTIAL, ixx=1e308, iyy=1e308, izz=1e308),
     InputLimitError, r"main_links\[l2\]\.inertial\.inertia\.ixx"),
    ("inertia_400_digits", _given_inertia(L2_INERTIAL, ixx=10**400, iyy=1.0, izz=1.0),
     InputLimitError, r"main_links\[l2\]\.inertial\.inertia\.ixx"),
    ("limits_1e308", _set(("main_links", 0, "joint", "limits"), {"lower": -1e308, "upper": 1e308}),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.lower"),
    ("limit_upper_1e308", _set(("main_links", 0, "joint", "limits"), {"lower": 0, "upper": 1e308}),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.upper"),
    ("stroke_1e12", _set(("loops", 0, "lk2", "joint", "limits"), {"lower": 0, "upper": 1e12}),
     InputLimitError, r"loops\[theta1\]\.lk2\.joint\.limits\.upper"),
    ("origin_1e308", _set(("main_links", 1, "joint", "origin", "xyz"), [1e308, 0, 0]),
     InputLimitError, r"main_links\[l2\]\.joint\.origin\.xyz\[0\]"),
    ("com_huge_int", _set(L2_INERTIAL + ("com",), [10**400, 0, 0]),
     InputLimitError, r"main_links\[l2\]\.inertial\.com\[0\]"),
    ("gravity_1e308", _set(("gravity",), [0, 0, -1e308]), InputLimitError, r"gravity\[2\]"),
    ("effort_1e308", _set(("main_links", 0, "joint", "limits", "effort"), 1e308),
     InputLimitError, r"main_links\[l1\]\.joint\.limits\.effort"),
    ("closure_xyz_1e308", _set(("loops", 0, "closure", "successor", "xyz"), [1e308, 0, 0]),
     InputLimitError, r"loops\[theta1\]\.closure\.successor\.xyz\[0\]"),
]


@pytest.mark.parametrize(("label", "mutate", "error", "field"),
                         [pytest.param(*c, id=c[0]) for c in NUMBERS])
def test_absurd_numbers_raise_typed_errors(label, mutate, error, field):
    """Non-finite or beyond MAX_MAGNITUDE: a typed error naming the field (no OverflowError,
    LinAlgError or ValueError)."""
    data = _forging()
    mutate(data)
    before = copy.deepcopy(data)
    with pytest.raises(error, match=field) as info:
        spec_from_dict(data)
    assert type(info.value) is error
    assert re.search(field, info.value.field)
    assert data == before, "the input was mutated"
    _check_message(info.value)


def test_400_digit_mass_from_yaml(tmp_path):
    """The same through the YAML file: the int is read, then refused as a mass."""
    text = forging_yaml_path().read_text(encoding="utf-8").replace("mass: 81.3", "mass: "
                                                                   + "9" * 400, 1)
    with pytest.raises(InertiaError, match=r"main_links\[l1\]\.inertial\.mass in .*hostile"):
        load_spec(_write(tmp_path, text))


def test_largest_magnitudes_are_accepted():
    """A 1e9 kg body, the stated limit, still validates (limits are inclusive)."""
    data = _forging()
    data["main_links"][3]["inertial"]["mass"] = limits.MAX_MAGNITUDE
    spec = spec_from_dict(data)
    assert spec.main_links[3].inertial.mass == limits.MAX_MAGNITUDE


# ---------------------------------------------------------------------------- item 8: references
REFERENCES = [
    ("base_list", _set(("loops", 0, "base"), ["l1"]), SpecError, r"loops\[theta1\]\.base"),
    ("base_mapping", _set(("loops", 0, "base"), {"a": 1}), SpecError, r"loops\[theta1\]\.base"),
    ("link_list", _set(("loops", 0, "link"), ["l2"]), MissingReferenceError,
     r"loops\[theta1\]\.link"),
    ("parent_list", _set(("main_links", 2, "parent"), ["l2"]), SpecError,
     r"main_links\[l3\]\.parent"),
    ("shape_axis_list", _set(("main_links", 0, "inertial", "shape", "axis"), ["x"]),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.axis"),
    ("shape_type_list", _set(("main_links", 0, "inertial", "shape", "type"), ["box"]),
     InertiaError, r"main_links\[l1\]\.inertial\.shape\.type"),
    ("end_effector_link_list", _set(("end_effector", "link"), ["l4"]), MissingReferenceError,
     r"end_effector\.link"),
    ("actuated_entry_list", _set(("actuated", 0), ["q1"]), MissingReferenceError,
     r"actuated\[0\]"),
    ("limits_list", _set(("main_links", 0, "joint", "limits"), [1]), SpecError,
     r"main_links\[l1\]\.joint\.limits"),
]


@pytest.mark.parametrize(("label", "mutate", "error", "field"),
                         [pytest.param(*c, id=c[0]) for c in REFERENCES])
def test_unhashable_references_raise_typed_errors(label, mutate, error, field):
    """A list or mapping where a name goes: SpecError naming the field (no TypeError)."""
    data = _forging()
    mutate(data)
    with pytest.raises(error, match=field) as info:
        spec_from_dict(data)
    assert type(info.value) is error


# ---------------------------------------------------------------------------- item 8: sizes
def _star(n: int) -> dict[str, Any]:
    """n main links, all hanging from l1."""
    d = examples.serial_arm(3)
    for i in range(4, n + 1):
        lk = copy.deepcopy(d["main_links"][1])
        lk["name"], lk["joint"]["name"], lk["parent"] = f"l{i}", f"q{i}", "l1"
        d["main_links"].append(lk)
    d["actuated"] = [f"q{i}" for i in range(1, n + 1)]
    return d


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


def test_links_at_the_limit_validate():
    """MAX_LINKS links exactly still validate (the limit is inclusive)."""
    spec = spec_from_dict(examples.serial_arm(limits.MAX_LINKS))
    assert len(spec.links) == limits.MAX_LINKS


def test_too_many_loops_is_refused():
    """More than MAX_LOOPS loops: InputLimitError naming ``loops``."""
    with pytest.raises(InputLimitError, match=r"^loops: .*loops") as info:
        spec_from_dict(examples.chain_arm(limits.MAX_LOOPS + 1))
    assert info.value.limit == limits.MAX_LOOPS


def test_loops_with_members_count_as_links():
    """Main links plus two members per loop are bounded together."""
    data = examples.chain_arm(limits.MAX_LOOPS, n_main=limits.MAX_LINKS - 2 * limits.MAX_LOOPS + 1)
    with pytest.raises(InputLimitError, match=r"^main_links: .*2 per loop"):
        spec_from_dict(data)


def test_too_many_visuals_is_refused():
    data = _forging()
    data["main_links"][0]["visual"] = [{"shape": "sphere", "radius": 0.1}] * (limits.MAX_VISUALS + 1)
    with pytest.raises(InputLimitError, match=r"main_links\[l1\]\.visual"):
        spec_from_dict(data)


def test_long_mesh_name_is_refused():
    data = _forging()
    data["main_links"][0]["visual"] = {"shape": "mesh", "mesh": "m" * (limits.MAX_MESH_LENGTH + 1)}
    with pytest.raises(InputLimitError, match=r"main_links\[l1\]\.visual\[0\]\.mesh"):
        spec_from_dict(data)


# ---------------------------------------------------------------------------- names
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


@pytest.mark.parametrize("where", list(NAME_FIELDS))
@pytest.mark.parametrize("bad", list(BAD_NAMES))
def test_bad_names_are_refused(where, bad):
    """Whitespace, control characters, empty and reserved names: SpecError naming the field."""
    path, field = NAME_FIELDS[where]
    data = _forging()
    _set(path, BAD_NAMES[bad])(data)
    with pytest.raises(SpecError, match=field):
        spec_from_dict(data)


@pytest.mark.parametrize("where", list(NAME_FIELDS))
def test_100k_character_name_is_refused(where):
    """A 100k-character name: InputLimitError at MAX_NAME_LENGTH, message bounded."""
    path, field = NAME_FIELDS[where]
    data = _forging()
    _set(path, "n" * 100_000)(data)
    with pytest.raises(InputLimitError, match=field) as info:
        spec_from_dict(data)
    assert info.value.limit == limits.MAX_NAME_LENGTH
    _check_message(info.value)


def test_name_at_the_length_limit_validates():
    data = _forging()
    data["name"] = "r" * limits.MAX_NAME_LENGTH
    assert spec_from_dict(data).name == data["name"]


def test_name_rule_is_reported_with_the_character():
    data = _forging()
    data["main_links"][1]["joint"]["name"] = "q\t2"
    with pytest.raises(SpecError, match=r"no whitespace \(character '\\t' at index 1\)"):
        spec_from_dict(data)


CLASHES = [
    ("joint_named_like_link", _set(("main_links", 1, "joint", "name"), "l1"),
     r"main_links\[l2\]\.joint\.name", r"main_links\[l1\]\.name"),
    ("member_joint_named_like_main_link", _set(("loops", 0, "lk1", "joint", "name"), "l3"),
     r"loops\[theta1\]\.lk1\.joint\.name", r"main_links\[l3\]\.name"),
    ("cut_named_like_link", _set(("loops", 0, "closure", "joint"), "l12"),
     r"loops\[theta1\]\.closure\.joint", r"loops\[theta1\]\.lk2\.name"),
    ("end_effector_named_like_cut", _set(("end_effector", "name"), "m1"),
     r"end_effector\.name", r"loops\[theta1\]\.closure\.joint"),
]


@pytest.mark.parametrize(("label", "mutate", "field", "other"),
                         [pytest.param(*c, id=c[0]) for c in CLASHES])
def test_names_are_unique_across_links_joints_and_frames(label, mutate, field, other):
    """A joint named like a link ("Several frames match" in Pinocchio): SpecError naming both."""
    data = _forging()
    mutate(data)
    with pytest.raises(SpecError, match=field) as info:
        spec_from_dict(data)
    assert re.search(field, info.value.field)
    assert re.search(other, info.value.expected), info.value.expected


def test_derived_frame_names_are_claimed():
    """The generator's ``<end effector>_joint`` and 6d ``<member>__cut`` names collide too."""
    data = _forging()
    data["main_links"][3]["joint"]["name"] = "E_joint"
    data["actuated"][3] = "E_joint"
    with pytest.raises(SpecError, match=r"^end_effector\.name.*main_links\[l4\]\.joint\.name "
                                        r"has the end effector's fixed joint 'E_joint'"):
        spec_from_dict(data)
    data = _forging()
    data["loops"][0]["closure"]["kind"] = "6d"  # theta1's predecessor l12 is split: l12__cut
    data["end_effector"]["name"] = "l12__cut"
    with pytest.raises(SpecError, match=r"^loops\[theta1\]\.closure\.kind.*end_effector\.name "
                                        r"has the split body of this 6d closure 'l12__cut'"):
        spec_from_dict(data)


# ---------------------------------------------------------------------------- valid inputs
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


def test_hostile_failures_leave_the_input_unchanged():
    """A description refused for a name or a size is not modified by validation."""
    for mutate in (_set(("main_links", 1, "joint", "name"), "l1"),
                   _set(("loops", 0, "base"), ["l1"]),
                   _set(("name",), "x" * 1000)):
        data = _forging()
        mutate(data)
        before = copy.deepcopy(data)
        with pytest.raises(SpecError):
            spec_from_dict(data)
        assert data == before


def test_budget_restores_the_limit():
    """The budget lowers RLIMIT_AS and arms the alarm only while it is active."""
    before = resource.getrlimit(resource.RLIMIT_AS)
    with hostile_budget():
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        assert soft != resource.RLIM_INFINITY
        assert soft <= address_space_bytes() + MEMORY_BUDGET_BYTES
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0.0
    assert resource.getrlimit(resource.RLIMIT_AS) == before
    assert MAX_QUOTED < MAX_MESSAGE_CHARS
