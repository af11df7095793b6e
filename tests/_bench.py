"""Sizes of the benchmark tests' runs (tests/benchmarks/, tests/cli/test_bench.py, tests/test_bench.py)."""

from __future__ import annotations

#: a short trajectory (the compiled walk, the path the full benchmark times, serves any length)
N_SAMPLES = 40

ID_METHODS = {"hybrid_pin", "symbolic", "full_dae", "floor"}
