"""Tests of hybrid_pin._tables: CSV tables read bounded into arrays.

A 48 MB CSV within 500 MB and 5 s, the sample limit before parsing, errors naming the field
and row, a byte-order mark; and a seeded mutation fuzz of the four CSV readers (success or a
typed error within the budget)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _arms import FORGING_YAML, ROOT
from _budget import hostile_budget
from _fuzz_runner import check_cases, report

import hybrid_pin
from hybrid_pin._tables import read_columns, read_table
from hybrid_pin.exceptions import InputLimitError, SpecError

#: the CSV readers a user reaches: --trajectory of dynamics (and a study's trajectory file),
#: --poses of statics, --tau of simulate, --trajectory of view
CSV_READERS = ("trajectory", "poses", "tau", "view")


def _csv_readers(robot):
    from hybrid_pin import reports
    from hybrid_pin.cli.simulate import load_tau_table
    from hybrid_pin.visualization.motion import load_trajectory_csv

    return {
        "trajectory": lambda p: reports.load_trajectory_table(p, robot),
        "poses": lambda p: reports.load_poses_csv(p, robot),
        "tau": lambda p: load_tau_table(p, robot.u_names),
        "view": lambda p: load_trajectory_csv(p, robot),
    }


def _valid_csv(robot, reader: str) -> bytes:
    """A valid input of ``reader``: 20 samples of the Fig. 10 motion."""
    import numpy as np

    t = np.linspace(0.0, 1.9, 20)
    U = np.column_stack([np.pi * t / 15, 0.1 + 0.01 * t, 0.15 + 0.01 * t, 0.0 * t])
    cols = list(robot.u_names)
    if reader == "poses":
        rows, header = U, cols
    elif reader == "tau":
        rows, header = np.column_stack([t, 0.0 * U + 1.0]), ["t", *cols]
    else:
        rows, header = np.column_stack([t, U]), ["t", *cols]
    lines = [",".join(header)] + [",".join(repr(float(v)) for v in r) for r in rows]
    return ("\n".join(lines) + "\n").encode()


_CSV_JUNK = [b"nan", b"inf", b"-inf", b"1e309", b"1e308", b"", b" ", b"abc", b'"1"', b'"',
             b"0x10", b"1,2", b"\xff\xfe", b"\xef\xbb\xbf", b"\x00", b"1" * 5000, b"-0",
             b"1e-320", b"+1", b"1_000", "ünï".encode()]


def _mutate_csv(data: bytes, rng) -> tuple[bytes, str]:
    lines = data.split(b"\n")
    kind = rng.choice(["cell", "drop_cell", "add_cell", "drop_line", "dup_line", "header",
                       "truncate", "bom", "crlf", "blank", "bytes", "dup_header", "many_cols"])
    k = rng.randrange(len(lines) - 1)
    cells = lines[k].split(b",")
    if kind == "cell":
        cells[rng.randrange(len(cells))] = rng.choice(_CSV_JUNK)
        lines[k] = b",".join(cells)
    elif kind == "drop_cell" and len(cells) > 1:
        del cells[rng.randrange(len(cells))]
        lines[k] = b",".join(cells)
    elif kind == "add_cell":
        lines[k] = lines[k] + b"," + rng.choice(_CSV_JUNK)
    elif kind == "drop_line":
        del lines[k]
    elif kind == "dup_line":
        lines.insert(k, lines[k])
    elif kind == "header":
        cells = lines[0].split(b",")
        cells[rng.randrange(len(cells))] = rng.choice([b"", b"q9", b"t", b"q1 [rad]", b"T",
                                                       b"\xff", b" q1 "])
        lines[0] = b",".join(cells)
    elif kind == "truncate":
        return data[:rng.randrange(len(data))], "truncate"
    elif kind == "bom":
        return b"\xef\xbb\xbf" + data, "bom"
    elif kind == "crlf":
        return data.replace(b"\n", b"\r\n"), "crlf"
    elif kind == "blank":
        lines.insert(k, rng.choice([b"", b"   ", b","]))
    elif kind == "bytes":
        pos = rng.randrange(len(data))
        return data[:pos] + bytes([rng.randrange(256)]) + data[pos + 1:], f"byte {pos}"
    elif kind == "dup_header":
        lines[0] = lines[0] + b"," + lines[0].split(b",")[-1]
    elif kind == "many_cols":
        lines[0] = lines[0] + b"," + b",".join(b"c%d" % i for i in range(rng.choice([3, 2000])))
    return b"\n".join(lines), f"{kind} line {k}"


def _fuzz_csv(tmp_path: Path, cases: int, seed: int) -> list[dict]:
    import random
    import time

    from _budget import hostile_budget

    import hybrid_pin

    robot = hybrid_pin.load(ROOT / "robots" / "forging" / "forging.yaml")
    readers = _csv_readers(robot)
    rng = random.Random(seed)
    results = []
    for i in range(cases):
        reader = CSV_READERS[i % len(CSV_READERS)]
        data, what = _mutate_csv(_valid_csv(robot, reader), rng)
        path = tmp_path / f"case{i}.csv"
        path.write_bytes(data)
        t0 = time.perf_counter()
        try:
            with hostile_budget():
                readers[reader](path)
            outcome, error = "ok", None
        except hybrid_pin.HybridPinError as exc:
            outcome, error = type(exc).__name__, None
        except BaseException as exc:  # noqa: BLE001 - every other outcome is a failure
            outcome, error = "FAIL", f"{type(exc).__name__}: {str(exc)[:300]}"
        results.append({"index": i, "description": reader, "mutation": what,
                        "outcome": outcome, "error": error,
                        "seconds": round(time.perf_counter() - t0, 4)})
    return results


@pytest.mark.hostile
def test_fuzz_csv_inputs(tmp_path: Path) -> None:
    """300 mutated CSVs through the four readers: success or a typed error within the budget
    (5 s of CPU, 500 MB), never another exception."""
    cases = _fuzz_csv(tmp_path, 300, seed=0)
    print(report(cases))
    check_cases(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and len(outcomes - {"ok"}) >= 2


@pytest.mark.hostile
@pytest.mark.slow
def test_fuzz_csv_inputs_many(tmp_path: Path) -> None:
    """3,000 mutated CSVs (``-m slow``)."""
    check_cases(_fuzz_csv(tmp_path, 3000, seed=1))


def _big_csv(path: Path, target_bytes: int) -> tuple[int, np.ndarray]:
    """A trajectory CSV of about ``target_bytes``: t and four columns of 17-digit floats, the
    rows repeating one block (the values are known to the test: row k has t = k)."""
    block_rows = 1000
    vals = np.array([0.12345678901234567, -1.2345678901234567, 2.3456789012345678e-3,
                     -3.4567890123456789])
    tail = ",".join(repr(float(v)) for v in vals)
    row_len = len(f"{10**6},{tail}\n")
    n_rows = target_bytes // row_len
    with path.open("wb") as fh:
        fh.write(b"t,q1,q12,q22,q4\n")
        for start in range(0, n_rows, block_rows):
            stop = min(n_rows, start + block_rows)
            fh.write("".join(f"{k},{tail}\n" for k in range(start, stop)).encode())
    return n_rows, vals


@pytest.mark.hostile
def test_a_48_mb_csv_is_parsed_into_arrays_within_the_budget(tmp_path):
    """48 MB (under the 64 MB limit): parsed straight into float arrays within 500 MB and 5 s
    (the old reader built Python lists: 1.5-2.6 GB, MemoryError)."""
    path = tmp_path / "traj.csv"
    n_rows, vals = _big_csv(path, 48 * 2**20)
    assert 400_000 < n_rows < 1_000_000
    with hostile_budget():
        cols = read_columns(path, "--trajectory", ["t", "q1", "q12", "q22", "q4"])
    assert cols["t"].shape == (n_rows,) and cols["t"][-1] == n_rows - 1
    for name, v in zip(["q1", "q12", "q22", "q4"], vals):
        assert cols[name][0] == v and cols[name][-1] == v  # round trip of repr(): exact


@pytest.mark.hostile
def test_the_sample_limit_refuses_before_parsing(tmp_path):
    path = tmp_path / "traj.csv"
    n_rows, _ = _big_csv(path, 2 * 2**20)
    with hostile_budget(), pytest.raises(InputLimitError, match="rows") as info:
        read_table(path, "--poses", max_rows=1000)
    assert info.value.limit == 1000
    assert read_table(path, "--poses", max_rows=n_rows)[1].shape == (n_rows, 5)


@pytest.mark.hostile
def test_csv_values_errors_name_the_field_and_row(tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,q1\n0,1\n1,x\n")
    with pytest.raises(SpecError, match=r"--tau values.*numbers, 2 per row.*line 3, column 2: 'x'"):
        read_table(path, "--tau")
    path.write_text("\nt,q1\n0,1\n\n1\n")
    with pytest.raises(SpecError, match=r"--tau values.*line 5 has 1 values"):
        read_table(path, "--tau")
    path.write_text("t,q1\n0,1\n1,inf\n")
    with pytest.raises(SpecError, match=r"--tau row 2 column q1"):
        read_table(path, "--tau")
    path.write_text("t,q1\n")
    with pytest.raises(SpecError, match=r"at least one row"):
        read_table(path, "--tau")


@pytest.mark.hostile
def test_a_byte_order_mark_is_read(tmp_path):
    """Excel's "CSV UTF-8" starts with a BOM; so may a YAML description saved on Windows."""
    path = tmp_path / "excel.csv"
    path.write_bytes(b"\xef\xbb\xbft,q1\r\n0,1.5\r\n1,2.5\r\n")
    cols = read_columns(path, "--trajectory", ["t", "q1"])
    np.testing.assert_array_equal(cols["q1"], [1.5, 2.5])
    yaml_path = tmp_path / "arm.yaml"
    yaml_path.write_bytes(b"\xef\xbb\xbf" + FORGING_YAML.read_bytes())
    with_bom, plain = hybrid_pin.load_spec(yaml_path), hybrid_pin.load_spec(FORGING_YAML)
    assert (with_bom.links, with_bom.loops) == (plain.links, plain.loops)
