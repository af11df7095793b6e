"""Fixtures of the benchmark tests."""

from __future__ import annotations

from types import ModuleType

import pytest

from hybrid_pin import benchmarks


@pytest.fixture(scope="module")
def bench() -> ModuleType:
    """The benchmark package."""
    return benchmarks
