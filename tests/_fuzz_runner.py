"""The pytest side of the mutation fuzz: the worker (tests/_fuzz.py) in a subprocess.

Each worker runs in its own folder under an address-space limit; nothing outside the test's
temporary folder may change and no hostile name may run code."""

from __future__ import annotations

import collections
import json
import os
import re
import resource
import subprocess
import sys
from pathlib import Path

from _arms import ROOT

WORKER = ROOT / "tests" / "_fuzz.py"

#: address-space limit of the worker [bytes]: the interpreter with pinocchio, numpy, sympy and
#: xacro loaded maps ~1.5 GB of virtual memory; 500 MB on top of that is the issue's budget
ADDRESS_SPACE_LIMIT = 2_000 * 2**20

#: folders whose content legitimately changes while tests run
VOLATILE = {".venv", ".git", "__pycache__", ".pytest_cache", ".hypothesis", ".mypy_cache",
            ".ruff_cache", "out"}


def tree_snapshot(root: Path) -> dict[str, tuple[int, int]]:
    """(size, mtime_ns) of every file under ``root`` outside the volatile folders."""
    snap = {}
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d not in VOLATILE]
        for f in filenames:
            st = os.lstat(os.path.join(dirpath, f))
            snap[os.path.join(dirpath, f)] = (st.st_size, st.st_mtime_ns)
    return snap


def limit_memory() -> None:
    resource.setrlimit(resource.RLIMIT_AS, (ADDRESS_SPACE_LIMIT, ADDRESS_SPACE_LIMIT))


def run_worker(tmp_path: Path, argv: list[str], cases: int) -> list[dict]:
    """Run the worker ``argv`` in a subprocess (its own folder and memory limit), check that
    nothing outside ``tmp_path`` changed and no hostile name ran code; its case records."""
    before = tree_snapshot(ROOT)
    env = {**os.environ, "OPENBLAS_NUM_THREADS": "1", "OMP_NUM_THREADS": "1",
           "PYTHONPATH": os.pathsep.join([str(ROOT), str(WORKER.parent)])}
    proc = subprocess.run([sys.executable, *argv, "--cases", str(cases), "--repo", str(ROOT)],
                          cwd=tmp_path, env=env, capture_output=True, text=True,
                          preexec_fn=limit_memory, timeout=60 + 6 * cases)
    assert proc.returncode == 0, proc.stderr[-3000:]
    result = json.loads(proc.stdout.splitlines()[-1])
    print(report(result["cases"]))
    after = tree_snapshot(ROOT)
    changed = sorted(k for k in set(before) | set(after) if before.get(k) != after.get(k))
    assert not changed, f"the fuzz changed files outside its temporary folder: {changed[:10]}"
    assert not Path("/tmp/hp_fuzz_pwned").exists(), "a hostile name ran code"
    return result["cases"]


def report(cases: list[dict]) -> str:
    counts = collections.Counter(c["outcome"] for c in cases)
    slowest = max(cases, key=lambda c: c["seconds"])
    return (f"{len(cases)} mutations: " + ", ".join(f"{k} {v}" for k, v in counts.most_common())
            + f"; slowest {slowest['seconds']:.2f} s ({slowest['mutation']})")


#: the mutation operators of ``_fuzz.mutate`` (descriptions), by the label each one writes
DESCRIPTION_OPERATORS = {
    "delete": r"^delete ", "number": r"^number ", "swap_type": r"^loop .* type -> ",
    "swap_mode": r"^loop .* assembly_mode -> ", "duplicate_name": r" renamed to the name at ",
    "rename": r"^rename ",
}
#: the study-specific operators of ``_fuzz.mutate_study`` (its "generic" ones are
#: ``mutate``'s; a study has no loops, so no swap_type or swap_mode)
STUDY_OPERATORS = {
    "path": r"^parameter .* path = ", "trajectory_file": r"^trajectory file = ",
    "base_file": r"^base = ", "sampling": r"^sampling = ", "grid": r"^grid = ",
    "metrics": r"^metrics = ", "duplicate_field": r"^parameter \d+ varies parameter",
    "chunk": r"^chunk_size = ",
    **{k: v for k, v in DESCRIPTION_OPERATORS.items() if not k.startswith("swap")},
}


def operators_drawn(cases: list[dict], operators: dict[str, str]) -> set[str]:
    """The names of ``operators`` whose label pattern matches some case's mutation."""
    return {name for name, pat in operators.items()
            if any(re.search(pat, c["mutation"]) for c in cases)}


def check_cases(cases: list[dict]) -> None:
    failures = [c for c in cases if c["outcome"] == "FAIL"]
    assert not failures, "\n\n".join(
        f"[{c['index']}] {c['description']}: {c['mutation']}\n{c['error']}" for c in failures[:10])


def run_study_fuzz(tmp_path: Path, fmt: str, cases: int, seed: int) -> list[dict]:
    """Run ``_fuzz.study_main`` (``--format fmt``) in a subprocess, as :func:`_run_fuzz`."""
    code = "import sys, _fuzz; raise SystemExit(_fuzz.study_main(sys.argv[1:]))"
    return run_worker(tmp_path, ["-c", code, "--format", fmt, "--seed", str(seed)], cases)
