"""sympy, imported on first use (the ``[symbolic]`` extra), and exact numbers from the spec.

Nothing in :mod:`hybrid_pin.symbolic` imports sympy when the package is imported; every
function that builds or prints expressions calls :func:`require_sympy`, which raises
:class:`~hybrid_pin.exceptions.MissingDependencyError` with the pip command when sympy is not
installed. The helpers below turn the spec's floats into exact sympy numbers and keep the
expressions small.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import ModuleType
from typing import TYPE_CHECKING

import numpy as np

from hybrid_pin._extras import require_module

if TYPE_CHECKING:
    import sympy

__all__ = ["INSTALL_SYMBOLIC", "require_sympy", "exact", "const_matrix", "tidy", "tidy_matrix",
           "stack"]

#: how to install what the symbolic model needs
INSTALL_SYMBOLIC = "pip install 'hybrid_pin[symbolic]'"
#: expressions with at most this many operations are tidied (angle sums folded); larger ones
#: are left to cse, which is far cheaper than simplifying them
_TIDY_MAX_OPS = 40


def require_sympy() -> ModuleType:
    """The sympy module.

    Raises:
        MissingDependencyError: sympy is not installed (says how to install it).
    """
    return require_module("sympy", "the symbolic model needs sympy, which is not installed: "
                                   f"{INSTALL_SYMBOLIC}")


def exact(x: float) -> sympy.Expr:
    """A number from the spec as an exact sympy number when it is a short decimal."""
    sp = require_sympy()
    x = float(x)
    if abs(x) < 1e-15:
        return sp.Integer(0)
    if abs(x - round(x)) < 1e-15:
        return sp.Integer(int(round(x)))
    r = sp.Rational(x).limit_denominator(10**6)
    if abs(float(r) - x) <= 1e-16 * abs(x):
        return r
    return sp.Float(x, 17)


def tidy(expr: sympy.Expr) -> sympy.Expr:
    """Fold cos a cos b - sin a sin b into cos(a + b) etc. (Fu's TR10i) on small expressions.

    Full ``trigsimp`` gives the same forms on rotation products but costs ~20x more.
    """
    sp = require_sympy()
    from sympy.simplify.fu import TR10i

    if expr.is_number or sp.count_ops(expr) > _TIDY_MAX_OPS:
        return expr
    return TR10i(expr)


def tidy_matrix(mat: sympy.Matrix) -> sympy.Matrix:
    """:func:`tidy` applied to every entry of ``mat``."""
    return mat.applyfunc(tidy)


def const_matrix(arr: np.ndarray) -> sympy.Matrix:
    """A 2-D numpy array as a sympy matrix of exact numbers (:func:`exact`)."""
    sp = require_sympy()
    return sp.Matrix(np.asarray(arr).shape[0], np.asarray(arr).shape[1],
                     [exact(v) for v in np.asarray(arr).ravel()])


def stack(mats: Sequence[sympy.Matrix]) -> sympy.Matrix:
    """The entries of ``mats`` (each in C order) stacked into one column."""
    sp = require_sympy()
    out: list[sympy.Expr] = []
    for m in mats:
        out.extend(list(m))
    return sp.Matrix(len(out), 1, out)
