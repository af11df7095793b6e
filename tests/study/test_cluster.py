"""Tests of hybrid_pin.study.cluster: the local Dask cluster and a scheduler address.

The cluster binds the loopback only; a scheduler that is not Dask (a web server, a silent
port, a closed port, a hostile handshake) is a typed error within the probe's deadline; Dask's
scratch space stays inside ``--out`` and is removed."""

from __future__ import annotations

import gc
import os
import socket
import struct
import time
import urllib.error
import urllib.request
from pathlib import Path

import psutil
import pytest
from _budget import hostile_budget
from _studies import Replier

from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import candidates, cluster, run, runner


def _handshake_then_hostile() -> Replier:
    """Sends a Dask-shaped handshake (it passes the probe), then a frame length of 2**62
    (found in review: Dask's client allocated EiB, exit 3)."""
    import msgpack

    payload = msgpack.packb({"compression": None, "python": [3, 11, 7], "pickle-protocol": 5})
    body = struct.pack("<QQ", 1, len(payload)) + payload
    return Replier(struct.pack("<Q", len(body)) + body + struct.pack("<Q", 2**62))


@pytest.mark.hostile
def test_a_server_that_passes_the_probe_then_misbehaves_is_a_typed_error(small_study, tmp_path):
    server = _handshake_then_hostile()
    server.start()
    try:
        with hostile_budget(), pytest.raises(StudyError) as err:
            run(small_study, out=tmp_path / "o", scheduler=server.address)
    finally:
        server.sock.close()
    assert err.value.field == "scheduler"


@pytest.mark.hostile
def test_a_failed_connection_leaves_no_client_for_a_later_collection(small_study, tmp_path):
    """The Client that the misbehaving server made fail is finalized before run() returns.
    Left as garbage, a collection inside a later LocalCluster's start closed it there and hung
    the process: its close waits for a lock of distributed's that the start holds (found in a
    whole-suite run: the next test's LocalCluster never started). Automatic collection is off
    here, so only run() itself can have finalized it."""
    from distributed import Client

    server = _handshake_then_hostile()
    server.start()
    gc.collect()
    gc.disable()
    try:
        with hostile_budget(), pytest.raises(StudyError):
            run(small_study, out=tmp_path / "o", scheduler=server.address)
        alive = [o for o in gc.get_objects() if isinstance(o, Client)]
    finally:
        gc.enable()
        server.sock.close()
    assert not alive, f"{len(alive)} Client objects left for the garbage collector"


@pytest.fixture
def closed_port():
    sock = socket.create_server(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    sock.close()
    return address


@pytest.mark.hostile
@pytest.mark.parametrize("server, words", [("web_server", "no Dask handshake within"),
                                           ("eager_server", "not a Dask handshake"),
                                           ("silent_server", "no Dask handshake within"),
                                           ("closed_port", "cannot connect")])
def test_a_scheduler_that_is_not_dask_is_a_typed_error(server, words, request, monkeypatch):
    address = request.getfixturevalue(server)
    monkeypatch.setattr(cluster, "PROBE_TIMEOUT_S", 1.0)
    t0 = time.monotonic()
    with hostile_budget(), pytest.raises(StudyError, match=words) as err:
        runner.probe_scheduler(address)
    assert err.value.field == "scheduler" and err.value.value == address
    assert time.monotonic() - t0 < 3.0  # bounded by the probe's deadline, not Dask's 30 s


@pytest.mark.hostile
def test_the_local_clusters_scratch_space_is_inside_out_and_removed(small_study, tmp_path):
    """A real LocalCluster of one worker (not under the hostile budget: it starts processes)."""
    fresh = tmp_path / "fresh"
    seen: list[list[Path]] = []

    def progress(k: int) -> None:
        seen.append(sorted(fresh.glob(f"{runner.SCRATCH_PREFIX}*/**/worker-*")))

    df = run(small_study, out=fresh, workers=1, progress=progress)
    assert df.attrs["computed"] == len(candidates(small_study))
    assert seen and all(found for found in seen), seen  # the worker's folder inside --out
    assert not list(fresh.glob(f"{runner.SCRATCH_PREFIX}*"))  # and removed afterwards
    with hostile_budget():  # a scratch folder left by a killed run does not block a re-run
        (fresh / f"{runner.SCRATCH_PREFIX}stale").mkdir()
        runner.check_study_out(fresh, small_study)


def test_cluster_binds_only_loopback(dask_cluster, dask_client):
    info = dask_client.scheduler_info()
    addresses = [dask_cluster.scheduler_address, *info["workers"],
                 *(w["nanny"] for w in info["workers"].values())]
    assert len(info["workers"]) == 2
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    port = dask_cluster.scheduler.services["dashboard"].port  # the HTTP server: health, no dashboard
    assert urllib.request.urlopen(f"http://127.0.0.1:{port}/health").status == 200
    with pytest.raises(urllib.error.HTTPError, match="404"):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/status")
    pids = {os.getpid(), *dask_client.run(os.getpid).values()}
    for pid in pids:
        for conn in psutil.Process(pid).net_connections(kind="inet"):
            if conn.status == psutil.CONN_LISTEN:
                assert conn.laddr.ip == "127.0.0.1", (pid, conn)
