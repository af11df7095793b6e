"""Tests of hybrid_pin.description.urdf_checks: the elements of an untrusted URDF.

Inertials checked as the YAML path checks them (the same error type and field), axes, origins,
limits, names and meshes, each refused naming the element and its line."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import pinocchio as pin
import pytest
from _arms import EXAMPLE_BUILDERS
from _cli import run_cli_err
from _descriptions import (
    FOUR_BAR,
    GRBDA_LOOP,
    HP,
    edit_urdf_file,
    edit_urdf_text,
    example_arm,
    mutated_forging_urdf,
    strict_parse,
    write_stl,
)
from lxml import etree

import hybrid_pin
from hybrid_pin import InertiaError, SpecError, UrdfLoopError
from hybrid_pin.description.urdf_loops import read_loop_records


def _rename_element(text: str, element: str, old: str, new: str) -> str:
    """``text`` with the name of the ``<element name="old">`` start tag set to ``new`` (raw:
    a tab stays a tab in the file, for XML attribute normalisation to act on)."""
    pattern = re.compile(rf'(<{element}\b[^>]*\bname=")({re.escape(old)})(")')
    out, n = pattern.subn(lambda m: m.group(1) + new + m.group(3), text, count=1)
    assert n == 1, (element, old)
    return out


def _set(xpath: str, **attrs: str) -> Callable[[etree._Element], None]:
    def edit(root: etree._Element) -> None:
        (el,) = root.xpath(xpath, namespaces={"hp": HP[1:-1]})
        for key, value in attrs.items():
            el.set(key, value)
    return edit


def _l2(tag: str) -> str:
    return f"link[@name='l2']/inertial/{tag}"


# (label, URDF edit, YAML inertial of l2 with the same defect)
BAD_INERTIALS = [
    ("ixx nan", _set(_l2("inertia"), ixx="nan"), {"mass": 4.0, "inertia": {
        "ixx": float("nan"), "iyy": 0.08, "izz": 0.08}}),
    ("ixx inf", _set(_l2("inertia"), ixx="inf"), {"mass": 4.0, "inertia": {
        "ixx": float("inf"), "iyy": 0.08, "izz": 0.08}}),
    ("mass nan", _set(_l2("mass"), value="nan"), {"mass": float("nan"), "inertia": {
        "ixx": 0.002, "iyy": 0.08, "izz": 0.08}}),
    ("mass negative", _set(_l2("mass"), value="-1"), {"mass": -1.0, "inertia": {
        "ixx": 0.002, "iyy": 0.08, "izz": 0.08}}),
    ("mass zero", _set(_l2("mass"), value="0"), {"mass": 0.0, "inertia": {
        "ixx": 0.002, "iyy": 0.08, "izz": 0.08}}),
    ("ixx negative", _set(_l2("inertia"), ixx="-5"), {"mass": 4.0, "inertia": {
        "ixx": -5.0, "iyy": 0.08, "izz": 0.08}}),
    ("not positive definite", _set(_l2("inertia"), ixx="1", iyy="1", izz="1", ixy="2"),
     {"mass": 4.0, "inertia": {"ixx": 1.0, "iyy": 1.0, "izz": 1.0, "ixy": 2.0}}),
    ("triangle inequality", _set(_l2("inertia"), ixx="10", iyy="1", izz="1", ixy="0",
                                 ixz="0", iyz="0"),
     {"mass": 4.0, "inertia": {"ixx": 10.0, "iyy": 1.0, "izz": 1.0}}),
]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "edit", "yaml_inertial"), BAD_INERTIALS,
                         ids=[b[0] for b in BAD_INERTIALS])
def test_item6_urdf_inertials_checked_as_in_yaml(label, edit, yaml_inertial, arm_urdf_text,
                                                 tmp_path):
    """The URDF path raises the YAML path's error type for the same defect, naming
    ``links[l2].inertial`` and the part (mass or inertia) the YAML path names."""
    d = example_arm("A")
    d["main_links"][1]["inertial"] = {"com": [0.25, 0, 0], **yaml_inertial}
    with pytest.raises(SpecError) as yaml_err:
        hybrid_pin.spec_from_dict(d)
    path = edit_urdf_text(arm_urdf_text, edit, tmp_path / "bad.urdf")
    with pytest.raises(InertiaError, match=r"links\[l2\]\.inertial") as urdf_err:
        hybrid_pin.load(path)
    assert isinstance(urdf_err.value, type(yaml_err.value))  # InertiaError is a SpecError
    part = yaml_err.value.field.split(".inertial.", 1)[1]  # mass, inertia or inertia.ixx
    assert urdf_err.value.field == f"links[l2].inertial.{part}", yaml_err.value.field
    assert str(path) in str(urdf_err.value)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item6_missing_mass_is_refused(arm_urdf_text, tmp_path):
    """An <inertial> without <mass> is refused (the YAML path requires a mass)."""
    def drop(root: etree._Element) -> None:
        (mass,) = root.xpath(_l2("mass"))
        mass.getparent().remove(mass)
    path = edit_urdf_text(arm_urdf_text, drop, tmp_path / "nomass.urdf")
    with pytest.raises(InertiaError, match=r"links\[l2\]\.inertial\.mass"):
        hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("where", "value"), [
    ("loop", "0 0 0"), ("loop", "nan 0 0"), ("loop", "1e308 0 -1"),
    ("joint", "0 0 0"), ("joint", "0 nan 1"), ("joint", "0 0 1e308"),
])
def test_item6_bad_axis_names_element_and_line(where, value, arm_urdf_text, tmp_path):
    """A zero, NaN or huge axis raises UrdfLoopError at the <axis> element's line."""
    xpath = "loop/axis" if where == "loop" else "joint[@name='q2']/axis"
    path = edit_urdf_text(arm_urdf_text, _set(xpath, xyz=value), tmp_path / "axis.urdf")
    line = strict_parse(path).xpath(xpath)[0].sourceline  # the line in the written file
    with pytest.raises(UrdfLoopError, match=rf"axis\.urdf:{line}: <axis>: xyz=") as info:
        hybrid_pin.load(path)
    assert info.value.line == line


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("value", ["nan 0 0", "0 inf 0", "1e308 0 0"])
def test_item6_bad_origin_names_element(value, arm_urdf_text, tmp_path):
    """A NaN, infinite or huge origin of a joint or a loop side raises UrdfLoopError."""
    for xpath in ("joint[@name='q2']/origin", "loop/predecessor/origin"):
        path = edit_urdf_text(arm_urdf_text, _set(xpath, xyz=value), tmp_path / "origin.urdf")
        with pytest.raises(UrdfLoopError, match=r"<origin>: xyz="):
            hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("char", ["\t", "\n", "\r", " "])
@pytest.mark.parametrize("element", ["joint", "link"])
def test_item7_urdf_name_with_whitespace(char, element, arm_urdf_text, tmp_path):
    """A name that XML attribute normalisation would rewrite raises UrdfLoopError naming the
    element (it would otherwise turn "q\\t2" into "q 2")."""
    old = "q2" if element == "joint" else "l3"
    text = _rename_element(arm_urdf_text, element, old, f"{old[0]}{char}{old[1:]}")
    path = tmp_path / "ws.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UrdfLoopError, match=rf"ws\.urdf:\d+: <{element}>: {element} name"):
        hybrid_pin.load(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "element", "old", "new"), [
    ("joint named like a link", "joint", "q2", "l1"),
    ("two links of one name", "link", "l3", "l2"),
    ("129 characters", "joint", "q2", "q" * 129),
])
def test_item7_urdf_names_unique_and_bounded(label, element, old, new, arm_urdf_text,
                                             tmp_path):
    """Names are unique across links, joints and loops and at most 128 characters."""
    text = _rename_element(arm_urdf_text, element, old, new)
    path = tmp_path / "names.urdf"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(UrdfLoopError, match=rf"names\.urdf:\d+: <{element}>"):
        read_loop_records(path)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("xyz", ["0 0 0", "nan 0 0", "1e308 0 0"], ids=["zero", "nan", "huge"])
def test_bad_loop_axis_in_urdf_is_typed(tmp_path, xyz) -> None:
    path = mutated_forging_urdf(tmp_path, '<axis xyz="0.0 -1.0 0.0"/>\n  </loop>',
                                f'<axis xyz="{xyz}"/>\n  </loop>')
    with pytest.raises(UrdfLoopError, match="axis"):
        hybrid_pin.load(path)


EXIT_BAD_INPUT = 2


def _spec_urdf(tmp_path: Path, case: str = "A") -> Path:
    spec = hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS[case]())
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    return urdf


@pytest.mark.hostile
def test_lower_above_upper_is_refused(tmp_path):
    """A <limit> with lower > upper (YAML refuses it) raises UrdfLoopError naming the joint."""
    urdf = _spec_urdf(tmp_path)
    root = etree.parse(str(urdf)).getroot()
    joint = next(j for j in root.findall("joint")
                 if j.get("type") == "revolute" and j.find("limit") is not None)
    name = joint.get("name")

    def swap(root):
        lim = root.find(f"joint[@name='{name}']/limit")
        lim.set("lower", "1.0")
        lim.set("upper", "-1.0")

    path = edit_urdf_file(urdf, swap, tmp_path / "swapped.urdf")
    with pytest.raises(UrdfLoopError, match=rf"<limit>: joint '{name}': lower=1 > upper=-1"):
        hybrid_pin.load(path)


def _with_mesh(filename: str, dest: Path) -> Path:
    def add(root):
        link = root.find("link[@name='link2']")
        visual = etree.SubElement(link, "visual")
        etree.SubElement(etree.SubElement(visual, "geometry"), "mesh", filename=filename)

    return edit_urdf_file(FOUR_BAR, add, dest)


@pytest.mark.hostile
@pytest.mark.parametrize("kind", ["absolute", "file_uri", "dotdot", "symlink", "http"])
def test_mesh_outside_the_folder_is_refused(kind, tmp_path, capsys):
    """A mesh at an absolute path, a file:// URI outside the URDF's folder, '..' above it, a
    symlink out of it or another scheme is refused at load (and so never embedded into a
    view --html page); view exits 2."""
    outside = write_stl(tmp_path / "secret" / "private.stl")
    folder = tmp_path / "robot"
    folder.mkdir()
    filename = {"absolute": str(outside), "file_uri": outside.as_uri(),
                "dotdot": "../secret/private.stl", "symlink": "meshes/link.stl",
                "http": "http://example.com/a.stl"}[kind]
    if kind == "symlink":
        (folder / "meshes").mkdir()
        (folder / "meshes" / "link.stl").symlink_to(outside)
    path = _with_mesh(filename, folder / "robot.urdf")
    with pytest.raises(UrdfLoopError, match=r"<mesh>: link 'link2': mesh filename=.*refused"):
        hybrid_pin.load(path)
    page = folder / "page.html"
    status, err = run_cli_err(["view", str(path), "--html", str(page),
                               "--assembly-mode", f"{GRBDA_LOOP}=1"], capsys)
    assert status == EXIT_BAD_INPUT, err
    assert "UrdfLoopError" in err and not page.exists()


@pytest.mark.hostile
@pytest.mark.parametrize("kind", ["relative", "absolute_inside", "file_uri_inside", "package"])
def test_mesh_inside_the_folder_is_accepted(kind, tmp_path):
    """package:// URIs and paths inside the URDF's folder (also absolute or file://) load."""
    folder = tmp_path / "robot"
    inside = write_stl(folder / "meshes" / "a.stl")
    filename = {"relative": "meshes/a.stl", "absolute_inside": str(inside),
                "file_uri_inside": inside.as_uri(), "package": "package://pkg/meshes/a.stl"}[kind]
    robot = hybrid_pin.load(_with_mesh(filename, folder / "robot.urdf"))
    assert robot.u_names == ("joint1",)


@pytest.mark.hostile
@pytest.mark.parametrize("jtype", ["revolute", "prismatic"])
def test_a_bounded_joint_without_limit_is_named(tmp_path, jtype):
    """urdfdom (so Pinocchio) refuses a revolute or prismatic joint without ``<limit>`` with
    "The XML stream does not contain a valid URDF model" and an stderr line of its own; the
    reader now names the joint, its line and the element to write (oracle: the URDF spec's
    rule, urdfdom's own refusal of the same file)."""
    text = f"""<robot name="r">
  <link name="a"/>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j.1" type="{jtype}"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/></joint>
</robot>
"""
    with pytest.raises(ValueError):
        pin.buildModelFromXML(text)  # the oracle refuses it too
    path = tmp_path / "nolimit.urdf"
    path.write_text(text)
    with pytest.raises(UrdfLoopError, match=rf"nolimit\.urdf:5: <joint>: joint 'j\.1': "
                                            rf"type='{jtype}' has no <limit>; expected <limit"):
        read_loop_records(path)


@pytest.mark.hostile
@pytest.mark.parametrize(("edit", "match"), [
    ('<parent link="a"/>', r"nolinks\.urdf:5: <joint>: joint 'j\.1' has no <parent "
                           r'link="\.\.\."/>; expected the name of its parent link'),
    ('<limit lower="0" upper="1"/>', r"<limit>: joint 'j\.1': <limit> has no effort and no "
                                     r"velocity; expected effort \[N m or N\]"),
])
def test_a_joint_without_its_parent_or_limit_numbers_is_named(tmp_path, edit, match):
    """A joint with no ``<parent>`` was refused as "loop ...: predecessor and successor share
    no ancestor"; a ``<limit>`` without effort and velocity by urdfdom with no line. Oracle:
    urdfdom (Pinocchio's parser) refuses both files too."""
    full = '<parent link="a"/><child link="b"/><limit lower="0" upper="1" effort="1" velocity="1"/>'
    body = full.replace(edit, "") if edit.startswith("<parent") else \
        full.replace('<limit lower="0" upper="1" effort="1" velocity="1"/>', edit)
    text = f"""<robot name="r">
  <link name="a"/>
  <link name="b"><inertial><mass value="1"/>
    <inertia ixx="1" iyy="1" izz="1" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j.1" type="revolute">{body}<axis xyz="0 0 1"/></joint>
</robot>
"""
    with pytest.raises(ValueError):
        pin.buildModelFromXML(text)
    path = tmp_path / "nolinks.urdf"
    path.write_text(text)
    with pytest.raises(UrdfLoopError, match=match):
        read_loop_records(path)
