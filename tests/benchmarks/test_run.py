"""Tests of hybrid_pin.benchmarks.run: a whole run and its JSON.

A tiny sample count: every route agrees on τ_u and the JSON has its keys; no timing is asserted
(the figures of a 40-sample run mean nothing)."""

from __future__ import annotations

import json
from pathlib import Path
from types import ModuleType

from _bench import ID_METHODS, N_SAMPLES

#: all routes are exact models of the same tree at the same assembled states: only rounding
#: through different factorizations (and the symbolic cse'd expressions) remains
TOL_SAME = 1e-9

TOP_KEYS = {"machine", "config", "inverse_dynamics", "forward_dynamics", "assembly", "scaling",
            "targets", "per_state", "all_targets_pass", "agree", "profile", "seconds"}
MACHINE_KEYS = {"cpu", "python", "numpy", "pinocchio", "blas_threads", "blas_threads_source"}

STAT_KEYS = {"median", "min", "max", "q1", "q3", "rounds"}
PER_STATE_CALLS = {"constraint_dynamics", "rnea", "inverse_dynamics_warm",
                   "inverse_dynamics_guess", "inverse_dynamics_loads", "inverse_dynamics_payload",
                   "inverse_dynamics_tracker", "assemble_warm", "compute_terms",
                   "forward_dynamics", "assemble_cold", "simulate_step"}
#: the per-state targets of issue 24: ten ratios to constraintDynamics and the cold assembly
N_PER_STATE_TARGETS = 11
PER_STATE_STAT_KEYS = {"median", "p99", "calls", "ratio_to_constraint_dynamics",
                       "p99_ratio_to_constraint_dynamics", "p99_over_median", "passes"}
#: states of the per-state section in the tests (Fig. 10 at 1 kHz: 0.06 s; simulate 59 steps)
N_PER_STATE = 60


def test_forging_run_writes_json(bench: ModuleType, tmp_path: Path) -> None:
    """A whole run on the forging robot: every route agrees and the JSON has its keys."""
    path = tmp_path / "bench.json"
    result = bench.run_benchmark(N_SAMPLES, 1, (1, 2), "forging", quick=True, json_out=path,
                                 profile=True, per_state_calls=N_PER_STATE)
    data = json.loads(path.read_text(encoding="utf-8"))
    assert TOP_KEYS <= set(data)
    assert MACHINE_KEYS <= set(data["machine"])
    idyn = data["inverse_dynamics"]
    assert set(idyn["methods"]) == ID_METHODS
    for entry in idyn["methods"].values():
        assert STAT_KEYS <= set(entry["us_per_sample"])
        assert {"ratio_to_hybrid_pin", "ratio_to_floor", "n_samples"} <= set(entry)
    for name, diff in idyn["max_rel_diff_tau"].items():
        assert diff < TOL_SAME, f"{name}: {diff:.2e}"
    for name, diff in data["forward_dynamics"]["max_rel_diff_ddu"].items():
        assert diff < TOL_SAME, f"{name}: {diff:.2e}"
    assert {"warm_start", "cold_start"} == set(data["assembly"]["methods"])
    assert {"m", "hybrid_pin_us", "floor_us", "exponent", "floor_exponent",
            "rows"} <= set(data["scaling"])
    assert len(data["targets"]) == 4
    assert all({"target", "measured", "pass"} <= set(t) for t in data["targets"])
    assert data["profile"]["top_by_tottime"]
    assert data["agree"] is True
    ps = data["per_state"]
    assert set(ps["calls"]) == PER_STATE_CALLS
    for name, entry in ps["calls"].items():
        assert PER_STATE_STAT_KEYS <= set(entry), name
    assert ps["calls"]["simulate_step"]["calls"] == N_PER_STATE - 1
    assert len(ps["targets"]) == N_PER_STATE_TARGETS
    assert all({"target", "measured", "pass"} <= set(t) for t in ps["targets"])
    assert ps["same"] is True
    wp = data["work_precision"]  # (section 7; its figures: tests/benchmarks/test_work_precision.py)
    assert "skipped" in wp or {"hybrid_pin", "mujoco", "ratio", "targets"} <= set(wp)
    assert "_tau" not in idyn  # arrays kept between sections are not written
    assert result["config"]["samples"] == N_SAMPLES
    assert isinstance(bench.format_report(result), str)
