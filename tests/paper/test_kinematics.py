"""Tests of hybrid_pin.paper.kinematics: the Figs. 8-9 demo (its CSVs and figures)."""

from __future__ import annotations

import csv

import numpy as np

from hybrid_pin.paper import KINEMATICS_HEADER, run_kinematics

#: the issue's bound on the recovered actuated joints [rad, m]
IK_TOL = 1e-8


def test_kinematics_demo_writes_csv_and_figures(tmp_path):
    summary = run_kinematics(tmp_path, n_samples=16)
    with open(tmp_path / "kinematics.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0] == KINEMATICS_HEADER
    data = np.array(rows[1:], dtype=float)
    assert data.shape == (16, len(KINEMATICS_HEADER))
    assert np.all(np.isfinite(data))
    # input columns are the paper's input
    t = data[:, 0]
    assert np.allclose(data[:, 1], np.pi * t / 15)
    assert np.allclose(data[:, 2], 0.1 + 0.01 * t)
    assert np.allclose(data[:, 3], 0.15 + 0.005 * t)
    with open(tmp_path / "inverse_kinematics.csv") as fh:
        ik = np.array(list(csv.reader(fh))[1:], dtype=float)
    assert np.max(np.abs(ik[:, 4:7])) < IK_TOL
    assert np.max(np.abs(ik[:, 1:4] - data[:, 1:4])) < IK_TOL
    for name in ("fig8.png", "fig9.png"):
        assert (tmp_path / name).stat().st_size > 10_000
    assert all(v == [1] for v in summary["assembly_modes"].values())
