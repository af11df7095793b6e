"""scripts/mpc.py: a short closed loop (receding-horizon FDDP, 1 kHz Riccati feedback, our RK4
plant) tracks its reference, and its report has the figures the README quotes. No wall-clock
assertion: whether it keeps up is measured by the script, not tested."""

from __future__ import annotations

import importlib.util
import sys

import pytest
from _arms import ROOT

pytest.importorskip("crocoddyl")

SCRIPT = ROOT / "scripts" / "mpc.py"
#: the plant starts on the reference; 0.1 s of MPC keeps it within this [rad, m] (the script's
#: own bound for a tracking run)
TOL_TRACK = 1e-2


@pytest.fixture(scope="module")
def mpc():
    """scripts/mpc.py imported as a module."""
    spec = importlib.util.spec_from_file_location("mpc_script", SCRIPT)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    sys.modules["mpc_script"] = module
    spec.loader.exec_module(module)
    return module


def test_short_loop_tracks(mpc):
    res = mpc.run(duration=0.1, rate=1000.0, replan=50.0, knots=5, iterations=1)
    assert res["tracking_error_max"] < TOL_TRACK
    assert res["knot_dt_s"] == pytest.approx(0.02)
    for key in ("replan_ms", "plant_step_us", "faster_than_real_time", "p99_below_period"):
        assert key in res


@pytest.mark.hostile
def test_bad_arguments_are_refused(mpc, capsys):
    with pytest.raises(SystemExit) as exc:
        mpc.main(["--replan", "2000"])
    assert exc.value.code == 2
    assert "--replan" in capsys.readouterr().err
