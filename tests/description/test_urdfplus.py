"""Tests of hybrid_pin.description.urdfplus: URDF+ as other tools write it (issue 15).

Oracles independent of the reader: Pinocchio's constrained dynamics (``constraintDynamics`` on
the closed tree). The files in ``tests/data/urdfplus/`` were written for these tests from the
URDF+ schema (continuous joints, a capitalised "True", no ``hp:`` attribute)."""

from __future__ import annotations

import re

import numpy as np
import pytest
from _arms import kkt_dynamics
from _descriptions import URDFPLUS_FILES, urdfplus_path

import hybrid_pin
from hybrid_pin import UrdfLoopError
from hybrid_pin.reduction import ReducedDynamics

#: τ_u (and ü) against Pinocchio's constrained dynamics, relative: a different algorithm
#: (proximal, mu = 1e-12) on O(1) terms; the issue asks 1e-9
DYN_REL_TOL = 1e-9
#: Pinocchio's proximal settings: accuracy, mu (0 gives NaN on the redundant axial rows of a
#: planar loop), iterations
#: the loops close to the assembly's tolerance [m]
CLOSE_TOL = 1e-10


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), 1.0))


@pytest.mark.parametrize(("name", "types"), [("four_bar", ["A"]),
                                             ("six_bar", ["B", "generic"])])
def test_plain_urdfplus_loads_with_inferred_records(name, types):
    """No hp: attribute: loops, members, types, u (the capitalised "True"), continuous joints
    as one unbounded coordinate each, a branch from the zero configuration."""
    robot = hybrid_pin.load(urdfplus_path(name))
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


@pytest.mark.parametrize("name", URDFPLUS_FILES)
def test_plain_urdfplus_tau_matches_constraint_dynamics(name):
    """τ_u of Eq. (17) drives Pinocchio's constrained forward dynamics to our ü and s̈."""
    robot = hybrid_pin.load(urdfplus_path(name))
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


def _broken(name: str, *edits: tuple[str, str]) -> str:
    text = urdfplus_path(name).read_text(encoding="utf-8")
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
