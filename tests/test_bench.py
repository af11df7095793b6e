"""hybrid_pin.benchmarks on a tiny sample count: all routes agree on τ_u and the JSON is complete.

``scripts/bench.py`` and ``hybrid-pin bench`` are thin entry points over the package; the last
tests check that both reach its parser and its run.

No timing is asserted (the figures of a 40-sample run mean nothing); the speed targets are the
benchmark's report, not a test.
"""

from __future__ import annotations

import importlib.util
import json
import sys
from pathlib import Path
from types import ModuleType

import numpy as np
import pytest

from hybrid_pin import benchmarks, cli
from hybrid_pin.kernels import BATCH_MIN_SAMPLES

ROOT = Path(__file__).resolve().parent.parent
BENCH_SCRIPT = ROOT / "scripts" / "bench.py"

#: all routes are exact models of the same tree at the same assembled states: only rounding
#: through different factorizations (and the symbolic cse'd expressions) remains
TOL_SAME = 1e-9
#: enough samples that hybrid_pin takes its batch path (the one the full benchmark times)
N_SAMPLES = BATCH_MIN_SAMPLES + 8
TOP_KEYS = {"machine", "config", "inverse_dynamics", "forward_dynamics", "assembly", "scaling",
            "targets", "per_state", "all_targets_pass", "agree", "profile", "seconds"}
MACHINE_KEYS = {"cpu", "python", "numpy", "pinocchio", "blas_threads", "blas_threads_source"}
ID_METHODS = {"hybrid_pin", "symbolic", "full_dae", "floor"}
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


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    """The benchmark package."""
    return benchmarks


@pytest.fixture(scope="module")
def bench_script() -> ModuleType:
    """scripts/bench.py imported as a module."""
    spec = importlib.util.spec_from_file_location("hybrid_pin_bench_script", BENCH_SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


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
    assert "_tau" not in idyn  # arrays kept between sections are not written
    assert result["config"]["samples"] == N_SAMPLES
    assert isinstance(bench.format_report(result), str)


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
    assert [t["pass"] in (True, False) for t in targets] == [True] * N_PER_STATE_TARGETS


def test_main_quick_arguments(bench_script: ModuleType, tmp_path: Path, capsys) -> None:
    """scripts/bench.py parses its options and prints the table (tiny run, single-loop arm);
    the progress lines go to stderr, the table to stdout."""
    path = tmp_path / "out" / "b.json"
    code = bench_script.main(["--samples", str(N_SAMPLES), "--repeats", "1", "--robot", "A",
                              "--json", str(path), "--quick"])
    assert code == 0
    assert path.is_file()
    captured = capsys.readouterr()
    assert "1. inverse dynamics" in captured.out and "5. targets" in captured.out
    assert "[bench] inverse dynamics" in captured.err and "[bench]" not in captured.out


def test_script_json_default_is_the_source_tree_out(bench_script: ModuleType) -> None:
    """From a source tree the script writes out/bench.json at the top of the tree; the
    package (``hybrid-pin bench``) writes out/bench.json under the working directory."""
    assert bench_script.build_parser().get_default("json") == ROOT / "out" / "bench.json"
    assert benchmarks.build_parser().get_default("json") == Path("out") / "bench.json"


def test_cli_bench_runs_the_package(tmp_path: Path, capsys) -> None:
    """``hybrid-pin bench ...`` runs hybrid_pin.benchmarks (no script, works from a wheel)."""
    path = tmp_path / "b.json"
    code = cli.main(["bench", "--samples", str(N_SAMPLES), "--repeats", "1", "--robot", "A",
                     "--json", str(path), "--quick"])
    assert code == 0
    assert json.loads(path.read_text(encoding="utf-8"))["agree"] is True
    assert "5. targets" in capsys.readouterr().out


def test_cli_bench_passes_options_through(capsys) -> None:
    """``hybrid-pin bench --help`` reaches the script's own parser (its --quick, --json)."""
    for argv in (["bench", "--help"], ["bench", "--", "--help"]):
        with pytest.raises(SystemExit) as exc:
            cli.main(argv)
        assert exc.value.code == 0
        printed = capsys.readouterr().out
        assert "--quick" in printed and "--json" in printed and "--samples" in printed
        assert printed.startswith("usage: hybrid-pin bench")


def test_cli_rejects_unknown_options_elsewhere(capsys) -> None:
    with pytest.raises(SystemExit) as exc:
        cli.main(["check", "robots/forging/forging.yaml", "--quick"])
    assert exc.value.code == 2
    assert "unrecognized arguments: --quick" in capsys.readouterr().err
