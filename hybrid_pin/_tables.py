"""CSV tables in and out: the one writer (every float as its repr) and the one bounded reader
the studies and commands share.

Nobody's API: the commands and studies (workspace, designer, paper, cli) call these so that a
table is written and read the same way everywhere.
"""

from __future__ import annotations

import csv
import io
import stat
from collections.abc import Iterable, Sequence
from pathlib import Path

import numpy as np

from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, SpecError

__all__ = ["MAX_CSV_BYTES", "csv_text", "read_columns", "read_csv_rows"]

#: largest CSV a command reads [bytes]: a 10 kHz trajectory of 20 joints for an hour is ~60 MB
MAX_CSV_BYTES = 64 * 1024 * 1024


def csv_text(header: Sequence[str], rows: Iterable[Iterable[float]]) -> str:
    """CSV text (``\\r\\n`` line ends, every float as its repr) of a header and rows."""
    buf = io.StringIO(newline="")
    writer = csv.writer(buf)
    writer.writerow(list(header))
    for row in rows:
        writer.writerow([repr(float(v)) for v in row])
    return buf.getvalue()


def read_csv_rows(path: str | Path, field: str, min_rows: int = 1
                  ) -> tuple[list[str], list[list[str]]]:
    """The stripped header and the non-empty rows of a UTF-8 CSV of at most MAX_CSV_BYTES.

    Raises:
        InputLimitError: the file is larger than :data:`MAX_CSV_BYTES`.
        SpecError: naming ``field``: unreadable, not UTF-8, not CSV, or fewer than
            ``min_rows`` rows after the header.
    """
    path = Path(path)
    try:
        info = path.stat()
        if stat.S_ISFIFO(info.st_mode) or stat.S_ISSOCK(info.st_mode):  # open() would block
            raise SpecError(field, str(path), "a regular file (not a pipe or socket)")
        if stat.S_ISREG(info.st_mode) and info.st_size > MAX_CSV_BYTES:
            raise InputLimitError(field, str(path), MAX_CSV_BYTES,
                                  f"bytes (it has {info.st_size})")
        with path.open("rb") as fh:  # bounded: a device (/dev/zero) has no size to check
            raw = fh.read(MAX_CSV_BYTES + 1)
    except OSError as exc:
        raise SpecError(field, str(path), f"a readable file ({exc.strerror or exc})") from exc
    if len(raw) > MAX_CSV_BYTES:
        raise InputLimitError(field, str(path), MAX_CSV_BYTES, "bytes (it has more)")
    try:
        text = raw.decode("utf-8")
        rows = [r for r in csv.reader(io.StringIO(text, newline="")) if r]
    except UnicodeDecodeError as exc:
        raise SpecError(field, str(path), f"UTF-8 text (byte {exc.start}: {exc.reason})"
                        ) from exc
    except csv.Error as exc:
        raise SpecError(field, str(path), f"a valid CSV ({exc})") from exc
    if len(rows) < 1 + min_rows:
        rows_text = "one row" if min_rows == 1 else f"{min_rows} rows"
        raise SpecError(field, str(path), f"a header line and at least {rows_text}")
    return [h.strip() for h in rows[0]], rows[1:]


def read_columns(path: str | Path, field: str, allowed: Sequence[str], min_rows: int = 1,
                 strip_units: bool = False) -> dict[str, np.ndarray]:
    """{column: (N,) float} of a CSV whose every column is in ``allowed``, each once, every
    value a finite number; ``strip_units`` drops a ``[unit]`` suffix from the header names.

    Raises:
        MissingReferenceError: a column not in ``allowed`` (listing them).
        SpecError, InputLimitError: naming ``field``, as :func:`read_csv_rows`, or a column
            named twice, a value that is not a number, a row of the wrong length, a non-finite
            value (its row and column).
    """
    header, rows = read_csv_rows(path, field, min_rows)
    if strip_units:
        header = [h.split("[")[0].strip() for h in header]
    for h in header:
        if h not in allowed:
            raise MissingReferenceError(f"{field} column", h, allowed, source=str(path))
    if len(set(header)) != len(header):
        raise SpecError(f"{field} header", header, "each column named once", source=str(path))
    try:
        table = np.array([[float(v) for v in r] for r in rows], dtype=float)
    except ValueError as exc:
        raise SpecError(f"{field} values", str(exc), "numbers", source=str(path)) from exc
    if table.ndim != 2 or table.shape[1] != len(header):
        raise SpecError(f"{field} rows", str(path), f"{len(header)} values per row")
    bad = ~np.isfinite(table)
    if bad.any():
        r, c = np.argwhere(bad)[0]
        raise SpecError(f"{field} row {int(r) + 1} column {header[c]}", table[r, c],
                        "a finite number", source=str(path))
    return {h: table[:, k] for k, h in enumerate(header)}
