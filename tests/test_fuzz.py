"""Mutation fuzz of every shipped description (issue: hostile and careless input).

300 seeded mutations in the default run, 3,000 under ``-m slow``. Every outcome must be success
or a :class:`hybrid_pin.HybridPinError` subclass, each case within
:data:`_fuzz.CASE_BUDGET_S` seconds, under an address-space limit; no file outside the test's
temporary folder may change. The worker (tests/_fuzz.py) runs in a subprocess so that the
memory limit and the working folder are its own.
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


def _run_fuzz(tmp_path: Path, cases: int, seed: int) -> list[dict]:
    before = _snapshot(REPO)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": str(REPO)}
    proc = subprocess.run(
        [sys.executable, str(WORKER), "--cases", str(cases), "--seed", str(seed),
         "--repo", str(REPO)],
        cwd=tmp_path, env=env, capture_output=True, text=True, preexec_fn=_limit_memory,
        timeout=60 + 6 * cases)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    print(_report(result["cases"]))
    after = _snapshot(REPO)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"the fuzz changed files outside its temporary folder: {changed[:10]}"
    assert not Path("/tmp/hp_fuzz_pwned").exists(), "a hostile name ran code"
    return result["cases"]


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
    before = _snapshot(REPO)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(REPO), str(WORKER.parent)])}
    code = "import sys, _fuzz; raise SystemExit(_fuzz.study_main(sys.argv[1:]))"
    proc = subprocess.run(
        [sys.executable, "-c", code, "--format", fmt, "--cases", str(cases), "--seed", str(seed),
         "--repo", str(REPO)],
        cwd=tmp_path, env=env, capture_output=True, text=True, preexec_fn=_limit_memory,
        timeout=60 + 6 * cases)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    print(_report(result["cases"]))
    after = _snapshot(REPO)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"the fuzz changed files outside its temporary folder: {changed[:10]}"
    return result["cases"]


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
