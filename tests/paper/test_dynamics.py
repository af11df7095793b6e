"""Tests of hybrid_pin.paper.dynamics: the Fig. 10 experiment (its CSV, figure, progress)."""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from _dynamics import fig10_motion, robot_named

from hybrid_pin.paper import DYNAMICS_HEADER, run_dynamics


def test_run_dynamics_reports_two_passes(tmp_path):
    """run_dynamics calls progress with k in [0, 2 n): the CLI's bar is sized for that."""
    seen: list[int] = []
    run_dynamics(tmp_path, n_samples=40, progress=seen.append)
    assert max(seen) == 2 * 40 - 1 and min(seen) >= 0


def test_run_dynamics_writes_csv_and_figure(tmp_path: Path) -> None:
    seen = []
    summary = run_dynamics(tmp_path / "out", t_end=15.0, n_samples=11, progress=seen.append,
                           robot=robot_named("forging"))
    assert seen == list(range(22))
    with summary["csv"].open(encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    lam_cols = [f"lambda_theta{k}_{ax}" for k in range(1, 5) for ax in ("x", "y")]
    assert rows[0] == list(DYNAMICS_HEADER) + lam_cols
    assert ",".join(rows[0]).startswith(
        "t,q1,q12,q22,q4,dq1,dq12,dq22,dq4,ddq1,ddq12,ddq22,ddq4,tau1,F12,F22,tau4,")
    table = np.array(rows[1:], dtype=float)
    assert table.shape == (11, len(rows[0]))
    assert np.all(np.isfinite(table))
    # the CSV τ columns are the reduction's τ_u along the same input
    _, _, _, _, tau, _ = fig10_motion(11)
    np.testing.assert_allclose(table[:, 13:17], tau, rtol=1e-12, atol=1e-9)
    png = summary["png"]
    assert png.exists() and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert summary["max_abs"]["F22"] == pytest.approx(np.max(np.abs(tau[:, 2])))
