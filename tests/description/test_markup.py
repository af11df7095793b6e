"""Tests of hybrid_pin.description.markup: user strings in xacro and XML text.

Names, mesh file names and comments reach the generated files literally (escaped, never
evaluated: no code run, no file read, no variable expanded); meshes outside the description's
folder are refused. Oracles: the strings themselves, checked in the written files, and an XML
parser of the test's own (lxml, strict)."""

from __future__ import annotations

import copy
import os
import re

import pytest
from _descriptions import HP, example_arm, renamed, strict_parse

import hybrid_pin
from hybrid_pin import SpecError, examples

HOSTILE_MESHES = [
    "${xacro.load_yaml('/etc/hostname')}",
    "$(env HOME)",
    "${'A'*10000000}",
    "meshes/$${x}/$(find pkg)",
]


def _with_meshes(d: dict, mesh: str) -> dict:
    """Every main link and loop member of ``d`` drawn by the mesh ``mesh`` (and a box)."""
    d = copy.deepcopy(d)
    for lk in d["main_links"]:
        lk["visual"] = [{"shape": "mesh", "mesh": mesh}]
    for lp in d.get("loops", []):
        for member in ("lk1", "lk2"):
            lp[member]["visual"] = [{"shape": "box", "size": [0.1, 0.1, 0.1]},
                                    {"shape": "mesh", "mesh": mesh}]
    return d


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("case", ["A", "D", "A_cylinder", "mixed_6d"])
@pytest.mark.parametrize("mesh", HOSTILE_MESHES)
def test_item2_mesh_names_are_not_evaluated(tmp_path, case, mesh):
    """Through every macro (main link, loop, cylinder, 6d split body) the URDF holds each mesh
    file name literally: nothing is read, no environment variable expanded, no 10 MB text."""
    spec = hybrid_pin.spec_from_dict(_with_meshes(example_arm(case), mesh))
    urdf, inst = hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    strict_parse(inst)
    root = strict_parse(urdf)
    per_link = {lk.get("name"): [m.get("filename") for m in lk.iter("mesh")]
                for lk in root.findall("link")}
    for lk in spec.links:
        assert per_link[lk.name] == [mesh], (lk.name, per_link[lk.name])
    assert urdf.stat().st_size < 1_000_000
    home = os.environ.get("HOME")
    if home and home != "/" and "HOME" in mesh:
        assert f'"{home}"' not in urdf.read_text(encoding="utf-8")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("mesh", ["/etc/passwd", "../secret.stl", "a/../../x.stl",
                                  "file:///etc/passwd", "http://example.com/x.stl",
                                  "package://../x.stl", "package://p/../../x.stl",
                                  "C:\\meshes\\x.stl", "meshes/..", "package://p"])
def test_item2_mesh_outside_the_folder_is_refused(tmp_path, mesh):
    """A mesh file name that leaves the description's folder raises SpecError naming it."""
    d = example_arm("A")
    d["main_links"][1]["visual"] = [{"shape": "mesh", "mesh": mesh}]
    spec = hybrid_pin.spec_from_dict(d)
    with pytest.raises(SpecError, match=r"links\[l2\]\.visual\[0\]\.mesh") as info:
        hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    assert info.value.value == mesh
    assert not list(tmp_path.iterdir())


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("mesh", ["meshes/l2.stl", "package://arm_description/meshes/l2.dae",
                                  "meshes/../l2.stl", "./l2.obj"])
def test_item2_mesh_inside_the_folder_is_kept(tmp_path, mesh):
    """Relative paths inside the folder and package:// URIs are written unchanged."""
    d = example_arm("A")
    d["main_links"][1]["visual"] = [{"shape": "mesh", "mesh": mesh}]
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")
    assert [m.get("filename") for m in strict_parse(urdf).iter("mesh")] == [mesh]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item2_dollar_runs_xacro_cannot_write_are_refused(tmp_path):
    """``$$`` before anything but a brace has no xacro spelling: SpecError naming the link."""
    d = renamed(example_arm("A"), "l2", "l$$2")
    with pytest.raises(SpecError, match=r"links\[l\$\$2\]\.name"):
        hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("case", ["A", "A_cylinder"])
def test_item7_joint_names_are_not_rewritten(case, tmp_path):
    """Joint names that contain the generator's own attribute text come back unchanged."""
    names = {"qk1": "xq1_joint=y", "qk2": "q2_joint=q2"}
    d = example_arm(case)
    for old, new in names.items():
        d = renamed(d, old, new)
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")
    joints = {el.get("name") for el in strict_parse(urdf).findall("joint")}
    assert set(names.values()) <= joints, joints
    robot = hybrid_pin.load(urdf)
    assert set(names.values()) <= set(robot.model.names)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item7_double_hyphen_in_file_and_robot_names(tmp_path):
    """``--`` (and a trailing ``-``) in the output file, the robot and a link stay out of
    the XML comments: both files parse strictly and the URDF loads."""
    d = renamed(example_arm("A"), "l2", "l--2-")
    d["name"] = "arm--x-"
    spec = hybrid_pin.spec_from_dict(d)
    urdf, inst = hybrid_pin.write_urdf(spec, tmp_path / "a--b.urdf", source_name="in--put-")
    for path in (urdf, inst):
        strict_parse(path)
        for comment in re.findall(r"<!--(.*?)-->", path.read_text(encoding="utf-8"), re.S):
            assert "--" not in comment and not comment.endswith("-"), comment
    robot = hybrid_pin.load(urdf)
    assert "l--2-" in set(robot.model.names) | {f.name for f in robot.model.frames}
    assert strict_parse(urdf).get("name") == "arm--x-"


#: names that xacro would evaluate ($...) or that XML must escape
NASTY = {
    "arm": "arm$(env)'x",  # names allow no whitespace: $(env HOME) becomes $(env)
    "link": 'a${1+1}<&"b',
    "joint": "j$(env)'q",
    "actuated_joint": "u${2*3}&",
    "loop": "lp${1+1}&<",
    "member": "k'1$${x}",
    "cut": 'cut"<${2*3}',
    "tool": "tool$(arg)",
}


def _nasty_description() -> dict:
    d = examples.single_loop_arm("A")
    d["name"] = NASTY["arm"]
    d["main_links"][1]["name"] = NASTY["link"]
    d["main_links"][1]["joint"]["name"] = NASTY["joint"]
    lp = d["loops"][0]
    lp["name"] = NASTY["loop"]
    lp["link"] = NASTY["link"]
    lp["lk1"]["name"] = NASTY["member"]
    lp["lk1"]["joint"]["name"] = NASTY["actuated_joint"]
    lp["closure"]["joint"] = NASTY["cut"]
    d["actuated"] = ["q1", NASTY["actuated_joint"], "q3"]
    d["end_effector"]["name"] = NASTY["tool"]
    return d


def test_names_are_escaped_not_evaluated(tmp_path):
    """Names with ${..}, $(..), quotes, < and & come out literally in valid XML files."""
    spec = hybrid_pin.spec_from_dict(_nasty_description())
    urdf, inst = hybrid_pin.write_urdf(spec, tmp_path / "nasty.urdf")
    strict_parse(inst)  # the instance is valid XML
    root = strict_parse(urdf)
    assert root.get("name") == NASTY["arm"]
    links = {el.get("name") for el in root.findall("link")}
    assert {NASTY["link"], NASTY["member"], NASTY["tool"]} <= links
    assert 'a2<&"b' not in links  # ${1+1} was not evaluated
    joints = {el.get("name"): el for el in root.findall("joint")}
    assert {NASTY["joint"], NASTY["actuated_joint"], NASTY["tool"] + "_joint"} <= set(joints)
    assert joints[NASTY["joint"]].find("child").get("link") == NASTY["link"]
    assert joints[NASTY["actuated_joint"]].get("independent") == "true"
    (loop,) = root.findall("loop")
    assert loop.get(f"{HP}loop") == NASTY["loop"]
    assert loop.get(f"{HP}link") == NASTY["link"]
    assert loop.get(f"{HP}lk1") == NASTY["member"]
    assert loop.get("name") == NASTY["cut"]
    assert loop.find("successor").get("link") == NASTY["link"]
    act = [el.get("name") for el in root.find(f"{HP}actuated")]
    assert act == ["q1", NASTY["actuated_joint"], "q3"]
    home = os.environ.get("HOME")
    if home and home != "/":
        assert f'"{home}' not in urdf.read_text(encoding="utf-8")


def test_nasty_names_survive_loading(tmp_path):
    """The escaped URDF loads back with the literal names."""
    spec = hybrid_pin.spec_from_dict(_nasty_description())
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "nasty.urdf")
    robot = hybrid_pin.load(urdf)
    assert robot.name == NASTY["arm"]
    assert robot.u_names == ("q1", NASTY["actuated_joint"], "q3")
    assert [lp.name for lp in robot.loops] == [NASTY["loop"]]
    assert robot.ee_name == NASTY["tool"]
