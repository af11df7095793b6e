"""Tests of hybrid_pin.symbolic.command: ``run_symbolic`` writes both files."""

from __future__ import annotations

import yaml

from hybrid_pin import examples
from hybrid_pin.symbolic import run_symbolic


def test_run_symbolic_writes_both_files(tmp_path):
    spec_file = tmp_path / "arm_c.yaml"
    spec_file.write_text(yaml.safe_dump(examples.single_loop_arm("C")), encoding="utf-8")
    args = type("Args", (), {"spec": str(spec_file), "latex": tmp_path / "c.tex",
                             "python": tmp_path / "c.py"})()
    assert run_symbolic(args) == 0
    assert (tmp_path / "c.tex").stat().st_size > 0
    assert "def inverse_dynamics(s, ds, ddu)" in (tmp_path / "c.py").read_text(encoding="utf-8")
