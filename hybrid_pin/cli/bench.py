"""``hybrid-pin bench [--quick] [...]``: the benchmarks of :mod:`hybrid_pin.benchmarks`.

Its options (``--quick``, ``--json``, ``--help`` ...) are the benchmark's own
(:func:`hybrid_pin.benchmarks.build_parser`): ``hybrid-pin`` passes them through unparsed
(:data:`PASS_THROUGH`). The exit status is the benchmark's: 0 when all methods agree, 1 when
they do not. The symbolic route needs sympy (the ``[symbolic]`` extra); without it the command
fails with :class:`~hybrid_pin.exceptions.MissingDependencyError` naming the extra. Its counts
are bounded before anything runs (:data:`COUNT_LIMITS`; an InputLimitError naming the option).
"""

from __future__ import annotations

import argparse

from hybrid_pin import benchmarks
from hybrid_pin.exceptions import InputLimitError, SpecError

__all__ = ["COUNT_LIMITS", "HELP", "PASS_THROUGH", "PROG", "add_arguments", "check_counts", "run"]

#: one-line help of the command in ``hybrid-pin --help``
HELP = "run the benchmarks (arguments passed through: hybrid-pin bench --help)"
#: the command's arguments go unparsed to the benchmark's own parser (``args.passed_args``)
PASS_THROUGH = True
#: the program name the benchmark's own parser shows in its usage line
PROG = "hybrid-pin bench"
#: option -> (attribute, smallest, largest): 10x the full run's 10,000 samples (a trajectory of
#: that many states per method, ~0.1 GB), rounds and per-state calls of minutes, not days
COUNT_LIMITS = {"--samples": ("samples", 2, 100_000), "--repeats": ("repeats", 1, 1_000),
                "--per-state-calls": ("per_state_calls", 0, 1_000_000)}


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """No options of its own: they are the benchmark's (see :data:`PASS_THROUGH`)."""


def check_counts(parsed: argparse.Namespace) -> None:
    """Each count of :data:`COUNT_LIMITS` given in ``parsed`` within its range, else a typed
    error naming the option (SpecError below, InputLimitError above)."""
    for option, (attr, lo, hi) in COUNT_LIMITS.items():
        value = getattr(parsed, attr, None)
        if value is None:
            continue
        if value < lo:
            raise SpecError(option, value, f"an integer of at least {lo}")
        if value > hi:
            raise InputLimitError(option, value, hi, option.lstrip("-").replace("-", " "))


def run(args: argparse.Namespace) -> int:
    """Run the benchmark with ``args.passed_args`` (counts checked first); its exit status."""
    passed = list(args.passed_args)
    check_counts(benchmarks.build_parser(PROG).parse_args(passed))
    return int(benchmarks.main(passed, parser=benchmarks.build_parser(PROG)))
