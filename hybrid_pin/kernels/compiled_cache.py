"""numba's compile cache for the compiled kernels: ``jit``, and the guard against a stale cache.

numba keeps each compiled function in a cache keyed on the function's own source file (its
time stamp and size). A compiled function that calls compiled functions of other files inlines
them, so after a change of ``compiled_math.py`` alone (a ``git pull``, an edited checkout) the
cached callers in ``compiled_calls.py`` would still run the old arithmetic. :func:`jit` stamps
every cached function with the digest of all compiled sources (:data:`COMPILED_SOURCES`) and
empties the cache of a function stamped with another digest; where it cannot check, it
compiles without a cache.
"""

from __future__ import annotations

import hashlib
import logging
import os
import time
from pathlib import Path

from hybrid_pin._extras import optional_module
from hybrid_pin._validate import read_flag
from hybrid_pin.exceptions import SpecError

__all__ = ["NUMBA", "COMPILING", "ENV_SWITCH", "SWITCH_ON", "SWITCH_OFF", "switch_value",
           "check_switch", "cache_off_reason", "jit", "is_cached", "announce_compile",
           "compiled_notice", "COMPILE_LOG", "COMPILED_SOURCES", "sources_digest"]

#: numba, or None when it is not installed
NUMBA = optional_module("numba")

#: environment variable, read once when hybrid_pin is imported: "0" runs the engine's
#: functions as plain Python (the same code, uncompiled: for debugging, ~100x slower)
ENV_SWITCH = "HYBRID_PIN_COMPILED"
#: the spellings of ``HYBRID_PIN_COMPILED`` (case and surrounding blanks ignored)
SWITCH_ON, SWITCH_OFF = ("1", "true", "on", "yes", ""), ("0", "false", "off", "no")


def switch_value(text: str | None) -> bool:
    """Whether ``HYBRID_PIN_COMPILED=text`` compiles the engine (unset: yes).

    Raises:
        SpecError: any other spelling than :data:`SWITCH_ON` / :data:`SWITCH_OFF` (a typo must
            not pass unnoticed).
    """
    flag = read_flag(text, SWITCH_ON, SWITCH_OFF)
    if flag is not None:
        return flag
    raise SpecError(ENV_SWITCH, text, "one of " + ", ".join(repr(w) for w in SWITCH_ON + SWITCH_OFF
                                                           if w) + " (or unset)")


def check_switch() -> bool:
    """:func:`switch_value` of ``HYBRID_PIN_COMPILED`` as it is set now (the CLI's check: a
    typo is a one-line error); what this process runs was fixed at import (:data:`COMPILING`)."""
    return switch_value(os.environ.get(ENV_SWITCH))


def _switch_at_import() -> bool:
    try:
        return check_switch()
    except SpecError:  # (a typo compiles; check_switch names it where it is asked)
        return True


#: the engine's functions are compiled by numba in this process (numba installed and
#: ``HYBRID_PIN_COMPILED`` not off at import); else they run as plain Python
COMPILING = NUMBA is not None and _switch_at_import()

_NO_CACHE: list[str] = []  # why numba's cache is not used (said once), empty while it is


def cache_off_reason() -> str:
    """Why numba compiles without a cache in this process ("" while it keeps one)."""
    return _NO_CACHE[0] if _NO_CACHE else ""


#: every module (relative to the package) holding numba-compiled functions: numba's cache keys
#: a function on its own file only, and a compiled caller inlines the compiled functions it
#: calls from other files, so each cached function is stamped with the digest of all of them
#: (:func:`sources_digest`); ``tests/kernels/test_compiled_cache.py`` keeps the list complete
COMPILED_SOURCES = ("kernels/compiled_math.py", "kernels/compiled_linalg.py",
                    "kernels/compiled_calls.py",
                    "kernels/compiled_terms.py", "kernels/compiled_batch.py",
                    "closure_derivatives.py", "reduction/derivative_algebra.py",
                    "reduction/stage.py", "ocp/action.py")
_DIGEST: list[str] = []


def sources_digest() -> str:
    """SHA-256 (16 hex digits) of the text of :data:`COMPILED_SOURCES` (a file missing from an
    install counts as empty)."""
    if not _DIGEST:
        root, h = Path(__file__).resolve().parents[1], hashlib.sha256()
        for rel in COMPILED_SOURCES:
            path = root / rel
            h.update(rel.encode() + b"\0" + (path.read_bytes() if path.is_file() else b""))
        _DIGEST.append(h.hexdigest()[:16])
    return _DIGEST[0]


def _stamp_path(disp, fn) -> Path:
    """The stamp file beside numba's index of ``fn``: the digest of the sources it was cached
    with."""
    name = f"{fn.__module__.rsplit('.', 1)[-1]}.{fn.__qualname__}-{fn.__code__.co_firstlineno}"
    return Path(disp._cache.cache_path) / f"{name}.hybrid_pin_sources"


def _cache_checked(disp, fn):
    """``disp`` with its cache emptied when that cache was written from other sources than
    today's (numba would not see a change in another compiled file: its index keys on the
    function's own file), then stamped with :func:`sources_digest`. Where the stamp cannot be
    read or written (numba's internals changed, a read-only folder), ``fn`` is compiled
    without a cache instead: a stale cached function must never be run."""
    try:
        stamp = _stamp_path(disp, fn)
        if not (stamp.is_file() and stamp.read_text(encoding="ascii") == sources_digest()):
            disp._cache.flush()
            stamp.write_text(sources_digest(), encoding="ascii")
        return disp
    except (AttributeError, OSError, UnicodeDecodeError) as exc:
        logging.getLogger("hybrid_pin").info(
            "numba's cache of %s cannot be checked against its sources (%s); compiling it "
            "without a cache", fn.__qualname__, exc)
        return NUMBA.njit(nogil=True)(fn)


def is_cached(disp) -> bool:
    """Whether numba's cache holds compiled code of the function ``disp`` from an earlier
    process (a non-empty index: :func:`_cache_checked` leaves an empty one when it flushes);
    False where the cache is off or numba's internals changed (the caller then announces a
    compile that may not come)."""
    try:
        cache_file = disp._cache._cache_file
        return Path(cache_file._index_path).is_file() and bool(cache_file._load_index())
    except (AttributeError, OSError, TypeError, ValueError, EOFError):
        return False


#: the logger of the compile notice (the CLI shows its INFO lines without ``-v``)
COMPILE_LOG = logging.getLogger("hybrid_pin.compile")
_ANNOUNCED: list[bool] = []


def announce_compile(disp) -> float | None:
    """Say, once per process and before numba compiles the closure engine, that it does and
    where the compiled code goes (INFO on :data:`COMPILE_LOG`): when numba's cache is off, or
    holds no index of ``disp`` (an entry point of the engine). Returns the start time
    (``time.perf_counter``) when it announced, else None (see :func:`compiled_notice`)."""
    if _ANNOUNCED or not COMPILING:
        return None
    _ANNOUNCED.append(True)
    if cache_off_reason():
        COMPILE_LOG.info("compiling the closure engine in this process (about a minute on two "
                         "cores; numba's cache is off: %s; set NUMBA_CACHE_DIR to a writable "
                         "folder to keep it)", cache_off_reason())
    elif not is_cached(disp):
        COMPILE_LOG.info("compiling the closure engine: first use of this version on this "
                         "machine (about a minute on two cores), then cached in %s",
                         getattr(disp.stats, "cache_path", "numba's cache"))
    else:
        return None
    return time.perf_counter()


def compiled_notice(start: float | None) -> None:
    """The closing line of :func:`announce_compile` (nothing when it did not announce)."""
    if start is not None:
        COMPILE_LOG.info("closure engine compiled in %.1f s", time.perf_counter() - start)


def jit(fn):
    """``numba.njit(cache=True, nogil=True)(fn)``, its cache checked against today's sources
    (:func:`_cache_checked`); where numba finds no writable cache folder (a read-only install
    and a read-only home), the function is compiled without a cache (one INFO line per
    process) instead of failing the import. Without numba, or with ``HYBRID_PIN_COMPILED=0``
    at import (:data:`COMPILING`), ``fn`` itself: the same engine, run as plain Python."""
    if not COMPILING:
        return fn
    if not _NO_CACHE:
        try:
            return _cache_checked(NUMBA.njit(cache=True, nogil=True)(fn), fn)
        except RuntimeError as exc:  # "cannot cache function ...: no locator available"
            _NO_CACHE.append(str(exc))
            logging.getLogger("hybrid_pin").info(
                "numba has no writable cache folder (%s); compiling without a cache (set "
                "NUMBA_CACHE_DIR to a writable folder to keep the compiled code)", exc)
    return NUMBA.njit(nogil=True)(fn)
