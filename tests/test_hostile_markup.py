"""Hostile names, mesh file names and URDFs against the generators and the URDF reader
(issue 11, items 1, 2, 6 and 7).

Every input below once ran code, read a file, blew up the output or was accepted although the
YAML path refuses it. Each must now give the safe output (the literal text, checked in the
written files) or a typed error naming the item, within the issue's budget of 5 s and 500 MB:
an autouse fixture lowers the address-space limit to the current size plus 500 MB and arms a
5 s alarm, and restores both after each test.

Description strings reach the generators here even where the description boundary
(``hybrid_pin.spec``) would refuse them: the generators must be safe on their own (defence in
depth), so some tests put the hostile string into a validated spec with
:func:`dataclasses.replace`.

Oracles: the hostile strings themselves (they must come back literally), files the payloads
would create, the YAML path's verdict on the same bad inertial, an XML parser of the test's own
(lxml, strict) and a LaTeX decoder written here.
"""

from __future__ import annotations

import ast
import copy
import dataclasses
import importlib.util
import os
import re
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _budget import budget  # noqa: F401 - autouse fixture: 5 s and 500 MB per test
from lxml import etree

import hybrid_pin
from hybrid_pin import (
    HybridPinError,
    InertiaError,
    InputLimitError,
    SpecError,
    UrdfLoopError,
    examples,
)
from hybrid_pin.description.urdf_loops import MAX_URDF_BODIES, MAX_URDF_BYTES, read_loop_records
from hybrid_pin.spec import ArmSpec
from hybrid_pin.symbolic import build_symbolic_model, export_latex, export_python
from hybrid_pin.symbolic import source as symbolic_model
from hybrid_pin.symbolic._codegen import FunctionSpec, generate_function

#: the generated symbolic functions agree to rounding when only the joint names differ
SYMBOLIC_TOL = 1e-12
SEED = 11
HP = "{https://hybrid-pin.github.io/ns/hybrid-arm/1}"



# ---------------------------------------------------------------------------- helpers
def _arm(case: str = "A") -> dict:
    """A fresh example description: A-D, A_cylinder or mixed_6d."""
    if case == "A_cylinder":
        return examples.single_loop_arm("A", cylinder=True)
    if case == "mixed_6d":
        return examples.set_closure_kind(examples.mixed_arm(), "6d")
    return examples.single_loop_arm(case)


def _rename(obj: Any, old: str, new: str) -> Any:
    """``obj`` with every string equal to ``old`` replaced by ``new`` (the example arms use
    each name once across links, joints and loops, so this renames one item everywhere)."""
    if isinstance(obj, dict):
        return {k: _rename(v, old, new) for k, v in obj.items()}
    if isinstance(obj, list):
        return [_rename(v, old, new) for v in obj]
    return new if obj == old else obj


def _strict_parse(path: Path) -> etree._Element:
    """Parse with a strict lxml parser of the test's own (no recovery, no entities)."""
    parser = etree.XMLParser(recover=False, resolve_entities=False)
    return etree.parse(str(path), parser).getroot()


def _with_name(spec: ArmSpec, name: str) -> ArmSpec:
    """The validated ``spec`` under a name the description boundary might refuse."""
    return dataclasses.replace(spec, name=name)


# ---------------------------------------------------------------------------- item 1: code
def _payload_name(marker: Path) -> str:
    """The issue's payload: closes the generated docstring and runs a shell command."""
    return f'x""";__import__("os").system("touch {marker}");"""'


def _import(path: Path) -> Any:
    spec = importlib.util.spec_from_file_location("hostile_symbolic_export", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.no_cpu_budget  # a symbolic build and export: ~3-6 s of CPU whatever the names
def test_item1_robot_name_never_runs_as_code(tmp_path):
    """The payload name: building, exporting and importing the module create no file, and the
    name arrives in the module as data (ROBOT_NAME), not in its docstring."""
    marker = tmp_path / "pwned_hp"
    hostile = _payload_name(marker)
    spec = _with_name(hybrid_pin.spec_from_dict(_arm("A")), hostile)
    sm = build_symbolic_model(spec)
    assert not marker.exists()
    out = export_python(sm, tmp_path / "arm.py")
    assert not marker.exists()
    module = _import(out)
    assert not marker.exists()
    assert module.ROBOT_NAME == hostile
    tree = ast.parse(out.read_text(encoding="utf-8"))
    doc = ast.get_docstring(tree)
    assert doc is not None and "__import__" not in doc
    kinds = {type(stmt).__name__ for stmt in tree.body[1:]}
    assert kinds <= {"Import", "Assign", "FunctionDef"}, kinds


@pytest.mark.parametrize("which", ["link", "joint", "loop"])
def test_item1_member_names_never_run_as_code(tmp_path, which):
    """Link, joint and loop names carrying the payload are data in the module too."""
    marker = tmp_path / "pwned_hp"
    hostile = _payload_name(marker)
    old = {"link": "l2", "joint": "q2", "loop": "fourbar"}[which]
    spec = hybrid_pin.spec_from_dict(_rename(_arm("A"), old, "placeholder"))
    # the frozen spec with the hostile name wherever the placeholder was
    spec = _respec(spec, "placeholder", hostile)
    sm = build_symbolic_model(spec)
    module = _import(export_python(sm, tmp_path / "arm.py"))
    assert not marker.exists()
    table = {"link": module.LINK_NAMES, "joint": module.JOINT_NAMES, "loop": module.LOOP_NAMES}
    assert hostile in table[which]


def _respec(obj: Any, old: str, new: str) -> Any:
    """A copy of a frozen dataclass tree with every string ``old`` replaced by ``new``."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        changes = {f.name: _respec(getattr(obj, f.name), old, new)
                   for f in dataclasses.fields(obj)}
        return dataclasses.replace(obj, **changes)
    if isinstance(obj, tuple):
        return tuple(_respec(v, old, new) for v in obj)
    return new if obj == old else obj


def test_item1_injected_statement_is_caught(monkeypatch):
    """The AST check refuses a module with a statement the generator does not write."""
    monkeypatch.setattr(symbolic_model, "TEMPLATE",
                        symbolic_model.TEMPLATE + "\nimport os\nos.getcwd()\n")
    spec = hybrid_pin.spec_from_dict(_arm("A"))
    with pytest.raises(HybridPinError, match="this is a bug"):
        build_symbolic_model(spec)


@pytest.mark.parametrize(("name", "doc"), [
    ("f", 'ends the docstring """; import os'),
    ("f", "a backslash \\ here"),
    ("f", "two\nlines"),
    ("f(): pass\nimport os\ndef g", "fine"),
])
def test_item1_codegen_refuses_unsafe_names_and_docstrings(name, doc):
    """generate_function writes only identifiers and one-line plain docstrings."""
    import sympy as sp

    q = sp.Symbol("q", real=True)
    fn = FunctionSpec(name, (("s", (q,)),), (((1,), sp.Matrix([q])),), doc)
    with pytest.raises(HybridPinError, match="this is a bug"):
        generate_function(fn)


@pytest.mark.no_cpu_budget  # a symbolic build and export: ~3-6 s of CPU whatever the names
def test_item1_joint_names_that_clash_with_generated_code():
    """Joints called like the generated code's own names (s, ds, float, numpy), like another
    joint's fallback (s1) or differently but equal after Python's NFKC rewrite (ﬁ, fi) give
    the same numbers as the plain names: no shadowing, no merged coordinates."""
    plain = hybrid_pin.spec_from_dict(_arm("A"))
    rng = np.random.default_rng(SEED)
    s = rng.uniform(-1, 1, 5)
    ds = rng.uniform(-1, 1, 5)
    ref = build_symbolic_model(plain)
    hostile = {"q1": "s", "q2": "float", "q3": "s1", "qk1": "\ufb01", "qk2": "fi"}
    d = _arm("A")
    for old, new in hostile.items():
        d = _rename(d, old, new)
    sm = build_symbolic_model(hybrid_pin.spec_from_dict(d))
    assert sm.joint_names == tuple(hostile[n] for n in ref.joint_names)
    assert len(set(map(str, sm.s))) == len(sm.s)
    for got, want in ((sm.compute_residual(s), ref.compute_residual(s)),
                      (sm.compute_mass_matrix(s), ref.compute_mass_matrix(s)),
                      (sm.compute_coriolis(s, ds), ref.compute_coriolis(s, ds))):
        np.testing.assert_allclose(got, want, rtol=0, atol=SYMBOLIC_TOL)


def _latex_decode(text: str) -> str:
    """The test's own reading of LaTeX text-mode escapes (the inverse of the escaping)."""
    out = text.replace(r"\textbackslash{}", "\0BS").replace(r"\textasciicircum{}", "^")
    out = out.replace(r"\textasciitilde{}", "~")
    out = re.sub(r"\\([{}$&#_%])", r"\1", out)
    return out.replace("\0BS", "\\")


@pytest.mark.no_cpu_budget  # the sympy export costs ~6 s of CPU whatever the name (_budget)
@pytest.mark.parametrize("name", [r"x}\input{/etc/hostname}", r"a\b{c}$d&e#f^g_h%i~j"])
def test_item1_latex_escapes_the_name(tmp_path, name):
    """The .tex holds no unescaped command from the name, and reads back as the name."""
    spec = _with_name(hybrid_pin.spec_from_dict(_arm("A")), name)
    tex = export_latex(build_symbolic_model(spec), tmp_path / "arm.tex").read_text("utf-8")
    assert r"\input" not in tex
    (line,) = [ln for ln in tex.splitlines() if ln.startswith(r"\section*")]
    inner = re.fullmatch(r"\\section\*\{Minimal-form dynamics of \\texttt\{(.*)\}\}", line)
    assert inner is not None, line
    escaped = inner.group(1)
    bare = re.sub(r"\\(textbackslash|textasciicircum|textasciitilde)\{\}|\\[{}$&#_%]", "",
                  escaped)
    assert not set(bare) & set("\\{}$&#^_%~"), bare
    assert _latex_decode(escaped) == name


# ---------------------------------------------------------------------------- item 2: meshes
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


@pytest.mark.parametrize("case", ["A", "D", "A_cylinder", "mixed_6d"])
@pytest.mark.parametrize("mesh", HOSTILE_MESHES)
def test_item2_mesh_names_are_not_evaluated(tmp_path, case, mesh):
    """Through every macro (main link, loop, cylinder, 6d split body) the URDF holds each mesh
    file name literally: nothing is read, no environment variable expanded, no 10 MB text."""
    spec = hybrid_pin.spec_from_dict(_with_meshes(_arm(case), mesh))
    urdf, inst = hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    _strict_parse(inst)
    root = _strict_parse(urdf)
    per_link = {lk.get("name"): [m.get("filename") for m in lk.iter("mesh")]
                for lk in root.findall("link")}
    for lk in spec.links:
        assert per_link[lk.name] == [mesh], (lk.name, per_link[lk.name])
    assert urdf.stat().st_size < 1_000_000
    home = os.environ.get("HOME")
    if home and home != "/" and "HOME" in mesh:
        assert f'"{home}"' not in urdf.read_text(encoding="utf-8")


@pytest.mark.parametrize("mesh", ["/etc/passwd", "../secret.stl", "a/../../x.stl",
                                  "file:///etc/passwd", "http://example.com/x.stl",
                                  "package://../x.stl", "package://p/../../x.stl",
                                  "C:\\meshes\\x.stl", "meshes/..", "package://p"])
def test_item2_mesh_outside_the_folder_is_refused(tmp_path, mesh):
    """A mesh file name that leaves the description's folder raises SpecError naming it."""
    d = _arm("A")
    d["main_links"][1]["visual"] = [{"shape": "mesh", "mesh": mesh}]
    spec = hybrid_pin.spec_from_dict(d)
    with pytest.raises(SpecError, match=r"links\[l2\]\.visual\[0\]\.mesh") as info:
        hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    assert info.value.value == mesh
    assert not list(tmp_path.iterdir())


@pytest.mark.parametrize("mesh", ["meshes/l2.stl", "package://arm_description/meshes/l2.dae",
                                  "meshes/../l2.stl", "./l2.obj"])
def test_item2_mesh_inside_the_folder_is_kept(tmp_path, mesh):
    """Relative paths inside the folder and package:// URIs are written unchanged."""
    d = _arm("A")
    d["main_links"][1]["visual"] = [{"shape": "mesh", "mesh": mesh}]
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")
    assert [m.get("filename") for m in _strict_parse(urdf).iter("mesh")] == [mesh]


def test_item2_dollar_runs_xacro_cannot_write_are_refused(tmp_path):
    """``$$`` before anything but a brace has no xacro spelling: SpecError naming the link."""
    d = _rename(_arm("A"), "l2", "l$$2")
    with pytest.raises(SpecError, match=r"links\[l\$\$2\]\.name"):
        hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")


# ---------------------------------------------------------------------------- item 6: inertias
@pytest.fixture(scope="module")
def arm_urdf_text(tmp_path_factory) -> str:
    """The URDF of example arm A (read-only for the tests)."""
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(_arm("A")),
                                    tmp_path_factory.mktemp("a") / "a.urdf")
    return urdf.read_text(encoding="utf-8")


def _edit_urdf(text: str, edit: Callable[[etree._Element], None], path: Path) -> Path:
    root = etree.fromstring(text.encode("utf-8"))
    edit(root)
    path.write_bytes(etree.tostring(root.getroottree(), xml_declaration=True, encoding="utf-8"))
    return path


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


@pytest.mark.parametrize(("label", "edit", "yaml_inertial"), BAD_INERTIALS,
                         ids=[b[0] for b in BAD_INERTIALS])
def test_item6_urdf_inertials_checked_as_in_yaml(label, edit, yaml_inertial, arm_urdf_text,
                                                 tmp_path):
    """The URDF path raises the YAML path's error type for the same defect, naming
    ``links[l2].inertial`` and the part (mass or inertia) the YAML path names."""
    d = _arm("A")
    d["main_links"][1]["inertial"] = {"com": [0.25, 0, 0], **yaml_inertial}
    with pytest.raises(SpecError) as yaml_err:
        hybrid_pin.spec_from_dict(d)
    path = _edit_urdf(arm_urdf_text, edit, tmp_path / "bad.urdf")
    with pytest.raises(InertiaError, match=r"links\[l2\]\.inertial") as urdf_err:
        hybrid_pin.load(path)
    assert isinstance(urdf_err.value, type(yaml_err.value))  # InertiaError is a SpecError
    part = yaml_err.value.field.split(".inertial.", 1)[1]  # mass, inertia or inertia.ixx
    assert urdf_err.value.field == f"links[l2].inertial.{part}", yaml_err.value.field
    assert str(path) in str(urdf_err.value)


def test_item6_missing_mass_is_refused(arm_urdf_text, tmp_path):
    """An <inertial> without <mass> is refused (the YAML path requires a mass)."""
    def drop(root: etree._Element) -> None:
        (mass,) = root.xpath(_l2("mass"))
        mass.getparent().remove(mass)
    path = _edit_urdf(arm_urdf_text, drop, tmp_path / "nomass.urdf")
    with pytest.raises(InertiaError, match=r"links\[l2\]\.inertial\.mass"):
        hybrid_pin.load(path)


def test_item6_non_utf8_urdf(arm_urdf_text, tmp_path):
    """Bytes that are not UTF-8 raise UrdfLoopError naming the file and the offset."""
    data = arm_urdf_text.encode("utf-8").replace(b"<robot", b"<!-- \xff\xfe -->\n<robot", 1)
    path = tmp_path / "latin.urdf"
    path.write_bytes(data)
    with pytest.raises(UrdfLoopError, match=r"latin\.urdf:\d+: <robot>: not UTF-8"):
        read_loop_records(path)


@pytest.mark.parametrize(("where", "value"), [
    ("loop", "0 0 0"), ("loop", "nan 0 0"), ("loop", "1e308 0 -1"),
    ("joint", "0 0 0"), ("joint", "0 nan 1"), ("joint", "0 0 1e308"),
])
def test_item6_bad_axis_names_element_and_line(where, value, arm_urdf_text, tmp_path):
    """A zero, NaN or huge axis raises UrdfLoopError at the <axis> element's line."""
    xpath = "loop/axis" if where == "loop" else "joint[@name='q2']/axis"
    path = _edit_urdf(arm_urdf_text, _set(xpath, xyz=value), tmp_path / "axis.urdf")
    line = _strict_parse(path).xpath(xpath)[0].sourceline  # the line in the written file
    with pytest.raises(UrdfLoopError, match=rf"axis\.urdf:{line}: <axis>: xyz=") as info:
        hybrid_pin.load(path)
    assert info.value.line == line


@pytest.mark.parametrize("value", ["nan 0 0", "0 inf 0", "1e308 0 0"])
def test_item6_bad_origin_names_element(value, arm_urdf_text, tmp_path):
    """A NaN, infinite or huge origin of a joint or a loop side raises UrdfLoopError."""
    for xpath in ("joint[@name='q2']/origin", "loop/predecessor/origin"):
        path = _edit_urdf(arm_urdf_text, _set(xpath, xyz=value), tmp_path / "origin.urdf")
        with pytest.raises(UrdfLoopError, match=r"<origin>: xyz="):
            hybrid_pin.load(path)


def test_item6_too_many_links(arm_urdf_text, tmp_path):
    """More <link> elements than MAX_URDF_BODIES raise InputLimitError stating the limit."""
    extra = "".join(f'<link name="extra{i}"/>' for i in range(MAX_URDF_BODIES + 1))
    path = tmp_path / "many.urdf"
    path.write_text(arm_urdf_text.replace("</robot>", extra + "</robot>"), encoding="utf-8")
    with pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BODIES} links"):
        hybrid_pin.load(path)


def test_item6_file_size_is_bounded(tmp_path):
    """A URDF larger than MAX_URDF_BYTES is refused before it is read."""
    path = tmp_path / "huge.urdf"
    with path.open("wb") as fh:
        fh.truncate(MAX_URDF_BYTES + 1)
    with pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BYTES} bytes"):
        read_loop_records(path)


# ---------------------------------------------------------------------------- item 7: names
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


@pytest.mark.parametrize("case", ["A", "A_cylinder"])
def test_item7_joint_names_are_not_rewritten(case, tmp_path):
    """Joint names that contain the generator's own attribute text come back unchanged."""
    names = {"qk1": "xq1_joint=y", "qk2": "q2_joint=q2"}
    d = _arm(case)
    for old, new in names.items():
        d = _rename(d, old, new)
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(d), tmp_path / "arm.urdf")
    joints = {el.get("name") for el in _strict_parse(urdf).findall("joint")}
    assert set(names.values()) <= joints, joints
    robot = hybrid_pin.load(urdf)
    assert set(names.values()) <= set(robot.model.names)


def test_item7_double_hyphen_in_file_and_robot_names(tmp_path):
    """``--`` (and a trailing ``-``) in the output file, the robot and a link stay out of
    the XML comments: both files parse strictly and the URDF loads."""
    d = _rename(_arm("A"), "l2", "l--2-")
    d["name"] = "arm--x-"
    spec = hybrid_pin.spec_from_dict(d)
    urdf, inst = hybrid_pin.write_urdf(spec, tmp_path / "a--b.urdf", source_name="in--put-")
    for path in (urdf, inst):
        _strict_parse(path)
        for comment in re.findall(r"<!--(.*?)-->", path.read_text(encoding="utf-8"), re.S):
            assert "--" not in comment and not comment.endswith("-"), comment
    robot = hybrid_pin.load(urdf)
    assert "l--2-" in set(robot.model.names) | {f.name for f in robot.model.frames}
    assert _strict_parse(urdf).get("name") == "arm--x-"


# ---------------------------------------------------------------------------- loop records
def _duplicate_actuated(root: etree._Element) -> None:
    act = root.find(f"{HP}actuated")
    act.append(copy.deepcopy(act[0]))


def _actuated_also_dependent(root: etree._Element) -> None:
    root.find(f"{HP}dependent").append(copy.deepcopy(root.find(f"{HP}actuated")[0]))


def _cut_to_itself(root: etree._Element) -> None:
    loop = root.find("loop")
    loop.find("successor").set("link", loop.find("predecessor").get("link"))


@pytest.mark.parametrize(("label", "edit", "message"), [
    ("joint listed twice", _duplicate_actuated, r"<hp:joint>: joint 'q1' is listed twice"),
    ("u and z at once", _actuated_also_dependent, r"<hp:dependent>: joint 'q1' is listed in "
                                                  r"hp:actuated too"),
    ("predecessor is successor", _cut_to_itself, r"<successor>: .*same link"),
])
def test_records_that_once_hung_the_assembly(label, edit, message, arm_urdf_text, tmp_path):
    """Records that sent the assembly into minutes of search are refused at reading."""
    path = _edit_urdf(arm_urdf_text, edit, tmp_path / "records.urdf")
    with pytest.raises(UrdfLoopError, match=message):
        hybrid_pin.load(path)
