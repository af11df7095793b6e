"""Tests of hybrid_pin.spec.io: reading a description file, safe and bounded.

YAML bombs, deep nesting, huge numbers, files larger than the limit, /dev/zero and FIFOs:
each a typed :class:`~hybrid_pin.SpecError` naming the file and line within the hostile
budget; and a seeded mutation fuzz of every shipped description (success or a typed error,
each case within its budget, nothing outside the test's folder touched)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
import yaml
from _arms import forging_yaml_path
from _descriptions import base_description, check_message
from _fuzz_runner import DESCRIPTION_OPERATORS, WORKER, check_cases, operators_drawn, run_worker

import hybrid_pin
from hybrid_pin import InertiaError, InputLimitError, SpecError, UnknownLoopTypeError, load_spec
from hybrid_pin.spec import limits


def _run_fuzz(tmp_path: Path, cases: int, seed: int) -> list[dict]:
    """The description fuzz (``_fuzz.main``) in a subprocess."""
    return run_worker(tmp_path, [str(WORKER), "--seed", str(seed)], cases)


#: mutations of the default run: the first 48 of seed 0's sequence, six per shipped
#: description (they take turns), which draw every operator of ``_fuzz.mutate``; the 300 of
#: seed 0 (every hostile name too) under ``-m slow``
DEFAULT_FUZZ_CASES = 48


@pytest.mark.hostile
@pytest.mark.parametrize("count", [DEFAULT_FUZZ_CASES, pytest.param(300, marks=pytest.mark.slow)])
def test_fuzz_shipped_descriptions(tmp_path: Path, count: int) -> None:
    """``count`` mutations: success or a typed error, each within the budget, nothing else
    touched; every mutation operator drawn."""
    cases = _run_fuzz(tmp_path, count, seed=0)
    check_cases(cases)
    # the fuzz must exercise both outcomes and every operator, or it tests less than it says
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and len(outcomes - {"ok"}) >= 3
    assert operators_drawn(cases, DESCRIPTION_OPERATORS) == set(DESCRIPTION_OPERATORS)


@pytest.mark.hostile
@pytest.mark.slow
def test_fuzz_shipped_descriptions_many(tmp_path: Path) -> None:
    """The 3,000-mutation study (``-m slow``)."""
    check_cases(_run_fuzz(tmp_path, 3000, seed=1))


def _write(tmp_path: Path, text: str | bytes, name: str = "hostile.yaml") -> Path:
    path = tmp_path / name
    if isinstance(text, bytes):
        path.write_bytes(text)
    else:
        path.write_text(text, encoding="utf-8")
    return path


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


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("field", ["name", "mass", "unknown_key"])
def test_alias_bomb_is_refused_by_node_budget(tmp_path, field):
    """Nine nested anchors of nine aliases: refused while parsing, naming the file and line."""
    path = _write(tmp_path, _bomb_in(field))
    with pytest.raises(InputLimitError, match=r"line \d+ in .*hostile\.yaml.*YAML nodes") as info:
        load_spec(path)
    assert info.value.limit == limits.MAX_YAML_NODES
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_alias_bomb_through_load_and_write(tmp_path):
    """``hybrid_pin.load`` (what ``check`` runs) stops at the same limit."""
    path = _write(tmp_path, _bomb_in("name"))
    with pytest.raises(InputLimitError, match=r"YAML nodes"):
        hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_small_aliases_still_work(tmp_path):
    """Anchors and aliases within the budget (a shared inertial block) stay valid YAML."""
    text = forging_yaml_path().read_text(encoding="utf-8")
    text = text.replace("    inertial: {mass: 81.3,", "    inertial: &col {mass: 81.3,", 1)
    spec = load_spec(_write(tmp_path, text))
    assert spec.main_links[0].inertial.mass == 81.3


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_recursive_alias_is_refused(tmp_path):
    """``&a [*a]`` would expand forever."""
    path = _write(tmp_path, "name: forging\nmain_links: &a [*a]\n")
    with pytest.raises(InputLimitError, match=r"line 2 .*recursive alias"):
        load_spec(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_file_larger_than_limit_is_refused(tmp_path):
    """A regular file over MAX_FILE_BYTES is refused before it is read."""
    path = _write(tmp_path, "#" * (limits.MAX_FILE_BYTES + 1))
    with pytest.raises(InputLimitError, match=r"^file in .*hostile\.yaml.*bytes") as info:
        load_spec(path)
    assert info.value.limit == limits.MAX_FILE_BYTES


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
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


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_deep_nesting_is_refused(tmp_path):
    """3000 nested flow lists: refused at MAX_YAML_DEPTH (no RecursionError)."""
    path = _write(tmp_path, "name: " + "[" * 3000 + "]" * 3000 + "\n")
    with pytest.raises(InputLimitError, match=r"line 1 .*levels of nesting"):
        load_spec(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_deep_block_nesting_is_refused(tmp_path):
    """The same in block style (3000 compact nested block sequences: ``- - - ... x``)."""
    text = "name:\n  " + "- " * 3000 + "x\n"
    with pytest.raises(InputLimitError, match=r"levels of nesting"):
        load_spec(_write(tmp_path, text))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_5000_digit_integer_is_refused(tmp_path):
    """Python refuses to parse ints of more than 4300 digits (ValueError); we name the line."""
    text = forging_yaml_path().read_text(encoding="utf-8").replace("mass: 81.3", "mass: "
                                                                   + "7" * 5000, 1)
    with pytest.raises(InputLimitError, match=r"line \d+ in .*characters of a number") as info:
        load_spec(_write(tmp_path, text))
    check_message(info.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_non_utf8_file_is_a_spec_error(tmp_path):
    """Latin-1 bytes: SpecError naming the line, not UnicodeDecodeError."""
    path = _write(tmp_path, b"name: forging\n# caf\xe9\n")
    with pytest.raises(SpecError, match=r"^line 2 in .*UTF-8"):
        load_spec(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_bad_timestamp_is_a_spec_error(tmp_path):
    """A scalar YAML reads as a date with month 13: SpecError, not ValueError."""
    with pytest.raises(SpecError, match=r"valid YAML"):
        load_spec(_write(tmp_path, "name: 2020-13-45\n"))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_400_digit_mass_from_yaml(tmp_path):
    """The same through the YAML file: the int is read, then refused as a mass."""
    text = forging_yaml_path().read_text(encoding="utf-8").replace("mass: 81.3", "mass: "
                                                                   + "9" * 400, 1)
    with pytest.raises(InertiaError, match=r"main_links\[l1\]\.inertial\.mass in .*hostile"):
        load_spec(_write(tmp_path, text))


def test_malformed_yaml_names_the_file_and_line(tmp_path):
    """A malformed YAML file raises SpecError naming the file and the line of the problem."""
    path = tmp_path / "broken.yaml"
    text = "name: broken\nactuated: [q1]\nend_effector: {link: l1}\n  bad: indent\nloops: []\n"
    path.write_text(text, encoding="utf-8")
    bad_line = text.splitlines().index("  bad: indent") + 1
    with pytest.raises(SpecError, match=re.escape(str(path))) as info:
        hybrid_pin.load_spec(path)
    assert type(info.value) is SpecError
    assert info.value.field == f"line {bad_line}"
    assert "valid YAML" in str(info.value)


def test_unclosed_yaml_flow_mapping_is_a_spec_error(tmp_path):
    """An unclosed flow mapping is reported as invalid YAML too (not a yaml.YAMLError)."""
    path = tmp_path / "unclosed.yaml"
    path.write_text("name: x\nmain_links:\n  - joint: {name: q1, type: revolute\n",
                    encoding="utf-8")
    with pytest.raises(SpecError, match=r"line \d+ in .*unclosed\.yaml.*valid YAML"):
        hybrid_pin.load_spec(path)


def test_unreadable_file_names_it(tmp_path):
    """A missing file raises SpecError (not OSError) naming the path."""
    path = tmp_path / "absent.yaml"
    with pytest.raises(SpecError, match=re.escape(str(path))):
        hybrid_pin.load_spec(path)


def test_error_message_names_the_source_file(tmp_path):
    """Errors of a description read from a file quote the file."""
    data = base_description("forging")
    data["loops"][0]["type"] = "E"
    path = tmp_path / "bad_type.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    with pytest.raises(UnknownLoopTypeError, match=r"loops\[theta1\]\.type") as info:
        hybrid_pin.load_spec(path)
    assert str(path) in str(info.value)


@pytest.mark.hostile
@pytest.mark.parametrize("name", ["arm.urdf", "arm.urdf.xacro", "arm.urdf.xml"])
def test_a_urdf_or_xacro_given_as_a_description_says_which_commands_take_it(tmp_path, name):
    """``generate arm.urdf`` used to answer a YAML parse error ("mapping values are not allowed
    here") about a file that is valid XML; now the refusal names the file and what takes it."""
    path = tmp_path / name
    path.write_text('<?xml version="1.0"?>\n<robot name="a">\n  <link name="b"/>\n</robot>\n')
    match = r"file in .*: got .*; expected a YAML arm description, not XML.*hybrid_pin\.load.*check"
    if name.endswith(".xacro"):
        match += r".*a xacro file once expanded \(`xacro "
    with pytest.raises(SpecError, match=match):
        load_spec(path)


#: the column's shape line of the forging description (its inertial ends there)
COLUMN_SHAPE = "               shape: {type: cylinder, radius: 0.10, length: 0.3, axis: z}}"


@pytest.mark.hostile
@pytest.mark.parametrize(("old", "added", "key", "first_at"), [
    # the column's inertial pasted again with a tenth of the mass: the second one won
    (COLUMN_SHAPE, "\n    inertial: {mass: 8.13, com: [0, 0, 0.15], shape: {type: box, size: "
     "[0.2, 0.2, 0.3]}}", "inertial", "    inertial: {mass: 81.3"),
    # u written again in another order: the second one reordered u silently
    ("actuated: [q1, q12, q22, q4]", "\nactuated: [q4, q22, q12, q1]", "actuated", "actuated:"),
    # a flow mapping with the key twice on one line
    ("limits: {lower: 0.0, upper: 0.35", ", upper: 0.3", "upper",
     "limits: {lower: 0.0, upper: 0.35"),
])
def test_a_key_written_twice_is_refused_naming_it_and_both_lines(tmp_path, old, added, key,
                                                                  first_at):
    """PyYAML's safe_load keeps the last of two equal keys (checked here: the oracle of what
    would have been read); the description reader refuses the file, naming the key and the
    lines of both."""
    text = forging_yaml_path().read_text()
    assert text.count(old) == 1 and text.count(first_at) == 1
    bad = tmp_path / "twice.yaml"
    bad.write_text(text.replace(old, old + added))
    assert yaml.safe_load(bad.read_text()) != yaml.safe_load(text)  # silently another arm
    first = text[:text.index(first_at)].count("\n") + 1
    second = text[:text.index(old) + len(old)].count("\n") + 1 + added.count("\n")
    with pytest.raises(SpecError, match=rf"line {second} in .*twice.yaml: got '{key}'; expected "
                       rf"each key once in a mapping \('{key}' is also on line {first};"):
        load_spec(bad)


@pytest.mark.hostile
def test_a_merged_key_written_again_is_yamls_override_not_a_duplicate():
    """``<<: *anchor`` then the same key: YAML's documented override, read as PyYAML does."""
    text = "a: &x {m: 1, n: 2}\nb:\n  <<: *x\n  m: 3\n"
    assert hybrid_pin.spec.io.load_yaml_bounded(text, "t") == yaml.safe_load(text)
