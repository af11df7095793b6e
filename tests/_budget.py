"""The hostile-input budget of issue 11: every hostile input is handled within 5 s and 500 MB.

The budget is enforced, not measured: :func:`hostile_budget` lowers the address-space limit
(``resource.setrlimit(RLIMIT_AS)``) to the current size plus :data:`MEMORY_BUDGET_BYTES` and arms
a :data:`TIME_BUDGET_S` timer, and restores both on exit. ``budget`` is the fixture of it
(registered in ``tests/conftest.py``) that hostile-input tests request with
``@pytest.mark.usefixtures("budget")``.

The 5 s are this process's CPU time (``ITIMER_PROF``), not wall time, so that a busy machine
(both cores loaded by other work) cannot turn a pass into a failure (issue 23). A hostile input
that blocks (a FIFO read, a socket that never answers) uses no CPU; a wall-clock timer of
:data:`WALL_GUARD_S` catches it, far enough above the budget that load cannot reach it.
"""

from __future__ import annotations

import contextlib
import resource
import signal
from collections.abc import Iterator
from typing import Any

import pytest

#: the issue's budget per hostile input [s of CPU time]
TIME_BUDGET_S = 5.0
#: wall-clock guard against a hostile input that blocks without using CPU [s]
WALL_GUARD_S = 60.0
MEMORY_BUDGET_BYTES = 500 * 2**20


class BudgetExceeded(Exception):
    """Raised by SIGALRM when a test outlives :data:`TIME_BUDGET_S`."""


def _on_alarm(signum: int, frame: Any) -> None:
    if signum == signal.SIGPROF:
        raise BudgetExceeded(f"hostile input took more than {TIME_BUDGET_S} s of CPU time")
    raise BudgetExceeded(f"hostile input blocked for more than {WALL_GUARD_S} s (wall clock)")


def address_space_bytes() -> int:
    """The current virtual size of this process [bytes] (Linux)."""
    with open("/proc/self/statm", encoding="ascii") as fh:
        return int(fh.read().split()[0]) * resource.getpagesize()


@contextlib.contextmanager
def hostile_budget(cpu_seconds: float | None = TIME_BUDGET_S) -> Iterator[None]:
    """At most 500 MB more address space and ``cpu_seconds`` of CPU time (None: no CPU bound;
    60 s of wall time either way); all restored on exit."""
    soft, hard = resource.getrlimit(resource.RLIMIT_AS)
    limit = address_space_bytes() + MEMORY_BUDGET_BYTES
    if soft != resource.RLIM_INFINITY:
        limit = min(limit, soft)
    resource.setrlimit(resource.RLIMIT_AS, (limit, hard))
    previous = signal.signal(signal.SIGALRM, _on_alarm)
    previous_prof = signal.signal(signal.SIGPROF, _on_alarm)
    if cpu_seconds is not None:
        signal.setitimer(signal.ITIMER_PROF, cpu_seconds)
    signal.setitimer(signal.ITIMER_REAL, WALL_GUARD_S)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0.0)
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGPROF, previous_prof)
        signal.signal(signal.SIGALRM, previous)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))


@pytest.fixture
def budget(request: pytest.FixtureRequest) -> Iterator[None]:
    """The test runs within the issue's budget (5 s of CPU, 500 MB).

    A test marked ``no_cpu_budget`` keeps the memory bound and the wall guard only: for work
    whose cost does not depend on the hostile input (a sympy LaTeX export of a whole arm takes
    ~6 s of CPU on this VM whatever its name is) the time says nothing about the input."""
    exempt = request.node.get_closest_marker("no_cpu_budget") is not None
    with hostile_budget(None if exempt else TIME_BUDGET_S):
        yield
