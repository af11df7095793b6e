"""The one bounded reader: every file hybrid_pin reads goes through :func:`read_bounded`.

Nobody's API. Descriptions, URDFs, CSVs, study files, results records, manifests and trajectory
files are all read here, so that the same rules hold everywhere:

* only a regular file is read. The file is opened with ``O_NONBLOCK`` (a FIFO opens at once
  instead of waiting for a writer) and its type is checked on the open descriptor, so a pipe,
  a socket, a device (``/dev/zero``) or a directory is refused without blocking, also when it
  hides behind a symlink;
* at most ``limit + 1`` bytes are ever read: a file that grows while it is read is refused
  with :class:`~hybrid_pin.exceptions.InputLimitError`, never held in memory whole;
* text is UTF-8; a leading byte-order mark (Excel writes one) is dropped;
* a JSON document is parsed with a nesting bound checked before the parser runs, and every
  parse failure (``RecursionError`` included) becomes a :class:`~hybrid_pin.exceptions.SpecError`.

=================  ==========  ============================================================
limit              value       what it bounds
=================  ==========  ============================================================
MAX_JSON_BYTES     1 MiB       a results record, a manifest (ours are < 10 kB)
MAX_JSON_DEPTH     64          nesting of a JSON document (ours nest 4 deep)
=================  ==========  ============================================================
"""

from __future__ import annotations

import errno
import json
import os
import stat
from pathlib import Path
from typing import Any

from hybrid_pin.exceptions import InputLimitError, SpecError

__all__ = ["BOM", "MAX_JSON_BYTES", "MAX_JSON_DEPTH", "decode_text", "load_json_bounded",
           "read_bounded", "read_json_file", "read_text_bounded", "strip_bom"]

#: largest JSON record read (a study's ``_study.json``, a folder's manifest) [bytes]
MAX_JSON_BYTES = 1 << 20
#: deepest nesting of a JSON document read (our records nest 4 deep)
MAX_JSON_DEPTH = 64

#: the UTF-8 byte-order mark (Excel's "CSV UTF-8" and some Windows editors write one)
BOM = b"\xef\xbb\xbf"


def strip_bom(raw: bytes) -> bytes:
    """``raw`` without a leading UTF-8 byte-order mark."""
    return raw.removeprefix(BOM)


def _kind(mode: int) -> str:
    if stat.S_ISDIR(mode):
        return "a directory"
    if stat.S_ISFIFO(mode):
        return "a pipe (FIFO)"
    if stat.S_ISSOCK(mode):
        return "a socket"
    if stat.S_ISCHR(mode) or stat.S_ISBLK(mode):
        return "a device"
    return "not a regular file"


def read_bounded(path: str | Path, *, limit: int, field: str, what: str = "file",
                 prefix: bool = False) -> bytes:
    """The bytes of the regular file ``path``, at most ``limit`` of them (with ``prefix``: its
    first ``limit`` bytes, however large the file is).

    Args:
        path: the file (a symlink is followed; what it points to must be a regular file).
        limit: the largest size accepted [bytes].
        field: the field or option the file came from, named in errors (``"--trajectory"``).
        what: what the file should be, for the message (``"a URDF"``, ``"a CSV"``).

    Raises:
        SpecError: naming ``field``: the file is missing, unreadable or not a regular file
            (a pipe, socket, device or directory; refused without blocking).
        InputLimitError: naming ``field``: the file is larger than ``limit`` (or grows past
            it while being read; at most ``limit + 1`` bytes are read).
    """
    source = str(path)
    try:
        fd = os.open(source, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        reason = "it does not exist" if exc.errno == errno.ENOENT else (exc.strerror or str(exc))
        raise SpecError(field, source, f"a readable {what} ({reason})") from None
    try:
        info = os.fstat(fd)
        if not stat.S_ISREG(info.st_mode):
            raise SpecError(field, source, f"a regular {what} (it is {_kind(info.st_mode)})")
        if info.st_size > limit and not prefix:
            raise InputLimitError(field, f"{info.st_size} bytes", limit, "bytes", source)
        os.set_blocking(fd, True)
        chunks: list[bytes] = []
        left = limit if prefix else limit + 1
        while left > 0:
            try:
                block = os.read(fd, min(left, 1 << 20))
            except OSError as exc:
                raise SpecError(field, source, f"a readable {what} ({exc.strerror or exc})"
                                ) from None
            if not block:
                break
            chunks.append(block)
            left -= len(block)
    finally:
        os.close(fd)
    raw = b"".join(chunks)
    if len(raw) > limit:
        raise InputLimitError(field, f"more than {limit} bytes", limit, "bytes", source)
    return raw


def decode_text(raw: bytes, *, field: str, source: str) -> str:
    """``raw`` as UTF-8 text with universal newlines; a leading byte-order mark is dropped.

    Raises:
        SpecError: naming ``field``, the line and byte that are not UTF-8.
    """
    raw = strip_bom(raw)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw.count(b"\n", 0, exc.start) + 1
        raise SpecError(field, source, f"UTF-8 text (line {line}, byte {exc.start} is not "
                        "UTF-8)") from None
    return text.replace("\r\n", "\n").replace("\r", "\n")


def read_text_bounded(path: str | Path, *, limit: int, field: str, what: str = "file") -> str:
    """:func:`read_bounded` then :func:`decode_text`."""
    return decode_text(read_bounded(path, limit=limit, field=field, what=what), field=field,
                       source=str(path))


def _json_depth_exceeds(text: str, bound: int) -> bool:
    """Whether brackets outside strings nest deeper than ``bound`` (a linear scan, no parse)."""
    depth = 0
    in_string = False
    escaped = False
    for ch in text:
        if in_string:
            if escaped:
                escaped = False
            elif ch == "\\":
                escaped = True
            elif ch == '"':
                in_string = False
        elif ch == '"':
            in_string = True
        elif ch in "[{":
            depth += 1
            if depth > bound:
                return True
        elif ch in "]}":
            depth -= 1
    return False


def load_json_bounded(text: str, *, field: str, source: str,
                      max_depth: int = MAX_JSON_DEPTH) -> Any:
    """Parse JSON ``text``; nesting beyond ``max_depth`` and every parse failure are refused.

    Raises:
        InputLimitError: nested deeper than ``max_depth``.
        SpecError: not valid JSON (``RecursionError`` included), naming ``field``.
    """
    if _json_depth_exceeds(text, max_depth):
        raise InputLimitError(field, source, max_depth, "levels of JSON nesting")
    try:
        return json.loads(text)
    except (ValueError, RecursionError) as exc:
        raise SpecError(field, source, f"valid JSON ({type(exc).__name__}: "
                        f"{str(exc)[:120]})") from None


def read_json_file(path: str | Path, *, field: str, limit: int = MAX_JSON_BYTES) -> Any:
    """A JSON file read bounded (:func:`read_bounded`) and parsed bounded."""
    source = str(path)
    text = read_text_bounded(path, limit=limit, field=field, what="JSON file")
    return load_json_bounded(text, field=field, source=source)
