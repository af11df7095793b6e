"""Tests of hybrid_pin.symbolic._latex: short floats, no Pythagoras pairs, pdflatex."""

from __future__ import annotations

import re
import shutil
import subprocess

import pytest
import sympy as sp

from hybrid_pin.symbolic import export_latex

#: a float printed with this many significant digits or more is rounding noise
NOISY_DIGITS = 15
_FLOAT = re.compile(r"\d+\.\d+")
_SQUARE = r"\\{f}\^\{{2\}}\{{\\left\((?P<arg>.*?) \\right\)\}}"
_PAIRS = [re.compile(_SQUARE.format(f=a) + r" \+ " + _SQUARE.format(f=b).replace("arg>", "arg2>"))
          for a, b in (("sin", "cos"), ("cos", "sin"))]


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
def latex_exports(arm_a_tex, forging_sm, tmp_path_factory):
    """The LaTeX export of arm A (the session's) and of the forging robot (of the session's
    model), once per module (each test reads its own copy: the forging export takes ~15 s)."""
    forging = export_latex(forging_sm, tmp_path_factory.mktemp("tex_forging") / "model.tex")
    return {"A": arm_a_tex, "forging": forging.read_text(encoding="utf-8")}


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
