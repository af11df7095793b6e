"""Tests of hybrid_pin.description.xacro_gen: description -> xacro instance -> URDF.

Oracles: urdfdom's check_urdf, yourdfpy and Pinocchio read every generated URDF; the loop
records against the spec; the committed forging files against a fresh generation; a URDF+
reader written here (the reference parser's ``independent`` rule)."""

from __future__ import annotations

import functools
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
import yourdfpy
from _arms import EXAMPLE_BUILDERS, ROOT, forging_yaml_path, repo_root
from _descriptions import HP, strict_parse
from lxml import etree

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.cli import main as cli_main
from hybrid_pin.description.xacro_gen import expand_xacro, macros_path
from hybrid_pin.spec import ArmSpec

XACRO = "{http://www.ros.org/wiki/xacro}"

#: nq of each arm's tree with point closures: n + 2m (every joint is 1-dof)
EXPECTED_NQ = {"A": 5, "B": 5, "C": 5, "D": 5, "A_cylinder": 5, "mixed": 13, "forging": 12}
#: a 6d closure keeps the pin as a tree joint: one more coordinate per loop
N_LOOPS = {"A": 1, "B": 1, "C": 1, "D": 1, "A_cylinder": 1, "mixed": 4, "forging": 4}

CASES = [*EXAMPLE_BUILDERS, "forging", "A_6d", "C_6d", "A_cylinder_6d", "mixed_6d", "forging_6d"]


def _description(case: str) -> dict:
    base = case.removesuffix("_6d")
    if base == "forging":
        with forging_yaml_path().open(encoding="utf-8") as fh:
            data = yaml.safe_load(fh)
    else:
        data = EXAMPLE_BUILDERS[base]()
    return examples.set_closure_kind(data, "6d") if case.endswith("_6d") else data


@functools.cache
def _spec(case: str) -> ArmSpec:
    """Validated spec of a case (frozen, safe to share between tests)."""
    return hybrid_pin.spec_from_dict(_description(case))


def _expected_nq(case: str) -> int:
    base = case.removesuffix("_6d")
    return EXPECTED_NQ[base] + (N_LOOPS[base] if case.endswith("_6d") else 0)


def _check_urdf_exe() -> str:
    exe = shutil.which("check_urdf") or str(Path(sys.executable).parent / "check_urdf")
    if not os.access(exe, os.X_OK):
        pytest.skip("check_urdf (urdfdom) is not installed")
    return exe


@pytest.fixture(scope="module")
def generated(tmp_path_factory) -> dict[str, tuple[Path, Path]]:
    """(urdf, xacro instance) of every case, written once for this module."""
    out = {}
    for case in CASES:
        out[case] = hybrid_pin.write_urdf(_spec(case), tmp_path_factory.mktemp(case) / "x.urdf")
    return out


@pytest.mark.parametrize("case", CASES)
def test_urdf_passes_check_urdf(case, generated):
    """urdfdom parses the URDF without any error (check_urdf exits 0 even after 'Error')."""
    urdf, _ = generated[case]
    res = subprocess.run([_check_urdf_exe(), str(urdf)], capture_output=True, text=True,
                         timeout=60, check=False)
    output = res.stdout + res.stderr
    assert res.returncode == 0, output
    assert "Error" not in output and "ERROR" not in output, output
    assert "Successfully Parsed" in output, output


@pytest.mark.parametrize("case", CASES)
def test_urdf_loads_with_yourdfpy(case, generated):
    """yourdfpy parses and validates the URDF; it holds every link and joint of the spec."""
    urdf, _ = generated[case]
    model = yourdfpy.URDF.load(str(urdf), build_scene_graph=False, load_meshes=False)
    assert model.validate()
    spec = _spec(case)
    links = {lk.name for lk in model.robot.links}
    joints = {j.name for j in model.robot.joints}
    assert {lk.name for lk in spec.links} | {"world", spec.end_effector.name} <= links
    assert set(spec.joint_names) <= joints
    assert model.robot.name == spec.name


@pytest.mark.parametrize("case", CASES)
def test_urdf_loads_with_pinocchio(case, generated):
    """Pinocchio builds the tree with nq = n + 2m (+ one per 6d cut) and the spec's joints."""
    urdf, _ = generated[case]
    model = pin.buildModelFromUrdf(str(urdf))
    assert model.nq == model.nv == _expected_nq(case)
    names = set(list(model.names)[1:])
    spec = _spec(case)
    assert set(spec.joint_names) <= names
    assert len(names - set(spec.joint_names)) == (N_LOOPS[case.removesuffix("_6d")]
                                                  if case.endswith("_6d") else 0)


@pytest.mark.parametrize("case", ["A", "mixed", "forging", "mixed_6d"])
def test_generation_is_deterministic(case, tmp_path):
    """Generating twice, into two directories, gives byte-identical instance and URDF."""
    first = hybrid_pin.write_urdf(_spec(case), tmp_path / "one" / "x.urdf")
    second = hybrid_pin.write_urdf(_spec(case), tmp_path / "two" / "x.urdf")
    for a, b in zip(first, second, strict=True):
        assert a.parent != b.parent
        assert a.read_bytes() == b.read_bytes(), a.name
    assert first[0].name == "x.urdf" and first[1].name == "x.urdf.xacro"


@pytest.mark.parametrize("case", ["A", "forging", "forging_6d"])
def test_instance_includes_macros_through_the_arg(case, generated):
    """The instance declares the hybrid_arm_macros arg and includes $(arg ...), no $(find)."""
    urdf, inst = generated[case]
    text = inst.read_text(encoding="utf-8")
    assert "$(find" not in text
    root = strict_parse(inst)
    args = [el for el in root.iter(f"{XACRO}arg") if el.get("name") == "hybrid_arm_macros"]
    assert len(args) == 1 and args[0].get("default") == "hybrid_arm.xacro"
    includes = list(root.iter(f"{XACRO}include"))
    assert [el.get("filename") for el in includes] == ["$(arg hybrid_arm_macros)"]
    # no absolute path of this machine leaks into the generated files
    assert str(urdf.parent) not in text
    assert str(urdf.parent) not in urdf.read_text(encoding="utf-8")


def test_packaged_macros_equal_top_level_xacro():
    """The package-data macro file is the repository's xacro/hybrid_arm.xacro."""
    top = repo_root() / "xacro" / "hybrid_arm.xacro"
    assert macros_path().is_file()
    assert macros_path().read_bytes() == top.read_bytes()
    assert "$(find" not in top.read_text(encoding="utf-8")


def test_instance_expands_with_top_level_macros(generated):
    """Expanding the instance with the top-level macro file reproduces the written URDF."""
    urdf, inst = generated["forging"]
    top = repo_root() / "xacro" / "hybrid_arm.xacro"
    assert expand_xacro(inst, top) == urdf.read_text(encoding="utf-8")


def test_instance_expands_with_plain_xacro_and_default_arg(tmp_path):
    """A ROS user's path: the macros beside the instance, plain xacro, no mappings."""
    import xacro

    urdf, inst = hybrid_pin.write_urdf(_spec("mixed"), tmp_path / "x.urdf")
    shutil.copy(macros_path(), tmp_path / "hybrid_arm.xacro")
    doc = xacro.process_file(str(inst))
    plain = etree.fromstring(doc.toxml().encode("utf-8"))
    ours = strict_parse(urdf)
    assert [(el.tag, sorted(el.attrib.items())) for el in plain.iter()
            if isinstance(el.tag, str)] == \
        [(el.tag, sorted(el.attrib.items())) for el in ours.iter() if isinstance(el.tag, str)]


def _floats(text: str) -> tuple[float, ...]:
    return tuple(float(v) for v in text.split())


@pytest.mark.parametrize("case", CASES)
def test_every_loop_has_a_record_matching_the_spec(case, generated):
    """One <loop> per loop with predecessor/successor/axis and hp: attributes of the spec."""
    urdf, _ = generated[case]
    root = strict_parse(urdf)
    spec = _spec(case)
    records = root.findall("loop")
    assert len(records) == len(spec.loops)
    by_loop = {el.get(f"{HP}loop"): el for el in records}
    assert set(by_loop) == {lp.name for lp in spec.loops}
    joints = {el.get("name"): el for el in root.findall("joint")}
    for lp in spec.loops:
        el = by_loop[lp.name]
        c = lp.closure
        assert el.get(f"{HP}loop_type") == lp.type
        assert el.get(f"{HP}closure") == c.kind
        assert int(el.get(f"{HP}assembly_mode")) == lp.assembly_mode
        assert (el.get(f"{HP}base"), el.get(f"{HP}link"), el.get(f"{HP}lk1"),
                el.get(f"{HP}lk2")) == (lp.base, lp.link, lp.lk1.name, lp.lk2.name)
        assert sorted(ch.tag for ch in el) == ["axis", "predecessor", "successor"]
        pred, succ = el.find("predecessor"), el.find("successor")
        assert pred.get("link") == lp.predecessor
        if c.kind == "point":
            assert el.get("name") == c.joint and el.get("type") == "revolute"
            assert succ.get("link") == lp.successor
            assert _floats(pred.find("origin").get("xyz")) == c.in_predecessor.xyz
            assert _floats(succ.find("origin").get("xyz")) == c.in_successor.xyz
            assert _floats(el.find("axis").get("xyz")) == c.axis
            assert c.joint not in joints
        else:
            # the pin stays a tree joint successor -> <pred>__cut; the record welds it back
            assert el.get("type") == "fixed"
            assert el.get(f"{HP}cut_joint") == c.joint
            split = f"{lp.predecessor}__cut"
            assert succ.get("link") == split
            pin_joint = joints[c.joint]
            assert pin_joint.find("parent").get("link") == lp.successor
            assert pin_joint.find("child").get("link") == split
            assert _floats(pin_joint.find("axis").get("xyz")) == c.axis


@pytest.mark.parametrize("case", CASES)
def test_actuated_joints_are_independent(case, generated):
    """Exactly the actuated joints carry independent="true", and hp:actuated lists u in order."""
    urdf, _ = generated[case]
    root = strict_parse(urdf)
    spec = _spec(case)
    indep = [el.get("name") for el in root.findall("joint") if el.get("independent") == "true"]
    assert sorted(indep) == sorted(spec.actuated)
    others = {el.get("independent") for el in root.findall("joint")
              if el.get("name") not in spec.actuated}
    assert others <= {None, "false"}
    assert [el.get("name") for el in root.find(f"{HP}actuated")] == list(spec.actuated)


@pytest.mark.parametrize("case", ["A", "mixed", "forging"])
def test_link_roles(case, generated):
    """Main links, loop members and the end effector carry their hp:role."""
    urdf, _ = generated[case]
    root = strict_parse(urdf)
    spec = _spec(case)
    roles = {el.get("name"): el.get(f"{HP}role") for el in root.findall("link")}
    for lk in spec.links:
        assert roles[lk.name] == lk.role, lk.name
    assert roles[spec.end_effector.name] == "end_effector"


def test_effort_and_velocity_limits_of_the_description_go_into_the_urdf(tmp_path):
    """Given limits are written as given; joints without them carry the named defaults, and
    the pin of a 6d weld (a tree joint then) the macro's default, which is the same number
    (xacro/hybrid_arm.xacro's ``effort:=10000.0 velocity:=10.0``)."""
    from hybrid_pin.spec import DEFAULT_EFFORT, DEFAULT_VELOCITY

    arm = examples.single_loop_arm("A", cylinder=True)
    arm["main_links"][0]["joint"]["limits"].update(effort=500.0, velocity=2.0)
    arm["loops"][0]["lk2"]["joint"]["limits"].update(effort=25000.0, velocity=0.3)
    urdf, _ = hybrid_pin.write_urdf(hybrid_pin.spec_from_dict(arm), tmp_path / "a.urdf")
    limits = {m[1]: m[2] for m in re.finditer(r'<joint [^>]*name="(\w+)"[^>]*>'
                                              r"(?:(?!</joint>)[\s\S])*?<limit ([^>]*)/>",
                                              urdf.read_text())}
    got = {n: (float(re.search(r'effort="(\S+)"', v)[1]),
               float(re.search(r'velocity="(\S+)"', v)[1])) for n, v in limits.items()}
    assert got["q1"] == (500.0, 2.0) and got["qk2"] == (25000.0, 0.3)
    assert got["q2"] == got["q3"] == got["qk1"] == (DEFAULT_EFFORT, DEFAULT_VELOCITY)
    robot = hybrid_pin.load(urdf)  # Pinocchio reads them back
    iv = robot.model.joints[robot.model.getJointId("qk2")].idx_v
    assert robot.model.effortLimit[iv] == 25000.0 and robot.model.velocityLimit[iv] == 0.3
    bennett = hybrid_pin.spec_from_dict(examples.bennett_arm())
    urdf6d, _ = hybrid_pin.write_urdf(bennett, tmp_path / "b.urdf")
    cut = bennett.loops[0].closure.joint
    m = re.search(rf'<joint [^>]*name="{cut}"[^>]*>(?:(?!</joint>)[\s\S])*?<limit ([^>]*)/>',
                  urdf6d.read_text())
    assert m and f'effort="{DEFAULT_EFFORT}"' in m[1] and f'velocity="{DEFAULT_VELOCITY}"' in m[1]


def test_committed_forging_files_are_the_generated_ones(tmp_path):
    """Golden files: regenerate into tmp and compare byte for byte."""
    subprocess.run([sys.executable, str(ROOT / "scripts" / "generate_forging.py"), "--out",
                    str(tmp_path / "forging.urdf"), "--package-copy",
                    str(tmp_path / "forging.yaml")], check=True, capture_output=True)
    for name in ("forging.urdf", "forging.urdf.xacro", "forging.yaml"):
        assert (tmp_path / name).read_bytes() == (ROOT / "robots" / "forging" / name).read_bytes()


#: Pinocchio's proximal settings: accuracy, mu (0 gives NaN on the redundant axial rows of a
#: planar loop), iterations
#: the loops close to the assembly's tolerance [m]
CLOSE_TOL = 1e-10


def _urdfplus_independent(path: Path) -> set[str]:
    """The independent joints as a URDF+ reader following the reference parser's rule sees
    them: a missing attribute is independent, "true"/"True" is, anything else is not."""
    root = etree.parse(str(path)).getroot()
    out = set()
    for j in root.findall("joint"):
        if j.get("type") == "fixed":
            continue
        value = j.get("independent")
        if value is None or value in ("true", "True"):
            out.add(j.get("name"))
    return out


@pytest.mark.parametrize("case", ["A", "B", "C", "D", "A_cylinder", "mixed", "forging"])
def test_our_urdf_read_by_a_urdfplus_reader_gives_our_u(case, tmp_path):
    """Every joint carries independent="true"/"false": a URDF+ reader finds exactly our u."""
    spec = (hybrid_pin.load_spec(forging_yaml_path()) if case == "forging"
            else hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS[case]()))
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "x.urdf")
    robot = hybrid_pin.load(urdf)
    assert _urdfplus_independent(urdf) == set(robot.u_names)
    root = etree.parse(str(urdf)).getroot()
    assert all(j.get("independent") in ("true", "false") for j in root.findall("joint"))


@pytest.mark.parametrize("case", ["A", "mixed", "forging"])
def test_cut_frames_sit_at_the_closure_points_and_are_ignored(case, tmp_path, capsys):
    """``generate --cut-frames``: closing_<loop>_1/_2 coincide when assembled; the robot is
    the same as without them (bodies, u, z); check does not count them as links."""
    spec = (hybrid_pin.load_spec(forging_yaml_path()) if case == "forging"
            else hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS[case]()))
    plain, _ = hybrid_pin.write_urdf(spec, tmp_path / "plain.urdf")
    framed, _ = hybrid_pin.write_urdf(spec, tmp_path / "framed.urdf", cut_frames=True)
    a, b = hybrid_pin.load(plain), hybrid_pin.load(framed)
    assert (a.nq, a.u_names, a.z_names) == (b.nq, b.u_names, b.z_names)
    lo, hi = b.model.lowerPositionLimit[b.u_idx], b.model.upperPositionLimit[b.u_idx]
    s = b.assemble(0.5 * (lo + hi))
    pin.framesForwardKinematics(b.model, b.data, s)
    for lp in spec.loops:
        f1, f2 = (b.model.getFrameId(f"closing_{lp.name}_{k}") for k in (1, 2))
        gap = b.data.oMf[f1].translation - b.data.oMf[f2].translation
        assert np.linalg.norm(gap) < CLOSE_TOL, (lp.name, gap)
    # exit 0, but 1 for the forging robot: its loop theta4 passes a dead centre inside the
    # actuated ranges (tests/cli/test_check.py), which cut frames do not change
    assert cli_main(["check", str(framed)]) == (1 if case == "forging" else 0)
    out, err = capsys.readouterr()
    assert case != "forging" or all("loop theta4 reaches a dead centre" in w
                                    for w in err.splitlines() if w.strip()), err
    links_line = next(ln for ln in out.splitlines() if ln.startswith("links ("))
    assert "closing_" not in links_line
