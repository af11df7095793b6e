"""Tests of hybrid_pin.study.results: a results folder, read bounded.

``_study.json`` as a pipe, a link to /dev/zero or 200,000 nested brackets; Parquet parts of 25 M
rows, of another schema, or whose text expands to gigabytes; duplicate parts, another study's
results; and a seeded mutation fuzz of a finished folder: each a typed error within the
hostile budget (``tests/_budget.py``)."""

from __future__ import annotations

import os
import shutil
import threading
import time
from pathlib import Path

import pyarrow as pa
import pyarrow.parquet as pq
import pytest
from _arms import ROOT
from _budget import hostile_budget
from _fuzz_runner import check_cases, run_study_fuzz
from _studies import BOOM_PARAMETERS, assert_same_tables, boom_study_raw

from hybrid_pin.exceptions import OutputFileError
from hybrid_pin.study import run, runner, study_from_dict

#: rows of the huge Parquet part: ~8 million times the study's 3 candidates (a 0.5 MB file
#: that a whole read would hold as ~1.5 GB)
HUGE_ROWS = 25_000_000
#: seconds after which the safety writer opens a test's pipe (a blocking reader then returns)
PIPE_RESCUE_S = 8.0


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


@pytest.mark.hostile
def test_a_study_json_pipe_is_refused_without_blocking(small_study, small_study_out):
    record = small_study_out / runner.RESULTS_DIR / "_study.json"
    record.unlink()
    os.mkfifo(record)
    _rescue_pipe(record)
    with hostile_budget(), pytest.raises(OutputFileError, match=r"it is a pipe \(FIFO\)"):
        runner.check_study_out(small_study_out, small_study)


@pytest.mark.hostile
def test_a_study_json_linked_to_dev_zero_is_refused_bounded(small_study, small_study_out):
    record = small_study_out / runner.RESULTS_DIR / "_study.json"
    record.unlink()
    record.symlink_to("/dev/zero")
    with hostile_budget(), pytest.raises(OutputFileError, match="_study.json") as err:
        runner.check_study_out(small_study_out, small_study)
    assert "device" in str(err.value)


@pytest.mark.hostile
def test_a_deeply_nested_study_json_is_a_typed_error(small_study, small_study_out):
    (small_study_out / runner.RESULTS_DIR / "_study.json").write_text("[" * 200_000, encoding="utf-8")
    with hostile_budget(), pytest.raises(OutputFileError, match="nesting"):
        runner.check_study_out(small_study_out, small_study)


@pytest.fixture(scope="module")
def huge_part(small_study, tmp_path_factory) -> Path:
    """A part with the study's schema and digest and HUGE_ROWS rows (all null: a tiny file)."""
    schema = runner.result_schema(small_study)
    chunk = 1_000_000
    table = pa.table({f.name: pa.chunked_array([pa.nulls(chunk, f.type)] * (HUGE_ROWS // chunk))
                      for f in schema}, schema=schema)
    path = tmp_path_factory.mktemp("huge") / "part.parquet"
    pq.write_table(table, path, row_group_size=HUGE_ROWS, compression="zstd")
    assert path.stat().st_size < 2 * 2**20
    return path


@pytest.mark.hostile
def test_a_part_of_millions_of_rows_is_refused_from_its_footer(small_study, small_study_out, huge_part):
    shutil.copy(huge_part, _part(small_study_out))
    with hostile_budget(), pytest.raises(OutputFileError, match="rows") as err:
        runner.read_results(small_study_out, small_study)
    assert f"{HUGE_ROWS} rows" in str(err.value) and "3 candidates" in str(err.value)


@pytest.mark.hostile
def test_a_part_of_another_schema_is_refused(small_study, small_study_out):
    table = pq.read_table(_part(small_study_out))
    other = table.append_column("extra", pa.array([1.0] * len(table)))
    pq.write_table(other.replace_schema_metadata(table.schema.metadata), _part(small_study_out))
    with hostile_budget(), pytest.raises(OutputFileError, match="columns are not the study's"):
        runner.read_results(small_study_out, small_study)


@pytest.fixture(scope="module")
def text_bomb(small_study, small_study_done, tmp_path_factory) -> Path:
    """A part whose three error messages are one 120 MB string (zstd: a few kB on disk)."""
    table = pq.read_table(_part(small_study_done)).slice(0, 1)
    big = "x" * (120 * 2**20)
    rows = table.to_pylist() * 3
    for k, row in enumerate(rows):
        row.update(index=k, error_message=big)
    bomb = pa.Table.from_pylist(rows, schema=runner.result_schema(small_study))
    path = tmp_path_factory.mktemp("bomb") / "part.parquet"
    pq.write_table(bomb, path, compression="zstd")
    assert path.stat().st_size < 2**20
    return path


@pytest.mark.hostile
def test_a_part_whose_text_expands_to_gigabytes_is_refused(small_study, small_study_out, text_bomb):
    shutil.copy(text_bomb, _part(small_study_out))
    with hostile_budget(), pytest.raises(OutputFileError, match="bytes, more than"):
        runner.read_results(small_study_out, small_study)


@pytest.mark.hostile
def test_parts_each_within_bounds_cannot_add_up_to_gigabytes(small_study, small_study_out, tmp_path):
    """Twelve parts of one 100 MB message each (every part under its own 256 MB bound, 2.4 GB
    together; found in review: exit 3 ArrowMemoryError): refused by the folder's total bound."""
    table = pq.read_table(_part(small_study_out)).slice(0, 1)
    row = table.to_pylist()[0]
    row.update(error_message="E" * (100 * 2**20))
    part = pa.Table.from_pylist([row], schema=runner.result_schema(small_study))
    first = _part(small_study_out)
    for k in range(12):
        pq.write_table(part, first.with_name(f"part-{k}-{k}-{k:08x}.parquet"),
                       compression="zstd")
    with hostile_budget(), pytest.raises(OutputFileError, match="left of the results' bound"):
        runner.read_results(small_study_out, small_study)


@pytest.mark.hostile
def test_a_part_that_is_a_pipe_is_refused_without_blocking(small_study, small_study_out):
    part = _part(small_study_out)
    part.unlink()
    os.mkfifo(part)
    _rescue_pipe(part)
    with hostile_budget(), pytest.raises(OutputFileError, match=r"it is a pipe \(FIFO\)"):
        runner.read_results(small_study_out, small_study)


@pytest.mark.hostile
def test_fuzz_results_folders(tmp_path: Path) -> None:
    """100 mutations of a finished results folder (``_study.json`` edited, nested, a pipe or a
    /dev/zero link; a Parquet part's bytes flipped or cut): the check, the read and the resumed
    run end in success or a typed error within the budget."""
    cases = run_study_fuzz(tmp_path, "results", 100, seed=0)
    check_cases(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and "OutputFileError" in outcomes


def test_duplicate_parts_give_each_candidate_once(study, sync_table, tmp_path):
    run(study, scheduler="sync", out=tmp_path)
    first = sorted((tmp_path / "results").glob("part-*.parquet"))[0]
    shutil.copy(first, first.with_name("part-0000000-0000001-ffffffffffff.parquet"))
    df = run(study, scheduler="sync", out=tmp_path)
    assert df.attrs == {"skipped": 24, "computed": 0}
    assert_same_tables(df, sync_table)


def test_other_studys_results_are_refused(study, tmp_path):
    small = study_from_dict(boom_study_raw(parameters=BOOM_PARAMETERS[:1]), "small", ROOT)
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


def test_a_changed_count_is_refused_in_the_same_folder(tmp_path):
    first = BOOM_PARAMETERS[:1]
    run(study_from_dict(boom_study_raw(parameters=first), "two", ROOT), scheduler="sync",
        out=tmp_path)
    changed = [dict(first[0], count=3)]  # the same path and range, three values not four
    with pytest.raises(OutputFileError, match="digest"):
        run(study_from_dict(boom_study_raw(parameters=changed), "three", ROOT), scheduler="sync",
            out=tmp_path)
