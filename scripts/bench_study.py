"""Benchmark a design study: candidates per second in-process, on 1 and on 2 Dask workers.

The study is the example boom-mount study of the mini excavator
(``robots/examples/mini_excavator/studies/boom_mounts.yaml``) on a finer grid: ``--count``
values of each of its three parameters (default 4: 64 candidates), ``--chunk-size``
candidates per task (default 4: 16 tasks). Each mode runs the whole study through
:func:`hybrid_pin.study.run` into a fresh results folder (Parquet parts written, as a real
study does):

* ``sync``: the plain loop, in a process of its own (as ``--scheduler sync`` runs: no Dask
  event loop beside it), after one warm-up candidate (imports, first calls);
* ``1 worker``, ``2 workers``: a :class:`distributed.LocalCluster` each (127.0.0.1), both
  started and warmed up first: every worker imports hybrid_pin and evaluates one candidate
  before any clock starts, so cluster start-up and worker imports are not in the figures; the
  time runs from :func:`run` to its return (scatter, submission, results, Parquet parts).

The three modes run in ``--repeats`` interleaved rounds (sync, 1, 2, sync, 1, 2, ...) and the
fastest round of each mode counts, so that the load of a shared machine, which changes from
second to second, disturbs the modes alike and as little as possible. The median in-task time
per candidate (the rows' ``seconds``) is shown beside, to tell a slower machine from overhead.

Reported: candidates per second per mode, the 2-worker speed-up over 1 worker (target
>= 1.7x), the Dask overhead per candidate (1 worker against the sequential loop, target
<= 5 %), the scheduler's cost per task (no-op tasks on the warm 1-worker cluster), and a table
extrapolating to 1,000,000 candidates on 10 and 100 workers from the measured costs. The
table's assumptions are printed with it. On a shared machine the figures are low and noisy:
the speed-up needs both cores free.

Usage::

    python scripts/bench_study.py [--count N] [--chunk-size C] [--repeats R] [--json PATH]

Exit status 0 (the targets are a report, not a test).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Any

from hybrid_pin._files import write_text
from hybrid_pin.spec.io import read_yaml_file
from hybrid_pin.study import candidates, evaluate_chunk, run, runner, study_from_dict
from hybrid_pin.study.sampling import MAX_CANDIDATES

ROOT = Path(__file__).resolve().parent.parent
STUDY = ROOT / "robots" / "examples" / "mini_excavator" / "studies" / "boom_mounts.yaml"
DEFAULT_JSON = ROOT / "out" / "bench_study.json"
#: targets of issue 16
MIN_SPEEDUP = 1.7
MAX_OVERHEAD = 0.05
#: the extrapolation
TARGET_CANDIDATES = 1_000_000
TARGET_WORKERS = (10, 100)
#: no-op tasks timed for the scheduler's cost per task
NOOP_TASKS = 400


def bench_study(count: int, chunk_size: int) -> Any:
    """The example study with ``count`` values per parameter and ``chunk_size``."""
    raw = read_yaml_file(STUDY)
    for p in raw["parameters"]:
        if "values" in p:
            lo, hi = min(p["values"]), max(p["values"])
            p.pop("values")
            p["range"] = [lo, hi]
        p["count"] = count
    raw["chunk_size"] = chunk_size
    raw["name"] = f"{raw['name']}_bench"
    return study_from_dict(raw, source=str(STUDY), here=STUDY.parent)


def noop(i: int) -> int:
    """A task that does nothing (the scheduler's cost per task)."""
    return i


def _warm(study: Any) -> None:
    """Warm this process up: one candidate (imports, first calls; nothing is cached)."""
    evaluate_chunk(study, candidates(study)[:1])


def _timed_run(study: Any, folder: Path, **kw: Any) -> dict[str, float]:
    """Wall seconds of one run into a fresh folder, and the median of the in-task seconds."""
    t0 = time.perf_counter()
    df = run(study, out=folder, **kw)
    seconds = time.perf_counter() - t0
    assert df.attrs["computed"] == len(df)
    return {"seconds": seconds, "task_seconds_median": float(df["seconds"].median()),
            "task_seconds_sum": float(df["seconds"].sum())}


def _warm_cluster(client: Any, study: Any, workers: int) -> None:
    """Every worker imports hybrid_pin and evaluates one candidate."""
    from distributed import wait

    client.wait_for_workers(workers)
    first = candidates(study)[:1]
    wait([client.submit(evaluate_chunk, study, first, workers=[a], pure=False,
                        allow_other_workers=False) for a in client.scheduler_info()["workers"]])


def noop_task_seconds(client: Any) -> float:
    """The scheduler's cost per task: seconds per no-op task, many in flight."""
    from distributed import wait

    wait(client.map(noop, range(50), pure=False))  # warm the path
    t0 = time.perf_counter()
    wait(client.map(noop, range(NOOP_TASKS), pure=False))
    return (time.perf_counter() - t0) / NOOP_TASKS


def measure(study: Any, repeats: int, folder: Path) -> tuple[dict[str, list[dict]], float, float]:
    """Rounds of (sync, 1 worker, 2 workers) on warm clusters, interleaved so that a change of
    the machine's load hits every mode alike; also the no-op task cost and the warm-up time."""
    from distributed import Client

    runs: dict[str, list[dict]] = {"sync": [], "1 worker": [], "2 workers": []}
    spawn = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(1, mp_context=spawn) as seq, \
            runner.local_cluster(1) as c1, Client(c1) as one, \
            runner.local_cluster(2) as c2, Client(c2) as two:
        t0 = time.perf_counter()
        seq.submit(_warm, study).result()
        _warm_cluster(one, study, 1)
        _warm_cluster(two, study, 2)
        warmup = time.perf_counter() - t0
        for r in range(repeats):
            runs["sync"].append(seq.submit(_timed_run, study, folder / f"sync{r}",
                                           scheduler="sync").result())
            runs["1 worker"].append(_timed_run(study, folder / f"one{r}", client=one))
            runs["2 workers"].append(_timed_run(study, folder / f"two{r}", client=two))
        per_task = noop_task_seconds(one)
    return runs, per_task, warmup


def extrapolate(per_candidate: float, per_task: float, chunk_size: int) -> list[dict]:
    """Hours for TARGET_CANDIDATES on each of TARGET_WORKERS."""
    rows = []
    tasks = -(-TARGET_CANDIDATES // chunk_size)
    for w in TARGET_WORKERS:
        compute = TARGET_CANDIDATES * per_candidate / w
        scheduler = tasks * per_task  # one scheduler handles the tasks one after another
        wall = max(compute, scheduler)
        rows.append({"workers": w, "tasks": tasks, "compute_hours": compute / 3600,
                     "scheduler_hours": scheduler / 3600, "wall_hours": wall / 3600,
                     "bound": "compute" if compute >= scheduler else "scheduler",
                     "candidates_per_second": TARGET_CANDIDATES / wall})
    return rows


ASSUMPTIONS = [
    "candidates are independent tasks: perfect scaling of the compute over the workers",
    "each worker core is as fast as one core of this machine (per-candidate cost of the "
    "1-worker run, Dask overhead included)",
    "one scheduler dispatches the tasks one after another at the cost per task measured "
    "here with no-op tasks; wall = max(compute / workers, tasks x that cost)",
    "Parquet parts (one per chunk) are written to a disk that keeps up; no network transfer "
    "cost beyond what the local cluster measured; no worker failures",
    f"a study holds at most {MAX_CANDIDATES:,} candidates (MAX_CANDIDATES): 1e6 candidates "
    f"are {-(-TARGET_CANDIDATES // MAX_CANDIDATES)} studies run one after another on the same "
    "cluster",
    "start-up of the cluster and of the workers' imports is left out (a few seconds, once)",
]


def report(res: dict[str, Any]) -> str:
    n = res["candidates"]
    lines = [f"study {res['study']}: {n} candidates, chunk_size {res['chunk_size']} "
             f"({res['tasks']} tasks); machine: {res['machine']['cpus']} cores, "
             f"{res['machine']['python']}", "",
             f"{'mode':<12} {'seconds':>9} {'cand/s':>9} {'s/cand':>9} {'in-task s':>10}  rounds"]
    for mode in ("sync", "1 worker", "2 workers"):
        m = res["modes"][mode]
        lines.append(f"{mode:<12} {m['seconds']:>9.3f} {m['candidates_per_second']:>9.2f} "
                     f"{m['seconds_per_candidate']:>9.4f} {m['task_seconds_median']:>10.4f}  "
                     + " ".join(f"{x:.2f}" for x in m["rounds"]))
    c = res["checks"]
    lines += ["",
              f"2 workers / 1 worker: {c['speedup']:.2f}x (target >= {MIN_SPEEDUP}x): "
              f"{'PASS' if c['speedup_pass'] else 'FAIL'}",
              f"Dask overhead per candidate (1 worker vs sync): "
              f"{c['overhead_seconds_per_candidate'] * 1e3:+.2f} ms = {c['overhead']:+.1%} "
              f"(target <= {MAX_OVERHEAD:.0%}): {'PASS' if c['overhead_pass'] else 'FAIL'}",
              f"  of which outside the candidates' evaluation (scheduling, transfer, Parquet): "
              f"{c['outside_tasks_overhead']:+.1%}; the rest is the in-task time, slower or "
              "faster in the worker process (its median in-task s above)",
              f"scheduler cost per task (no-op tasks, 1 worker): "
              f"{res['noop_task_seconds'] * 1e3:.2f} ms", "",
              f"extrapolation to {TARGET_CANDIDATES:,} candidates "
              f"(chunk_size {res['chunk_size']}):",
              f"{'workers':>8} {'tasks':>9} {'compute h':>10} {'sched. h':>9} {'wall h':>8} "
              f"{'bound':>10} {'cand/s':>9}"]
    for r in res["extrapolation"]:
        lines.append(f"{r['workers']:>8} {r['tasks']:>9} {r['compute_hours']:>10.2f} "
                     f"{r['scheduler_hours']:>9.3f} {r['wall_hours']:>8.2f} {r['bound']:>10} "
                     f"{r['candidates_per_second']:>9.1f}")
    lines += ["assumptions:"] + [f"  - {a}" for a in res["assumptions"]]
    if res["machine"]["load_average"] is not None:
        lines.append(f"load average at the start: {res['machine']['load_average']} (a shared "
                     "machine lowers the figures, the 2-worker speed-up first)")
    return "\n".join(lines)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="scripts/bench_study.py", description=__doc__.split("\n")[0])
    p.add_argument("--count", type=int, default=4,
                   help="values per parameter (3 parameters: count**3 candidates; default 4)")
    p.add_argument("--chunk-size", type=int, default=4, help="candidates per task (default 4)")
    p.add_argument("--repeats", type=int, default=5,
                   help="interleaved rounds of the three modes; the fastest counts (default 5: "
                        "a round's time varies by +-15 %% on this VM)")
    p.add_argument("--json", type=Path, default=DEFAULT_JSON,
                   help=f"where to write the JSON (default {DEFAULT_JSON})")
    return p


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    if args.count < 2 or args.chunk_size < 1 or args.repeats < 1:
        raise SystemExit("bench_study: --count must be >= 2, --chunk-size and --repeats >= 1")
    runner.require_study_extras()
    study = bench_study(args.count, args.chunk_size)
    n = len(candidates(study))
    load = os.getloadavg() if hasattr(os, "getloadavg") else None
    with tempfile.TemporaryDirectory(prefix="bench_study_") as tmp:
        runs, per_task, warmup = measure(study, args.repeats, Path(tmp))
    modes: dict[str, dict[str, Any]] = {}
    for mode, rs in runs.items():
        fastest = min(rs, key=lambda r: r["seconds"])  # the least disturbed round
        best = fastest["seconds"]
        modes[mode] = {"seconds": best, "rounds": [r["seconds"] for r in rs],
                       "candidates_per_second": n / best, "seconds_per_candidate": best / n,
                       "task_seconds_median": fastest["task_seconds_median"],
                       "outside_tasks_seconds": best - fastest["task_seconds_sum"]}
    t_sync, t_one, t_two = (modes[m]["seconds"] for m in ("sync", "1 worker", "2 workers"))
    speedup = t_one / t_two
    overhead = (t_one - t_sync) / t_sync
    per_candidate = t_one / n
    res = {
        "study": study.name, "candidates": n, "chunk_size": study.chunk_size,
        "tasks": -(-n // study.chunk_size),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(),
                    "platform": platform.platform(), "load_average": load,
                    "OMP_NUM_THREADS": os.environ.get("OMP_NUM_THREADS")},
        "timing": f"{args.repeats} interleaved rounds of the three modes, the fastest round of "
                  "each; after a warm-up (both clusters started, every worker has imported "
                  f"hybrid_pin and evaluated one candidate: {warmup:.1f} s, excluded); the "
                  "clock runs from run() to its return, Parquet parts written",
        "modes": modes, "noop_task_seconds": per_task,
        "checks": {"speedup": speedup, "speedup_pass": speedup >= MIN_SPEEDUP,
                   "overhead": overhead, "overhead_pass": overhead <= MAX_OVERHEAD,
                   "overhead_seconds_per_candidate": (t_one - t_sync) / n,
                   # the same, counting only the time outside the candidates' own evaluation
                   # (scheduling, transfer, Parquet): what Dask adds, whatever the in-task speed
                   "outside_tasks_overhead": (modes["1 worker"]["outside_tasks_seconds"]
                                              - modes["sync"]["outside_tasks_seconds"]) / t_sync},
        "extrapolation": extrapolate(per_candidate, per_task, study.chunk_size),
        "assumptions": ASSUMPTIONS,
    }
    print(report(res))
    write_text(args.json, json.dumps({"generator": "Generated by hybrid_pin", **res}, indent=1)
               + "\n")
    print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
