"""Tests of hybrid_pin.symbolic._codegen: only identifiers and plain docstrings are written."""

from __future__ import annotations

import pytest

from hybrid_pin import HybridPinError
from hybrid_pin.symbolic._codegen import FunctionSpec, generate_function


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("name", "doc"), [
    ("f", 'ends the docstring """; import os'),
    ("f", "a backslash \\ here"),
    ("f", "two\nlines"),
    ("f(): pass\nimport os\ndef g", "fine"),
])
def test_item1_codegen_refuses_unsafe_names_and_docstrings(name, doc):
    """generate_function writes only identifiers and one-line plain docstrings."""
    import sympy as sp

    q = sp.Symbol("q", real=True)
    fn = FunctionSpec(name, (("s", (q,)),), (((1,), sp.Matrix([q])),), doc)
    with pytest.raises(HybridPinError, match="this is a bug"):
        generate_function(fn)
