"""Run a study: its candidates in chunks, on Dask or in-process, into a resumable Parquet table.

``run(study)`` evaluates every candidate of :func:`~hybrid_pin.study.spec.candidates` with
:func:`~hybrid_pin.study.evaluate.evaluate_chunk`, ``study.chunk_size`` candidates per task:

* ``scheduler=None`` or ``"local"``: a :class:`distributed.LocalCluster` of ``workers``
  processes (default one per core, one thread each) listening on 127.0.0.1 only (scheduler,
  nannies, workers and the scheduler's HTTP health endpoint, at free ports), no dashboard,
  created and closed by :func:`run`; ``"sync"``: a plain loop in this process (no Dask: for
  debugging and profiling); ``"tcp://HOST:PORT"``: an existing scheduler (its workers need
  hybrid_pin installed; the study travels to them, files are not needed there); ``client``: a
  :class:`distributed.Client` used as is (not closed; its pending tasks are cancelled if the
  run stops).
* Where it runs is :mod:`hybrid_pin.study.cluster`, the results folder
  :mod:`hybrid_pin.study.results`. The local cluster's workers keep their scratch space
  (spilled data, Dask's worker folders) in a hidden folder ``out/.hybrid_pin-dask-*`` that is
  removed when the run ends (without ``out``: Dask's default, the system temporary folder).
  ``workers`` is at most
  :data:`MAX_WORKERS`. A ``tcp://`` address is probed first (:func:`probe_scheduler`, at most
  :data:`PROBE_TIMEOUT_S`): anything that does not answer as a Dask scheduler is a
  :class:`~hybrid_pin.exceptions.StudyError`, never a hang.
* The study is scattered once (to every worker); each chunk is one task with a stable key
  (study digest and first candidate) and ``retries``; a worker that dies is replaced by the
  scheduler, its task runs again elsewhere. A chunk that keeps killing workers
  (:class:`distributed.KilledWorker`) becomes error rows for its candidates in the returned
  table, not saved, so a re-run tries it again.
* ``out``: each finished chunk is written at once (temporary file + rename) as one Parquet
  file ``out/results/part-<first>-<last>-<hash>.parquet`` with the fixed schema of
  :func:`result_schema`; ``out/results/_study.json`` records the study's name and digest.
  Re-running the same study resumes: candidates whose key is in a part are skipped
  (``df.attrs["skipped"]``), the rest computed (``df.attrs["computed"]``). A folder that holds
  another study's results (another digest: a changed study file is another study) is refused
  with :class:`~hybrid_pin.exceptions.OutputFileError`, never mixed; so is a folder holding
  files hybrid_pin did not write (unless ``force``). Everything in the results folder is read
  bounded (:mod:`hybrid_pin._reading`): ``_study.json`` as a JSON record of at most 1 MiB, a
  part's Parquet footer before its rows (its schema must be the study's, its rows at most the
  study's candidates, its size at most :data:`MAX_PART_BYTES` on disk and
  :data:`MAX_PART_DECODED_BYTES` decoded); a pipe, a device or a part that breaks a rule is an
  ``OutputFileError`` naming the file.

The returned :class:`pandas.DataFrame` has every candidate exactly once (duplicates, e.g. a
chunk written twice, are dropped by key), sorted by index, columns ``study.columns()``.

dask, distributed, pandas and pyarrow are the optional extra ``hybrid_pin[study]``, imported
when a run starts (:func:`require_study_extras`).
"""

from __future__ import annotations

import contextlib
import gc
import hashlib
import json
import logging
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

from hybrid_pin._files import write_bytes, write_text
from hybrid_pin.exceptions import StudyError
from hybrid_pin.study.cluster import (
    MAX_WORKERS,
    PROBE_TIMEOUT_S,
    SCHEDULERS,
    STUDY_INSTALL,
    WORKER_CONFIG,
    check_scheduler,
    is_scheduler_address,
    local_cluster,
    probe_scheduler,
    require_study_extras,
    scratch_folder,
)
from hybrid_pin.study.evaluate import evaluate_chunk
from hybrid_pin.study.results import (
    MAX_PART_BYTES,
    MAX_PART_DECODED_BYTES,
    RESULTS_DIR,
    SCRATCH_PREFIX,
    check_study_out,
    read_results,
    result_schema,
    study_record,
)
from hybrid_pin.study.spec import Candidate, Study, candidates

if TYPE_CHECKING:  # the study extra is imported when a run starts
    import pandas as pd

#: the names of :mod:`hybrid_pin.study.cluster` and :mod:`hybrid_pin.study.results` that the
#: CLI and the tests reach through the runner are re-exported here
__all__ = ["STUDY_INSTALL", "RESULTS_DIR", "RETRIES", "WORKER_CONFIG", "SCHEDULERS", "MAX_WORKERS",
           "PROBE_TIMEOUT_S", "MAX_PART_BYTES", "MAX_PART_DECODED_BYTES", "SCRATCH_PREFIX",
           "require_study_extras", "is_scheduler_address", "probe_scheduler", "result_schema",
           "check_study_out", "read_results", "local_cluster", "run"]

log = logging.getLogger(__name__)

#: times a chunk whose task raised is run again (a lost worker is rescheduled by Dask anyway)
RETRIES = 2


def _chunks(todo: Sequence[Candidate], size: int) -> list[list[Candidate]]:
    """Missing candidates in chunks of the global chunking (chunk j: indices j*size ...)."""
    groups: dict[int, list[Candidate]] = {}
    for c in todo:
        groups.setdefault(c.index // size, []).append(c)
    return [groups[k] for k in sorted(groups)]


def _chunk_id(study: Study, chunk: Sequence[Candidate]) -> str:
    h = hashlib.sha256("".join(c.key for c in chunk).encode()).hexdigest()[:12]
    return f"{chunk[0].index:07d}-{chunk[-1].index:07d}-{h}"


@contextlib.contextmanager
def _connect(mode: str, scheduler: str | None, workers: int | None, client: Any,
             out: Path | None = None) -> Iterator[Any]:
    from distributed import Client

    if mode == "client":
        yield client
    elif mode == "address":
        failed = None
        try:  # run() probed it (probe_scheduler); a server that sent a scheduler's handshake
            # and then misbehaves (a huge frame length, garbage, silence) is refused here
            cl = Client(scheduler, timeout=10.0)
        except Exception as exc:  # noqa: BLE001 - anything a foreign server makes the client do
            failed = f"{type(exc).__name__}: {str(exc)[:120]}"
        if failed is not None:
            # the half-built Client is garbage in a reference cycle: finalized now, not by a
            # later collection inside another Dask loop's start (its close then waits for the
            # lock that start holds, a lock shared by all of distributed's loops: a hang)
            gc.collect()
            raise StudyError("scheduler", scheduler, "a working Dask scheduler (connecting "
                             f"failed: {failed})")
        with cl:
            yield cl
    else:
        with scratch_folder(out) as scratch, local_cluster(workers, scratch) as cluster, \
                Client(cluster) as cl:
            yield cl


def _failed_rows(study: Study, chunk: Sequence[Candidate], exc: BaseException) -> list[dict]:
    """Error rows for a chunk whose task failed on the cluster (not saved: a re-run retries)."""
    rows = []
    for c in chunk:
        row: dict[str, Any] = {col: float("nan") for col in study.columns()}
        row.update(index=c.index, key=c.key, status="error", violations="",
                   error_type=type(exc).__name__,
                   error_message=f"the task failed on the cluster ({str(exc)[:300]}); not saved: "
                                 "a re-run tries it again")
        row.update(zip(study.param_names, c.values))
        rows.append(row)
    return rows


def _run_dask(client: Any, study: Study, chunks: list[list[Candidate]],
              finish: Callable[[list[Candidate], list[dict], bool], None]) -> None:
    from distributed import KilledWorker, as_completed

    study_f = client.scatter(study, broadcast=True, hash=False)
    keys = [f"hybrid-pin-study-{study.digest[:12]}-{_chunk_id(study, c)}" for c in chunks]
    submitted = client.map(evaluate_chunk, [study_f] * len(chunks), chunks, key=keys,
                           retries=RETRIES, pure=False)
    futures = dict(zip(submitted, chunks))
    del submitted
    try:
        for fut in as_completed(list(futures)):
            if fut not in futures:  # finished again after its result was lost with a worker
                continue
            chunk = futures.pop(fut)  # released once handled: workers drop its result
            try:
                rows = fut.result()
            except KilledWorker as exc:
                log.warning("chunk %s killed its workers: %s", _chunk_id(study, chunk), exc)
                finish(chunk, _failed_rows(study, chunk, exc), False)
                continue
            finish(chunk, rows, True)
    finally:
        if futures:
            client.cancel(list(futures))
        client.cancel([study_f])


def run(study: Study, client: Any = None, *, out: str | Path | None = None,
        scheduler: str | None = None, workers: int | None = None,
        progress: Callable[[int], None] | None = None, force: bool = False) -> pd.DataFrame:
    """Evaluate every candidate of ``study`` (see the module docstring).

    Args:
        study: a validated study (:func:`~hybrid_pin.study.spec.load_study`).
        client: a :class:`distributed.Client` to use (not closed); excludes ``scheduler``.
        out: folder for the results (``out/results``, resumable); None: no files.
        scheduler: None or "local" (a LocalCluster), "sync" (in-process) or "tcp://HOST:PORT".
        workers: processes of the local cluster (default: one per core).
        progress: called with the number of candidates done minus one (a ProgressBar), the
            skipped ones included, after each chunk (and after its part is written).
        force: accept files hybrid_pin did not write in ``out``.

    Returns:
        DataFrame of every candidate (columns ``study.columns()``, sorted by index);
        ``attrs["skipped"]``: candidates found in ``out``, ``attrs["computed"]``: evaluated now.

    Raises:
        StudyError: a bad ``scheduler`` (one that does not answer as a Dask scheduler
            included) or ``workers`` (more than :data:`MAX_WORKERS` included).
        MissingDependencyError: the ``study`` extra is not installed.
        OutputFileError: ``out`` is refused (see :func:`check_study_out`).
    """
    mode = check_scheduler(scheduler, workers, client)
    require_study_extras(dask=mode != "sync")
    if mode == "address":
        assert scheduler is not None
        probe_scheduler(scheduler)  # before any file is written
    import pandas as pd
    import pyarrow as pa
    import pyarrow.parquet as pq

    cands = candidates(study)
    schema = result_schema(study)
    frames = []
    results = None
    if out is not None:
        check_study_out(out, study, force=force)
        results = Path(out) / RESULTS_DIR
        if not (results / "_study.json").exists():
            write_text(results / "_study.json",
                       json.dumps(study_record(study, len(cands)), indent=1) + "\n")
        frames.append(read_results(out, study))
    wanted = {c.key for c in cands}
    done_keys = set(frames[0]["key"]) & wanted if frames else set()
    todo = [c for c in cands if c.key not in done_keys]
    skipped, computed = len(cands) - len(todo), 0
    log.info("study %s: %d candidates, %d already in %s, %d to compute", study.name,
             len(cands), skipped, results, len(todo))
    if progress is not None and skipped:
        progress(skipped - 1)

    def finish(chunk: list[Candidate], rows: list[dict], save: bool) -> None:
        nonlocal computed
        table = pa.Table.from_pylist(rows, schema=schema)
        if results is not None and save:
            sink = pa.BufferOutputStream()
            pq.write_table(table, sink)
            write_bytes(results / f"part-{_chunk_id(study, chunk)}.parquet",
                        sink.getvalue().to_pybytes(), force=True)
        frames.append(table.to_pandas())
        computed += len(chunk)
        if progress is not None:
            progress(skipped + computed - 1)

    chunks = _chunks(todo, study.chunk_size)
    if mode == "sync":
        for chunk in chunks:
            finish(chunk, evaluate_chunk(study, chunk), True)
    elif chunks:
        with _connect(mode, scheduler, workers, client, None if out is None else Path(out)) as cl:
            _run_dask(cl, study, chunks, finish)
    frames = [f for f in frames if len(f)]
    df = pd.concat(frames, ignore_index=True) if frames else schema.empty_table().to_pandas()
    df = df[df["key"].isin(wanted)].drop_duplicates("key", keep="first")
    df = df.sort_values("index", kind="stable").reset_index(drop=True)[list(study.columns())]
    if len(df) != len(cands):  # by construction; a guard against a silent gap
        raise RuntimeError(f"study {study.name}: {len(df)} rows for {len(cands)} candidates")
    df.attrs.update(skipped=skipped, computed=computed)
    return df
