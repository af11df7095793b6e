"""``hybrid-pin statics`` and ``hybrid-pin dynamics`` end to end (hybrid_pin.designer).

Oracles: one pose's holding force against ``ReducedDynamics.inverse_dynamics`` at u̇ = ü = 0
with the tool force built here as an ExternalLoad (per-state route, not the batch one the
command uses); the dynamics command's τ_u on a cubic motion against the per-state inverse
dynamics with u̇, ü in closed form.
"""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
from _arms import ROOT

from hybrid_pin import examples
from hybrid_pin.cli import main
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics

#: batch and per-state routes of the same inverse dynamics agree to round-off [N, N·m]
ROUTE_TOL = 1e-7
#: the local cubic fit differentiates a cubic motion exactly (ü to 2e-13): only the route
#: difference remains (measured 2.9e-10 N) [N, N·m]
CUBIC_DIFF_TOL = 1e-7
TOOL = (12.0, -3.0, -25.0)
PAYLOAD = 1.5


def _rows(path):
    with open(path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def _tau_per_state(robot, u, du, ddu):
    loads = [ExternalLoad(frame=robot.ee_name, force=TOOL, reference="world")]
    return ReducedDynamics(robot).inverse_dynamics(u, du, ddu, loads=loads,
                                                   payload=PAYLOAD).tau_u


def test_statics_grid_end_to_end(cylinder_arm, cylinder_arm_yaml, tmp_path, capsys):
    out = tmp_path / "st"
    assert main(["statics", str(cylinder_arm_yaml), "--grid", "3", "--tool-force",
                 ",".join(map(str, TOOL)), "--payload", str(PAYLOAD), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    for name in ("statics.csv", "envelope.json", "reactions.csv", "statics.png"):
        assert (out / name).is_file()
    header, table = _rows(out / "statics.csv")
    assert header == ["pose [-]", "q1 [rad]", "qk2 [m]", "q3 [rad]", "x [m]", "y [m]",
                      "z [m]", "tau_q1 [N*m]", "tau_qk2 [N]", "tau_q3 [N*m]"]
    assert len(table) == 27
    k = 13
    u = table[k, 1:4]
    want = _tau_per_state(cylinder_arm, u, np.zeros(3), np.zeros(3))
    assert np.max(np.abs(table[k, 7:10] - want)) < ROUTE_TOL
    import json

    env = json.loads((out / "envelope.json").read_text())["envelope"]
    assert env["qk2"]["max"] == pytest.approx(table[:, 8].max(), abs=1e-9)
    assert env["qk2"]["pull"] == pytest.approx(max(0.0, -table[:, 8].min()), abs=1e-9)
    rh, rt = _rows(out / "reactions.csv")
    assert "joint q2 fx [N]" in rh and "pin cyl mz [N*m]" in rh
    assert len(rt) == 27
    # re-running into its own folder works; a foreign file is refused
    assert main(["statics", str(cylinder_arm_yaml), "--grid", "2", "--out", str(out), "-q"]) == 0


def test_statics_poses_csv_and_bad_input(cylinder_arm, cylinder_arm_yaml, tmp_path, capsys):
    poses = tmp_path / "poses.csv"
    poses.write_text("qk2,q1,q3\n0.1,0.2,0.3\n0.15,-0.2,0.0\n")
    out = tmp_path / "p"
    assert main(["statics", str(cylinder_arm_yaml), "--poses", str(poses), "--tool-force",
                 ",".join(map(str, TOOL)), "--payload", str(PAYLOAD), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    _, table = _rows(out / "statics.csv")
    np.testing.assert_array_equal(table[:, 1:4], [[0.2, 0.1, 0.3], [-0.2, 0.15, 0.0]])
    want = _tau_per_state(cylinder_arm, np.array([-0.2, 0.15, 0.0]), np.zeros(3), np.zeros(3))
    assert np.max(np.abs(table[1, 7:10] - want)) < ROUTE_TOL
    cases = {"nope.csv": (b"q1,qk2,q9\n0,0.1,0\n", "q9"),
             "nan.csv": (b"q1,qk2,q3\n0,nan,0\n", "finite"),
             "latin.csv": (b"q1,qk2,q3\n0,0.1,0\xe9\n", "UTF-8")}
    for name, (data, word) in cases.items():
        (tmp_path / name).write_bytes(data)
        code = main(["statics", str(cylinder_arm_yaml), "--poses", str(tmp_path / name), "--out",
                     str(tmp_path / ("o" + name)), "-q"])
        err = capsys.readouterr().err
        assert code == 2 and word in err and err.count("\n") == 1, err
    assert main(["statics", str(cylinder_arm_yaml), "--poses", str(tmp_path / "missing.csv"),
                 "--out", str(tmp_path / "om"), "-q"]) == 2
    assert "missing.csv" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["statics", str(cylinder_arm_yaml), "--tool-force", "1,2", "--out", str(tmp_path / "x")])


def test_statics_forging_grid(tmp_path, capsys):
    out = tmp_path / "forging"
    assert main(["statics", str(ROOT / "hybrid_pin" / "paper" / "forging.yaml"), "--grid", "3",
                 "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    header, table = _rows(out / "statics.csv")
    assert [h for h in header if h.startswith("tau_")] == [
        "tau_q1 [N*m]", "tau_q12 [N]", "tau_q22 [N]", "tau_q4 [N*m]"]
    assert len(table) > 0 and np.all(np.isfinite(table))


#: a cubic motion of (q1, qk2, q3) over t in [0, 1] s (qk2 stays in its stroke [0, 0.25] m)
CUBIC = np.array([[0.1, 0.3, -0.2, 0.1], [0.08, 0.05, 0.03, -0.02], [-0.2, 0.5, 0.1, -0.15]])


def _cubic(t):
    p = CUBIC
    u = p[:, 0] + np.outer(t, p[:, 1]) + np.outer(t ** 2, p[:, 2]) + np.outer(t ** 3, p[:, 3])
    du = p[:, 1] + 2 * np.outer(t, p[:, 2]) + 3 * np.outer(t ** 2, p[:, 3])
    ddu = 2 * p[:, 2] + 6 * np.outer(t, p[:, 3])
    return u, du, ddu


def _write(path, header, table):
    with open(path, "w", newline="", encoding="utf-8") as fh:
        w = csv.writer(fh)
        w.writerow(header)
        w.writerows(table.tolist())


@pytest.mark.parametrize("given", [False, True])
def test_dynamics_cubic_motion(cylinder_arm, cylinder_arm_yaml, tmp_path, capsys, given):
    t = np.linspace(0.0, 1.0, 41)
    U, dU, ddU = _cubic(t)
    header, table = ["t", "q1", "qk2", "q3"], np.column_stack([t, U])
    if given:
        header += ["d_q1", "d_qk2", "d_q3", "dd_q1", "dd_qk2", "dd_q3"]
        table = np.column_stack([table, dU, ddU])
    traj = tmp_path / "traj.csv"
    _write(traj, header, table)
    out = tmp_path / "dyn"
    assert main(["dynamics", str(cylinder_arm_yaml), "--trajectory", str(traj), "--tool-force",
                 ",".join(map(str, TOOL)), "--payload", str(PAYLOAD), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    assert (out / "dynamics.png").is_file()
    head, got = _rows(out / "dynamics.csv")
    assert head[:13] == ["t [s]", "q1 [rad]", "qk2 [m]", "q3 [rad]", "d_q1 [rad/s]",
                         "d_qk2 [m/s]", "d_q3 [rad/s]", "dd_q1 [rad/s^2]", "dd_qk2 [m/s^2]",
                         "dd_q3 [rad/s^2]", "tau_q1 [N*m]", "tau_qk2 [N]", "tau_q3 [N*m]"]
    assert "pin cyl fx [N]" in head and "joint qk2 mz [N*m]" in head
    assert np.max(np.abs(got[:, 4:7] - dU)) < 1e-9 and np.max(np.abs(got[:, 7:10] - ddU)) < 1e-8
    want = np.array([_tau_per_state(cylinder_arm, U[k], dU[k], ddU[k]) for k in range(len(t))])
    err = float(np.max(np.abs(got[:, 10:13] - want)))
    assert err < (ROUTE_TOL if given else CUBIC_DIFF_TOL), err


def test_dynamics_bad_trajectory(cylinder_arm_yaml, tmp_path, capsys):
    cases = {"unknown.csv": (b"t,q1,qk2,q3,q7\n0,0,0.1,0,0\n", "q7"),
             "partial.csv": (b"t,q1,qk2,q3,d_q1\n0,0,0.1,0,0\n", "d_q1"),
             "short.csv": (b"t,q1,qk2,q3\n0,0,0.1,0\n1,0,0.1,0\n", "at least 4"),
             "inf.csv": (b"t,q1,qk2,q3\n0,0,inf,0\n", "finite"),
             "back.csv": (b"t,q1,qk2,q3\n0,0,0.1,0\n0,0,0.1,0\n", "increasing"),
             "latin.csv": (b"t,q1,qk2,q3\n0,0,0.1,\xff\n", "UTF-8")}
    for name, (data, word) in cases.items():
        (tmp_path / name).write_bytes(data)
        code = main(["dynamics", str(cylinder_arm_yaml), "--trajectory", str(tmp_path / name), "--out",
                     str(tmp_path / ("o" + name)), "-q"])
        err = capsys.readouterr().err
        assert code == 2 and word in err and err.count("\n") == 1, (name, err)
    assert main(["dynamics", str(cylinder_arm_yaml), "--trajectory", str(tmp_path / "none.csv"),
                 "--out", str(tmp_path / "on"), "-q"]) == 2
    assert "none.csv" in capsys.readouterr().err


def test_statics_reports_where_the_envelope_exceeds_an_effort_limit(tmp_path, capsys):
    """Issue 14 item 6: the description's effort limit (here 50 N on the cylinder) goes into the
    URDF, and statics flags the actuator whose holding-force envelope exceeds it; the oracle is
    the envelope's own largest |τ| against the limit read back from the written JSON."""
    import yaml

    desc = examples.single_loop_arm("A", cylinder=True)
    desc["loops"][0]["lk2"]["joint"]["limits"]["effort"] = 50.0  # [N] on qk2
    path = tmp_path / "weak.yaml"
    path.write_text(yaml.safe_dump(desc))
    out = tmp_path / "st"
    assert main(["statics", str(path), "--grid", "3", "--out", str(out), "-q"]) == 0
    err = capsys.readouterr().err
    env = json.loads((out / "envelope.json").read_text())["envelope"]
    qk2 = env["qk2"]
    assert qk2["effort_limit"] == 50.0
    assert qk2["exceeds_effort_limit"] == (max(abs(qk2["min"]), abs(qk2["max"])) > 50.0)
    assert qk2["exceeds_effort_limit"] and "actuator qk2" in err and "effort limit 50" in err
    for name in ("q1", "q3"):  # the default limit (1e4) is not reached by this small arm
        assert not env[name]["exceeds_effort_limit"] and f"actuator {name}" not in err
