"""The benchmark run: all sections in order, the JSON, and the command line (``hybrid-pin bench``).

:func:`run_benchmark` runs sections 1-7 and writes the JSON; :func:`build_parser` and
:func:`main` are the command line shared by ``hybrid-pin bench`` and ``scripts/bench.py``
(progress goes to stderr through the ``hybrid_pin.benchmarks`` logger, the table to stdout).
"""

from __future__ import annotations

import argparse
import contextlib
import json
import logging
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np

from hybrid_pin._files import check_targets, write_text
from hybrid_pin.benchmarks.cases import load_case, motion_of
from hybrid_pin.benchmarks.derivatives import (
    FULL_DERIVATIVE_CALLS,
    FULL_DERIVATIVE_PASSES,
    QUICK_DERIVATIVE_CALLS,
    QUICK_DERIVATIVE_PASSES,
    bench_derivatives,
    format_derivatives,
)
from hybrid_pin.benchmarks.per_state import bench_per_state, evaluate_per_state_targets
from hybrid_pin.benchmarks.report import format_report
from hybrid_pin.benchmarks.sections import (
    bench_assembly,
    bench_forward_dynamics,
    bench_inverse_dynamics,
    bench_scaling,
)
from hybrid_pin.benchmarks.settings import (
    DEFAULT_JSON,
    FULL_M,
    FULL_PER_STATE_CALLS,
    FULL_PER_STATE_PASSES,
    FULL_REPEATS,
    FULL_SAMPLES,
    PROFILE_SAMPLES,
    QUICK_M,
    QUICK_PER_STATE_CALLS,
    QUICK_PER_STATE_PASSES,
    QUICK_REPEATS,
    QUICK_SAMPLES,
    WARMUP_SAMPLES,
)
from hybrid_pin.benchmarks.targets import evaluate_targets, profile_hybrid_pin
from hybrid_pin.benchmarks.timing import machine_info
from hybrid_pin.benchmarks.work_precision import bench_work_precision, evaluate_work_precision

__all__ = ["DESCRIPTION", "build_parser", "main", "run_benchmark"]

log = logging.getLogger(__name__)

#: one line: what the benchmark does (the parser's description)
DESCRIPTION = ("Benchmark the minimal-form dynamics against the symbolic model, the KKT route "
               "and RNEA.")
#: the logger the progress lines go to (the package's root logger)
PROGRESS_LOGGER = "hybrid_pin.benchmarks"


def _public(obj: Any) -> Any:
    """JSON-ready copy: private keys (arrays kept for later sections) dropped."""
    if isinstance(obj, dict):
        return {k: _public(v) for k, v in obj.items() if not str(k).startswith("_")}
    if isinstance(obj, list | tuple):
        return [_public(v) for v in obj]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def run_benchmark(samples: int, repeats: int, ms: tuple[int, ...], robot_name: str = "forging",
                  quick: bool = False, json_out: Path | None = DEFAULT_JSON,
                  profile: bool | None = None, per_state_calls: int | None = None,
                  force: bool = False) -> dict[str, Any]:
    """Run all sections and write the JSON; ``profile`` None means: only when a target is missed.

    Sub-sections use fewer samples: forward dynamics and scaling a fifth (at least 50), cold
    assembly a hundredth (at least 10); never more than ``samples``. The per-state section
    (forging robot only: it follows the Fig. 10 input) visits ``per_state_calls`` states
    (default: FULL_PER_STATE_CALLS, quick QUICK_PER_STATE_CALLS; 0 skips it, and the
    work-precision section with it, which needs MuJoCo: skipped without). ``json_out`` is
    checked before any work and written like every output (:mod:`hybrid_pin._files`: never
    through a symlink, never over a file hybrid_pin did not write unless ``force``; the JSON is
    recorded in its folder's manifest).

    Raises:
        OutputFileError: ``json_out`` is refused (before any timing is run).
    """
    if json_out is not None:
        check_targets([json_out], force=force)
    t_start = time.perf_counter()

    def sub(frac: int, low: int) -> int:
        return min(samples, max(low, samples // frac))

    spec, robot = load_case(robot_name)
    idyn = bench_inverse_dynamics(robot_name, spec, robot, samples, repeats)
    n_fd = sub(5, 50)
    _, _, _, ddU = motion_of(robot_name, robot, samples)
    fdyn = bench_forward_dynamics(robot, idyn["_S"][:n_fd], idyn["_dS"][:n_fd],
                                  idyn["_tau"][:n_fd], ddU[:n_fd], repeats)
    asm = bench_assembly(robot, idyn["_U"], sub(100, 10), repeats)
    scaling = bench_scaling(ms, sub(5, 50), repeats)
    targets = evaluate_targets(idyn, scaling)
    if per_state_calls is None:
        per_state_calls = QUICK_PER_STATE_CALLS if quick else FULL_PER_STATE_CALLS
    per_state = None
    if robot_name == "forging" and per_state_calls > 0:
        per_state = bench_per_state(robot_name, robot, max(2, per_state_calls),
                                    QUICK_PER_STATE_PASSES if quick else FULL_PER_STATE_PASSES)
        per_state["targets"] = evaluate_per_state_targets(per_state)
        per_state["all_targets_pass"] = bool(all(t["pass"] for t in per_state["targets"]))
    work_precision = None
    if robot_name == "forging" and per_state_calls > 0:
        work_precision = bench_work_precision(robot, rounds=1 if quick else 3, quick=quick)
        work_precision["targets"] = evaluate_work_precision(work_precision)
    result: dict[str, Any] = {
        "machine": machine_info(),
        "config": {"samples": samples, "repeats": repeats, "quick": quick, "robot": robot_name,
                   "scaling_m": list(ms), "warmup_samples": WARMUP_SAMPLES,
                   "per_state_calls": per_state_calls if per_state is not None else 0,
                   "timing": "interleaved round-robin, gc disabled per call, median and "
                             "min/max/IQR over rounds of us per sample"},
        "inverse_dynamics": idyn, "forward_dynamics": fdyn, "assembly": asm,
        "scaling": scaling, "targets": targets, "per_state": per_state,
        "work_precision": work_precision,
        "all_targets_pass": bool(all(t["pass"] for t in targets)),
        "agree": bool(idyn["same_tau"] and fdyn["same_ddu"] and scaling["same_tau"]
                      and (per_state is None or per_state["same"])),
        "profile": None,
        "derivatives": bench_derivatives(  # section 8 (issue 25)
            robot_name, robot, QUICK_DERIVATIVE_CALLS if quick else FULL_DERIVATIVE_CALLS,
            QUICK_DERIVATIVE_PASSES if quick else FULL_DERIVATIVE_PASSES),
    }
    if profile or (profile is None and not result["all_targets_pass"]):
        log.info("[bench] profiling hybrid_pin's batch ...")
        result["profile"] = profile_hybrid_pin(robot_name, robot, min(samples, PROFILE_SAMPLES))
    result["seconds"] = time.perf_counter() - t_start
    public = _public(result)
    if json_out is not None:
        write_text(json_out, json.dumps(public, indent=2) + "\n", force=force, manifest=True)
    return public


def build_parser(prog: str | None = None, default_json: Path = DEFAULT_JSON
                 ) -> argparse.ArgumentParser:
    """The benchmark's argument parser.

    Args:
        prog: program name in the usage line (``hybrid-pin bench``, ``scripts/bench.py``).
        default_json: the ``--json`` default (relative paths are from the working directory).
    """
    ap = argparse.ArgumentParser(prog=prog, description=DESCRIPTION)
    ap.add_argument("--quick", action="store_true",
                    help=f"{QUICK_SAMPLES} samples, {QUICK_REPEATS} rounds, m in {QUICK_M}")
    ap.add_argument("--samples", type=int, default=None,
                    help=f"trajectory samples (default {FULL_SAMPLES}, quick {QUICK_SAMPLES})")
    ap.add_argument("--repeats", type=int, default=None,
                    help=f"timed rounds per method (default {FULL_REPEATS}, quick "
                         f"{QUICK_REPEATS})")
    ap.add_argument("--json", type=Path, default=default_json,
                    help=f"output JSON path (default {default_json})")
    ap.add_argument("--robot", default="forging",
                    help="forging (Fig. 10 input) or an example arm: A, B, C, D, A_cylinder, mixed")
    ap.add_argument("--per-state-calls", type=int, default=None,
                    help=f"states of the per-state section (default {FULL_PER_STATE_CALLS}, "
                         f"quick {QUICK_PER_STATE_CALLS}; 0 skips it; forging only)")
    ap.add_argument("--force", action="store_true",
                    help="overwrite a --json file that hybrid_pin did not write")
    ap.add_argument("--profile", action="store_true",
                    help="always profile hybrid_pin's batch (default: only on a missed target)")
    return ap


@contextlib.contextmanager
def progress_on_stderr() -> Iterator[None]:
    """While running: the benchmark's progress lines (INFO) on stderr, message only."""
    logger = logging.getLogger(PROGRESS_LOGGER)
    handler = logging.StreamHandler(sys.stderr)
    handler.setFormatter(logging.Formatter("%(message)s"))
    saved = (logger.level, logger.propagate)
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    logger.propagate = False
    try:
        yield
    finally:
        logger.removeHandler(handler)
        logger.setLevel(saved[0])
        logger.propagate = saved[1]


def main(argv: list[str] | None = None, parser: argparse.ArgumentParser | None = None) -> int:
    """Run, print the tables, write the JSON; 0 if all methods agree, 1 otherwise.

    Args:
        argv: the arguments (default ``sys.argv[1:]``).
        parser: the parser to use (default :func:`build_parser`).
    """
    ap = parser or build_parser()
    args = ap.parse_args(argv)
    samples = args.samples or (QUICK_SAMPLES if args.quick else FULL_SAMPLES)
    repeats = args.repeats or (QUICK_REPEATS if args.quick else FULL_REPEATS)
    if samples < 2 or repeats < 1:
        ap.error("--samples must be >= 2 and --repeats >= 1")
    ms = QUICK_M if args.quick else FULL_M
    with progress_on_stderr():
        result = run_benchmark(samples, repeats, ms, args.robot, args.quick, args.json,
                               profile=True if args.profile else None,
                               per_state_calls=args.per_state_calls, force=args.force)
    print(format_report(result))
    print("\n" + format_derivatives(result["derivatives"]))
    print(f"\nwrote {args.json} ({result['seconds']:.1f} s)")
    if not result["agree"]:
        print("methods DISAGREE beyond the tolerance (see max rel diff above)")
        return 1
    return 0
