"""Tests of tests/_budget.py: the hostile-input budget restores what it changes."""

from __future__ import annotations

import resource
import signal

import pytest
from _budget import MEMORY_BUDGET_BYTES, address_space_bytes, hostile_budget
from _descriptions import MAX_MESSAGE_CHARS

from hybrid_pin.exceptions import MAX_QUOTED


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_budget_restores_the_limit():
    """The budget lowers RLIMIT_AS and arms the alarm only while it is active."""
    before = resource.getrlimit(resource.RLIMIT_AS)
    with hostile_budget():
        soft, _ = resource.getrlimit(resource.RLIMIT_AS)
        assert soft != resource.RLIM_INFINITY
        assert soft <= address_space_bytes() + MEMORY_BUDGET_BYTES
        assert signal.getitimer(signal.ITIMER_REAL)[0] > 0.0
    assert resource.getrlimit(resource.RLIMIT_AS) == before
    assert MAX_QUOTED < MAX_MESSAGE_CHARS
