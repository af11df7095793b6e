"""LaTeX text of symbolic entries: cheap simplification, short floats and line breaking.

Nobody's API: :mod:`hybrid_pin.symbolic.export` uses it to write equations that pdflatex
sets without "Dimension too large" or overfull lines. Everything here acts on the printed
text only; the model's expressions (and the generated numpy module) are never changed.
"""

from __future__ import annotations

import re

from hybrid_pin.symbolic._sympy import require_sympy

#: significant digits of a printed float: 71.064300000000001 prints as 71.0643
FLOAT_DIGITS = 12
#: entries up to this many operations are expanded and get the sin²+cos² → 1 pass
EXPAND_MAX_OPS = 1500
#: entries up to this many operations also go through sympy's trigsimp (seconds beyond)
TRIGSIMP_MAX_OPS = 60
#: estimated printed width of one display line [characters of 10pt math]
LINE_WIDTH = 80


def _pythagoras_add(expr):
    """``a·r·sin²x + a·r·cos²x → a·r`` among the terms of one sum (repeated to a fixpoint)."""
    sp = require_sympy()
    terms = list(sp.Add.make_args(expr))
    changed = True
    while changed:
        changed = False
        by_key: dict = {}
        for k, t in enumerate(terms):
            for f, e in t.as_powers_dict().items():
                if isinstance(f, (sp.sin, sp.cos)) and e.is_Integer and e >= 2:
                    rest = sp.expand(t / f**2)
                    by_key.setdefault((f.args[0], rest, f.func), k)
        for (arg, rest, func), k in list(by_key.items()):
            if func is sp.sin and (arg, rest, sp.cos) in by_key:
                j = by_key[(arg, rest, sp.cos)]
                if j != k:
                    terms = [t for i, t in enumerate(terms) if i not in (j, k)] + [rest]
                    changed = True
                    break
    return sp.Add(*terms)


def simplify_entry(expr):
    """A shorter, equal form of ``expr`` for printing; bounded work by size.

    Entries up to :data:`EXPAND_MAX_OPS` operations are expanded and their ``sin²x + cos²x``
    pairs (same argument, same cofactor) replaced by 1; entries up to
    :data:`TRIGSIMP_MAX_OPS` also go through ``sympy.trigsimp``. Larger entries are
    printed as built.
    """
    sp = require_sympy()
    if not isinstance(expr, sp.Basic) or expr.is_Number:
        return expr
    ops = sp.count_ops(expr)
    if ops > EXPAND_MAX_OPS:
        return expr
    out = sp.expand(expr)
    out = out.replace(lambda e: e.is_Add, _pythagoras_add)
    if sp.count_ops(out) <= TRIGSIMP_MAX_OPS:
        out = sp.trigsimp(out)
    return out if sp.count_ops(out) <= ops else expr


def _short_float(value: float) -> str:
    text = f"{value:.{FLOAT_DIGITS}g}"
    if "e" in text:
        mant, exp = text.split("e")
        return rf"{mant} \cdot 10^{{{int(exp)}}}"
    return text


def make_printer(names: dict):
    """A LaTeX printer with the model's symbol names, ``\\cdot`` and short floats.

    It remembers the text of every object it printed (by identity, for its lifetime):
    :func:`break_lines` prints an entry, then its terms and factors (the same objects) again,
    level by level, and the text of an object printed without options depends on nothing else.
    """
    sp = require_sympy()
    from sympy.printing.latex import LatexPrinter

    class _Printer(LatexPrinter):
        _memo: dict[int, tuple[object, str]]

        def _print(self, expr, **kwargs) -> str:
            if kwargs:  # (exp=..., the power a function is printed with: not remembered)
                return super()._print(expr, **kwargs)
            memo = self.__dict__.setdefault("_memo", {})
            hit = memo.get(id(expr))
            if hit is not None and hit[0] is expr:
                return hit[1]
            tex = super()._print(expr)
            memo[id(expr)] = (expr, tex)  # (the object kept alive: its id stays its own)
            return tex

        def _print_Float(self, expr):  # noqa: N802 (sympy's dispatch name)
            return _short_float(float(expr))

    del sp
    return _Printer({"symbol_names": names, "mul_symbol": "dot"})


def text_width(tex: str) -> int:
    """Rough printed width of ``tex`` [characters]: commands and braces count little."""
    s = re.sub(r"\\(left|right|[bB]igl|[bB]igr)(?![a-zA-Z])", "", tex)
    s = re.sub(r"\\(cdot|quad|,)", "x", s)
    s = re.sub(r"\\([a-zA-Z]+)", r"\1", s)
    return len(re.sub(r"[{} ]", "", s))


def _pieces(expr, printer, width: int) -> list[str]:
    """LaTeX of ``expr`` as pieces whose concatenation (with spaces) is the whole, breakable
    between pieces; a piece is split further only when it is wider than ``width``."""
    tex = printer.doprint(expr)
    if text_width(tex) <= width:
        return [tex]
    if expr.is_Add:
        out: list[str] = []
        for k, t in enumerate(printer._as_ordered_terms(expr)):
            neg = t.could_extract_minus_sign()
            sub = _pieces(-t if neg else t, printer, width)
            sub[0] = ("- " if neg else ("+ " if k else "")) + sub[0]
            out += sub
        return out
    if expr.is_Mul:
        coeff, factors = expr.as_coeff_mul()
        out = []
        if coeff.could_extract_minus_sign():
            out.append("-")
            coeff = -coeff
        if coeff != 1:
            out.append(printer.doprint(coeff) + r" \cdot")
        for k, f in enumerate(factors):
            dot = r" \cdot" if k < len(factors) - 1 else ""
            if f.is_Add:
                sub = _pieces(f, printer, width)
                out += [r"\Bigl(" + sub[0], *sub[1:]]
                out[-1] += r"\Bigr)" + dot
            else:
                sub = _pieces(f, printer, width)
                out += sub
                out[-1] += dot
        return out
    return [tex]


def break_lines(expr, printer, width: int = LINE_WIDTH) -> list[str]:
    """``expr`` printed as display lines, each of estimated width ≤ ``width`` where the
    expression allows (a single atom wider than a line stays whole)."""
    lines: list[str] = []
    cur = ""
    for piece in _pieces(expr, printer, width):
        if cur and text_width(cur + " " + piece) > width:
            lines.append(cur)
            cur = piece
        else:
            cur = f"{cur} {piece}" if cur else piece
    lines.append(cur)
    return lines
