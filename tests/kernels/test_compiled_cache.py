"""Tests of hybrid_pin.kernels.compiled_cache: numba's cache never runs stale compiled code."""

from __future__ import annotations

import os
import re
import subprocess
import sys

import pytest
from _arms import ROOT

from hybrid_pin.kernels import compiled_cache

pytestmark = pytest.mark.skipif(compiled_cache.NUMBA is None, reason="numba is not installed")

#: a compiled callee in one file, its compiled caller in another (the caller inlines it)
_CALLEE = "from hybrid_pin.kernels.compiled_cache import jit\n\n@jit\ndef k():\n    return {value}\n"
_CALLER = ("from hybrid_pin.kernels.compiled_cache import jit\nfrom callee import k\n\n"
           "@jit\ndef f():\n    return k() + 0\n")
#: run the caller with the sources' digest forced to argv[1] (as if the package's compiled
#: files had that digest)
_RUN = ("import sys\nfrom hybrid_pin.kernels import compiled_cache as cc\n"
        "cc._DIGEST[:] = [sys.argv[1]]\nimport caller\nprint(caller.f())\n")


def _run(folder, digest: str) -> int:
    env = {k: v for k, v in os.environ.items() if not k.startswith("NUMBA_")}
    env["PYTHONPATH"] = os.pathsep.join([str(folder), str(ROOT)])
    res = subprocess.run([sys.executable, "-c", _RUN, digest], cwd=folder, env=env,
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    return int(res.stdout.split()[-1])


def test_a_changed_callee_in_another_file_is_recompiled_in_its_cached_caller(tmp_path):
    """numba keys a cached function on its own file only: after the callee's file changes,
    the cached caller still returns the old value (shown first, with the digest unchanged: the
    hazard is real). With the sources' digest changed, as a change of any compiled file of the
    package changes it, the caller's cache is emptied and it returns the new value."""
    (tmp_path / "callee.py").write_text(_CALLEE.format(value=1))
    (tmp_path / "caller.py").write_text(_CALLER)
    assert _run(tmp_path, "digest-a") == 1
    (tmp_path / "callee.py").write_text(_CALLEE.format(value=2))
    assert _run(tmp_path, "digest-a") == 1  # numba alone: stale
    assert _run(tmp_path, "digest-b") == 2  # stamped with another digest: recompiled
    assert _run(tmp_path, "digest-b") == 2


def test_compiled_sources_lists_every_module_with_compiled_functions():
    """The digest covers every file of the package that defines numba functions."""
    package = ROOT / "hybrid_pin"
    found = {p.relative_to(package).as_posix() for p in package.rglob("*.py")
             if re.search(r"^@jit\b|= jit\(", p.read_text(encoding="utf-8"), flags=re.M)}
    assert found == set(compiled_cache.COMPILED_SOURCES)


@pytest.mark.parametrize("off", ["", "cannot cache function 'rows': no locator available"])
def test_the_first_compile_announces_itself_once(off, monkeypatch, caplog):
    """Where numba's cache holds no compiled engine (or is off: a read-only install), building
    a kernel says so before it compiles, on the logger the CLI shows, and how long it took;
    once per process. Where the cache holds it, nothing is said."""
    from _arms import arm

    from hybrid_pin.kernels import stacked_kernel

    monkeypatch.setattr(compiled_cache, "_ANNOUNCED", [])
    monkeypatch.setattr(compiled_cache, "_NO_CACHE", [off] if off else [])
    monkeypatch.setattr(compiled_cache, "is_cached", lambda disp: False)
    with caplog.at_level("INFO", logger="hybrid_pin.compile"):
        assert stacked_kernel(arm("A").copy()).compiled is not None
        assert stacked_kernel(arm("B").copy()).compiled is not None
    said = [r.getMessage() for r in caplog.records if r.name == "hybrid_pin.compile"]
    assert len(said) == 2, said
    assert said[0].startswith("compiling the closure engine")
    assert ("cache is off: " + off in said[0]) if off else ("then cached in" in said[0])
    assert re.fullmatch(r"closure engine compiled in \d+\.\d s", said[1])
    caplog.clear()
    monkeypatch.setattr(compiled_cache, "_ANNOUNCED", [])
    monkeypatch.setattr(compiled_cache, "_NO_CACHE", [])
    monkeypatch.setattr(compiled_cache, "is_cached", lambda disp: True)
    with caplog.at_level("INFO", logger="hybrid_pin.compile"):
        assert stacked_kernel(arm("C").copy()).compiled is not None
    assert not [r for r in caplog.records if r.name == "hybrid_pin.compile"]


def test_is_cached_reads_numbas_index():
    """After a compiled call in a process whose cache is on, numba's index of it exists."""
    import numpy as np
    from _arms import arm

    from hybrid_pin.kernels import compiled_calls, stacked_kernel

    if compiled_cache.cache_off_reason():
        pytest.skip("numba's cache is off here")
    ck = stacked_kernel(arm("A")).compiled
    ck.rows(np.zeros(arm("A").nq), np.zeros(2), np.zeros((2, arm("A").nq)))
    assert compiled_cache.is_cached(compiled_calls.rows)
    assert not compiled_cache.is_cached(object())


def test_a_fresh_cache_holds_no_engine(tmp_path):
    """In a process with an empty NUMBA_CACHE_DIR the stamp check leaves empty indexes: none
    counts as cached (so the first build announces its compile; the import compiles nothing)."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "HYBRID_PIN_"))}
    env.update(NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    code = ("from hybrid_pin.kernels import compiled_cache, compiled_calls\n"
            "print(compiled_cache.is_cached(compiled_calls.step),"
            " compiled_cache.is_cached(compiled_calls.rows))\n")
    res = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True,
                         timeout=240)
    assert res.returncode == 0, res.stderr
    assert res.stdout.split() == ["False", "False"]
