"""``hybrid-pin optimize``: a tiny problem file runs end to end (CSV, JSON, PNG in the folder;
the CSV's knots closed and its τ_u within the force limits; the summary's numbers those of the
CSV), and bad input is one line naming the field."""

from __future__ import annotations

import json

import _closure_oracle as closure_oracle
import numpy as np
import pinocchio as pin
import pytest
import yaml
from _arms import FORGING_YAML, requires
from _cli import assert_one_line_error, read_csv_rows, run_cli, run_cli_typed

pytest.importorskip("crocoddyl")
pytest.importorskip("matplotlib")

from hybrid_pin.actuators import effort_bounds  # noqa: E402

TINY = {"robot": str(FORGING_YAML), "horizon": 0.2, "dt": 0.04, "integrator": "euler",
        "frame": "E", "start": {"u": [0.0, 0.15, 0.12, 0.0]},
        "goal": {"u": [0.05, 0.155, 0.125, 0.0]}, "solver": {"max_iterations": 50}}
#: the CSV's frame columns against forward kinematics of the state re-assembled from its own u
#: columns (written exactly, as repr): both assemblies close to 1e-12, on ~1 m levers [m]
TOL_FRAME = 1e-9
#: the package closes every assembly to 1e-12; the CSV's residual column says so per knot
TOL_CLOSURE = 1e-10


def test_optimize_writes_its_files(tmp_path, capsys, forging_robot):
    problem = tmp_path / "tiny.yaml"
    problem.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "out"
    code, stdout, _ = run_cli(["optimize", str(problem), "--out", str(out), "-q"], capsys)
    assert code == 0
    summary = json.loads((out / "optimization.json").read_text())
    assert summary == json.loads(stdout)
    assert summary["converged"] and summary["limits_respected"]
    header, rows = read_csv_rows(out / "optimization.csv")
    assert header[0] == "t [s]" and header[-1] == "closure_residual" and len(rows) == 6
    assert (out / "optimization.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # every knot of the CSV re-assembled independently closes, and matches the column
    U = rows[:, 1:5]
    for u, r in zip(U, rows[:, -1]):
        s = forging_robot.assemble(u)
        assert np.abs(closure_oracle.residual(forging_robot, s)).max() < TOL_CLOSURE
        assert r < TOL_CLOSURE
    lo, hi = effort_bounds(forging_robot)
    tau = rows[:, 9:13]
    assert (tau >= lo).all() and (tau <= hi).all()
    assert summary["max_closure_residual"] == pytest.approx(rows[:, -1].max(), rel=1e-12)
    # the frame's columns carry its name (they were "tip_x" for any frame) and its position at
    # each knot: Pinocchio's forward kinematics of the re-assembled state
    assert header[13:16] == ["E_x [m]", "E_y [m]", "E_z [m]"]
    fid = forging_robot.model.getFrameId("E")
    for u, p in zip(U, rows[:, 13:16]):
        data = forging_robot.model.createData()
        pin.framesForwardKinematics(forging_robot.model, data, forging_robot.assemble(u))
        assert np.abs(data.oMf[fid].translation - p).max() < TOL_FRAME
    assert np.allclose(U[-1], TINY["goal"]["u"], atol=1e-3)
    # a second run writes over its own files
    assert run_cli(["optimize", str(problem), "--out", str(out), "-q"], capsys)[0] == 0


@pytest.mark.hostile
def test_bad_problem_is_one_line_naming_the_field(tmp_path, capsys):
    problem = tmp_path / "bad.yaml"
    problem.write_text(yaml.safe_dump({**TINY, "integrator": "leapfrog"}))
    code, err = run_cli_typed(["optimize", str(problem), "--out", str(tmp_path / "o")], capsys)
    assert code == 2
    assert_one_line_error(err, "SpecError", "integrator", "rk4")


@pytest.mark.hostile
def test_mujoco_replay_of_a_loaded_problem_is_refused_before_solving(tmp_path, capsys):
    problem = tmp_path / "loaded.yaml"
    problem.write_text(yaml.safe_dump({**TINY, "payload": 10.0}))
    code, err = run_cli_typed(["optimize", str(problem), "--out", str(tmp_path / "o"),
                               "--mujoco"], capsys)
    assert code == 2
    assert_one_line_error(err, "SpecError", "--mujoco", "payload")
    assert not (tmp_path / "o" / "optimization.json").exists()


@pytest.mark.hostile
def test_a_foreign_file_is_not_overwritten(tmp_path, capsys):
    problem = tmp_path / "tiny.yaml"
    problem.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "out"
    out.mkdir()
    (out / "optimization.csv").write_text("my own notes\n")
    code, err = run_cli_typed(["optimize", str(problem), "--out", str(out)], capsys)
    assert code == 2 and "optimization.csv" in err
    assert (out / "optimization.csv").read_text() == "my own notes\n"


@pytest.mark.hostile
def test_a_failed_replay_is_reported_not_lost(tmp_path, capsys, monkeypatch):
    """An open-loop replay that leaves a loop's closable range (a coarse Euler solution
    replayed on RK4 can) must not lose the solution: the files are written, the summary names
    the error, the exit status is 1."""
    from hybrid_pin.exceptions import LoopClosureError
    from hybrid_pin.ocp import replay

    def leaves_the_range(sol):
        raise LoopClosureError("theta2", 5e-7, sol.U[-1])

    monkeypatch.setattr(replay, "replay_on_simulator", leaves_the_range)
    problem = tmp_path / "tiny.yaml"
    problem.write_text(yaml.safe_dump(TINY))
    out = tmp_path / "out"
    code, stdout, _ = run_cli(["optimize", str(problem), "--out", str(out), "-q"], capsys)
    assert code == 1
    summary = json.loads((out / "optimization.json").read_text())
    assert "theta2" in summary["replay"]["hybrid_pin simulate (RK4)"]["error"]
    assert (out / "optimization.csv").exists()


@requires("mujoco")
def test_mujoco_replay_in_the_summary(tmp_path, capsys):
    problem = tmp_path / "tiny.yaml"
    problem.write_text(yaml.safe_dump({**TINY, "integrator": "rk4"}))
    out = tmp_path / "out"
    code, stdout, _ = run_cli(["optimize", str(problem), "--out", str(out), "-q", "--mujoco"],
                              capsys)
    assert code == 0
    replay = json.loads(stdout)["replay"]
    # 0.2 s of RK4 knots at 40 ms replayed open-loop: both within a millimetre (issue 25)
    assert replay["MuJoCo"]["max_tip_error [m]"] < 1e-3
    assert replay["hybrid_pin simulate (RK4)"]["max_tip_error [m]"] < 1e-3
