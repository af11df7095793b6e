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
