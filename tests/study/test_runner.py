"""Tests of hybrid_pin.study.runner: running a study (run), resumable and on Dask.

The reference everywhere is the same study run with ``scheduler="sync"`` (a plain loop in
this process, no Dask); a resumed run is compared with it and with the count of rows found on
disk. The study: the mini excavator with its boom cylinder's base pin (x, z) and the rod's lug
moved, 24 candidates on a 3 x 3 workspace grid, two candidates per chunk."""

from __future__ import annotations

import os
import signal
import sys
import time

import dask
import numpy as np
import pandas as pd
import psutil
import pytest
import yaml
from _arms import ROOT
from _budget import hostile_budget
from _studies import BOOM_PARAMETERS, assert_same_tables, boom_study_raw
from distributed import Client

from hybrid_pin import cli
from hybrid_pin.exceptions import MissingDependencyError, StudyError
from hybrid_pin.study import candidates, run, runner, study_from_dict, summary


class StopAfter:
    """A progress callback that interrupts the run (Ctrl-C) once ``n`` candidates are done."""

    def __init__(self, n: int):
        self.n = n

    def __call__(self, k: int) -> None:
        if k + 1 >= self.n:
            raise KeyboardInterrupt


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
    assert_same_tables(df, sync_table)
    time.sleep(0.2)
    left = [p for p in psutil.Process().children(recursive=True) if p.pid not in before
            and "multiprocessing.spawn" in " ".join(p.cmdline())]
    assert not left, "run() left worker processes behind"


def test_scheduler_address_equals_sync(study, sync_table, dask_cluster):
    df = run(study, scheduler=dask_cluster.scheduler_address)
    assert_same_tables(df, sync_table)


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
    assert_same_tables(df, sync_table)


def test_interrupted_sync_run_resumes(study, sync_table, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run(study, scheduler="sync", out=tmp_path, progress=StopAfter(10))
    parts = sorted((tmp_path / "results").glob("part-*.parquet"))
    on_disk = runner.read_results(tmp_path, study)
    assert len(parts) == 5 and len(on_disk) == 10  # five chunks of two written, then Ctrl-C
    df = run(study, scheduler="sync", out=tmp_path)
    assert df.attrs == {"skipped": 10, "computed": 14}
    assert_same_tables(df, sync_table)
    again = run(study, scheduler="sync", out=tmp_path)
    assert again.attrs == {"skipped": 24, "computed": 0}
    assert_same_tables(again, sync_table)
    # the folder is a plain Parquet dataset: pandas reads it without hybrid_pin
    plain = pd.read_parquet(tmp_path / "results").sort_values("index").reset_index(drop=True)
    assert_same_tables(plain[list(study.columns())], sync_table)
    # the rows found on disk are returned as they were (not recomputed: same seconds)
    kept = df.set_index("key").loc[on_disk["key"], "seconds"].to_numpy()
    np.testing.assert_array_equal(kept, on_disk["seconds"].to_numpy())


def test_interrupted_dask_run_resumes(study, sync_table, dask_client, tmp_path):
    with pytest.raises(KeyboardInterrupt):
        run(study, dask_client, out=tmp_path, progress=StopAfter(6))
    n = len(runner.read_results(tmp_path, study))
    assert 6 <= n < 24
    df = run(study, dask_client, out=tmp_path)
    assert df.attrs == {"skipped": n, "computed": 24 - n}
    assert_same_tables(df, sync_table)


def test_invalid_candidates_are_error_rows(dask_client):
    raw = boom_study_raw(parameters=[*BOOM_PARAMETERS[:2],
                                     {"name": "boom_mass", "path": "main_links[boom].inertial.mass",
                                      "values": [85.0, -1.0]}])
    study = study_from_dict(raw, "bad_mass", ROOT)
    df = run(study, dask_client)
    negative = df["boom_mass"] < 0
    assert negative.sum() == 12 and len(df) == 24
    assert set(df.loc[negative, "status"]) == {"error"}
    assert set(df.loc[negative, "error_type"]) == {"InertiaError"}
    assert df.loc[negative, "error_message"].str.contains("inertial.mass").all()
    assert set(df.loc[~negative, "status"]) <= {"ok", "infeasible"}
    assert summary.summarize(study, df)["failures_by_error_type"] == {"InertiaError": 12}
    assert_same_tables(df, run(study, scheduler="sync"))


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
    path.write_text(yaml.safe_dump(boom_study_raw()))
    assert cli.main(["study", str(path), "--out", str(tmp_path / "out"), "-q"]) == 2
    assert not (tmp_path / "out").exists()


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
    assert_same_tables(again, sync_table)


def test_equal_draws_are_separate_rows(tmp_path):
    """LHS over a two-value list draws each value twice: four rows, four keys, no crash."""
    raw = boom_study_raw(parameters=[BOOM_PARAMETERS[-1]], sampling={"method": "lhs", "samples": 4,
                                                               "seed": 3})
    lhs = study_from_dict(raw, "lhs", ROOT)
    df = run(lhs, scheduler="sync", out=tmp_path)
    assert len(df) == 4 and df["key"].is_unique
    assert sorted(df["lug_x"].tolist()) == [0.9, 0.9, 1.1, 1.1]


@pytest.mark.hostile
def test_run_refuses_more_workers_than_the_limit(small_study, small_study_out):
    with hostile_budget(), pytest.raises(StudyError, match="at most") as err:
        run(small_study, out=small_study_out, workers=runner.MAX_WORKERS + 1)
    assert err.value.field == "workers"


@pytest.mark.hostile
def test_run_probes_the_scheduler_before_writing(small_study, tmp_path, eager_server):
    fresh = tmp_path / "fresh"
    with hostile_budget(), pytest.raises(StudyError, match="not a Dask handshake"):
        run(small_study, out=fresh, scheduler=eager_server)
    assert not fresh.exists()
