"""Tests of hybrid_pin.reports: the trajectory and pose CSVs of statics and dynamics."""

from __future__ import annotations

import os

import numpy as np
import pytest
from _arms import FORGING_YAML, requires

from hybrid_pin import cli, reports
from hybrid_pin.exceptions import SpecError


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("command", ["dynamics", "statics"])
def test_csv_inputs_from_a_device_or_a_pipe_are_refused_within_budget(tmp_path, capsys, command):
    """A CSV read refuses a device (/dev/zero, which has no size) and a pipe without reading
    from either or waiting for a writer."""
    fifo = tmp_path / "pipe.csv"
    os.mkfifo(fifo)
    option = "--trajectory" if command == "dynamics" else "--poses"
    for source, word in (("/dev/zero", "a device"), (str(fifo), "a pipe")):
        code = cli.main([command, str(FORGING_YAML), option, source, "--out",
                         str(tmp_path / "out")])
        err = capsys.readouterr().err
        assert code == 2 and word in err and err.count("\n") == 1


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_differentiation_checks_its_times():
    """The library's differentiation (used by studies too) refuses the same times."""
    U = np.zeros((5, 3))
    for t in (np.arange(5) * 5e-324, np.array([0.0, 1.0, 1.0, 2.0, 3.0]),
              np.array([-1.7e308, -1e308, 0.0, 1e308, 1.7e308])):
        with pytest.raises(SpecError, match="column t"):
            reports.differentiate_samples(t, U)
    dU, ddU = reports.differentiate_samples(np.arange(5.0), np.arange(15.0).reshape(5, 3))
    assert np.allclose(dU, 3.0) and np.allclose(ddU, 0.0, atol=1e-9)



@requires("matplotlib")
def test_a_force_zero_to_round_off_is_drawn_as_zero(monkeypatch, tmp_path):
    """The forging robot's slew torque under gravity is zero to round-off: statics.png draws
    it as 0 and says so; every other force is drawn as computed (oracle: the report's own τ,
    the numbers of statics.csv)."""
    from matplotlib.axes import Axes

    from hybrid_pin import load

    robot = load(FORGING_YAML)
    drawn: dict[str, np.ndarray] = {}
    real_plot = Axes.plot

    def plot(ax, x, y, **kw):
        drawn[kw["label"]] = np.asarray(y)
        return real_plot(ax, x, y, **kw)

    monkeypatch.setattr(Axes, "plot", plot)
    U, S, _ = reports.grid_poses(robot, 2)
    report = reports.compute_statics_report(robot, U, guesses=S)
    reports.write_statics(robot, report, tmp_path / "statics")
    tau = report.holding.tau
    floor = 1e-9 * np.abs(tau).max()
    flat = [k for k in range(robot.n_u) if np.abs(tau[:, k]).max() <= floor]
    assert robot.u_names[0] == "q1" and 0 in flat and len(flat) < robot.n_u
    for k, name in enumerate(robot.u_names):
        if k in flat:
            assert np.array_equal(drawn[f"τ {name} (0 to round-off)"], np.zeros(len(tau)))
        else:
            assert np.array_equal(drawn[f"τ {name}"], tau[:, k])
