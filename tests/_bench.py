"""Sizes of the benchmark tests' runs (tests/benchmarks/, tests/cli/test_bench.py, tests/test_bench.py)."""

from __future__ import annotations

from hybrid_pin.kernels import BATCH_MIN_SAMPLES

#: enough samples that hybrid_pin takes its batch path (the one the full benchmark times)
N_SAMPLES = BATCH_MIN_SAMPLES + 8

ID_METHODS = {"hybrid_pin", "symbolic", "full_dae", "floor"}
