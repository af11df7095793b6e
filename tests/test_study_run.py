"""Running a design study (hybrid_pin.study.run, ``hybrid-pin study``): Dask against the
in-process loop, a killed worker, an interrupted and resumed run, error rows, the summary.

The reference everywhere is the same study run with ``scheduler="sync"`` (a plain loop in
this process, no Dask); a resumed run is compared with it and with the count of rows found on
disk. The study: the mini excavator with its boom cylinder's base pin (x, z) and the rod's lug
moved, 24 candidates on a 3 x 3 workspace grid, two candidates per chunk.
"""

from __future__ import annotations

import os
import shutil
import signal
import sys
import time
import urllib.error
import urllib.request

import dask
import numpy as np
import pandas as pd
import psutil
import pytest
import yaml
from _arms import ROOT, run_without
from distributed import Client

from hybrid_pin import cli
from hybrid_pin.exceptions import MissingDependencyError, OutputFileError, StudyError
from hybrid_pin.study import candidates, run, runner, study_from_dict, summary

BASE = ROOT / "robots" / "examples" / "mini_excavator" / "mini_excavator.yaml"
PARAMETERS = [
    {"name": "foot_x", "path": "loops[boom_cyl].lk1.joint.origin.xyz[0]", "range": [0.4, 0.6],
     "count": 4},
    {"name": "foot_z", "path": "loops[boom_cyl].lk1.joint.origin.xyz[2]",
     "values": [-0.36, -0.30, -0.24]},
    {"name": "lug_x", "path": "loops[boom_cyl].closure.successor.xyz[0]", "values": [0.9, 1.1]},
]


def study_raw(**changes) -> dict:
    raw = {"name": "boom24", "base": str(BASE), "parameters": PARAMETERS,
           "sampling": {"method": "grid"},
           "evaluation": {"workspace": {"grid": 3, "fix": {"q1": 0.0, "q4": -0.5}},
                          "payload": 50.0},
           "constraints": {"strokes_closable": True, "min_transmission_deg": 10.0},
           "chunk_size": 2}
    raw.update(changes)
    return raw


class StopAfter:
    """A progress callback that interrupts the run (Ctrl-C) once ``n`` candidates are done."""

    def __init__(self, n: int):
        self.n = n

    def __call__(self, k: int) -> None:
        if k + 1 >= self.n:
            raise KeyboardInterrupt


@pytest.fixture(scope="module")
def study():
    return study_from_dict(study_raw(), source="test_study_run", here=ROOT)


@pytest.fixture(scope="module")
def sync_table(study):
    df = run(study, scheduler="sync")
    assert df.attrs == {"skipped": 0, "computed": 24}
    return df


@pytest.fixture(scope="module")
def cluster():
    with runner.local_cluster(2) as c:
        yield c


@pytest.fixture
def client(cluster):
    with Client(cluster) as cl:
        yield cl


def assert_same(a, b):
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


def test_sync_table_is_every_candidate_once(study, sync_table):
    cands = candidates(study)
    assert list(sync_table.columns) == list(study.columns())
    assert sync_table["key"].tolist() == [c.key for c in cands]
    assert sync_table["index"].tolist() == list(range(24))
    assert str(sync_table["index"].dtype) == "int64"
    assert set(sync_table["status"]) <= {"ok", "infeasible"}
    assert (sync_table["status"] == "ok").sum() >= 12  # a study with something to choose from


def test_local_cluster_equals_sync(study, sync_table):
    before = {p.pid for p in psutil.Process().children(recursive=True)}
    df = run(study, scheduler="local", workers=2)
    assert df.attrs == {"skipped": 0, "computed": 24}
    assert_same(df, sync_table)
    time.sleep(0.2)
    left = [p for p in psutil.Process().children(recursive=True) if p.pid not in before
            and "multiprocessing.spawn" in " ".join(p.cmdline())]
    assert not left, "run() left worker processes behind"


def test_cluster_binds_only_loopback(cluster, client):
    info = client.scheduler_info()
    addresses = [cluster.scheduler_address, *info["workers"],
                 *(w["nanny"] for w in info["workers"].values())]
    assert len(info["workers"]) == 2
    assert all(a.startswith("tcp://127.0.0.1:") for a in addresses), addresses
    port = cluster.scheduler.services["dashboard"].port  # the HTTP server: health, no dashboard
    assert urllib.request.urlopen(f"http://127.0.0.1:{port}/health").status == 200
    with pytest.raises(urllib.error.HTTPError, match="404"):
        urllib.request.urlopen(f"http://127.0.0.1:{port}/status")
    pids = {os.getpid(), *client.run(os.getpid).values()}
    for pid in pids:
        for conn in psutil.Process(pid).net_connections(kind="inet"):
            if conn.status == psutil.CONN_LISTEN:
                assert conn.laddr.ip == "127.0.0.1", (pid, conn)


def test_scheduler_address_equals_sync(study, sync_table, cluster):
    df = run(study, scheduler=cluster.scheduler_address)
    assert_same(df, sync_table)


def test_killed_worker_study_completes(study, sync_table):
    killed: dict = {}
    with runner.local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_one(k: int) -> None:
            if not killed:  # after the first chunk: the worker with the most tasks in hand
                busy = client.processing()
                addr = max(pids, key=lambda a: len(busy.get(a, ())))
                killed.update(pid=pids[addr], tasks=len(busy.get(addr, ())))
                os.kill(pids[addr], signal.SIGKILL)

        df = run(study, client, progress=kill_one)
        assert killed["pid"] not in client.run(os.getpid).values()
    assert killed["tasks"] >= 1  # the worker died holding work
    assert df.attrs == {"skipped": 0, "computed": 24}
    assert_same(df, sync_table)


def test_interrupted_sync_run_resumes(study, sync_table, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run(study, scheduler="sync", out=tmp_path, progress=StopAfter(10))
    parts = sorted((tmp_path / "results").glob("part-*.parquet"))
    on_disk = runner.read_results(tmp_path, study)
    assert len(parts) == 5 and len(on_disk) == 10  # five chunks of two written, then Ctrl-C
    df = run(study, scheduler="sync", out=tmp_path)
    assert df.attrs == {"skipped": 10, "computed": 14}
    assert_same(df, sync_table)
    again = run(study, scheduler="sync", out=tmp_path)
    assert again.attrs == {"skipped": 24, "computed": 0}
    assert_same(again, sync_table)
    # the folder is a plain Parquet dataset: pandas reads it without hybrid_pin
    plain = pd.read_parquet(tmp_path / "results").sort_values("index").reset_index(drop=True)
    assert_same(plain[list(study.columns())], sync_table)
    # the rows found on disk are returned as they were (not recomputed: same seconds)
    kept = df.set_index("key").loc[on_disk["key"], "seconds"].to_numpy()
    np.testing.assert_array_equal(kept, on_disk["seconds"].to_numpy())


def test_interrupted_dask_run_resumes(study, sync_table, client, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run(study, client, out=tmp_path, progress=StopAfter(6))
    n = len(runner.read_results(tmp_path, study))
    assert 6 <= n < 24
    df = run(study, client, out=tmp_path)
    assert df.attrs == {"skipped": n, "computed": 24 - n}
    assert_same(df, sync_table)


def test_duplicate_parts_give_each_candidate_once(study, sync_table, tmp_path):
    run(study, scheduler="sync", out=tmp_path)
    first = sorted((tmp_path / "results").glob("part-*.parquet"))[0]
    shutil.copy(first, first.with_name("part-0000000-0000001-ffffffffffff.parquet"))
    df = run(study, scheduler="sync", out=tmp_path)
    assert df.attrs == {"skipped": 24, "computed": 0}
    assert_same(df, sync_table)


def test_other_studys_results_are_refused(study, tmp_path):
    small = study_from_dict(study_raw(parameters=PARAMETERS[:1]), "small", ROOT)
    run(small, scheduler="sync", out=tmp_path)
    with pytest.raises(OutputFileError, match="digest"):
        run(study, scheduler="sync", out=tmp_path)
    # the user's own files beside the results are fine and untouched (issue 23) ...
    (tmp_path / "notes.txt").write_text("mine")
    run(small, scheduler="sync", out=tmp_path)
    assert (tmp_path / "notes.txt").read_text() == "mine"
    # ... but one under a summary's name is refused, and so is a symlinked --out
    (tmp_path / "summary.json").write_text('{"mine": "generated by hybrid_pin? no"}')
    with pytest.raises(OutputFileError, match="summary.json"):
        run(small, scheduler="sync", out=tmp_path)
    link = tmp_path.parent / f"{tmp_path.name}_link"
    link.symlink_to(tmp_path, target_is_directory=True)
    with pytest.raises(OutputFileError, match="symbolic link"):
        run(small, scheduler="sync", out=link)


def test_invalid_candidates_are_error_rows(client):
    raw = study_raw(parameters=[*PARAMETERS[:2],
                                {"name": "boom_mass", "path": "main_links[boom].inertial.mass",
                                 "values": [85.0, -1.0]}])
    study = study_from_dict(raw, "bad_mass", ROOT)
    df = run(study, client)
    negative = df["boom_mass"] < 0
    assert negative.sum() == 12 and len(df) == 24
    assert set(df.loc[negative, "status"]) == {"error"}
    assert set(df.loc[negative, "error_type"]) == {"InertiaError"}
    assert df.loc[negative, "error_message"].str.contains("inertial.mass").all()
    assert set(df.loc[~negative, "status"]) <= {"ok", "infeasible"}
    assert summary.summarize(study, df)["failures_by_error_type"] == {"InertiaError": 12}
    assert_same(df, run(study, scheduler="sync"))


@pytest.mark.parametrize("kw, field", [({"scheduler": "http://host:1"}, "scheduler"),
                                       ({"scheduler": "tcp://host"}, "scheduler"),
                                       ({"workers": 0}, "workers"),
                                       ({"workers": True}, "workers"),
                                       ({"scheduler": "sync", "workers": 2}, "workers")])
def test_bad_scheduler_or_workers(study, kw, field):
    with pytest.raises(StudyError) as err:
        run(study, **kw)
    assert err.value.field == field


def test_missing_dask_names_the_extra(study, monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "distributed", None)
    with pytest.raises(MissingDependencyError, match=r"pip install 'hybrid_pin\[study\]'"):
        run(study, scheduler="local")
    runner.require_study_extras(dask=False)  # the sync loop needs only pandas and pyarrow
    path = tmp_path / "s.yaml"
    path.write_text(yaml.safe_dump(study_raw()))
    assert cli.main(["study", str(path), "--out", str(tmp_path / "out"), "-q"]) == 2
    assert not (tmp_path / "out").exists()


def test_package_imports_without_the_extras():
    code = ("import hybrid_pin.study, hybrid_pin.study.runner, hybrid_pin.study.summary\n"
            "import hybrid_pin.cli\n"
            "try:\n    hybrid_pin.study.runner.require_study_extras(dask=False)\n"
            "except hybrid_pin.exceptions.MissingDependencyError as e:\n    print(e)\n")
    res = run_without(["dask", "distributed", "pandas", "pyarrow"], code)
    assert res.returncode == 0, res.stderr
    assert "hybrid_pin[study]" in res.stdout


def test_cli_end_to_end(study, tmp_path, capsys, sync_table):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_raw()))
    out = tmp_path / "out"
    args = ["study", str(path), "--out", str(out), "--scheduler", "sync", "-q"]
    assert cli.main(args) == 0
    text = capsys.readouterr().out
    assert "24 candidates" in text and "Pareto front" in text and "0 skipped, 24 computed" in text
    assert (out / "summary.json").is_file() and (out / "pareto.png").is_file()
    assert b"Generated by hybrid_pin" in (out / "pareto.png").read_bytes()[:200]
    assert len(list((out / "results").glob("part-*.parquet"))) == 12
    assert cli.main(args) == 0  # resumes: nothing computed, the summary rewritten
    assert "24 skipped, 0 computed" in capsys.readouterr().out
    # the study read from the file is the same study (same digest, same keys)
    on_disk = runner.read_results(out, study).sort_values("index").reset_index(drop=True)
    assert_same(on_disk, sync_table)


@pytest.mark.parametrize("change, field", [({"metrics": ["peak_force", "speed"]}, "metrics[1]"),
                                           ({"parameters": [{"path": "links[nope].mass",
                                                             "values": [1.0]}]},
                                            "parameters[0].path")])
def test_cli_bad_study_is_one_line(tmp_path, capsys, change, field):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_raw(**change)))
    assert cli.main(["study", str(path), "--out", str(tmp_path / "out"), "-q"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "StudyError" in err and field in err
    assert not (tmp_path / "out").exists()


def test_pareto_front_matches_brute_force():
    rng = np.random.default_rng(3)
    x, y = rng.random(60), rng.random(60)
    x[[4, 9]], y[7] = np.nan, np.nan
    x[20], y[20] = x[21], y[21]  # a tie: only the lower index is on the front
    front = set(summary.pareto_front(x, y).tolist())
    ok = np.isfinite(x) & np.isfinite(y)
    expected = set()
    for i in np.flatnonzero(ok):
        dominated = any((x[j] <= x[i] and y[j] >= y[i]) and (x[j] < x[i] or y[j] > y[i] or j < i)
                        for j in np.flatnonzero(ok) if j != i)
        if not dominated:
            expected.add(int(i))
    assert front == expected and front


def test_best_by_metric_matches_pandas(study, sync_table):
    best = summary.best_by_metric(study, sync_table)
    ok = sync_table[sync_table["status"] == "ok"]
    for col in study.metric_columns():
        entry = best[col]
        idx = ok[col].idxmax() if col in summary.MAXIMISED else ok[col].idxmin()
        assert entry["sense"] == ("max" if col in summary.MAXIMISED else "min")
        assert entry["best"][0]["value"] == ok.loc[idx, col]
    text = summary.format_summary(summary.summarize(study, sync_table), study.param_names)
    assert "peak_effort_ratio" in text and "failures by error type: none" in text


@pytest.mark.parametrize("how", ["local", "tcp"])
def test_cli_on_dask_equals_sync(study, sync_table, cluster, tmp_path, capsys, how):
    path = tmp_path / "study.yaml"
    path.write_text(yaml.safe_dump(study_raw()))
    out = tmp_path / "out"
    extra = ["--workers", "2"] if how == "local" else ["--scheduler", cluster.scheduler_address]
    assert cli.main(["study", str(path), "--out", str(out), "-q", *extra]) == 0
    assert "0 skipped, 24 computed" in capsys.readouterr().out
    on_disk = runner.read_results(out, study).sort_values("index").reset_index(drop=True)
    assert_same(on_disk, sync_table)


def test_chunk_that_kills_workers_is_error_rows_not_saved(study, sync_table, tmp_path):
    """With no second chance for a task whose worker died (allowed-failures 0), the killed
    chunks come back as KilledWorker error rows, are not saved, and a re-run computes them."""
    killed: dict = {}
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            runner.local_cluster(2) as cluster, Client(cluster) as client:
        pids = client.run(os.getpid)

        def kill_one(k: int) -> None:
            if not killed:
                busy = client.processing()
                addr = max(pids, key=lambda a: len(busy.get(a, ())))
                killed.update(tasks=len(busy.get(addr, ())))
                os.kill(pids[addr], signal.SIGKILL)

        df = run(study, client, out=tmp_path, progress=kill_one)
    lost = df["error_type"] == "KilledWorker"
    assert killed["tasks"] >= 1 and 1 <= lost.sum() < 24 and lost.sum() % 2 == 0
    assert set(df.loc[lost, "status"]) == {"error"}
    assert df.loc[lost, "error_message"].str.contains("re-run").all()
    assert len(runner.read_results(tmp_path, study)) == 24 - lost.sum()
    again = run(study, scheduler="sync", out=tmp_path)
    assert again.attrs == {"skipped": 24 - lost.sum(), "computed": lost.sum()}
    assert_same(again, sync_table)


def test_force_axis_falls_back_to_the_largest_push_pull(study, sync_table):
    """Without a finite effort ratio (an actuator without an effort limit), the Pareto front is
    taken over the largest push/pull of any actuator."""
    df = sync_table.copy()
    df["peak_effort_ratio"] = np.inf
    label, force = summary.force_measure(study, df)
    cols = [c for c in study.metric_columns() if c.startswith(("push:", "pull:"))]
    assert label == "largest push/pull"
    np.testing.assert_array_equal(force, df[cols].max(axis=1).to_numpy())
    assert summary.summarize(study, df)["pareto"]["force"] == "largest push/pull"


def test_equal_draws_are_separate_rows(tmp_path):
    """LHS over a two-value list draws each value twice: four rows, four keys, no crash."""
    raw = study_raw(parameters=[PARAMETERS[-1]], sampling={"method": "lhs", "samples": 4,
                                                          "seed": 3})
    lhs = study_from_dict(raw, "lhs", ROOT)
    df = run(lhs, scheduler="sync", out=tmp_path)
    assert len(df) == 4 and df["key"].is_unique
    assert sorted(df["lug_x"].tolist()) == [0.9, 0.9, 1.1, 1.1]


def test_a_changed_count_is_refused_in_the_same_folder(tmp_path):
    first = PARAMETERS[:1]
    run(study_from_dict(study_raw(parameters=first), "two", ROOT), scheduler="sync",
        out=tmp_path)
    changed = [dict(first[0], count=3)]  # the same path and range, three values not four
    with pytest.raises(OutputFileError, match="digest"):
        run(study_from_dict(study_raw(parameters=changed), "three", ROOT), scheduler="sync",
            out=tmp_path)
