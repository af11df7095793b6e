"""Tests of scripts/bench.py: a thin entry point over hybrid_pin.benchmarks.

No timing is asserted (the figures of a tiny run mean nothing)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path
from types import ModuleType

import pytest
from _arms import ROOT
from _bench import N_SAMPLES

from hybrid_pin import benchmarks

BENCH_SCRIPT = ROOT / "scripts" / "bench.py"


@pytest.fixture(scope="module")
def bench_script() -> ModuleType:
    """scripts/bench.py imported as a module."""
    spec = importlib.util.spec_from_file_location("hybrid_pin_bench_script", BENCH_SCRIPT)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod
    spec.loader.exec_module(mod)
    return mod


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
