"""Tests of hybrid_pin.benchmarks.per_state (section 6): the per-state calls.

No timing is asserted; every call must give what constraintDynamics and the reference pass
give at the same states."""

from __future__ import annotations

from types import ModuleType

#: all routes are exact models of the same tree at the same assembled states: only rounding
#: through different factorizations (and the symbolic cse'd expressions) remains
TOL_SAME = 1e-9

#: states of the per-state section in the tests (Fig. 10 at 1 kHz: 0.06 s; simulate 59 steps)
N_PER_STATE = 60


def test_per_state_agrees_with_constraint_dynamics(bench: ModuleType) -> None:
    """Section 6 on the forging robot: every per-state call gives what constraintDynamics and the
    reference pass give at the same states (ü, τ_u, s); the simulate chunks stay closed."""
    _, robot = bench.load_case("forging")
    out = bench.bench_per_state("forging", robot, N_PER_STATE)
    assert out["n_calls"] == N_PER_STATE
    for name, diff in out["max_rel_diff"].items():
        assert diff < TOL_SAME, f"{name}: {diff:.2e}"
    assert out["max_rel_diff"]["forward_dynamics_vs_constraint_dynamics"] < TOL_SAME
    assert out["simulate_max_residual"] < 1e-10
    for name in ("inverse_dynamics_tracker", "inverse_dynamics_guess", "inverse_dynamics_loads",
                 "inverse_dynamics_payload"):
        assert out["fallbacks"][name] <= 1, name  # only the cold first state
    targets = bench.evaluate_per_state_targets(out)
    assert [t["pass"] in (True, False) for t in targets] == [True] * 11  # (10 ratios, cold)
