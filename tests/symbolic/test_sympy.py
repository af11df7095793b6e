"""Tests of hybrid_pin.symbolic._sympy: sympy imported on first use (the [symbolic] extra)."""

from __future__ import annotations

import sys

import pytest
from _arms import run_without

import hybrid_pin as hp
from hybrid_pin.symbolic import build_symbolic_model, export_latex


def test_missing_sympy_raises_with_the_pip_command(arm_a, tmp_path, monkeypatch):
    """Without sympy, building and exporting say how to install the extra."""
    spec, _, sm = arm_a
    monkeypatch.setitem(sys.modules, "sympy", None)  # import of it raises ImportError
    for call in (lambda: build_symbolic_model(spec),
                 lambda: export_latex(sm, tmp_path / "a.tex")):
        with pytest.raises(hp.MissingDependencyError,
                           match=r"pip install 'hybrid_pin\[symbolic\]'"):
            call()
    assert not (tmp_path / "a.tex").exists()


def test_package_imports_without_sympy():
    """``import hybrid_pin.symbolic`` needs no sympy until a model is built."""
    proc = run_without(["sympy"], "import hybrid_pin.symbolic as s\n"
                       "assert callable(s.build_symbolic_model) and "
                       "callable(s.add_symbolic_arguments)\n")
    assert proc.returncode == 0, proc.stderr
