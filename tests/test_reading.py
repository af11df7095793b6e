"""Tests of hybrid_pin._reading: the one bounded reader.

A FIFO, a link to /dev/zero or a directory is refused without blocking, a file over the
limit without reading it whole, nested JSON without a RecursionError."""

from __future__ import annotations

import os

import pytest
from _budget import hostile_budget

from hybrid_pin._reading import MAX_JSON_DEPTH, read_bounded, read_json_file
from hybrid_pin._tables import MAX_CSV_BYTES
from hybrid_pin.exceptions import InputLimitError, SpecError


@pytest.mark.hostile
@pytest.mark.parametrize("kind", ["fifo", "dev_zero_link", "directory"])
def test_the_reader_refuses_what_is_not_a_regular_file_without_blocking(tmp_path, kind):
    path = tmp_path / "input.urdf"
    if kind == "fifo":
        os.mkfifo(path)
        word = "a pipe"
    elif kind == "dev_zero_link":
        path.symlink_to("/dev/zero")
        word = "a device"
    else:
        path.mkdir()
        word = "a directory"
    with hostile_budget(), pytest.raises(SpecError, match=word) as info:
        read_bounded(path, limit=MAX_CSV_BYTES, field="--thing", what="URDF")
    assert info.value.field == "--thing"


@pytest.mark.hostile
def test_the_reader_stops_at_the_limit(tmp_path):
    path = tmp_path / "big.csv"
    path.write_bytes(b"1" * 1001)
    assert read_bounded(path, limit=1001, field="f") == b"1" * 1001
    with pytest.raises(InputLimitError) as info:
        read_bounded(path, limit=1000, field="f")
    assert info.value.limit == 1000


@pytest.mark.hostile
@pytest.mark.parametrize("depth", [MAX_JSON_DEPTH + 1, 200_000])
def test_nested_json_is_a_typed_error_not_a_recursion_error(tmp_path, depth):
    path = tmp_path / "_study.json"
    path.write_text("[" * depth + "]" * depth)
    with hostile_budget(), pytest.raises(InputLimitError, match="levels of JSON nesting"):
        read_json_file(path, field="results")
    # nesting within the bound, and brackets inside strings, parse as JSON
    path.write_text('{"a": [[["' + "[" * 100 + '\\"["]]]}')
    assert read_json_file(path, field="results") == {"a": [[["[" * 100 + '"[']]]}
