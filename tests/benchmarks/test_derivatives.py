"""Tests of hybrid_pin.benchmarks.derivatives: the derivatives section of the benchmark (issue 25).

A tiny run: the analytic derivatives agree with the central differences it times, and the
section has its methods and targets; no timing is asserted."""

from __future__ import annotations

from hybrid_pin.benchmarks.cases import load_case
from hybrid_pin.benchmarks.derivatives import bench_derivatives, format_derivatives

#: central differences (step 1e-6) against the analytic matrices: the issue's accuracy bound
FD_TOL = 1e-6
METHODS = {"constraintDynamics", "kkt_route", "inverse_dynamics_derivatives",
           "forward_dynamics_derivatives", "central_differences_inverse",
           "central_differences_forward"}


def test_section_on_a_small_run() -> None:
    _, robot = load_case("forging")
    sec = bench_derivatives("forging", robot, 8, 1)
    assert set(sec["methods"]) == METHODS
    assert all(v <= FD_TOL for v in sec["max_rel_diff"].values()), sec["max_rel_diff"]
    assert len(sec["targets"]) == 6
    assert all({"name", "value", "bound", "pass", "target", "measured", "unit"} <= set(t)
               for t in sec["targets"])
    assert sec["methods"]["kkt_route"]["ratio_to_kkt_route"] == 1.0
    text = format_derivatives(sec)
    assert "8. derivatives" in text
    # the report's target lines (benchmarks.report.target_lines), one per target
    assert sum(line.lstrip().startswith(("[PASS] ", "[MISS] ")) for line in text.splitlines()) == 6
