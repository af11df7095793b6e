"""Tests of hybrid_pin.symbolic.source: the generated module's source and its safety check."""

from __future__ import annotations

import numpy as np
import pytest
from _descriptions import example_arm, renamed

import hybrid_pin
from hybrid_pin import HybridPinError
from hybrid_pin.symbolic import build_symbolic_model
from hybrid_pin.symbolic import source as symbolic_model

#: the generated symbolic functions agree to rounding when only the joint names differ
SYMBOLIC_TOL = 1e-12
SEED = 11


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_item1_injected_statement_is_caught(monkeypatch):
    """The AST check refuses a module with a statement the generator does not write."""
    monkeypatch.setattr(symbolic_model, "TEMPLATE",
                        symbolic_model.TEMPLATE + "\nimport os\nos.getcwd()\n")
    spec = hybrid_pin.spec_from_dict(example_arm("A"))
    with pytest.raises(HybridPinError, match="this is a bug"):
        build_symbolic_model(spec)


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.no_cpu_budget  # a symbolic build and export: ~3-6 s of CPU whatever the names
def test_item1_joint_names_that_clash_with_generated_code():
    """Joints called like the generated code's own names (s, ds, float, numpy), like another
    joint's fallback (s1) or differently but equal after Python's NFKC rewrite (ﬁ, fi) give
    the same numbers as the plain names: no shadowing, no merged coordinates."""
    plain = hybrid_pin.spec_from_dict(example_arm("A"))
    rng = np.random.default_rng(SEED)
    s = rng.uniform(-1, 1, 5)
    ds = rng.uniform(-1, 1, 5)
    ref = build_symbolic_model(plain)
    hostile = {"q1": "s", "q2": "float", "q3": "s1", "qk1": "\ufb01", "qk2": "fi"}
    d = example_arm("A")
    for old, new in hostile.items():
        d = renamed(d, old, new)
    sm = build_symbolic_model(hybrid_pin.spec_from_dict(d))
    assert sm.joint_names == tuple(hostile[n] for n in ref.joint_names)
    assert len(set(map(str, sm.s))) == len(sm.s)
    for got, want in ((sm.compute_residual(s), ref.compute_residual(s)),
                      (sm.compute_mass_matrix(s), ref.compute_mass_matrix(s)),
                      (sm.compute_coriolis(s, ds), ref.compute_coriolis(s, ds))):
        np.testing.assert_allclose(got, want, rtol=0, atol=SYMBOLIC_TOL)
