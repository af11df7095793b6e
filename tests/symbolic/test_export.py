"""Tests of hybrid_pin.symbolic.export: the LaTeX equations and the standalone module.

The exported module reproduces τ_u on its own; hostile names (a payload that closes the
docstring, LaTeX commands) come out as data, never as code or markup."""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import json
import re
import subprocess
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from _descriptions import example_arm, renamed

import hybrid_pin
from hybrid_pin.spec import ArmSpec
from hybrid_pin.symbolic import build_symbolic_model, export_latex, export_python


def _with_name(spec: ArmSpec, name: str) -> ArmSpec:
    """The validated ``spec`` under a name the description boundary might refuse."""
    return dataclasses.replace(spec, name=name)


def _payload_name(marker: Path) -> str:
    """The issue's payload: closes the generated docstring and runs a shell command."""
    return f'x""";__import__("os").system("touch {marker}");"""'


def _import(path: Path) -> Any:
    spec = importlib.util.spec_from_file_location("hostile_symbolic_export", path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.no_cpu_budget  # a symbolic build and export: ~3-6 s of CPU whatever the names
def test_item1_robot_name_never_runs_as_code(tmp_path):
    """The payload name: building, exporting and importing the module create no file, and the
    name arrives in the module as data (ROBOT_NAME), not in its docstring."""
    marker = tmp_path / "pwned_hp"
    hostile = _payload_name(marker)
    spec = _with_name(hybrid_pin.spec_from_dict(example_arm("A")), hostile)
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


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("which", ["link", "joint", "loop"])
def test_item1_member_names_never_run_as_code(tmp_path, which):
    """Link, joint and loop names carrying the payload are data in the module too."""
    marker = tmp_path / "pwned_hp"
    hostile = _payload_name(marker)
    old = {"link": "l2", "joint": "q2", "loop": "fourbar"}[which]
    spec = hybrid_pin.spec_from_dict(renamed(example_arm("A"), old, "placeholder"))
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


def _latex_decode(text: str) -> str:
    """The test's own reading of LaTeX text-mode escapes (the inverse of the escaping)."""
    out = text.replace(r"\textbackslash{}", "\0BS").replace(r"\textasciicircum{}", "^")
    out = out.replace(r"\textasciitilde{}", "~")
    out = re.sub(r"\\([{}$&#_%])", r"\1", out)
    return out.replace("\0BS", "\\")


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.no_cpu_budget  # the sympy export costs ~6 s of CPU whatever the name (_budget)
@pytest.mark.parametrize("name", [r"x}\input{/etc/hostname}", r"a\b{c}$d&e#f^g_h%i~j"])
def test_item1_latex_escapes_the_name(tmp_path, name):
    """The .tex holds no unescaped command from the name, and reads back as the name."""
    spec = _with_name(hybrid_pin.spec_from_dict(example_arm("A")), name)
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


#: symbolic vs Pinocchio, relative to max(1, |ref|): both are exact, only rounding differs
TOL = 1e-9
SEED = 7


def test_exported_module_is_standalone_and_reproduces_tau_u(arm_a, tmp_path):
    _, robot, sm = arm_a
    path = export_python(sm, tmp_path / "arm_a_dynamics.py")
    tree = ast.parse(path.read_text(encoding="utf-8"))
    imported = {a.name.split(".")[0] for node in ast.walk(tree)
                if isinstance(node, ast.Import) for a in node.names}
    imported |= {node.module.split(".")[0] for node in ast.walk(tree)
                 if isinstance(node, ast.ImportFrom) and node.module}
    assert imported == {"numpy"}

    from hybrid_pin.reduction import ReducedDynamics

    red = ReducedDynamics(robot)
    rng = np.random.default_rng(SEED)
    cases, ref = [], []
    for _ in range(3):
        u = rng.uniform(-1.0, 1.0, robot.n_u)
        du, ddu = rng.normal(size=robot.n_u), rng.normal(size=robot.n_u)
        res = red.inverse_dynamics(u, du, ddu)
        cases.append({"s": res.s.tolist(), "ds": res.ds.tolist(), "ddu": ddu.tolist(),
                      "dds": res.dds.tolist()})
        ref.append(res.tau_u)
    (tmp_path / "cases.json").write_text(json.dumps(cases), encoding="utf-8")
    numpy_dir = str(Path(np.__file__).resolve().parent.parent)
    code = (
        "import sys, json, importlib.util\n"
        f"sys.path[:] = [p for p in sys.path if 'site-packages' not in p] + [{numpy_dir!r}]\n"
        "assert importlib.util.find_spec('hybrid_pin') is None, 'hybrid_pin is importable'\n"
        "spec = importlib.util.spec_from_file_location('dyn', 'arm_a_dynamics.py')\n"
        "dyn = importlib.util.module_from_spec(spec); spec.loader.exec_module(dyn)\n"
        "out = []\n"
        "for c in json.load(open('cases.json')):\n"
        "    out.append([dyn.inverse_dynamics(c['s'], c['ds'], c['ddu']).tolist(),\n"
        "                dyn.tau_u(c['s'], c['ds'], c['dds']).tolist()])\n"
        "print(json.dumps(out))\n"
    )
    proc = subprocess.run([sys.executable, "-I", "-S", "-c", code], cwd=tmp_path,
                          capture_output=True, text=True, env={}, timeout=120)
    assert proc.returncode == 0, proc.stderr
    for (tau_min, tau_proj), tau_ref in zip(json.loads(proc.stdout), ref):
        scale = max(1.0, np.abs(tau_ref).max())
        assert np.abs(np.array(tau_min) - tau_ref).max() <= TOL * scale
        assert np.abs(np.array(tau_proj) - tau_ref).max() <= TOL * scale


def test_export_latex_writes_the_minimal_form(arm_a_tex):
    text = arm_a_tex  # export_latex of arm A's model, written and read back (conftest.py)
    first, rest = text.split("\n", 1)  # our marker in the header position (a comment), then
    assert first.startswith("% Generated by hybrid_pin")  # the document
    assert rest.startswith(r"\documentclass") and text.rstrip().endswith(r"\end{document}")
    for token in (r"\bar M &= R^T M R", "{M}_{1,1}", "{J_z}_{1,", "{g}_{", r"\dot{q_{1}}"):
        assert token in text
