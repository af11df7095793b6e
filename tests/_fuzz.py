"""Mutation fuzz of the shipped descriptions (the worker that tests/_fuzz_runner.py starts).

Each case takes one shipped description (the forging robot's YAML or an example arm of
``hybrid_pin.examples``), applies one seeded mutation — delete a key, replace a number by a
random float / negative / zero / huge / non-finite value / string / list, swap a loop type or
assembly mode, rename something to a hostile string — writes it as YAML in the working folder and
runs what a user runs: ``load_spec``, ``write_urdf``, ``load`` of the written URDF and an assembly
at mid-range u (what ``hybrid-pin check`` does). The outcome of a case is ``ok``, the name of a
:class:`hybrid_pin.HybridPinError` subclass, or a failure: any other exception, or a case that
outlives its time budget (``SIGPROF``: 5 s of this process's CPU time, so that a busy machine
cannot fail a case; a 60 s wall-clock ``SIGALRM`` catches a case that blocks).

Run as a script it prints one JSON object: ``{"cases": [...], "seconds": ...}``. It runs in the
folder it is started in and writes only there (_fuzz_runner.py starts it in a temporary folder, with
an address-space limit set by ``resource.setrlimit``).
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import random
import signal
import sys
import time
import traceback
from pathlib import Path
from typing import Any

import yaml

#: per-case time budget [s of CPU time]; the issue asks every outcome within 5 s
CASE_BUDGET_S = 5.0
#: per-case wall-clock guard against a case that blocks without using CPU [s]
CASE_WALL_GUARD_S = 60.0

#: strings a hostile or careless user puts where a name goes
HOSTILE_NAMES = [
    'x""";__import__("os").system("touch /tmp/hp_fuzz_pwned");"""',
    "x}\\input{/etc/hostname}",
    "${xacro.load_yaml('/etc/hostname')}",
    "$(env HOME)",
    "${'A'*10000000}",
    "q\t2",
    "q\n2",
    "a--b",
    "<&>'\"",
    "",
    " ",
    "l" * 300,
    "world",
    "ünïcødé",
    "../../etc/passwd",
]

HOSTILE_NUMBERS = [0, 0.0, -1.0, -1e-9, 1e308, -1e308, 1e-308, 10**400, "nan", ".inf", "abc",
                   [1.0], [], None, True, {"a": 1}]


class CaseTimeout(Exception):
    """Raised by SIGPROF when a case outlives :data:`CASE_BUDGET_S` of CPU time (or by SIGALRM
    past :data:`CASE_WALL_GUARD_S` of wall time)."""


def _on_alarm(signum: int, frame: Any) -> None:
    raise CaseTimeout(f"case outlived its {CASE_BUDGET_S} s budget")


def shipped_descriptions(repo: Path) -> dict[str, dict]:
    """Every description the project ships, as plain dicts keyed by a label."""
    from hybrid_pin import examples

    out = {"forging": yaml.safe_load((repo / "robots" / "forging" / "forging.yaml").read_text())}
    for t in "ABCD":
        out[f"arm_{t}"] = examples.single_loop_arm(t)
    out["arm_A_cylinder"] = examples.single_loop_arm("A", cylinder=True)
    out["mixed"] = examples.mixed_arm()
    out["serial"] = examples.serial_arm()
    return out


def _paths(node: Any, prefix: tuple = ()) -> list[tuple]:
    """Every path (tuple of keys/indices) into a nested dict/list structure."""
    found = []
    if isinstance(node, dict):
        for k, v in node.items():
            found.append(prefix + (k,))
            found.extend(_paths(v, prefix + (k,)))
    elif isinstance(node, list):
        for i, v in enumerate(node):
            found.append(prefix + (i,))
            found.extend(_paths(v, prefix + (i,)))
    return found


def _get(node: Any, path: tuple) -> Any:
    for k in path:
        node = node[k]
    return node


def _set(node: Any, path: tuple, value: Any) -> None:
    _get(node, path[:-1])[path[-1]] = value


def _random_number(rng: random.Random) -> Any:
    choice = rng.random()
    if choice < 0.5:
        return rng.choice(HOSTILE_NUMBERS)
    if choice < 0.8:
        return rng.uniform(-10.0, 10.0)
    return rng.choice([-1, 1]) * 10.0 ** rng.uniform(-12, 12)


def mutate(desc: dict, rng: random.Random) -> tuple[dict, str]:
    """One seeded mutation of a description; returns (mutated copy, what was done)."""
    d = copy.deepcopy(desc)
    paths = _paths(d)
    kind = rng.choice(["delete", "number", "number", "swap_type", "swap_mode", "rename",
                       "rename", "duplicate_name"])
    if kind == "delete":
        path = rng.choice(paths)
        parent = _get(d, path[:-1])
        del parent[path[-1]]
        return d, f"delete {path}"
    if kind == "number":
        nums = [p for p in paths if isinstance(_get(d, p), (int, float))
                and not isinstance(_get(d, p), bool)]
        path = rng.choice(nums)
        value = _random_number(rng)
        _set(d, path, value)
        return d, f"number {path} = {value!r:.60}"
    loops = d.get("loops") or []
    if kind == "swap_type" and loops:
        lp = rng.choice(loops)
        lp["type"] = rng.choice([t for t in "ABCDE" if t != lp.get("type")])
        return d, f"loop {lp.get('name')} type -> {lp['type']}"
    if kind == "swap_mode" and loops:
        lp = rng.choice(loops)
        lp["assembly_mode"] = rng.choice([-1, 0, 2, "up"])
        return d, f"loop {lp.get('name')} assembly_mode -> {lp['assembly_mode']!r}"
    names = [p for p in paths if p and p[-1] in ("name", "base", "link", "joint", "parent",
                                                  "predecessor", "successor")
             and isinstance(_get(d, p), str)]
    if kind == "duplicate_name" and len(names) > 1:
        a, b = rng.sample(names, 2)
        _set(d, a, _get(d, b))
        return d, f"{a} renamed to the name at {b} ({_get(d, b)!r})"
    path = rng.choice(names) if names else ("name",)
    value = rng.choice(HOSTILE_NAMES)
    _set(d, path, value)
    return d, f"rename {path} = {value!r:.60}"


def run_case(desc: dict, label: str, index: int) -> str:
    """Run what a user runs on one description; returns 'ok' or the HybridPinError's type."""
    import numpy as np

    import hybrid_pin
    from hybrid_pin.cli import reference_configuration

    folder = Path(f"case{index:04d}")
    folder.mkdir()
    path = folder / f"{label}.yaml"
    path.write_text(yaml.safe_dump(desc, allow_unicode=True), encoding="utf-8")
    try:
        spec = hybrid_pin.load_spec(path)
        urdf, _ = hybrid_pin.write_urdf(spec, folder / "out.urdf")
        robot = hybrid_pin.load(urdf)
        s, _ = reference_configuration(robot)
        if robot.loops:
            assert np.all(np.isfinite(robot.residual(s)))
    except hybrid_pin.HybridPinError as exc:
        return type(exc).__name__
    return "ok"


def timed_case(case: Any, index: int, description: str) -> dict:
    """Run ``case()`` (returning (outcome, mutation)) within the budget of the module
    docstring; the record of the case, a failure with its traceback's tail."""
    what = ""
    t0 = time.perf_counter()
    signal.setitimer(signal.ITIMER_PROF, CASE_BUDGET_S)
    signal.setitimer(signal.ITIMER_REAL, CASE_WALL_GUARD_S)
    try:
        outcome, what = case()
        error = None
    except CaseTimeout as exc:
        outcome, error = "FAIL", f"timeout: {exc}"
    except BaseException as exc:  # noqa: BLE001 - every other outcome is a failure
        outcome = "FAIL"
        error = f"{type(exc).__name__}: {str(exc)[:300]}\n" + "".join(
            traceback.format_exc(limit=-3))[-1500:]
    finally:
        signal.setitimer(signal.ITIMER_PROF, 0)
        signal.setitimer(signal.ITIMER_REAL, 0)
    return {"index": index, "description": description, "mutation": what, "outcome": outcome,
            "error": error, "seconds": round(time.perf_counter() - t0, 4)}


def main(argv: list[str] | None = None) -> int:
    """Run ``--cases`` mutations with ``--seed`` and print the outcomes as JSON."""
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--cases", type=int, default=300)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repo", type=Path, required=True)
    args = p.parse_args(argv)
    sys.setrecursionlimit(10_000)
    rng = random.Random(args.seed)
    descs = shipped_descriptions(args.repo)
    labels = sorted(descs)
    signal.signal(signal.SIGALRM, _on_alarm)
    signal.signal(signal.SIGPROF, _on_alarm)
    cases = []
    t_all = time.perf_counter()
    for i in range(args.cases):
        label = labels[i % len(labels)]
        mutated, what = mutate(descs[label], rng)
        cases.append(timed_case(lambda m=mutated, lab=label, k=i, w=what: (run_case(m, lab, k), w),
                                i, label))
    print(json.dumps({"cases": cases, "seconds": time.perf_counter() - t_all}))
    return 0


# ---- design studies: study files and results folders (issue 23) ----------------------------
#
# ``study_main(["--format", "study" | "results", ...])`` runs the same loop over a study file or
# a finished results folder. A study case mutates the shipped study (robots/examples/
# mini_excavator/studies/boom_mounts.yaml: its base and trajectory given as paths into the
# repository) with :func:`mutate` or a study-specific mutation (parameter paths, file names,
# sampling, grid, metrics), writes it as YAML and runs ``load_study`` and the sampling. A
# results case copies a finished three-candidate results folder, mutates its ``_study.json``
# (JSON edits, bytes, nesting, a pipe, a /dev/zero link) or a Parquet part's bytes, and runs
# what a resumed ``hybrid-pin study`` runs: ``check_study_out``, ``read_results`` and ``run``.

#: file names a careless or hostile study gives as its trajectory or base
HOSTILE_FILES = ["/etc/passwd", "/dev/zero", "../../../../../../etc/passwd", "..", ".", "",
                 "dig.csv\0", "~/.ssh/id_rsa", "C:\\dig.csv", "x" * 5000, "/proc/self/environ",
                 "results", 3, None, ["dig.csv"]]
#: parameter paths a careless user writes
HOSTILE_PATHS = ["loops[boom_cyl].lk1.joint.origin.xyz[-3]", "loops[0].lk1.joint.origin.xyz[0]",
                 "loops[-1].closure.successor.xyz[9]", "loops[nope].lk1", "gravity",
                 "loops[boom_cyl]", "main_links[0].inertial.mass", "a..b", "[0]", "x[",
                 "loops[boom_cyl].lk1.joint.limits.velocity", "l" * 600, 7, None]


def _study_case_files(repo: Path) -> tuple[dict, Path, Path]:
    """The shipped study (as data), its base description and its trajectory (absolute)."""
    folder = repo / "robots" / "examples" / "mini_excavator"
    raw = yaml.safe_load((folder / "studies" / "boom_mounts.yaml").read_text(encoding="utf-8"))
    return raw, folder / "mini_excavator.yaml", folder / "dig.csv"


def mutate_study(raw: dict, rng: random.Random) -> tuple[dict, str]:
    """One seeded mutation of a study: :func:`mutate` or a study-specific one."""
    d = copy.deepcopy(raw)
    kind = rng.choice(["generic", "generic", "path", "file", "sampling", "grid", "metrics",
                       "duplicate", "chunk"])
    if kind == "path":
        p = rng.choice(d["parameters"])
        p["path"] = rng.choice(HOSTILE_PATHS)
        return d, f"parameter {p.get('name')!r} path = {p['path']!r:.60}"
    if kind == "file":
        value = rng.choice(HOSTILE_FILES)
        if rng.random() < 0.7:
            d["evaluation"]["trajectory"] = {"file": value}
            return d, f"trajectory file = {value!r:.60}"
        d["base"] = value
        return d, f"base = {value!r:.60}"
    if kind == "sampling":
        d["sampling"] = rng.choice([{"method": "lhs", "samples": rng.choice([1, 10, 10**9])},
                                    {"method": "random", "samples": 5, "seed": -1},
                                    {"method": "grid", "samples": 4}, {"method": "sobol"},
                                    "grid", None, []])
        return d, f"sampling = {d['sampling']!r:.60}"
    if kind == "grid":
        d["evaluation"]["workspace"]["grid"] = _random_number(rng) if rng.random() < 0.5 \
            else rng.choice([1, 2, 101, 10**6])
        return d, f"grid = {d['evaluation']['workspace']['grid']!r:.60}"
    if kind == "metrics":
        d["metrics"] = rng.choice([[], ["peak_forse"], ["workspace_area"] * 100, "peak_force",
                                   [["peak_force"]], None])
        return d, f"metrics = {d['metrics']!r:.60}"
    if kind == "duplicate":
        a, b = rng.sample(range(len(d["parameters"])), 2)
        d["parameters"][b]["path"] = d["parameters"][a]["path"].replace("[boom_cyl]", "[0]")
        return d, f"parameter {b} varies parameter {a}'s field"
    if kind == "chunk":
        d["chunk_size"] = rng.choice([0, -1, 10**9, 2.5, "8", None])
        return d, f"chunk_size = {d['chunk_size']!r}"
    return mutate(d, rng)


def run_study_case(raw: dict, index: int, base: Path, trajectory: Path) -> str:
    """Write the study, load and sample it; returns 'ok' or the HybridPinError's type."""
    import hybrid_pin
    from hybrid_pin.study import candidate_count, candidates, load_study

    folder = Path(f"case{index:04d}").resolve()
    folder.mkdir()
    raw = copy.deepcopy(raw)
    if raw.get("base") == "../mini_excavator.yaml":
        raw["base"] = str(base)
    traj = raw.get("evaluation", {}).get("trajectory") if isinstance(raw.get("evaluation"),
                                                                     dict) else None
    if isinstance(traj, dict) and traj.get("file") == "../dig.csv":  # beside the base
        traj["file"] = os.path.relpath(trajectory, folder)
    path = folder / "study.yaml"
    path.write_text(yaml.safe_dump(raw, allow_unicode=True), encoding="utf-8")
    try:
        study = load_study(path)
        if candidate_count(study) <= 5_000:
            assert len(candidates(study)) == candidate_count(study)
    except hybrid_pin.HybridPinError as exc:
        text = str(exc)
        assert "root:x:" not in text, f"a message quotes a file: {text[:200]}"
        return type(exc).__name__
    return "ok"


def _results_reference(repo: Path) -> tuple[Any, Path]:
    """A three-candidate study and its finished results folder (computed once, in-process)."""
    from hybrid_pin.study import run, study_from_dict

    folder = repo / "robots" / "examples" / "mini_excavator"
    raw = {"name": "fuzz", "base": str(folder / "mini_excavator.yaml"),
           "parameters": [{"name": "foot_x", "path": "loops[boom_cyl].lk1.joint.origin.xyz[0]",
                           "values": [0.45, 0.5, 0.55]}],
           "evaluation": {"workspace": {"grid": 2, "fix": {"q1": 0.0, "q4": -0.5}}},
           "metrics": ["reachable_fraction"], "chunk_size": 1}
    study = study_from_dict(raw, source="fuzz")
    out = Path("reference").resolve() / "out"
    run(study, out=out, scheduler="sync")
    return study, out


def _mutate_json(record: dict, rng: random.Random) -> str | bytes | dict | list:
    """A mutated ``_study.json`` document: data (JSON-dumped by the caller) or raw text."""
    kind = rng.choice(["edit", "edit", "delete", "nest", "text", "bytes", "type"])
    d = copy.deepcopy(record)
    if kind == "edit":
        key = rng.choice(sorted(d))
        d[key] = rng.choice([*HOSTILE_NUMBERS, *HOSTILE_NAMES, "x" * 300_000])
        return d
    if kind == "delete":
        d.pop(rng.choice(sorted(d)))
        return d
    if kind == "nest":
        depth = rng.choice([63, 64, 65, 1000, 200_000])
        return "[" * depth + "]" * rng.choice([0, depth])
    if kind == "text":
        return rng.choice(["", "{", "null", "[]", '"Generated by hybrid_pin"', "{}" * 10,
                           json.dumps(d)[:rng.randrange(1, 60)], "\ufeff" + json.dumps(d),
                           json.dumps(d) + "x" * (1 << 20)])
    if kind == "bytes":
        raw = bytearray(json.dumps(d).encode())
        for _ in range(rng.randint(1, 8)):
            raw[rng.randrange(len(raw))] = rng.randrange(256)
        return bytes(raw)
    return rng.choice([[d], 1.5, None, "generator"])


def mutate_results(out: Path, rng: random.Random) -> str:
    """Mutate the results folder ``out`` in place; returns what was done."""
    results = out / "results"
    record = results / "_study.json"
    parts = sorted(results.glob("part-*.parquet"))
    kind = rng.choice(["json", "json", "json", "part", "part", "special"])
    if kind == "json":
        doc = _mutate_json(json.loads(record.read_text(encoding="utf-8")), rng)
        data = doc if isinstance(doc, bytes) else (
            doc if isinstance(doc, str) else json.dumps(doc)).encode("utf-8", "surrogatepass")
        record.write_bytes(data)
        return f"_study.json = {data[:60]!r} ({len(data)} bytes)"
    if kind == "part":
        part = rng.choice(parts)
        raw = bytearray(part.read_bytes())
        how = rng.choice(["flip", "truncate", "append", "footer"])
        if how == "flip":
            for _ in range(rng.randint(1, 16)):
                raw[rng.randrange(len(raw))] = rng.randrange(256)
        elif how == "truncate":
            raw = raw[:rng.randrange(len(raw))]
        elif how == "append":
            raw += bytes(rng.randrange(256) for _ in range(rng.randint(1, 64)))
        else:  # the footer and its length (the last 8 bytes)
            for _ in range(rng.randint(1, 4)):
                raw[len(raw) - 1 - rng.randrange(min(len(raw), 200))] = rng.randrange(256)
        part.write_bytes(bytes(raw))
        return f"part {part.name}: {how}"
    target = rng.choice([record, *parts])
    target.unlink()
    special = rng.choice(["fifo", "dev_zero", "directory", "missing", "link_outside"])
    if special == "fifo":
        os.mkfifo(target)
    elif special == "dev_zero":
        target.symlink_to("/dev/zero")
    elif special == "directory":
        target.mkdir()
    elif special == "link_outside":
        target.symlink_to("/etc/passwd")
    return f"{target.name} -> {special}"


def run_results_case(study: Any, reference: Path, index: int, rng: random.Random
                     ) -> tuple[str, str]:
    """Copy and mutate the reference results, then check, read and resume them."""
    import shutil

    import hybrid_pin
    from hybrid_pin.study import run
    from hybrid_pin.study.runner import check_study_out, read_results

    out = Path(f"case{index:04d}").resolve() / "out"
    shutil.copytree(reference, out, symlinks=True)
    what = mutate_results(out, rng)
    try:
        check_study_out(out, study)
        read_results(out, study)
        df = run(study, out=out, scheduler="sync")
        assert len(df) == 3 and sorted(df["index"]) == [0, 1, 2]
    except hybrid_pin.HybridPinError as exc:
        return type(exc).__name__, what
    return "ok", what


def study_main(argv: list[str] | None = None) -> int:
    """Run ``--cases`` study-file or results-folder mutations (``--format``) with ``--seed``
    and print the outcomes as JSON (as :func:`main`)."""
    p = argparse.ArgumentParser(description="mutation fuzz of study files and results folders")
    p.add_argument("--format", choices=["study", "results"], required=True)
    p.add_argument("--cases", type=int, default=100)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--repo", type=Path, required=True)
    args = p.parse_args(argv)
    sys.setrecursionlimit(10_000)
    rng = random.Random(args.seed)
    if args.format == "study":
        raw, base, trajectory = _study_case_files(args.repo)
    else:
        study, reference = _results_reference(args.repo)
    signal.signal(signal.SIGALRM, _on_alarm)
    signal.signal(signal.SIGPROF, _on_alarm)
    cases = []
    t_all = time.perf_counter()
    for i in range(args.cases):
        def case(k: int = i) -> tuple[str, str]:
            if args.format == "study":
                mutated, what = mutate_study(raw, rng)
                return run_study_case(mutated, k, base, trajectory), what
            return run_results_case(study, reference, k, rng)

        cases.append(timed_case(case, i, args.format))
    print(json.dumps({"cases": cases, "seconds": time.perf_counter() - t_all}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
