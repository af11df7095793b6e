"""CSV tables in and out: the one writer (every float as its repr) and the one bounded reader
the commands, reports and design studies share.

Nobody's API: workspace, reports, poses, paper, study, visualization and cli call these so that a
table is written and read the same way everywhere.
"""

from __future__ import annotations

import csv
import io
import warnings
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hybrid_pin._reading import read_bounded, strip_bom
from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError

__all__ = ["MAX_CSV_BYTES", "MAX_CSV_COLUMNS", "MAX_CSV_ROWS", "csv_text", "read_columns",
           "read_table"]

#: largest CSV a command reads [bytes]: a 10 kHz trajectory of 20 joints for an hour is ~60 MB
MAX_CSV_BYTES = 64 * 1024 * 1024
#: most samples (rows after the header) a command reads by default: 1,000,000 is 1,000 s at
#: 1 kHz; a command whose samples each cost an assembly passes a smaller bound
MAX_CSV_ROWS = 1_000_000
#: most columns of a CSV read (a 32-loop arm's full state has 3 x 164 columns)
MAX_CSV_COLUMNS = 1024
#: longest cell of a numeric CSV, on average over a line [characters]: a float64's repr takes
#: at most 24, quotes and blanks a few more; a line longer than this per header column is not
#: a row of this table (a 48 MB line of commas would otherwise cost NumPy's reader 1.2 GB)
MAX_CELL_CHARS = 64


def csv_text(header: Sequence[str], rows: Iterable[Iterable[float]]) -> str:
    """CSV text (``\\r\\n`` line ends, every float as its repr) of a header and rows."""
    buf = io.StringIO(newline="")
    writer = csv.writer(buf)
    writer.writerow(list(header))
    for row in rows:
        writer.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def _header_and_body(raw: bytes, field: str, source: str) -> tuple[list[str], bytes]:
    """The header cells (UTF-8, a BOM dropped, stripped) and the bytes after the header line."""
    raw = strip_bom(raw)
    start = 0
    while True:  # leading blank lines are skipped, as csv.reader skips them
        end = raw.find(b"\n", start)
        line = raw[start:] if end < 0 else raw[start:end]
        if line.strip() or end < 0:
            break
        start = end + 1
    body = b"" if end < 0 else raw[end + 1:]
    try:
        cells = next(csv.reader([line.decode("utf-8").rstrip("\r")]), [])
    except UnicodeDecodeError as exc:
        raise SpecError(field, source, f"UTF-8 text (header byte {exc.start} is not UTF-8: "
                        f"{exc.reason})"
                        ) from None
    except csv.Error as exc:
        raise SpecError(field, source, f"a valid CSV header ({exc})") from None
    return [h.strip() for h in cells], body


def _check_line_lengths(body: bytes, columns: int, field: str, source: str, offset: int
                        ) -> None:
    """Refuse a line longer than :data:`MAX_CELL_CHARS` per column before anything is parsed
    (vectorised over the newline positions: no Python object per line)."""
    limit = MAX_CELL_CHARS * columns + 2
    data = np.frombuffer(body, dtype=np.uint8)
    ends = np.flatnonzero(data == 10)
    starts = np.concatenate(([0], ends + 1))
    lengths = np.append(ends, data.size) - starts
    if lengths.size and int(lengths.max()) > limit:
        k = int(np.argmax(lengths > limit))
        raise InputLimitError(f"{field} line {offset + 1 + k}", source, limit,
                              f"characters per line ({columns} columns of at most "
                              f"{MAX_CELL_CHARS}; it has {int(lengths[k])})")


def _rows_exceed(body: bytes, max_rows: int) -> bool:
    """Whether ``body`` holds more than ``max_rows`` non-blank lines (one line at a time)."""
    rows = 0
    for line in io.BytesIO(body):
        if line.strip():
            rows += 1
            if rows > max_rows:
                return True
    return False


def _first_bad_line(body: bytes, columns: int, offset: int) -> str:
    """Where NumPy's reader stopped, in the file's own line numbers (only on the error path:
    one line at a time, never the whole body as a list)."""
    stream = io.BytesIO(body)
    for number, line in enumerate(stream, start=offset + 1):
        cells = line.strip().split(b",")
        if cells == [b""]:
            continue
        if len(cells) != columns:
            return f"line {number} has {len(cells)} values"
        for k, cell in enumerate(cells):
            try:
                float(cell.strip().strip(b'"'))
            except ValueError:
                return f"line {number}, column {k + 1}: {cell[:40].decode('utf-8', 'replace')!r}"
    return "a value NumPy could not read"


def read_table(path: str | Path, field: str, *, min_rows: int = 1,
               max_rows: int = MAX_CSV_ROWS) -> tuple[list[str], np.ndarray]:
    """The stripped header and the ``(rows, columns)`` float64 table of a numeric CSV.

    The file is read bounded (:func:`hybrid_pin._reading.read_bounded`, at most
    :data:`MAX_CSV_BYTES`), its rows are counted before anything is parsed (at most
    ``max_rows``, at most :data:`MAX_CSV_COLUMNS` columns), and the body is parsed straight into
    a float array by NumPy's C reader (no Python list per value). A UTF-8 byte-order mark is
    dropped; blank lines are skipped; every value must be a finite number.

    Raises:
        InputLimitError: the file is larger than :data:`MAX_CSV_BYTES`, or has more than
            ``max_rows`` rows or :data:`MAX_CSV_COLUMNS` columns.
        SpecError: naming ``field``: unreadable, not a regular file, not UTF-8, fewer than
            ``min_rows`` rows after the header, a value that is not a number (its row), a row
            of the wrong length, a non-finite value (its row and column).
    """
    source = str(path)
    raw = read_bounded(path, limit=MAX_CSV_BYTES, field=field, what="CSV file")
    header, body = _header_and_body(raw, field, source)
    header_line = raw[:len(raw) - len(body)].count(b"\n")  # the file line of the last header byte
    del raw
    if not header or header == [""]:
        raise SpecError(field, source, "a header line naming the columns")
    if len(header) > MAX_CSV_COLUMNS:
        raise InputLimitError(f"{field} header", source, MAX_CSV_COLUMNS, "columns")
    _check_line_lengths(body, len(header), field, source, header_line)
    if body.count(b"\n") >= max_rows and _rows_exceed(body, max_rows):  # (an exact count
        # only where the line count alone cannot decide: blank lines are not samples)
        raise InputLimitError(f"{field} rows", source, max_rows, "rows (samples) after the header")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")  # an empty body: counted below
            table = np.loadtxt(io.BytesIO(body), delimiter=",", dtype=np.float64, ndmin=2,
                               quotechar='"', encoding="utf-8", comments=None)
    except UnicodeDecodeError as exc:
        line = body.count(b"\n", 0, exc.start) + 1
        raise SpecError(f"{field} values", source, f"UTF-8 text (data row {line} is not UTF-8: {exc.reason})"
                        ) from None
    except ValueError:
        raise SpecError(f"{field} values", source, f"numbers, {len(header)} per row ("
                        f"{_first_bad_line(body, len(header), header_line)})") from None
    if table.shape[0] < min_rows:
        rows_text = "one row" if min_rows == 1 else f"{min_rows} rows"
        raise SpecError(field, source, f"a header line and at least {rows_text}")
    if table.shape[1] != len(header):
        raise SpecError(f"{field} rows", source, f"{len(header)} values per row (one per "
                        f"header column), got {table.shape[1]}")
    bad = ~np.isfinite(table)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise SpecError(f"{field} row {int(r) + 1} column {header[c]}", table[r, c],
                        "a finite number", source=source)
    return header, table


def read_columns(path: str | Path, field: str, allowed: Sequence[str], min_rows: int = 1,
                 strip_units: bool = False, *, max_rows: int = MAX_CSV_ROWS,
                 ignore_others: bool = False) -> dict[str, np.ndarray]:
    """{column: (N,) float} of a numeric CSV (:func:`read_table`) whose every column is in
    ``allowed``, each once; ``strip_units`` drops a ``[unit]`` suffix from the header names;
    ``ignore_others`` drops the columns not in ``allowed`` instead of refusing them.

    Raises:
        MissingReferenceError: a column not in ``allowed`` (listing them).
        SpecError, InputLimitError: naming ``field``, as :func:`read_table`, or a column named
            twice.
    """
    header, table = read_table(path, field, min_rows=min_rows, max_rows=max_rows)
    if strip_units:
        header = [h.split("[")[0].strip() for h in header]
    if not ignore_others:
        for h in header:
            if h not in allowed:
                raise MissingReferenceError(f"{field} column", h, allowed, source=str(path))
    kept = [h for h in header if h in allowed]
    if len(set(kept)) != len(kept):
        raise SpecError(f"{field} header", header, "each column named once", source=str(path))
    return {h: table[:, k] for k, h in enumerate(header) if h in allowed}
