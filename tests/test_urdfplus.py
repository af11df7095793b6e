"""Tests of reading URDF+ as other tools write it (issue 15 items 1, 2, 5).

Oracles independent of the reader: Pinocchio's constrained dynamics (``constraintDynamics`` on
the closed tree), the mobility nq - rank(J) of ``hybrid-pin check``, a tiny URDF+ reader
written here with lxml that applies the reference parser's ``independent`` rule, and
yourdfpy's round trip. The test files in ``tests/data/urdfplus/`` were written for these
tests from the URDF+ schema (continuous joints, a capitalised "True", no ``hp:`` attribute).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import kkt_dynamics
from conftest import EXAMPLE_BUILDERS, forging_yaml_path
from lxml import etree

import hybrid_pin
from hybrid_pin import UrdfLoopError
from hybrid_pin.cli import main as cli_main
from hybrid_pin.description.urdf_loops import read_loop_records
from hybrid_pin.reduction import ReducedDynamics

DATA = Path(__file__).resolve().parent / "data" / "urdfplus"
FILES = ("four_bar", "six_bar")
#: τ_u (and ü) against Pinocchio's constrained dynamics, relative: a different algorithm
#: (proximal, mu = 1e-12) on O(1) terms; the issue asks 1e-9
DYN_REL_TOL = 1e-9
#: Pinocchio's proximal settings: accuracy, mu (0 gives NaN on the redundant axial rows of a
#: planar loop), iterations
#: the loops close to the assembly's tolerance [m]
CLOSE_TOL = 1e-10


def _path(name: str) -> Path:
    return DATA / f"{name}.urdf"


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1.0))


# ----------------------------------------------------------------------------- plain files
@pytest.mark.parametrize(("name", "types"), [("four_bar", ["A"]),
                                             ("six_bar", ["B", "generic"])])
def test_plain_urdfplus_loads_with_inferred_records(name, types):
    """No hp: attribute: loops, members, types, u (the capitalised "True"), continuous joints
    as one unbounded coordinate each, a branch from the zero configuration."""
    robot = hybrid_pin.load(_path(name))
    assert [lp.loop_type for lp in robot.loops] == types
    assert robot.u_names == ("j1",)
    assert robot.model.nq == robot.model.nv == len(robot.joint_types)
    assert np.all(np.isinf(robot.model.upperPositionLimit))
    assert all(lp.assembly_mode in (1, -1) and lp.planar for lp in robot.loops)
    assert all(lp.record.members for lp in robot.loops)
    s = robot.assemble(np.array([0.3]))
    assert np.abs(robot.residual(s)).max() < CLOSE_TOL
    # the branch of s = 0 is kept: a small move of u stays in it
    assert np.allclose(robot.assemble(np.array([0.0])), 0.0, atol=1e-9)


@pytest.mark.parametrize("name", FILES)
def test_plain_urdfplus_check_reports_the_right_mobility(name, capsys):
    """``hybrid-pin check`` assembles it and finds mobility 1 = the one actuated joint."""
    assert cli_main(["check", str(_path(name))]) == 0
    out = capsys.readouterr().out
    assert re.search(r"mobility = nq - rank\(J\) = \d+ - \d+ = 1 at an assembled", out), out


@pytest.mark.parametrize("name", FILES)
def test_plain_urdfplus_tau_matches_constraint_dynamics(name):
    """τ_u of Eq. (17) drives Pinocchio's constrained forward dynamics to our ü and s̈."""
    robot = hybrid_pin.load(_path(name))
    rd = ReducedDynamics(robot)
    rng = np.random.default_rng(15)
    worst = 0.0
    for _ in range(10):
        u, du, ddu = rng.uniform(-0.4, 0.4, 1), rng.uniform(-1, 1, 1), rng.uniform(-2, 2, 1)
        res = rd.inverse_dynamics(u, du, ddu)
        tau = np.zeros(robot.nq)
        tau[robot.u_idx] = res.tau_u
        dds = kkt_dynamics(robot, res.s, res.ds, tau)[0]
        assert np.all(np.isfinite(dds))
        worst = max(worst, _rel(dds[robot.u_idx], ddu), _rel(dds, res.dds))
    print(f"{name}: ü and s̈ vs constraintDynamics, worst relative {worst:.1e}")
    assert worst < DYN_REL_TOL


# ----------------------------------------------------------------------------- one error
def _broken(name: str, *edits: tuple[str, str]) -> str:
    text = _path(name).read_text(encoding="utf-8")
    for old, new in edits:
        assert old in text, old
        text = text.replace(old, new, 1)
    return text


BROKEN = [
    ("four_bar", [('<axis xyz="0 0 1"/>\n  </loop>', "</loop>"),
                  ('independent="false"', 'independent="ja"'),
                  ('<predecessor link="coupler">', '<predecessor link="couplr">')],
     [r"has no <axis>", r"independent='ja'", r"'couplr' is no link"]),
    ("four_bar", [("</robot>", '  <coupling name="g"/>\n</robot>'),
                  ('<loop name="cut_p" type="revolute">', '<loop name="cut_p" type="prismatic">')],
     [r"<coupling>.*not supported", r"type='prismatic'"]),
    ("six_bar", [('<loop name="cut_q" type="revolute">', '<loop name="cut_q" type="revolute" '
                  'hp:loop_typ="A" xmlns:hp="https://hybrid-pin.github.io/ns/hybrid-arm/1">'),
                 ('<joint name="j4" type="continuous"', '<joint name="j4" type="planar"'),
                 ('<successor link="coupler">', '<successor>'),
                 ('<axis xyz="0 0 1"/>\n  </loop>', '<axis xyz="0 0 1"/>\n    <spring/>\n  </loop>')],
     [r"unknown attribute hp:loop_typ", r"type='planar'", r"missing attribute link",
      r"<spring>: unknown child"]),
]


@pytest.mark.parametrize(("name", "edits", "messages"), BROKEN,
                         ids=[f"{b[0]}-{len(b[1])}" for b in BROKEN])
def test_broken_file_gives_one_error_listing_every_problem(name, edits, messages, tmp_path):
    """Several problems in one file: one UrdfLoopError that names each, with its line."""
    path = tmp_path / f"{name}.urdf"
    path.write_text(_broken(name, *edits), encoding="utf-8")
    with pytest.raises(UrdfLoopError) as info:
        hybrid_pin.load(path)
    text = str(info.value)
    for msg in messages:
        assert re.search(msg, text), (msg, text)
    problems = info.value.problems
    assert len(problems) == len(messages), problems
    assert all(line is not None for line, _, _ in problems)
    assert text.count(f"{path}:") == len(messages)


def test_flat_zero_configuration_asks_for_the_assembly_mode(tmp_path):
    """A loop with no hp:assembly_mode that is at a dead centre at s = 0 loads with its branch
    unknown (issue 23 item 6); an assembly that needs the branch and has none names the loop."""
    text = """<?xml version="1.0"?>
<robot name="flat">
  <link name="b"/><link name="l1"/><link name="l2"/><link name="l3"/>
  <joint name="j1" type="continuous"><parent link="b"/><child link="l1"/>
    <axis xyz="0 0 1"/></joint>
  <joint name="j2" type="continuous" independent="false"><parent link="l1"/><child link="l2"/>
    <origin xyz="0.1 0 0"/><axis xyz="0 0 1"/></joint>
  <joint name="j3" type="continuous" independent="false"><parent link="b"/><child link="l3"/>
    <axis xyz="0 0 1"/></joint>
  <loop name="c" type="revolute"><predecessor link="l3"><origin xyz="0.3 0 0"/></predecessor>
    <successor link="l2"><origin xyz="0.2 0 0"/></successor><axis xyz="0 0 1"/></loop>
</robot>
"""
    path = tmp_path / "flat.urdf"
    path.write_text(text, encoding="utf-8")
    robot = hybrid_pin.load(path)
    assert [lp.assembly_mode for lp in robot.loops] == [0]
    with pytest.raises(hybrid_pin.SpecError, match=r"assembly_modes\[c\].*dead centre.*"
                                                   r"--assembly-mode c=1"):
        robot.assemble([0.3])


# ----------------------------------------------------------------------------- our files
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


# ----------------------------------------------------------------------------- cut frames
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
    assert cli_main(["check", str(framed)]) == 0
    out = capsys.readouterr().out
    links_line = next(ln for ln in out.splitlines() if ln.startswith("links ("))
    assert "closing_" not in links_line


def test_generate_cli_writes_cut_frames(tmp_path):
    """The --cut-frames option of ``hybrid-pin generate``."""
    spec = tmp_path / "a.yaml"
    spec.write_text(yaml.safe_dump(EXAMPLE_BUILDERS["A"]()), encoding="utf-8")
    assert cli_main(["generate", str(spec), "-o", str(tmp_path / "a.urdf"), "--cut-frames"]) == 0
    text = (tmp_path / "a.urdf").read_text(encoding="utf-8")
    assert text.count('hp:role="closing"') == 2
    assert re.search(r'hp:planar="(true|false)"', text)


def test_serial_arm_without_loops_is_not_lost(tmp_path):
    """A generated arm with no loop (hp:actuated, no <loop>) loads: nothing was lost."""
    spec = hybrid_pin.spec_from_dict(hybrid_pin.examples.serial_arm(3))
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "s.urdf")
    assert hybrid_pin.load(urdf).loops == ()
