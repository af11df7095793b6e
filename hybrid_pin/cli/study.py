"""``hybrid-pin study STUDY.yaml --out DIR [--scheduler local|sync|tcp://HOST:PORT] [--workers N]``:
a design study.

Validates the study file (a bad one: one line, exit 2, before any work), then evaluates its
candidates with :func:`hybrid_pin.study.run`: by default on a local Dask cluster of one
process per core listening on 127.0.0.1; ``--scheduler sync`` in this process;
``--scheduler tcp://HOST:PORT`` on an existing Dask scheduler. Results go chunk by chunk to
``DIR/results/`` (Parquet); re-running the same command resumes (finished candidates are
skipped and counted). Then ``DIR/summary.json`` and ``DIR/pareto.png`` (when the study
records ``workspace_area``)
(:mod:`hybrid_pin.study.summary`), the summary printed. The extras (``hybrid_pin[study]``,
matplotlib), ``--workers`` (at most :data:`hybrid_pin.study.runner.MAX_WORKERS`), the
scheduler (a ``tcp://`` address must answer as a Dask scheduler within
:data:`hybrid_pin.study.runner.PROBE_TIMEOUT_S`) and the output folder are checked before the
computing; the local cluster's scratch space is a hidden folder inside ``--out``, removed
afterwards. The progress bar is on stderr where it is a terminal.
"""

from __future__ import annotations

import argparse
import logging
import sys
from pathlib import Path

from hybrid_pin import study as study_api
from hybrid_pin._progress import ProgressBar
from hybrid_pin.cli.options import add_output_dir_arguments
from hybrid_pin.cli.status import EXIT_OK
from hybrid_pin.exceptions import StudyError
from hybrid_pin.study import runner, summary

__all__ = ["HELP", "add_arguments", "run", "scheduler_argument", "workers_argument"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "a design study: sweep a description's parameters (Dask or in-process), Parquet results"


def scheduler_argument(text: str) -> str:
    """argparse type of ``--scheduler``: local, sync or tcp://HOST:PORT."""
    if text in ("local", "sync") or runner.is_scheduler_address(text):
        return text
    raise argparse.ArgumentTypeError(f"expected local, sync or tcp://HOST:PORT, got {text[:80]!r}")


def workers_argument(text: str) -> int:
    """argparse type of ``--workers``: an integer of at least 1."""
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected an integer of at least 1, got "
                                         f"{text[:80]!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"need at least 1 worker, got {value}")
    return value


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """The options of ``study``."""
    parser.add_argument("study", help="the study file (YAML)")
    parser.add_argument("--scheduler", type=scheduler_argument, default="local",
                        help="local (default: a LocalCluster on 127.0.0.1, one process per "
                             "core), sync (in this process) or tcp://HOST:PORT (a running "
                             "Dask scheduler)")
    parser.add_argument("--workers", type=workers_argument, default=None, metavar="N",
                        help=f"processes of the local cluster (default: one per core; at "
                             f"most {runner.MAX_WORKERS})")
    add_output_dir_arguments(parser)


def run(args: argparse.Namespace) -> int:
    """Run the study into ``args.out``, write and print its summary; returns 0.

    Raises:
        StudyError: ``--workers`` beyond :data:`~hybrid_pin.study.runner.MAX_WORKERS` or
            beside another scheduler, a ``--scheduler`` address where no Dask scheduler
            answers, a bad study file.
    """
    if args.workers is not None and args.workers > runner.MAX_WORKERS:
        raise StudyError("--workers", args.workers, f"at most {runner.MAX_WORKERS} worker "
                         "processes (each is a process of its own; more than the machine's "
                         "cores add no speed)")
    if args.workers is not None and args.scheduler != "local":
        raise StudyError("--workers", args.workers, "--workers only with --scheduler local "
                         "(a scheduler has its own workers)")
    runner.require_study_extras(dask=args.scheduler != "sync")
    if not (getattr(args, "verbose", False) or getattr(args, "debug", False)):
        logging.getLogger("distributed").setLevel(logging.WARNING)  # its INFO lines: with -v
    study = study_api.load_study(args.study)
    plot = "workspace_area" in study.metrics  # the Pareto front is force vs area
    if plot:
        summary.require_matplotlib()  # the figure: fail now, not after the computing
    if runner.is_scheduler_address(args.scheduler):
        try:
            runner.probe_scheduler(args.scheduler)  # before the output folder is touched
        except StudyError as exc:
            raise StudyError("--scheduler", exc.value, exc.expected) from None
    out = Path(args.out)
    runner.check_study_out(out, study, force=args.force)
    total = study_api.candidate_count(study)
    bar = ProgressBar(total, f"study {study.name}", enabled=False if args.quiet else None)
    try:
        df = study_api.run(study, out=out, scheduler=args.scheduler, workers=args.workers,
                           progress=bar, force=args.force)
    except KeyboardInterrupt:
        print(f"\nhybrid-pin study: the finished chunks are in {out / runner.RESULTS_DIR}; "
              "re-run the same command to resume", file=sys.stderr)
        raise
    bar.close()
    paths = summary.write_summary(study, df, out, force=args.force, plot=plot)
    print(summary.format_summary(summary.summarize(study, df), study.param_names))
    print(f"results: {out / runner.RESULTS_DIR} ({len(df)} rows, Parquet; "
          f"{df.attrs['skipped']} skipped, {df.attrs['computed']} computed)")
    print("summary: " + ", ".join(str(p) for p in paths))
    return EXIT_OK
