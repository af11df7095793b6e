"""Design studies of the tests: study dicts, table comparison, fake schedulers (shared helpers)."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np
from _arms import EXCAVATOR_YAML

FOOT_X = "loops[boom_cyl].lk1.joint.origin.xyz[0]"


def small_study_raw(**changes) -> dict:
    """Three candidates on a 2 x 2 workspace grid, one metric (a small schema)."""
    raw = {"name": "hostile", "base": str(EXCAVATOR_YAML),
           "parameters": [{"name": "foot_x", "path": FOOT_X, "values": [0.45, 0.5, 0.55]}],
           "evaluation": {"workspace": {"grid": 2, "fix": {"q1": 0.0, "q4": -0.5}}},
           "metrics": ["reachable_fraction"], "chunk_size": 1}
    raw.update(changes)
    return raw


class Replier(threading.Thread):
    """A TCP server that sends ``reply`` on every connection at once, then closes it."""

    def __init__(self, reply: bytes) -> None:
        super().__init__(daemon=True)
        self.reply = reply
        self.sock = socket.create_server(("127.0.0.1", 0))
        self.address = f"tcp://127.0.0.1:{self.sock.getsockname()[1]}"

    def run(self) -> None:
        while True:
            try:
                conn, _ = self.sock.accept()
            except OSError:
                return
            with conn:
                try:
                    conn.sendall(self.reply)
                    time.sleep(0.5)  # (the reader takes it before the close)
                except OSError:
                    pass


def eager_http() -> Replier:
    """Answers every connection at once with an HTTP error."""
    return Replier(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")


BOOM_PARAMETERS = [
    {"name": "foot_x", "path": "loops[boom_cyl].lk1.joint.origin.xyz[0]", "range": [0.4, 0.6],
     "count": 4},
    {"name": "foot_z", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
     "values": [-0.36, -0.30, -0.24]},
    {"name": "lug_x", "path": "loops[boom_cyl].closure.successor.xyz[0]", "values": [0.9, 1.1]},
]


def boom_study_raw(**changes) -> dict:
    raw = {"name": "boom24", "base": str(EXCAVATOR_YAML), "parameters": BOOM_PARAMETERS,
           "sampling": {"method": "grid"},
           "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0, "q4": -0.5}},
                          "payload": 50.0},
           "constraints": {"strokes_closable": True, "min_transmission_deg": 10.0},
           "chunk_size": 2}
    raw.update(changes)
    return raw


def assert_same_tables(a, b):
    """Equal tables: numbers to 1e-12 (NaN where NaN), text exactly; ``seconds`` aside."""
    assert list(a.columns) == list(b.columns)
    assert len(a) == len(b) and a["key"].is_unique and b["key"].is_unique
    for col in a.columns:
        if col == "seconds":
            continue
        if col in ("key", "status", "violations", "error_type", "error_message"):
            assert a[col].astype(str).tolist() == b[col].astype(str).tolist(), col
        elif col == "index":
            assert a[col].tolist() == b[col].tolist() == sorted(b[col].tolist())
        else:
            np.testing.assert_allclose(a[col].to_numpy(float), b[col].to_numpy(float),
                                       rtol=1e-12, atol=1e-12, equal_nan=True, err_msg=col)


def foot_x_study_raw(**changes) -> dict:
    raw = {"name": "t", "base": str(EXCAVATOR_YAML),
           "parameters": [{"name": "foot_x", "path": FOOT_X, "range": [0.4, 0.6], "count": 3}],
           "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0, "q4": 0.0}}}}
    raw.update(changes)
    return raw
