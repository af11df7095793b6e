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
import inspect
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
    # the wrapper takes the method's own parameters (no *args/**kwargs packing: that cost
    # ~1 μs a call, as much as the rest of the guard), generated from its signature; its own
    # names start with _x_ (a parameter named so is refused)
    params: list[str] = []
    call: list[str] = []
    env: dict[str, Any] = {"_x_method": method, "_x_error": ConcurrentUseError}
    star = False
    for k, p in enumerate(inspect.signature(method).parameters.values()):
        default = ""
        if p.default is not p.empty:
            env[f"_x_d{k}"] = p.default
            default = f"=_x_d{k}"
        if p.kind is p.POSITIONAL_ONLY or p.name.startswith("_x_"):
            raise TypeError(f"exclusive: {name}'s parameter {p.name!r} is not supported")
        if p.kind is p.VAR_POSITIONAL:
            params.append(f"*{p.name}")
            call.append(f"*{p.name}")
            star = True
        elif p.kind is p.VAR_KEYWORD:
            params.append(f"**{p.name}")
            call.append(f"**{p.name}")
        elif p.kind is p.KEYWORD_ONLY:
            params.append(("" if star else "*, ") + f"{p.name}{default}")
            call.append(f"{p.name}={p.name}")
            star = True
        else:
            params.append(f"{p.name}{default}")
            call.append(p.name)
    this = params[0]
    source = (f"def guarded({', '.join(params)}):\n"
              f"    _x_lock = {this}._in_use\n"
              f"    if not _x_lock.acquire(False):\n"
              f"        raise _x_error(type({this}).__name__, {name!r})\n"
              f"    try:\n"
              f"        return _x_method({', '.join(call)})\n"
              f"    finally:\n"
              f"        _x_lock.release()\n")
    exec(source, env)  # noqa: S102 (our own source, from the method's signature)
    guarded: Any = env["guarded"]
    return functools.update_wrapper(guarded, method)  # type: ignore[return-value]


def exclusive_methods(*names: str) -> Callable[[C], C]:
    """A class decorator: wrap each method ``names`` of the class with :func:`exclusive`."""

    def decorate(cls: C) -> C:
        for name in names:
            setattr(cls, name, exclusive(getattr(cls, name)))
        return cls

    return decorate
