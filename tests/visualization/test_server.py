"""Tests of hybrid_pin.visualization.server: the live viewer on the loopback only."""

from __future__ import annotations

import ipaddress
import os
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest

from hybrid_pin import visualization as vis_mod
from hybrid_pin.exceptions import HybridPinError


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_view_port_zero_reports_the_port_it_binds():
    from hybrid_pin.visualization import LoopbackMeshcatServer

    with LoopbackMeshcatServer(port=0) as server:
        port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        assert port != 0
        import socket

        with socket.create_connection(("127.0.0.1", port), timeout=5.0):
            pass


def _listening(psutil_process) -> set[tuple[str, int]]:
    return {(c.laddr.ip, c.laddr.port) for c in psutil_process.net_connections(kind="inet")
            if c.status == "LISTEN"}


def _listening_from_proc() -> set[tuple[str, int]]:
    """LISTEN sockets of this process from /proc (when psutil is missing)."""

    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = set()
    for table, family in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 6)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if cols[3] != "0A" or cols[9] not in inodes:  # 0A = LISTEN
                continue
            hex_ip, hex_port = cols[1].split(":")
            raw = bytes.fromhex(hex_ip)
            if family == 4:
                ip = str(ipaddress.IPv4Address(raw[::-1]))
            else:  # four little-endian 32-bit words
                ip = str(ipaddress.IPv6Address(b"".join(raw[i:i + 4][::-1]
                                                       for i in range(0, 16, 4))))
            out.add((ip, int(hex_port, 16)))
    return out


def _listening_now() -> set[tuple[str, int]]:
    try:
        import psutil
    except ImportError:
        return _listening_from_proc()
    return _listening(psutil.Process())


def test_viewer_server_listens_on_loopback_only(forging_robot):
    before = _listening_now()
    with vis_mod.LoopbackMeshcatServer() as server:
        opened = _listening_now() - before
        assert len(opened) >= 2, opened  # the ZMQ socket and the web page
        for ip, port in opened:
            assert ipaddress.ip_address(ip).is_loopback, (ip, port)
        web_port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert {web_port, zmq_port} <= {port for _, port in opened}
        assert server.web_url.startswith("http://127.0.0.1:")
        vis = server.connect()
        try:
            vis_mod.draw_robot(vis, forging_robot,
                               forging_robot.assemble(np.array([0.0, 0.1, 0.15, 0.0]))[None])
            with urllib.request.urlopen(server.web_url, timeout=5) as page:
                assert b"meshcat-pane" in page.read()
        finally:
            vis_mod.close_client(vis)
    assert not server.running
    # everything was closed; the ZMQ socket's teardown is asynchronous (under load it was seen
    # still listening right after the context manager returned), so poll for it briefly
    for _ in range(50):
        left = _listening_now() - before
        if not left:
            break
        time.sleep(0.1)
    assert not left, left


def test_busy_port_is_reported(forging_robot):
    with vis_mod.LoopbackMeshcatServer() as first:
        port = int(first.web_url.rsplit(":", 1)[1].split("/")[0])
        with pytest.raises(HybridPinError, match=f"port {port}"):
            vis_mod.LoopbackMeshcatServer(port=port)
