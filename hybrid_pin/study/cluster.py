"""Where a study runs: the local Dask cluster and a scheduler address, checked before use.

:func:`local_cluster` starts a :class:`distributed.LocalCluster` on 127.0.0.1 with at most
:data:`MAX_WORKERS` processes, its scratch space in a folder of the caller's choosing
(:func:`scratch_folder`: a hidden folder inside the study's ``out``, removed afterwards);
:func:`probe_scheduler` checks, within :data:`PROBE_TIMEOUT_S`, that a ``tcp://`` address
answers as a Dask scheduler (a web server or a silent port is a
:class:`~hybrid_pin.exceptions.StudyError`, never a hang or an allocation of EiB);
:func:`check_scheduler` validates the ``scheduler``/``workers``/``client`` choice of
:func:`hybrid_pin.study.run`.
"""

from __future__ import annotations

import contextlib
import gc
import os
import re
import shutil
import socket
import struct
import tempfile
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from hybrid_pin._extras import require_module
from hybrid_pin.exceptions import StudyError
from hybrid_pin.study.results import SCRATCH_PREFIX

__all__ = ["STUDY_INSTALL", "WORKER_CONFIG", "SCHEDULERS", "MAX_WORKERS", "PROBE_TIMEOUT_S",
           "require_study_extras", "is_scheduler_address", "probe_scheduler", "check_scheduler",
           "local_cluster", "scratch_folder"]

#: the pip command that installs the study runner's dependencies
STUDY_INSTALL = "pip install 'hybrid_pin[study]'"
#: Dask settings of the local cluster's workers. A worker's statistical profiler (a stack
#: sample of every thread each 10 ms), its 20 ms event-loop tick and its 100 ms/500 ms memory
#: and system monitors take the GIL from the task: measured on the example study, a candidate
#: took +10-17 % in a default worker and +3-5 % with these (best of 3, vs the same candidates
#: in a plain process). Give a cluster of your own the same settings (README, "On a cluster").
WORKER_CONFIG = {"distributed.worker.profile.enabled": False,
                 "distributed.admin.tick.interval": "1s",
                 "distributed.admin.system-monitor.interval": "5s",
                 "distributed.worker.memory.monitor-interval": "1s"}
#: the values ``--scheduler`` takes (``tcp://HOST:PORT``: an existing scheduler)
SCHEDULERS = ("local", "sync", "tcp://HOST:PORT")
#: most processes of a local cluster: each worker is a process of its own (176 MB resident
#: with hybrid_pin imported, measured, before any model) and workers beyond the machine's
#: cores add no speed, so a larger number is a typo or a fork bomb; 64, or the number of cores
#: of a machine that has more
MAX_WORKERS = max(64, os.cpu_count() or 1)
#: seconds a ``tcp://`` scheduler has to connect and send its handshake: a Dask scheduler
#: sends it unasked on accepting a connection (< 1 ms on loopback); a server that stays
#: silent (an HTTP server waits for a request) is not one
PROBE_TIMEOUT_S = 5.0
#: largest handshake frame accepted from a scheduler [bytes] (Dask's is ~60 bytes)
_MAX_HANDSHAKE_BYTES = 64 * 1024
_ADDRESS = re.compile(r"tcp://[A-Za-z0-9.\-_\[\]:]+:\d{1,5}")

def require_study_extras(dask: bool = True) -> None:
    """Raise MissingDependencyError (with the pip command) unless pandas, pyarrow and, if
    ``dask``, dask.distributed import."""
    names = ["pandas", "pyarrow", "pyarrow.parquet"] + (["dask", "distributed"] if dask else [])
    for name in names:
        require_module(name, f"design studies need {name.split('.')[0]}: {STUDY_INSTALL}")


def is_scheduler_address(text: Any) -> bool:
    """Whether ``text`` is a scheduler address ``tcp://HOST:PORT`` (port 1-65535)."""
    if not isinstance(text, str) or _ADDRESS.fullmatch(text) is None:
        return False
    return 1 <= int(text.rsplit(":", 1)[1]) <= 65535


def probe_scheduler(address: str, timeout: float | None = None) -> None:
    """Check that a Dask scheduler answers at ``address`` (``tcp://HOST:PORT``), in at most
    ``timeout`` seconds (default :data:`PROBE_TIMEOUT_S`).

    A raw TCP connection, then the first frame a Dask scheduler sends on every connection (its
    handshake: an 8-byte little-endian length, a frame count, frame lengths, msgpack naming the
    ``pickle-protocol``) is read within the deadline and checked. Dask's own client would read
    a web server's ``HTTP/1.1`` as an 8-byte frame length (an allocation of EiB) and would wait
    for a silent server without end.

    Raises:
        StudyError: naming ``scheduler``: nothing listens, the server stays silent past the
            deadline, closes the connection, or sends something that is not Dask's handshake.
    """
    timeout = PROBE_TIMEOUT_S if timeout is None else float(timeout)
    host, _, port = address[len("tcp://"):].rpartition(":")
    host = host[1:-1] if host.startswith("[") and host.endswith("]") else host
    deadline = time.monotonic() + timeout

    def fail(why: str) -> StudyError:
        return StudyError("scheduler", address, f"a running Dask scheduler at this address "
                          f"({why})")

    try:
        sock = socket.create_connection((host, int(port)), timeout=timeout)
    except OSError as exc:
        raise fail(f"cannot connect: {exc.strerror or type(exc).__name__}") from None

    def read(n: int) -> bytes:
        data = b""
        while len(data) < n:
            left = deadline - time.monotonic()
            if left <= 0:
                raise fail(f"it sent no Dask handshake within {timeout:g} s")
            sock.settimeout(left)
            try:
                block = sock.recv(n - len(data))
            except TimeoutError:
                raise fail(f"it sent no Dask handshake within {timeout:g} s") from None
            except OSError as exc:
                raise fail(f"the connection failed: {exc.strerror or type(exc).__name__}"
                           ) from None
            if not block:
                raise fail("it closed the connection without a Dask handshake")
            data += block
        return data

    with sock:
        (size,) = struct.unpack("<Q", read(8))
        if not 16 <= size <= _MAX_HANDSHAKE_BYTES:  # an HTTP or other banner, read as a length
            raise fail("what it sent is not a Dask handshake frame: is it another kind of "
                       "server, a web server say?")
        body = read(size)
        (frames,) = struct.unpack("<Q", body[:8])
        if not 1 <= frames <= 16 or b"pickle-protocol" not in body:
            raise fail("what it sent is not a Dask handshake")


def check_scheduler(scheduler: Any, workers: Any, client: Any) -> str:
    """The mode: "local", "sync", "address" or "client"."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int)
                                or workers < 1):
        raise StudyError("workers", workers, "an integer of at least 1")
    if workers is not None and workers > MAX_WORKERS:
        raise StudyError("workers", workers, f"at most {MAX_WORKERS} worker processes (each is "
                         "a process of its own; more than the machine's cores add no speed)")
    if client is not None:
        if scheduler is not None:
            raise StudyError("scheduler", scheduler, "no scheduler beside a client")
        mode = "client"
    elif scheduler is None or scheduler == "local":
        mode = "local"
    elif scheduler == "sync":
        mode = "sync"
    elif is_scheduler_address(scheduler):
        mode = "address"
    else:
        raise StudyError("scheduler", scheduler, f"one of {list(SCHEDULERS)}")
    if workers is not None and mode != "local":
        raise StudyError("workers", workers, "workers only for a local cluster (a scheduler or "
                         "client has its own; sync runs in this process)")
    return mode


def local_cluster(workers: int | None = None, scratch: str | Path | None = None) -> Any:
    """A LocalCluster of ``workers`` processes (default: one per core, at most
    :data:`MAX_WORKERS`), one thread each, listening on 127.0.0.1 only, no dashboard; its
    workers' scratch space in the folder ``scratch`` (default: Dask's, the system temporary
    folder). The caller closes it.

    Raises:
        StudyError: ``workers`` is not an integer in [1, MAX_WORKERS].
    """
    check_scheduler(None, workers, None)
    require_study_extras()
    import dask
    from distributed import LocalCluster

    # no dashboard; the scheduler's HTTP server (health, metrics) on loopback at a free port;
    # the workers get WORKER_CONFIG (their nannies keep it for the workers they restart)
    config = dict(WORKER_CONFIG)
    kwargs: dict[str, Any] = {}
    if scratch is not None:
        config["temporary-directory"] = str(scratch)
        kwargs["local_directory"] = str(scratch)
    gc.collect()  # (a garbage Client finalized inside the cluster's loop start would hang it:
    # its close waits for the lock of distributed's loops that the start holds)
    with dask.config.set(config):
        return LocalCluster(n_workers=workers or min(os.cpu_count() or 1, MAX_WORKERS),
                            threads_per_worker=1, processes=True, host="127.0.0.1",
                            dashboard_address=None,
                            scheduler_kwargs={"dashboard_address": "127.0.0.1:0"}, **kwargs)


@contextlib.contextmanager
def scratch_folder(out: Path | None) -> Iterator[Path | None]:
    """A fresh hidden folder ``out/.hybrid_pin-dask-*`` for the local cluster's scratch space,
    removed afterwards (None without ``out``: Dask's default)."""
    if out is None:
        yield None
        return
    out.mkdir(parents=True, exist_ok=True)
    folder = Path(tempfile.mkdtemp(prefix=SCRATCH_PREFIX, dir=out))
    try:
        yield folder
    finally:
        shutil.rmtree(folder, ignore_errors=True)
