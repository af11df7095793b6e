"""Tests of hybrid_pin._exclusive: one caller at a time on a shared ReducedDynamics."""

from __future__ import annotations

import threading

import numpy as np
import pytest

import hybrid_pin
from hybrid_pin.exceptions import ConcurrentUseError


@pytest.mark.hostile
def test_a_second_thread_is_refused_while_a_call_runs(forging_robot):
    """Deterministic: inside a simulation's τ(t) callback (the dynamics busy), another thread
    calls inverse_dynamics and gets ConcurrentUseError; the same thread may call in again."""
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    u0 = np.array([0.5, 0.1, 0.15, 0.0])
    zero = np.zeros(4)
    seen: list[BaseException | None] = []

    def other_thread():
        try:
            dyn.inverse_dynamics(u0, zero, zero)
            seen.append(None)
        except BaseException as exc:  # noqa: BLE001 - recorded for the assertion
            seen.append(exc)

    def tau(t):
        if not seen:
            th = threading.Thread(target=other_thread)
            th.start()
            th.join()
        return np.zeros(4)

    dyn.simulate(u0, zero, tau, 0.004, 0.002)
    assert len(seen) == 1 and isinstance(seen[0], ConcurrentUseError), seen
    assert "ReducedDynamics.inverse_dynamics" in str(seen[0])
    # after the call, another thread may use it (in turn)
    th = threading.Thread(target=other_thread)
    th.start()
    th.join()
    assert seen[1] is None


@pytest.mark.hostile
def test_threads_sharing_one_dynamics_get_right_answers_or_the_error(forging_robot):
    """Two threads hammering one ReducedDynamics: every answer returned equals the one computed
    alone (to round-off, 1e-9 relative), the others are ConcurrentUseError (before the guard,
    about one in ten answers was silently wrong)."""
    dyn = hybrid_pin.ReducedDynamics(forging_robot)
    alone = hybrid_pin.ReducedDynamics(forging_robot.copy())
    rng = np.random.default_rng(7)
    t = np.linspace(0.0, 2.0, 150)
    U = np.column_stack([np.pi * t / 15, 0.1 + 0.01 * t, 0.15 + 0.01 * t, 0.0 * t])
    dU = np.tile([np.pi / 15, 0.01, 0.01, 0.0], (len(t), 1))
    ddU = rng.normal(scale=0.1, size=U.shape)
    ref = [alone.inverse_dynamics(U[k], dU[k], ddU[k]).tau_u for k in range(len(t))]
    wrong, refused = [], [0]

    def worker(order):
        for k in order:
            try:
                tau = dyn.inverse_dynamics(U[k], dU[k], ddU[k], check_limits=False).tau_u
            except ConcurrentUseError:
                refused[0] += 1
                continue
            if not np.allclose(tau, ref[k], rtol=1e-9, atol=1e-9 * np.abs(ref[k]).max()):
                wrong.append(k)

    threads = [threading.Thread(target=worker, args=(range(len(t)),)),
               threading.Thread(target=worker, args=(range(len(t) - 1, -1, -1),))]
    for th in threads:
        th.start()
    for th in threads:
        th.join()
    assert wrong == []


def test_the_guard_passes_every_kind_of_argument_as_the_method_takes_it():
    """The guard's wrapper is generated with the method's own parameters (no *args/**kwargs
    packing): positional, defaults, keyword-only, *args and **kwargs reach the method as
    they reach the unwrapped one (the oracle), the signature reads the same, a missing
    argument is the same TypeError, and a held lock still refuses another thread."""
    import inspect

    from hybrid_pin._exclusive import exclusive_methods, new_guard

    class Probe:
        def __init__(self) -> None:
            self._in_use = new_guard()

        def f(self, a, b=2, *rest, c, d=4, **extra):
            return a, b, rest, c, d, extra

    guarded_cls = exclusive_methods("f")(type("Guarded", (Probe,), {"f": Probe.f}))
    obj = guarded_cls()
    for args, kwargs in (((1,), {"c": 3}), ((1, 5, 6, 7), {"c": 3, "d": 8, "e": 9}),
                         ((), {"a": 0, "b": 1, "c": 2})):
        assert obj.f(*args, **kwargs) == Probe.f(obj, *args, **kwargs)
    assert inspect.signature(guarded_cls.f) == inspect.signature(Probe.f)
    with pytest.raises(TypeError, match="'c'"):
        obj.f(1)
    held = threading.Event()
    done = threading.Event()

    def hold():
        with obj._in_use:
            held.set()
            done.wait(5.0)

    worker = threading.Thread(target=hold)
    worker.start()
    held.wait(5.0)
    try:
        with pytest.raises(ConcurrentUseError, match="Guarded"):
            obj.f(1, c=3)
    finally:
        done.set()
        worker.join()
