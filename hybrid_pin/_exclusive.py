"""One caller at a time: the guard that turns a shared ReducedDynamics or tracker into an error.

Nobody's API. A :class:`~hybrid_pin.reduction.ReducedDynamics` keeps one ``pin.Data`` and one
set of buffers; its trackers share them. Two threads calling into it at once would overwrite each
other's intermediate arrays and return wrong numbers silently. :func:`exclusive` wraps a method
so that a call from a second thread while another call is running raises
:class:`~hybrid_pin.exceptions.ConcurrentUseError` at once (a non-blocking re-entrant lock:
the same thread may call in again, another thread never waits). The cost is one lock acquire
and release per call (~0.1 µs).
"""

from __future__ import annotations

import functools
import threading
from collections.abc import Callable
from typing import Any, TypeVar

from hybrid_pin.exceptions import ConcurrentUseError

__all__ = ["exclusive", "exclusive_methods", "new_guard"]

F = TypeVar("F", bound=Callable[..., Any])
C = TypeVar("C", bound=type)


def new_guard() -> threading.RLock:
    """The lock an object's :func:`exclusive` methods share (attribute ``_in_use``)."""
    return threading.RLock()


def exclusive(method: F) -> F:
    """``method`` refusing a concurrent call from another thread (see the module docstring)."""
    name = method.__name__

    @functools.wraps(method)
    def guarded(self: Any, *args: Any, **kwargs: Any) -> Any:
        lock = self._in_use
        if not lock.acquire(False):
            raise ConcurrentUseError(type(self).__name__, name)
        try:
            return method(self, *args, **kwargs)
        finally:
            lock.release()

    return guarded  # type: ignore[return-value]


def exclusive_methods(*names: str) -> Callable[[C], C]:
    """A class decorator: wrap each method ``names`` of the class with :func:`exclusive`."""

    def decorate(cls: C) -> C:
        for name in names:
            setattr(cls, name, exclusive(getattr(cls, name)))
        return cls

    return decorate
