"""The guide's code runs (issue 27): the ``python`` blocks of every page of the guide, the
tutorial walked end to end, and the descriptions of "Describing an arm" (moved from the README
with their tests).

A page's ``python`` blocks run in order in one namespace, from the repository's root (the
paths they name are relative to it); a block written as a ``{code-block}`` directive is an
illustration that needs what a test cannot have (a cluster, a generated module) and is not
run. These tests need no Sphinx.
"""

from __future__ import annotations

import math
import os
import re
import subprocess
import sys

import numpy as np
import pytest
import yaml
from _arms import ROOT

import hybrid_pin
from hybrid_pin.actuators import effort_bounds
from hybrid_pin.assembly import compute_assembly_modes
from hybrid_pin.reduction import ReducedDynamics

DOCS = ROOT / "docs"
PAGES = sorted([*(DOCS / "guide").glob("*.md"), *(DOCS / "explanations").glob("*.md"),
                DOCS / "getting-started" / "install.md", DOCS / "getting-started" / "forging.md"])


def _blocks(text: str, lang: str) -> list[str]:
    return re.findall(rf"^```{lang}\n(.+?)\n```", text, flags=re.S | re.M)


@pytest.mark.parametrize("page", PAGES, ids=lambda p: f"{p.parent.name}/{p.name}")
def test_python_blocks_of_the_page_run(page, monkeypatch):
    monkeypatch.chdir(ROOT)
    namespace: dict = {"__name__": "__docs__"}
    for k, block in enumerate(_blocks(page.read_text(encoding="utf-8"), "python")):
        try:
            exec(compile(block, f"{page.name}[block {k}]", "exec"), namespace)
        except Exception as exc:  # noqa: BLE001 - report which block of which page
            pytest.fail(f"{page.relative_to(ROOT)} block {k} raised {exc!r}:\n{block}")


def test_the_tutorial_walks_from_an_empty_folder(tmp_path):
    """Every step of "Your first cylinder arm" in an empty folder: the YAML saved, each
    ``hybrid-pin`` command exits 0 and writes what the page says, the Python block runs (its
    own asserts: the boom rose, the loop stayed closed)."""
    text = (DOCS / "getting-started" / "tutorial.md").read_text(encoding="utf-8")
    (yaml_block,) = _blocks(text, "yaml")
    (tmp_path / "crane.yaml").write_text(yaml_block + "\n", encoding="utf-8")
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(
        [str(ROOT), *filter(None, [os.environ.get("PYTHONPATH")])]))
    commands = _blocks(text, "bash")
    assert [c.split()[1] for c in commands] == ["check", "view", "statics"]
    for cmd in commands:
        args = cmd.split()
        assert args[0] == "hybrid-pin"
        proc = subprocess.run([sys.executable, "-m", "hybrid_pin", *args[1:], "--no-browser"]
                              if args[1] == "view" else [sys.executable, "-m", "hybrid_pin",
                                                          *args[1:]],
                              cwd=tmp_path, env=env, capture_output=True, text=True)
        assert proc.returncode == 0, f"{cmd}:\n{proc.stderr}"
    assert (tmp_path / "crane.html").exists()
    assert {p.name for p in (tmp_path / "statics").iterdir()} >= {
        "statics.csv", "envelope.json", "hydraulics.csv", "statics.png"}
    (block,) = _blocks(text, "python")
    cwd = os.getcwd()
    try:
        os.chdir(tmp_path)
        exec(compile(block, "tutorial.md", "exec"), {"__name__": "__docs__"})
    finally:
        os.chdir(cwd)


def _describing_yaml() -> list[str]:
    blocks = _blocks((DOCS / "guide" / "describing.md").read_text(encoding="utf-8"), "yaml")
    assert len(blocks) == 2  # the arm, then "Hydraulic cylinders as parts"
    return blocks


def test_arm_description_builds_and_assembles():
    """The YAML of "Describing an arm" is a working description: it loads, its mobility is
    its number of actuated joints, it assembles in the stated branch and its inverse
    dynamics run (a newcomer pasted an earlier version that did not load)."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(yaml.safe_load(_describing_yaml()[0])))
    assert list(robot.u_names) == ["q1", "qk2", "q3"]
    u = np.array([0.3, 0.1, -0.4])
    s = robot.assemble(u)
    _, jz = robot.split_jacobian(s)
    assert np.linalg.matrix_rank(jz) == jz.shape[0]  # J_z invertible: mobility = n_u
    assert compute_assembly_modes(robot, s) == {"lift": -1}
    tau = ReducedDynamics(robot).inverse_dynamics(u, np.zeros(3), np.zeros(3)).tau_u
    # holding the boom against gravity from below, the cylinder pushes (extension force > 0)
    assert np.all(np.isfinite(tau)) and tau[1] > 0.0


def test_cylinder_description_builds_with_its_push_and_pull():
    """The YAML of "Hydraulic cylinders as parts" is a whole description: it builds, its
    cylinder's push and pull are relief × π bore²/4 and relief × π (bore² − rod²)/4 by hand
    (1e-12 relative: two roundings), and holding the boom up the cylinder pushes."""
    data = yaml.safe_load(_describing_yaml()[1])
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))
    assert list(robot.u_names) == ["q1", "lift_stroke"]
    lower, upper = effort_bounds(robot)
    relief, bore, rod = 25.0e6, 0.110, 0.070
    assert upper[1] == pytest.approx(relief * math.pi * bore**2 / 4, rel=1e-12)
    assert lower[1] == pytest.approx(-relief * math.pi * (bore**2 - rod**2) / 4, rel=1e-12)
    u = np.array([0.0, 0.4])
    tau = ReducedDynamics(robot).inverse_dynamics(u, np.zeros(2), np.zeros(2)).tau_u
    assert 0.0 < tau[1] < upper[1]


def test_tutorial_uses_the_guide_cylinder():
    """The tutorial's arm is the guide's cylinder description (one text, two pages)."""
    text = (DOCS / "getting-started" / "tutorial.md").read_text(encoding="utf-8")
    assert _blocks(text, "yaml")[0] == _describing_yaml()[1]
