"""Hostile and careless input to design studies (issue 23, items 1, 3, 5 and Dask's scratch).

Each test feeds one input a careless user or a hostile folder gives ``hybrid-pin study``: a
results folder whose ``_study.json`` is a pipe, a link to ``/dev/zero`` or 200,000 nested
brackets; a Parquet part of 25 M rows or of another schema; a part whose text expands to GBs;
two parameters on one field spelled differently; ``--workers 100000``; a ``--scheduler`` that is
a web server or a silent server; a trajectory outside the study's folder, or one whose content
is someone's ``/etc/passwd``; a 48 MB trajectory. Every outcome is a typed
:class:`~hybrid_pin.HybridPinError` (exit 2 from the CLI) within the hostile budget of
``tests/_budget.py`` (5 s, 500 MB more address space), and no message quotes the content of a
file it refused.

Files are built outside the budget (module fixtures); the budget covers only what the user's
command does. A pipe test starts a writer after a delay, so that code which blocks on the pipe
fails by the budget instead of hanging the suite.
"""

from __future__ import annotations

import http.server
import os
import shutil
import socket
import struct
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
import yaml
from _arms import ROOT
from _budget import hostile_budget

from hybrid_pin import cli
from hybrid_pin.exceptions import OutputFileError, StudyError
from hybrid_pin.study import candidates, cluster, run, runner, study_from_dict

BASE = ROOT / "robots" / "examples" / "mini_excavator" / "mini_excavator.yaml"
FOOT_X = "loops[boom_cyl].lk1.joint.origin.xyz[0]"
#: a line no error message may quote (the first line of a Unix password file)
SECRET = "root:x:0:0:root:/root:/bin/bash"
#: rows of the huge Parquet part: ~8 million times the study's 3 candidates (a 0.5 MB file
#: that a whole read would hold as ~1.5 GB)
HUGE_ROWS = 25_000_000
#: seconds after which the safety writer opens a test's pipe (a blocking reader then returns)
PIPE_RESCUE_S = 8.0


def study_raw(**changes) -> dict:
    """Three candidates on a 2 x 2 workspace grid, one metric (a small schema)."""
    raw = {"name": "hostile", "base": str(BASE),
           "parameters": [{"name": "foot_x", "path": FOOT_X, "values": [0.45, 0.5, 0.55]}],
           "evaluation": {"workspace": {"grid": 2, "fix": {"q1": 0.0, "q4": -0.5}}},
           "metrics": ["reachable_fraction"], "chunk_size": 1}
    raw.update(changes)
    return raw


@pytest.fixture(scope="module")
def study():
    return study_from_dict(study_raw(), source="test_hostile_study", here=ROOT)


@pytest.fixture(scope="module")
def done(study, tmp_path_factory) -> Path:
    """A results folder that holds every candidate of ``study`` (computed in this process)."""
    out = tmp_path_factory.mktemp("done") / "out"
    df = run(study, out=out, scheduler="sync")
    assert df.attrs["computed"] == 3
    return out


@pytest.fixture
def out(done, tmp_path) -> Path:
    """A private copy of the finished results folder."""
    copy = tmp_path / "out"
    shutil.copytree(done, copy, symlinks=True)
    return copy


@pytest.fixture
def study_file(tmp_path) -> Path:
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_raw()), encoding="utf-8")
    return path


def _rescue_pipe(fifo: Path) -> threading.Thread:
    """Open ``fifo`` for writing after :data:`PIPE_RESCUE_S` (unblocks a reader stuck on it)."""
    def writer() -> None:
        time.sleep(PIPE_RESCUE_S)
        try:
            fd = os.open(fifo, os.O_WRONLY | os.O_NONBLOCK)
            os.close(fd)
        except OSError:
            pass  # no reader: nobody was stuck

    thread = threading.Thread(target=writer, daemon=True)
    thread.start()
    return thread


def _part(out: Path) -> Path:
    return sorted((out / runner.RESULTS_DIR).glob("part-*.parquet"))[0]


# ---- item 1: the results folder's records -------------------------------------------------


def test_a_study_json_pipe_is_refused_without_blocking(study, out):
    record = out / runner.RESULTS_DIR / "_study.json"
    record.unlink()
    os.mkfifo(record)
    _rescue_pipe(record)
    with hostile_budget(), pytest.raises(OutputFileError, match=r"it is a pipe \(FIFO\)"):
        runner.check_study_out(out, study)


def test_a_study_json_linked_to_dev_zero_is_refused_bounded(study, out):
    record = out / runner.RESULTS_DIR / "_study.json"
    record.unlink()
    record.symlink_to("/dev/zero")
    with hostile_budget(), pytest.raises(OutputFileError, match="_study.json") as err:
        runner.check_study_out(out, study)
    assert "device" in str(err.value)


def test_a_deeply_nested_study_json_is_a_typed_error(study, out):
    (out / runner.RESULTS_DIR / "_study.json").write_text("[" * 200_000, encoding="utf-8")
    with hostile_budget(), pytest.raises(OutputFileError, match="nesting"):
        runner.check_study_out(out, study)


def test_the_cli_refuses_a_nested_study_json_with_exit_2(out, study_file, capsys):
    (out / runner.RESULTS_DIR / "_study.json").write_text("[" * 200_000, encoding="utf-8")
    with hostile_budget():
        code = cli.main(["study", str(study_file), "--out", str(out), "--scheduler", "sync",
                         "-q"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "OutputFileError" in err and "_study.json" in err


# ---- item 1: the Parquet parts -------------------------------------------------------------


@pytest.fixture(scope="module")
def huge_part(study, tmp_path_factory) -> Path:
    """A part with the study's schema and digest and HUGE_ROWS rows (all null: a tiny file)."""
    schema = runner.result_schema(study)
    chunk = 1_000_000
    table = pa.table({f.name: pa.chunked_array([pa.nulls(chunk, f.type)] * (HUGE_ROWS // chunk))
                      for f in schema}, schema=schema)
    path = tmp_path_factory.mktemp("huge") / "part.parquet"
    pq.write_table(table, path, row_group_size=HUGE_ROWS, compression="zstd")
    assert path.stat().st_size < 2 * 2**20
    return path


def test_a_part_of_millions_of_rows_is_refused_from_its_footer(study, out, huge_part):
    shutil.copy(huge_part, _part(out))
    with hostile_budget(), pytest.raises(OutputFileError, match="rows") as err:
        runner.read_results(out, study)
    assert f"{HUGE_ROWS} rows" in str(err.value) and "3 candidates" in str(err.value)


def test_a_part_of_another_schema_is_refused(study, out):
    table = pq.read_table(_part(out))
    other = table.append_column("extra", pa.array([1.0] * len(table)))
    pq.write_table(other.replace_schema_metadata(table.schema.metadata), _part(out))
    with hostile_budget(), pytest.raises(OutputFileError, match="columns are not the study's"):
        runner.read_results(out, study)


@pytest.fixture(scope="module")
def text_bomb(study, done, tmp_path_factory) -> Path:
    """A part whose three error messages are one 120 MB string (zstd: a few kB on disk)."""
    table = pq.read_table(_part(done)).slice(0, 1)
    big = "x" * (120 * 2**20)
    rows = table.to_pylist() * 3
    for k, row in enumerate(rows):
        row.update(index=k, error_message=big)
    bomb = pa.Table.from_pylist(rows, schema=runner.result_schema(study))
    path = tmp_path_factory.mktemp("bomb") / "part.parquet"
    pq.write_table(bomb, path, compression="zstd")
    assert path.stat().st_size < 2**20
    return path


def test_a_part_whose_text_expands_to_gigabytes_is_refused(study, out, text_bomb):
    shutil.copy(text_bomb, _part(out))
    with hostile_budget(), pytest.raises(OutputFileError, match="bytes, more than"):
        runner.read_results(out, study)


def test_parts_each_within_bounds_cannot_add_up_to_gigabytes(study, out, tmp_path):
    """Twelve parts of one 100 MB message each (every part under its own 256 MB bound, 2.4 GB
    together; found in review: exit 3 ArrowMemoryError): refused by the folder's total bound."""
    table = pq.read_table(_part(out)).slice(0, 1)
    row = table.to_pylist()[0]
    row.update(error_message="E" * (100 * 2**20))
    part = pa.Table.from_pylist([row], schema=runner.result_schema(study))
    first = _part(out)
    for k in range(12):
        pq.write_table(part, first.with_name(f"part-{k}-{k}-{k:08x}.parquet"),
                       compression="zstd")
    with hostile_budget(), pytest.raises(OutputFileError, match="left of the results' bound"):
        runner.read_results(out, study)


def test_a_part_that_is_a_pipe_is_refused_without_blocking(study, out):
    part = _part(out)
    part.unlink()
    os.mkfifo(part)
    _rescue_pipe(part)
    with hostile_budget(), pytest.raises(OutputFileError, match=r"it is a pipe \(FIFO\)"):
        runner.read_results(out, study)


# ---- item 5: duplicate fields spelled differently -------------------------------------------


@pytest.mark.parametrize("first, second", [
    (FOOT_X, "loops[boom_cyl].lk1.joint.origin.xyz[-3]"),
    (FOOT_X, "loops[0].lk1.joint.origin.xyz[0]"),
    ("loops[0].lk1.joint.origin.xyz[2]", "loops[-2].lk1.joint.origin.xyz[-1]"),
])
def test_one_field_spelled_two_ways_is_a_duplicate(first, second):
    raw = study_raw(parameters=[{"name": "a", "path": first, "values": [0.45]},
                                {"name": "b", "path": second, "values": [0.5]}])
    with hostile_budget(), pytest.raises(StudyError, match="override") as err:
        study_from_dict(raw)
    assert err.value.field == "parameters"
    assert "'a' and 'b'" in str(err.value) and "loops[0].lk1.joint.origin.xyz[" in str(err.value)


def test_two_fields_of_one_vector_are_not_duplicates():
    raw = study_raw(parameters=[{"name": "a", "path": FOOT_X, "values": [0.45]},
                                {"name": "b", "path": "loops[0].lk1.joint.origin.xyz[-1]",
                                 "values": [-0.3]}])
    study = study_from_dict(raw)
    assert study.param_names == ("a", "b")
    with pytest.raises(StudyError, match="override"):  # and the same field twice is refused
        study_from_dict(study_raw(parameters=[{"name": "a", "path": FOOT_X, "values": [0.4]},
                                              {"name": "b", "path": "loops[-2].lk1.joint."
                                               "origin.xyz[0]", "values": [0.5]}]))


# ---- item 5: --workers and --scheduler ----------------------------------------------------


def test_a_hundred_thousand_workers_are_refused_naming_the_option(out, study_file, capsys):
    with hostile_budget():  # the folder is complete: old code would start no cluster
        code = cli.main(["study", str(study_file), "--out", str(out), "--workers", "100000",
                         "-q"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert "StudyError" in err and "--workers" in err and str(runner.MAX_WORKERS) in err


def test_run_refuses_more_workers_than_the_limit(study, out):
    with hostile_budget(), pytest.raises(StudyError, match="at most") as err:
        run(study, out=out, workers=runner.MAX_WORKERS + 1)
    assert err.value.field == "workers"


class _Replier(threading.Thread):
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


def _eager_http() -> _Replier:
    """Answers every connection at once with an HTTP error."""
    return _Replier(b"HTTP/1.1 400 Bad Request\r\nContent-Length: 0\r\n\r\n")


@pytest.fixture
def web_server():
    """A real HTTP server (it waits for a request, then answers 400 to Dask's bytes)."""
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    yield f"tcp://127.0.0.1:{server.server_address[1]}"
    server.shutdown()
    server.server_close()


def _handshake_then_hostile() -> _Replier:
    """Sends a Dask-shaped handshake (it passes the probe), then a frame length of 2**62
    (found in review: Dask's client allocated EiB, exit 3)."""
    import msgpack

    payload = msgpack.packb({"compression": None, "python": [3, 11, 7], "pickle-protocol": 5})
    body = struct.pack("<QQ", 1, len(payload)) + payload
    return _Replier(struct.pack("<Q", len(body)) + body + struct.pack("<Q", 2**62))


def test_a_server_that_passes_the_probe_then_misbehaves_is_a_typed_error(study, tmp_path):
    server = _handshake_then_hostile()
    server.start()
    try:
        with hostile_budget(), pytest.raises(StudyError) as err:
            run(study, out=tmp_path / "o", scheduler=server.address)
    finally:
        server.sock.close()
    assert err.value.field == "scheduler"


@pytest.fixture
def eager_server():
    server = _eager_http()
    server.start()
    yield server.address
    server.sock.close()


@pytest.fixture
def silent_server():
    """A port that accepts connections (the kernel's backlog) and never sends a byte."""
    sock = socket.create_server(("127.0.0.1", 0), backlog=16)
    yield f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    sock.close()


@pytest.fixture
def closed_port():
    sock = socket.create_server(("127.0.0.1", 0))
    address = f"tcp://127.0.0.1:{sock.getsockname()[1]}"
    sock.close()
    return address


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


@pytest.mark.parametrize("server", ["web_server", "eager_server", "silent_server"])
def test_the_cli_refuses_a_non_dask_scheduler_with_exit_2(server, request, monkeypatch, out,
                                                          study_file, capsys):
    address = request.getfixturevalue(server)
    monkeypatch.setattr(cluster, "PROBE_TIMEOUT_S", 1.0)
    with hostile_budget():  # the folder is complete: old code would not even connect
        code = cli.main(["study", str(study_file), "--out", str(out), "--scheduler", address,
                         "-q"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "StudyError" in err and "--scheduler" in err


def test_run_probes_the_scheduler_before_writing(study, tmp_path, eager_server):
    fresh = tmp_path / "fresh"
    with hostile_budget(), pytest.raises(StudyError, match="not a Dask handshake"):
        run(study, out=fresh, scheduler=eager_server)
    assert not fresh.exists()


# ---- item 5 and 3: the trajectory file --------------------------------------------------


@pytest.fixture
def outside(tmp_path) -> Path:
    """A secret outside the study's folder."""
    folder = tmp_path / "private"
    folder.mkdir()
    secret = folder / "passwd.csv"
    secret.write_text(SECRET + "\ndaemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n")
    return secret


def _trajectory_study(tmp_path: Path, file: str) -> dict:
    (tmp_path / "study").mkdir(exist_ok=True)
    return study_raw(evaluation={"trajectory": {"file": file}},
                     metrics=["peak_force"])


@pytest.mark.parametrize("name", ["/etc/passwd", "ABSOLUTE", "../private/passwd.csv",
                                  "../../../../../../../../etc/passwd", "LINK"])
def test_a_trajectory_outside_the_study_folder_is_refused_unread(name, tmp_path, outside):
    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, name)
    if name == "ABSOLUTE":
        raw["evaluation"]["trajectory"]["file"] = str(outside)
    if name == "LINK":  # a link inside the folder to a file outside it
        (here / "dig.csv").symlink_to(outside)
        raw["evaluation"]["trajectory"]["file"] = "dig.csv"
    with hostile_budget(), pytest.raises(StudyError) as err:
        study_from_dict(raw, here=here)
    assert err.value.field == "evaluation.trajectory.file"
    assert "root:" not in str(err.value) and "daemon" not in str(err.value)
    assert "relative path" in str(err.value) or "leaves" in str(err.value)


@pytest.mark.parametrize("content", ["t,q1\n0," + SECRET + "\n", "t," + SECRET + "\n0,1\n",
                                     "t,q1,q2,q3,q4\n0,1,2,3,4\n0.1,1,2," + SECRET + ",4\n"])
def test_a_trajectory_error_never_quotes_the_file(content, tmp_path):
    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, "notes.csv")
    (here / "notes.csv").write_text(content)
    with hostile_budget(), pytest.raises(StudyError) as err:
        study_from_dict(raw, here=here)
    assert err.value.field.startswith("evaluation.trajectory.file")
    assert "root:" not in str(err.value) and "/bin/bash" not in str(err.value)
    assert err.value.value == "notes.csv"


@pytest.fixture(scope="module")
def long_trajectory(tmp_path_factory) -> Path:
    """48 MB of a plausible trajectory: 560,000 rows (< the CSV reader's 1,000,000)."""
    rows = 48 * 2**20 // 90
    body = b"".join(b"%.6f,%.16f,%.16f,%.16f,%.16f\n" % (k * 1e-3, 0.1, -0.5, -0.8, -0.5)
                    for k in range(rows))
    path = tmp_path_factory.mktemp("traj") / "dig.csv"
    path.write_bytes(b"t,q1,q2,q3,q4\n" + body)
    assert 40 * 2**20 < path.stat().st_size < 64 * 2**20
    return path


def test_a_48_mb_trajectory_is_refused_from_its_row_count(tmp_path, long_trajectory):
    from hybrid_pin.study.spec import MAX_TRAJECTORY_SAMPLES

    here = tmp_path / "study"
    raw = _trajectory_study(tmp_path, "dig.csv")
    shutil.copy(long_trajectory, here / "dig.csv")
    with hostile_budget(), pytest.raises(StudyError, match=f"at most {MAX_TRAJECTORY_SAMPLES}"):
        study_from_dict(raw, here=here)


# ---- item 10: Dask's scratch space inside --out ----------------------------------------


def test_the_local_clusters_scratch_space_is_inside_out_and_removed(study, tmp_path):
    """A real LocalCluster of one worker (not under the hostile budget: it starts processes)."""
    fresh = tmp_path / "fresh"
    seen: list[list[Path]] = []

    def progress(k: int) -> None:
        seen.append(sorted(fresh.glob(f"{runner.SCRATCH_PREFIX}*/**/worker-*")))

    df = run(study, out=fresh, workers=1, progress=progress)
    assert df.attrs["computed"] == len(candidates(study))
    assert seen and all(found for found in seen), seen  # the worker's folder inside --out
    assert not list(fresh.glob(f"{runner.SCRATCH_PREFIX}*"))  # and removed afterwards
    with hostile_budget():  # a scratch folder left by a killed run does not block a re-run
        (fresh / f"{runner.SCRATCH_PREFIX}stale").mkdir()
        runner.check_study_out(fresh, study)


def test_a_base_that_is_not_a_description_is_never_quoted(tmp_path):
    """``base: pwb.yaml`` linked to /etc/passwd (found in review: its first 200 characters
    were quoted): refused naming the field and the kind of content, not the content."""
    link = tmp_path / "pwb.yaml"
    link.symlink_to("/etc/passwd")
    raw = study_raw()
    raw["base"] = "pwb.yaml"
    with hostile_budget(), pytest.raises(StudyError, match="YAML mapping") as err:
        study_from_dict(raw, source="t", here=tmp_path)
    assert "root:" not in str(err.value) and err.value.field == "base"
