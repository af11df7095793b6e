"""Mutation fuzz of every input format a user hands the package (issues 11 and 23).

* shipped descriptions: 300 seeded mutations in the default run, 3,000 under ``-m slow``;
* study files and results folders (``_study.json``, Parquet parts): 100 each, 1,000 slow;
* CSV inputs (``--trajectory``, ``--poses``, ``--tau``, ``view --trajectory``): 300, 3,000 slow.

Every outcome must be success or a :class:`hybrid_pin.HybridPinError` subclass, each case within
:data:`_fuzz.CASE_BUDGET_S` seconds of CPU time, under an address-space limit; no file outside
the test's temporary folder may change. The description and study workers (tests/_fuzz.py) run
in a subprocess so that the memory limit and the working folder are their own; the CSV cases
run in-process under :func:`_budget.hostile_budget`.
"""

from __future__ import annotations

import collections
import json
import os
import resource
import subprocess
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
WORKER = Path(__file__).with_name("_fuzz.py")

#: address-space limit of the worker [bytes]: the interpreter with pinocchio, numpy, sympy and
#: xacro loaded maps ~1.5 GB of virtual memory; 500 MB on top of that is the issue's budget
ADDRESS_SPACE_LIMIT = 2_000 * 2**20

#: folders whose content legitimately changes while tests run
_VOLATILE = {".venv", ".git", "__pycache__", ".pytest_cache", ".hypothesis", ".mypy_cache",
             ".ruff_cache", "out"}


def _snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """(size, mtime_ns) of every file under ``root`` outside the volatile folders."""
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in _VOLATILE]
        for f in filenames:
            st = os.lstat(os.path.join(dirpath, f))
            snap[os.path.join(dirpath, f)] = (st.st_size, st.st_mtime_ns)
    return snap


def _limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_LIMIT, ADDRESS_SPACE_LIMIT))


def _run_worker(tmp_path: Path, argv: list[str], cases: int) -> list[dict]:
    """Run the worker ``argv`` in a subprocess (its own folder and memory limit), check that
    nothing outside ``tmp_path`` changed and no hostile name ran code; its case records."""
    before = _snapshot(REPO)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO), str(WORKER.parent)])}
    proc = subprocess.run([sys.executable, *argv, "--cases", str(cases), "--repo", str(REPO)],
                          cwd=tmp_path, env=env, capture_output=True, text=True,
                          preexec_fn=_limit_memory, timeout=60 + 6 * cases)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    print(_report(result["cases"]))
    after = _snapshot(REPO)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"the fuzz changed files outside its temporary folder: {changed[:10]}"
    assert not Path("/tmp/hp_fuzz_pwned").exists(), "a hostile name ran code"
    return result["cases"]


def _run_fuzz(tmp_path: Path, cases: int, seed: int) -> list[dict]:
    """The description fuzz (``_fuzz.main``) in a subprocess."""
    return _run_worker(tmp_path, [str(WORKER), "--seed", str(seed)], cases)


def _report(cases: list[dict]) -> str:
    counts = collections.Counter(c["outcome"] for c in cases)
    slowest = max(cases, key=lambda c: c["seconds"])
    return (f"{len(cases)} mutations: " + ", ".join(f"{k} {v}" for k, v in counts.most_common())
            + f"; slowest {slowest['seconds']:.2f} s ({slowest['mutation']})")


def _check(cases: list[dict]) -> None:
    failures = [c for c in cases if c["outcome"] == "FAIL"]
    assert not failures, "\n\n".join(
        f"[{c['index']}] {c['description']}: {c['mutation']}\n{c['error']}" for c in failures[:10])
    # the budget is enforced in the worker (SIGALRM); a case that ran over it is a FAIL above


def test_fuzz_shipped_descriptions(tmp_path: Path) -> None:
    """300 mutations: success or a typed error, each within the budget, nothing else touched."""
    cases = _run_fuzz(tmp_path, 300, seed=0)
    _check(cases)
    # the fuzz must exercise both outcomes, or it tests nothing
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and len(outcomes - {"ok"}) >= 3


@pytest.mark.slow
def test_fuzz_shipped_descriptions_study(tmp_path: Path) -> None:
    """The 3,000-mutation study (``-m slow``)."""
    _check(_run_fuzz(tmp_path, 3000, seed=1))


# ---- design studies: study files and results folders (issue 23) ----------------------------


def _run_study_fuzz(tmp_path: Path, fmt: str, cases: int, seed: int) -> list[dict]:
    """Run ``_fuzz.study_main`` (``--format fmt``) in a subprocess, as :func:`_run_fuzz`."""
    code = "import sys, _fuzz; raise SystemExit(_fuzz.study_main(sys.argv[1:]))"
    return _run_worker(tmp_path, ["-c", code, "--format", fmt, "--seed", str(seed)], cases)


def test_fuzz_study_files(tmp_path: Path) -> None:
    """100 mutations of the shipped study file: load and sampling end in success or a typed
    error within the budget, no message quotes a file's text, nothing else touched."""
    cases = _run_study_fuzz(tmp_path, "study", 100, seed=0)
    _check(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and "StudyError" in outcomes and len(outcomes) >= 3


def test_fuzz_results_folders(tmp_path: Path) -> None:
    """100 mutations of a finished results folder (``_study.json`` edited, nested, a pipe or a
    /dev/zero link; a Parquet part's bytes flipped or cut): the check, the read and the resumed
    run end in success or a typed error within the budget."""
    cases = _run_study_fuzz(tmp_path, "results", 100, seed=0)
    _check(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and "OutputFileError" in outcomes


@pytest.mark.slow
def test_fuzz_study_formats_study(tmp_path: Path) -> None:
    """1,000 mutations of each study format (``-m slow``)."""
    for fmt in ("study", "results"):
        (tmp_path / fmt).mkdir()
        _check(_run_study_fuzz(tmp_path / fmt, fmt, 1000, seed=1))


# ------------------------------------------------------------------ CSV inputs (issue 23)
#: the CSV readers a user reaches: --trajectory of dynamics (and a study's trajectory file),
#: --poses of statics, --tau of simulate, --trajectory of view
CSV_READERS = ("trajectory", "poses", "tau", "view")


def _csv_readers(robot):
    from hybrid_pin import designer
    from hybrid_pin.cli.simulate import load_tau_table
    from hybrid_pin.visualization.motion import load_trajectory_csv

    return {
        "trajectory": lambda p: designer.load_trajectory_table(p, robot),
        "poses": lambda p: designer.load_poses_csv(p, robot),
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

    robot = hybrid_pin.load(REPO / "robots" / "forging" / "forging.yaml")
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


def test_fuzz_csv_inputs(tmp_path: Path) -> None:
    """300 mutated CSVs through the four readers: success or a typed error within the budget
    (5 s of CPU, 500 MB), never another exception."""
    cases = _fuzz_csv(tmp_path, 300, seed=0)
    print(_report(cases))
    _check(cases)
    outcomes = {c["outcome"] for c in cases}
    assert "ok" in outcomes and len(outcomes - {"ok"}) >= 2


@pytest.mark.slow
def test_fuzz_csv_inputs_study(tmp_path: Path) -> None:
    """3,000 mutated CSVs (``-m slow``)."""
    _check(_fuzz_csv(tmp_path, 3000, seed=1))
