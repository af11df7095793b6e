"""The README's two commands and .ci/run stay in step."""

from __future__ import annotations

import re

import pytest
from _arms import ROOT


def _readme_commands() -> list[str]:
    text = (ROOT / "README.md").read_text()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    return re.findall(r"```bash\n(.+?)\n```", quick, flags=re.S)


def test_quick_start_has_exactly_two_commands():
    cmds = _readme_commands()
    assert len(cmds) == 2
    assert "hybrid-pin forging" in cmds[0]
    assert "pytest" in cmds[1]
    for cmd in cmds:
        assert "python3 -m venv" in cmd and "pip install" in cmd


def test_ci_runs_exactly_the_readme_test_command():
    ci = (ROOT / ".ci" / "run").read_text().strip().splitlines()
    assert ci[-1].strip() == _readme_commands()[1].strip()
    assert "rm -rf .venv" in "\n".join(ci)  # a fresh environment every run


def test_readme_arm_description_builds_and_assembles():
    """The YAML of "Describing an arm" is a working description: it loads, its mobility is
    its number of actuated joints, it assembles in the stated branch and its inverse
    dynamics run (a newcomer pasted an earlier version that did not load)."""
    import numpy as np
    import yaml

    import hybrid_pin
    from hybrid_pin.assembly import compute_assembly_modes
    from hybrid_pin.reduction import ReducedDynamics

    text = (ROOT / "README.md").read_text()
    section = text.split("## Describing an arm", 1)[1].split("\n## ", 1)[0]
    block = re.findall(r"```yaml\n(.+?)\n```", section, flags=re.S)
    assert len(block) == 2  # the arm, then "Hydraulic cylinders as parts"
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(yaml.safe_load(block[0])))
    assert list(robot.u_names) == ["q1", "qk2", "q3"]
    u = np.array([0.3, 0.1, -0.4])
    s = robot.assemble(u)
    _, jz = robot.split_jacobian(s)
    assert np.linalg.matrix_rank(jz) == jz.shape[0]  # J_z invertible: mobility = n_u
    assert compute_assembly_modes(robot, s) == {"lift": -1}
    tau = ReducedDynamics(robot).inverse_dynamics(u, np.zeros(3), np.zeros(3)).tau_u
    # holding the boom against gravity from below, the cylinder pushes (extension force > 0)
    assert np.all(np.isfinite(tau)) and tau[1] > 0.0


def test_readme_cylinder_description_builds_with_its_push_and_pull():
    """The YAML of "Hydraulic cylinders as parts" is a whole description: it builds, its
    cylinder's push and pull are relief × π bore²/4 and relief × π (bore² − rod²)/4 by hand
    (1e-12 relative: two roundings), and holding the boom up the cylinder pushes."""
    import math

    import numpy as np
    import yaml

    import hybrid_pin
    from hybrid_pin.actuators import effort_bounds
    from hybrid_pin.reduction import ReducedDynamics

    text = (ROOT / "README.md").read_text()
    section = text.split("## Describing an arm", 1)[1].split("\n## ", 1)[0]
    data = yaml.safe_load(re.findall(r"```yaml\n(.+?)\n```", section, flags=re.S)[1])
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))
    assert list(robot.u_names) == ["q1", "lift_stroke"]
    lower, upper = effort_bounds(robot)
    relief, bore, rod = 25.0e6, 0.110, 0.070
    assert upper[1] == pytest.approx(relief * math.pi * bore**2 / 4, rel=1e-12)
    assert lower[1] == pytest.approx(-relief * math.pi * (bore**2 - rod**2) / 4, rel=1e-12)
    u = np.array([0.0, 0.4])
    tau = ReducedDynamics(robot).inverse_dynamics(u, np.zeros(2), np.zeros(2)).tau_u
    assert 0.0 < tau[1] < upper[1]
