"""Tests of hybrid_pin.symbolic: the symbolic model against Pinocchio, its exports, its errors."""

from __future__ import annotations

import ast
import dataclasses
import importlib.util
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import sympy as sp
import yaml
from _arms import run_without

import hybrid_pin as hp
from hybrid_pin import examples
from hybrid_pin.symbolic import (
    build_symbolic_model,
    export_latex,
    export_python,
    run_symbolic,
)

ROOT = Path(__file__).resolve().parent.parent
SCRIPT = ROOT / "scripts" / "compare_symbolic.py"
#: symbolic vs Pinocchio, relative to max(1, |ref|): both are exact, only rounding differs
TOL = 1e-9
SEED = 7


def _load_script():
    spec = importlib.util.spec_from_file_location("compare_symbolic", SCRIPT)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def compare_script():
    return _load_script()


@pytest.fixture(scope="module")
def arm_a():
    spec = hp.spec_from_dict(examples.single_loop_arm("A"))
    robot = hp.build_robot(spec)
    sm = build_symbolic_model(spec, list(robot.model.names[1:]), list(robot.z_names))
    return spec, robot, sm


@pytest.mark.parametrize("arm", ["A", "B", "C", "D", "A_cylinder"])
def test_comparison_passes_on_example_arms(compare_script, arm):
    res = compare_script.compare(arm, samples=3)
    failed = [r["quantity"] for r in res["symbolic"] if not r["pass"]]
    assert res["pass"], failed
    assert {r["quantity"] for r in res["symbolic"]} >= {"R", "M_bar", "C_bar u_dot", "G_bar",
                                                        "tau_u", "J_u", "J_z"}


def test_comparison_fails_when_a_loop_length_changes(compare_script):
    spec = hp.spec_from_dict(examples.single_loop_arm("A"))
    k2 = spec.link("k2")
    xyz = k2.joint.origin.xyz
    moved = dataclasses.replace(k2, joint=dataclasses.replace(
        k2.joint, origin=dataclasses.replace(k2.joint.origin, xyz=(xyz[0] + 0.01, *xyz[1:]))))
    links = tuple(moved if lk.name == "k2" else lk for lk in spec.links)
    wrong = dataclasses.replace(spec, links=links)
    res = compare_script.compare("A", samples=3, spec_override=wrong)
    failed = {r["quantity"] for r in res["symbolic"] if not r["pass"]}
    assert not res["pass"]
    assert {"residual", "R", "tau_u"} <= failed


def test_forging_comparison_lists_only_excluded_paper_entries(compare_script):
    res = compare_script.compare("forging", samples=4)
    assert res["pass"], [r for r in res["symbolic"] if not r["pass"]]
    paper = compare_script.load_paper()
    listed = {r["excluded_as"] for r in res["paper"]["disagreements"]}
    assert listed <= set(paper.EXCLUDED)
    assert "omega_9 z component" in listed and compare_script.JZ_KEY in listed
    json.dumps(res)  # the result is JSON-serialisable


def test_rows_and_orders_match_the_pinocchio_model(arm_a):
    _, robot, sm = arm_a
    assert sm.joint_names == tuple(robot.model.names[1:])
    assert sm.u_names == robot.u_names and sm.z_names == robot.z_names
    for lp in robot.loops:
        np.testing.assert_allclose(sm.rows[lp.name], lp.rows, atol=1e-12)


def test_coriolis_equals_christoffel_form(arm_a):
    """C ṡ from the per-body Lagrange form equals Σ Γ_ijk ṡ_j ṡ_k of M (Christoffel)."""
    _, robot, sm = arm_a
    s_vec, ds_vec = sp.Matrix(sm.s), sp.Matrix(sm.ds)
    n = sm.nq
    dM = [sm.M.diff(q) for q in sm.s]
    c = [sum(sp.Rational(1, 2) * (dM[k][i, j] + dM[j][i, k] - dM[i][j, k])
             * ds_vec[j] * ds_vec[k] for j in range(n) for k in range(n)) for i in range(n)]
    f = sp.lambdify([s_vec, ds_vec], c, "numpy", cse=True)
    rng = np.random.default_rng(SEED)
    for _ in range(3):
        s = robot.assemble(rng.uniform(-1.0, 1.0, robot.n_u))
        ds = robot.velocity(s, rng.normal(size=robot.n_u))
        ref = np.array(f(s, ds), dtype=float)
        got = sm.compute_coriolis(s, ds)
        assert np.abs(got - ref).max() <= TOL * max(1.0, np.abs(ref).max())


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


def test_export_latex_writes_the_minimal_form(arm_a, tmp_path):
    _, _, sm = arm_a
    text = export_latex(sm, tmp_path / "arm.tex").read_text(encoding="utf-8")
    first, rest = text.split("\n", 1)  # our marker in the header position (a comment), then
    assert first.startswith("% Generated by hybrid_pin")  # the document
    assert rest.startswith(r"\documentclass") and text.rstrip().endswith(r"\end{document}")
    for token in (r"\bar M &= R^T M R", "{M}_{1,1}", "{J_z}_{1,", "{g}_{", r"\dot{q_{1}}"):
        assert token in text


def test_run_symbolic_writes_both_files(tmp_path):
    spec_file = tmp_path / "arm_c.yaml"
    spec_file.write_text(yaml.safe_dump(examples.single_loop_arm("C")), encoding="utf-8")
    args = type("Args", (), {"spec": str(spec_file), "latex": tmp_path / "c.tex",
                             "python": tmp_path / "c.py"})()
    assert run_symbolic(args) == 0
    assert (tmp_path / "c.tex").stat().st_size > 0
    assert "def inverse_dynamics(s, ds, ddu)" in (tmp_path / "c.py").read_text(encoding="utf-8")


def test_6d_closure_is_rejected_naming_the_loop():
    spec = hp.spec_from_dict(examples.set_closure_kind(examples.single_loop_arm("A"), "6d"))
    with pytest.raises(hp.HybridPinError, match="fourbar"):
        build_symbolic_model(spec)


def test_bad_joint_order_is_rejected_naming_the_joints(arm_a):
    spec, _, _ = arm_a
    with pytest.raises(hp.HybridPinError, match="qk2"):
        build_symbolic_model(spec, ["q1", "q2", "qk1", "q3"])


# ------------------------------------------------------------------------------ the [symbolic] extra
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


# ------------------------------------------------------------------------------ LaTeX export
#: a float printed with this many significant digits or more is rounding noise
NOISY_DIGITS = 15
_FLOAT = re.compile(r"\d+\.\d+")
_SQUARE = r"\\{f}\^\{{2\}}\{{\\left\((?P<arg>.*?) \\right\)\}}"
_PAIRS = [re.compile(_SQUARE.format(f=a) + r" \+ " + _SQUARE.format(f=b).replace("arg>", "arg2>"))
          for a, b in (("sin", "cos"), ("cos", "sin"))]


@pytest.fixture(scope="module")
def forging_sm():
    return build_symbolic_model(hp.load_spec(ROOT / "robots" / "forging" / "forging.yaml"))


def _assert_clean_tex(text: str) -> None:
    noisy = [m for m in _FLOAT.findall(text) if len(m.replace(".", "").lstrip("0")) >= NOISY_DIGITS]
    assert not noisy, noisy[:5]
    for pat in _PAIRS:
        pairs = [m.group(0) for m in pat.finditer(text) if m.group("arg") == m.group("arg2")]
        assert not pairs, pairs[:3]
    assert "breqn" not in text and "dmath" not in text


def test_latex_simplifies_pythagoras_and_prints_short_floats():
    from hybrid_pin.symbolic._latex import break_lines, make_printer, simplify_entry

    x, a, b = sp.symbols("x a b")
    assert simplify_entry(a * b * sp.sin(x) ** 2 + a * b * sp.cos(x) ** 2 + x) == a * b + x
    printer = make_printer({})
    assert printer.doprint(sp.Float("71.064300000000001") * x) == r"71.0643 \cdot x"
    assert printer.doprint(sp.Float("1.5e-17")) == r"1.5 \cdot 10^{-17}"
    long_sum = sum(sp.Symbol(f"a{k}") * sp.sin(x + k) for k in range(40))
    assert len(break_lines(long_sum, printer)) > 5


@pytest.fixture(scope="module")
def latex_exports(arm_a, forging_sm, tmp_path_factory):
    """The LaTeX export of arm A and of the forging robot, once per module (each test reads
    its own copy: the forging export takes ~15 s)."""
    return {arm: export_latex(sm, tmp_path_factory.mktemp(f"tex_{arm}") / "model.tex").read_text(
        encoding="utf-8") for arm, sm in (("A", arm_a[2]), ("forging", forging_sm))}


@pytest.mark.parametrize("arm", ["A", "forging"])
def test_latex_export_has_no_float_noise_or_pythagoras_pairs(arm, latex_exports):
    _assert_clean_tex(latex_exports[arm])


@pytest.mark.skipif(shutil.which("pdflatex") is None,
                    reason="pdflatex not installed (apt-get install texlive-latex-base)")
@pytest.mark.parametrize("arm", ["A", "forging"])
def test_latex_export_compiles_with_pdflatex(arm, latex_exports, tmp_path):
    tex = tmp_path / "model.tex"
    tex.write_text(latex_exports[arm], encoding="utf-8")
    proc = subprocess.run(["pdflatex", "-interaction=nonstopmode", "-halt-on-error", tex.name],
                          cwd=tmp_path, capture_output=True, text=True, timeout=300,
                          check=False)
    log = (tmp_path / "model.log").read_text(encoding="utf-8", errors="replace")
    assert proc.returncode == 0, log[-3000:]
    assert (tmp_path / "model.pdf").stat().st_size > 0
    assert "Dimension too large" not in log
    assert "Overfull" not in log, [ln for ln in log.splitlines() if "Overfull" in ln][:5]
