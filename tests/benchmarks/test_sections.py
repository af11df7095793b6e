"""Tests of hybrid_pin.benchmarks.sections: the routes of sections 1-4 agree.

On a tiny sample count the symbolic model, the full DAE and hybrid_pin give the same τ_u; no
timing is asserted."""

from __future__ import annotations

from types import ModuleType

import numpy as np
from _bench import ID_METHODS, N_SAMPLES

#: all routes are exact models of the same tree at the same assembled states: only rounding
#: through different factorizations (and the symbolic cse'd expressions) remains
TOL_SAME = 1e-9


def test_single_loop_arm_routes_agree(bench: ModuleType) -> None:
    """On single_loop_arm('A'): symbolic, full DAE and hybrid_pin give the same τ_u."""
    spec, robot = bench.load_case("A")
    out = bench.bench_inverse_dynamics("A", spec, robot, N_SAMPLES, repeats=1)
    assert set(out["methods"]) == ID_METHODS
    for name, diff in out["max_rel_diff_tau"].items():
        assert diff < TOL_SAME, f"{name}: {diff:.2e}"
    assert out["max_abs_diff_s"] < 1e-10
    assert np.all(np.isfinite(out["_tau"]))


def test_scaling_chain_arms_agree(bench: ModuleType) -> None:
    """chain_arm(1), chain_arm(2): τ_u of hybrid_pin equals the KKT route; strokes assemble."""
    out = bench.bench_scaling((1, 2), N_SAMPLES, repeats=1)
    assert out["m"] == [1, 2]
    for row in out["rows"]:
        assert row["max_rel_diff_tau_vs_full_dae"] < TOL_SAME
        assert row["max_residual"] < 1e-10
    assert np.isfinite(out["exponent"])
