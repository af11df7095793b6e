"""Tests of hybrid_pin.description.urdf_loops: the strict reader of the loop records.

Oracles: the spec the URDF was generated from, line numbers found by searching the URDF text in
the test; bounded reads (a FIFO, /dev/zero, a file over the limit) within the hostile budget."""

from __future__ import annotations

import copy
import os
import re
from pathlib import Path

import pytest
from _arms import forging_yaml_path
from _budget import hostile_budget
from _cli import run_cli_err
from _descriptions import FOUR_BAR, HP, edit_urdf_file, edit_urdf_text, spec_of_case
from lxml import etree

import hybrid_pin
from hybrid_pin import InputLimitError, SpecError, UrdfLoopError
from hybrid_pin.description.urdf_loops import MAX_URDF_BODIES, MAX_URDF_BYTES, read_loop_records

EXIT_BAD_INPUT = 2


@pytest.mark.hostile
def test_fifo_urdf_is_refused_without_blocking(tmp_path, capsys):
    """A FIFO named .urdf (no writer) is refused at once by load, check and export-mjcf."""
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    with hostile_budget():
        with pytest.raises(SpecError, match=r"URDF.*robot\.urdf.*pipe \(FIFO\)"):
            hybrid_pin.load(fifo)
        with pytest.raises(SpecError, match="pipe"):
            read_loop_records(fifo)
        for argv in (["check", str(fifo)],
                     ["export-mjcf", str(fifo), "-o", str(tmp_path / "x.xml"), "--no-check"]):
            status, err = run_cli_err(argv, capsys)
            assert status == EXIT_BAD_INPUT, err
            assert "SpecError" in err and "pipe" in err
    assert not (tmp_path / "x.xml").exists()


@pytest.mark.hostile
def test_dev_zero_urdf_is_refused_within_the_budget(tmp_path, capsys):
    """A .urdf symlinked to /dev/zero is refused (a device) within 500 MB and 5 s; before,
    the whole-file read grew to GBs and ended in MemoryError (exit 3)."""
    link = tmp_path / "zero.urdf"
    link.symlink_to("/dev/zero")
    with hostile_budget():
        with pytest.raises(SpecError, match="a device"):
            hybrid_pin.load(link)
        for argv in (["check", str(link)],
                     ["export-mjcf", str(link), "-o", str(tmp_path / "z.xml"), "--no-check"]):
            status, err = run_cli_err(argv, capsys)
            assert status == EXIT_BAD_INPUT, err
            assert "a device" in err


@pytest.mark.hostile
def test_oversized_urdf_keeps_its_limit(tmp_path):
    """The 20 MB limit of a URDF is kept (InputLimitError naming it)."""
    path = tmp_path / "big.urdf"
    with path.open("wb") as fh:
        fh.truncate(MAX_URDF_BYTES + 1)
    with hostile_budget(), pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BYTES}"):
        hybrid_pin.load(path)


@pytest.mark.hostile
def test_bom_urdf_is_read(tmp_path):
    """A UTF-8 byte-order mark before the XML declaration is dropped."""
    path = tmp_path / "bom.urdf"
    path.write_bytes(b"\xef\xbb\xbf" + FOUR_BAR.read_bytes())
    assert hybrid_pin.load(path).u_names == ("joint1",)


@pytest.mark.hostile
def test_mimic_is_refused_naming_the_joint(tmp_path):
    """<mimic> made the joint a free dependent joint silently; now UrdfLoopError names it."""
    def add_mimic(root):
        joint = root.find("joint[@name='joint3']")
        etree.SubElement(joint, "mimic", joint="joint1", multiplier="1", offset="0")

    path = edit_urdf_file(FOUR_BAR, add_mimic, tmp_path / "mimic.urdf")
    with pytest.raises(UrdfLoopError, match=r"<mimic>.*joint 'joint3'.*<mimic joint='joint1'>"):
        hybrid_pin.load(path)


def _line_of(text: str, needle: str) -> int:
    """1-based number of the only line containing ``needle``."""
    hits = [i for i, ln in enumerate(text.splitlines(), start=1) if needle in ln]
    assert len(hits) == 1, (needle, hits)
    return hits[0]


def _write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("case", ["A", "B", "A_cylinder", "mixed", "forging", "mixed_6d"])
def test_read_loop_records_returns_the_loops(case, tmp_path):
    """Every loop of the spec is read back with its type, closure, mode, members and line."""
    spec = spec_of_case(case)
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "x.urdf")
    text = urdf.read_text(encoding="utf-8")
    rec = read_loop_records(urdf)
    assert rec.name == spec.name
    assert rec.actuated == spec.actuated
    assert rec.end_effector == spec.end_effector.name
    assert {lk.name: lk.role for lk in spec.links}.items() <= rec.roles.items()
    by_loop = {r.loop: r for r in rec.loops}
    assert len(rec.loops) == len(spec.loops)
    assert set(by_loop) == {lp.name for lp in spec.loops}
    for lp in spec.loops:
        r = by_loop[lp.name]
        assert (r.loop_type, r.closure, r.assembly_mode) == (lp.type, lp.closure.kind,
                                                            lp.assembly_mode)
        assert (r.base, r.link, r.lk1, r.lk2) == (lp.base, lp.link, lp.lk1.name, lp.lk2.name)
        assert r.cut_joint == lp.closure.joint
        assert r.predecessor == lp.predecessor
        assert r.axis == lp.closure.axis
        if lp.closure.kind == "point":
            assert r.cut == lp.closure.joint
            assert r.successor == lp.successor
            assert r.pred_origin == lp.closure.in_predecessor
            assert r.succ_origin == lp.closure.in_successor
        assert r.line == _line_of(text, f'hp:loop="{lp.name}"')


def test_read_loop_records_from_text_equals_from_file(forging_urdf):
    """Passing the text gives the same records as reading the file."""
    text = forging_urdf.read_text(encoding="utf-8")
    assert read_loop_records(forging_urdf, text) == read_loop_records(forging_urdf)


def _lines(text: str) -> list[str]:
    return text.splitlines(keepends=True)


def _edit(text: str, anchor: str, old: str, new: str, after: str | None = None):
    """Replace ``old`` by ``new`` on the line holding ``anchor`` (or, with ``after``, on the
    first line after it that holds ``after``); return (text, 1-based line edited)."""
    lines = _lines(text)
    k = _line_of(text, anchor) - 1
    if after is not None:
        k = next(i for i in range(k + 1, len(lines)) if after in lines[i])
    assert old in lines[k], (old, lines[k])
    lines[k] = lines[k].replace(old, new, 1)
    return "".join(lines), k + 1


def _insert(text: str, anchor: str, new_line: str, after: str | None = None):
    """Insert ``new_line`` below the line holding ``anchor`` (or below the first line after it
    that holds ``after``); return (text, 1-based line of the inserted line)."""
    lines = _lines(text)
    k = _line_of(text, anchor) - 1
    if after is not None:
        k = next(i for i in range(k + 1, len(lines)) if after in lines[i])
    lines.insert(k + 1, new_line + "\n")
    return "".join(lines), k + 2


BAD_RECORDS = [
    # (id, edit -> (text, expected line), regex the message must also contain)
    ("misspelled_loop_attr",
     lambda t: _edit(t, 'hp:loop="theta3"', "hp:loop_type=", "hp:loop_typ="), r"hp:loop_typ\b"),
    ("misspelled_role_attr",
     lambda t: _edit(t, 'name="l31"', "hp:role=", "hp:rol="), r"hp:rol\b"),
    ("hp_attr_on_joint",
     lambda t: _edit(t, '<joint independent="true" name="q4"', "<joint ",
                     '<joint hp:role="main" '), r"hp:role"),
    ("unknown_role_value",
     lambda t: _edit(t, '<link hp:role="loop" name="l41">', 'hp:role="loop"', 'hp:role="lop"'),
     r"'lop'"),
    ("unknown_loop_type_value",
     lambda t: _edit(t, 'hp:loop="theta2"', 'hp:loop_type="A"', 'hp:loop_type="E"'),
     r"hp:loop_type='E'"),
    ("bad_assembly_mode",
     lambda t: _edit(t, 'hp:loop="theta4"', 'hp:assembly_mode="1"', 'hp:assembly_mode="0"'),
     r"hp:assembly_mode='0'"),
    ("unknown_hp_element",
     lambda t: _insert(t, "<hp:actuated>", '    <hp:jiont name="q9"/>'), r"hp:jiont"),
    ("unknown_hp_element_top",
     lambda t: _insert(t, 'hp:loop="theta4"', '  <hp:comment text="x"/>', after="</loop>"),
     r"hp:comment"),
    ("unknown_loop_child",
     lambda t: _insert(t, 'hp:loop="theta1"', '    <axle xyz="0 -1 0"/>'), r"<axle>"),
    ("duplicate_loop_child",
     lambda t: _insert(t, 'hp:loop="theta3"', '    <axis xyz="0 -1 0"/>', after="<axis"),
     r"<axis>: appears twice"),
    ("bad_origin_numbers",
     lambda t: _edit(t, 'hp:loop="theta2"', 'xyz="0.0 0.0 0.0"', 'xyz="0.0 0.0"',
                     after="<origin"), r"expected 3 numbers"),
    ("unknown_origin_attr",
     lambda t: _edit(t, 'hp:loop="theta2"', "<origin ", '<origin xzy="1 2 3" ', after="<origin"),
     r"unknown attribute 'xzy'"),
    ("malformed_xml",
     lambda t: _insert(t, '<link hp:role="loop" name="l21">', '  <oops name="x" <'),
     r"malformed XML"),
]


@pytest.mark.parametrize(("label", "edit", "message"), BAD_RECORDS,
                         ids=[b[0] for b in BAD_RECORDS])
def test_bad_record_raises_with_line_number(label, edit, message, forging_urdf, tmp_path):
    """Each bad record raises UrdfLoopError naming the file, the right line and the item."""
    text, line = edit(forging_urdf.read_text(encoding="utf-8"))
    path = _write(tmp_path / f"{label}.urdf", text)
    with pytest.raises(UrdfLoopError, match=re.escape(f"{path}:{line}:")) as info:
        read_loop_records(path)
    assert info.value.line == line
    assert info.value.path == str(path)
    assert re.search(message, str(info.value)), str(info.value)


def test_missing_loop_child_names_the_loop(forging_urdf, tmp_path):
    """A <loop> without <axis> raises at the loop's line, naming the cut and the element."""
    text = forging_urdf.read_text(encoding="utf-8")
    lines = text.splitlines(keepends=True)
    start = _line_of(text, 'hp:loop="theta4"')
    k = next(i for i in range(start, len(lines)) if "<axis" in lines[i])
    path = _write(tmp_path / "no_axis.urdf", "".join(lines[:k] + lines[k + 1:]))
    with pytest.raises(UrdfLoopError, match=rf"{re.escape(str(path))}:{start}:.*'m4'.*<axis>"):
        read_loop_records(path)


def test_truncated_urdf_raises(forging_urdf, tmp_path):
    """A truncated file is malformed XML: UrdfLoopError, not an lxml error."""
    text = forging_urdf.read_text(encoding="utf-8")
    path = _write(tmp_path / "truncated.urdf", text[: len(text) // 2])
    with pytest.raises(UrdfLoopError, match=r"truncated\.urdf:\d+: <robot>: malformed XML"):
        read_loop_records(path)


def test_load_of_bad_urdf_raises_urdf_loop_error(forging_urdf, tmp_path):
    """hybrid_pin.load goes through the strict reader."""
    text, line = _edit(forging_urdf.read_text(encoding="utf-8"), 'hp:loop="theta4"',
                       "hp:closure=", "hp:clossure=")
    path = _write(tmp_path / "bad.urdf", text)
    with pytest.raises(UrdfLoopError, match=rf"bad\.urdf:{line}:.*hp:clossure"):
        hybrid_pin.load(path)


def test_non_robot_root_raises(tmp_path):
    """A document whose root is not <robot> is refused."""
    path = _write(tmp_path / "sdf.urdf", '<?xml version="1.0"?>\n<sdf version="1.9"/>\n')
    with pytest.raises(UrdfLoopError, match=r"sdf\.urdf:2: <sdf>"):
        read_loop_records(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item6_non_utf8_urdf(arm_urdf_text, tmp_path):
    """Bytes that are not UTF-8 raise UrdfLoopError naming the file and the offset."""
    data = arm_urdf_text.encode("utf-8").replace(b"<robot", b"<!-- \xff\xfe -->\n<robot", 1)
    path = tmp_path / "latin.urdf"
    path.write_bytes(data)
    with pytest.raises(UrdfLoopError, match=r"latin\.urdf:\d+: <robot>: not UTF-8"):
        read_loop_records(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item6_too_many_links(arm_urdf_text, tmp_path):
    """More <link> elements than MAX_URDF_BODIES raise InputLimitError stating the limit."""
    extra = "".join(f'<link name="extra{i}"/>' for i in range(MAX_URDF_BODIES + 1))
    path = tmp_path / "many.urdf"
    path.write_text(arm_urdf_text.replace("</robot>", extra + "</robot>"), encoding="utf-8")
    with pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BODIES} links"):
        hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item6_file_size_is_bounded(tmp_path):
    """A URDF larger than MAX_URDF_BYTES is refused before it is read."""
    path = tmp_path / "huge.urdf"
    with path.open("wb") as fh:
        fh.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BYTES} bytes"):
        read_loop_records(path)


def _duplicate_actuated(root: etree._Element) -> None:
    act = root.find(f"{HP}actuated")
    act.append(copy.deepcopy(act[0]))


def _actuated_also_dependent(root: etree._Element) -> None:
    root.find(f"{HP}dependent").append(copy.deepcopy(root.find(f"{HP}actuated")[0]))


def _cut_to_itself(root: etree._Element) -> None:
    loop = root.find("loop")
    loop.find("successor").set("link", loop.find("predecessor").get("link"))


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "edit", "message"), [
    ("joint listed twice", _duplicate_actuated, r"<hp:joint>: joint 'q1' is listed twice"),
    ("u and z at once", _actuated_also_dependent, r"<hp:dependent>: joint 'q1' is listed in "
                                                  r"hp:actuated too"),
    ("predecessor is successor", _cut_to_itself, r"<successor>: .*same link"),
])
def test_records_that_once_hung_the_assembly(label, edit, message, arm_urdf_text, tmp_path):
    """Records that sent the assembly into minutes of search are refused at reading."""
    path = edit_urdf_text(arm_urdf_text, edit, tmp_path / "records.urdf")
    with pytest.raises(UrdfLoopError, match=message):
        hybrid_pin.load(path)


def test_yourdfpy_round_trip_says_the_loop_records_are_lost(tmp_path):
    """yourdfpy drops <loop> and hp:*: loading its output names the lost records."""
    yourdfpy = pytest.importorskip("yourdfpy")
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.load_spec(forging_yaml_path()),
                                    tmp_path / "f.urdf")
    out = tmp_path / "round_trip.urdf"
    yourdfpy.URDF.load(str(urdf), load_meshes=False, build_scene_graph=False).write_xml_file(
        str(out))
    with pytest.raises(UrdfLoopError, match="this URDF lost its loop records"):
        hybrid_pin.load(out)


def test_hp_role_without_loops_says_the_loop_records_are_lost(tmp_path):
    """Links with hp:role but no <loop>: the same message."""
    text = ('<robot name="r" xmlns:hp="https://hybrid-pin.github.io/ns/hybrid-arm/1">'
            '<link name="a" hp:role="main"/></robot>')
    with pytest.raises(UrdfLoopError, match="lost its loop records"):
        read_loop_records(tmp_path / "r.urdf", text)


def test_serial_arm_without_loops_is_not_lost(tmp_path):
    """A generated arm with no loop (hp:actuated, no <loop>) loads: nothing was lost."""
    spec = hybrid_pin.spec_from_dict(hybrid_pin.examples.serial_arm(3))
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "s.urdf")
    assert hybrid_pin.load(urdf).loops == ()


@pytest.mark.hostile
def test_joint_damping_and_friction_are_warned_about_not_dropped_silently(tmp_path, caplog):
    """A CAD exporter writes ``<dynamics damping friction>``; no dynamics of hybrid_pin (nor
    Pinocchio's rnea/aba) uses them, so the load logs a warning naming the joint, its line and
    the values; a zero damping is no warning. Before, both were dropped without a word."""
    def edit(root):
        joints = root.findall("joint")
        etree.SubElement(joints[0], "dynamics", damping="0.5", friction="0.1")
        etree.SubElement(joints[1], "dynamics", damping="0.0")

    path = edit_urdf_file(FOUR_BAR, edit, tmp_path / "damped.urdf")
    first = etree.parse(str(path)).getroot().findall("joint")[0].get("name")
    with caplog.at_level("WARNING", logger="hybrid_pin.description.urdf_loops"):
        read_loop_records(path)
    warned = [r.getMessage() for r in caplog.records if "is not modelled" in r.getMessage()]
    assert len(warned) == 1
    assert re.search(rf"damped\.urdf:\d+: joint '{first}': <dynamics damping='0.5' "
                     r"friction='0.1'> is not modelled: .*frictionless", warned[0])
