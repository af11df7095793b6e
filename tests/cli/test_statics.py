"""Tests of ``hybrid-pin statics`` (hybrid_pin.cli.statics) end to end.

Oracle: one pose's holding force against ``ReducedDynamics.inverse_dynamics`` at u̇ = ü = 0 with
the tool force built here as an ExternalLoad (the per-state route, not the batch one the
command uses); the effort limits; bad poses and loads refused."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest
import yaml
from _arms import ROOT, requires
from _cli import PAYLOAD, TOOL, assert_refused, read_csv_rows, tau_per_state, write_csv

from hybrid_pin import examples
from hybrid_pin.cli import main

#: batch and per-state routes of the same inverse dynamics agree to round-off [N, N·m]
ROUTE_TOL = 1e-7


def test_statics_grid_end_to_end(cylinder_arm, cylinder_arm_yaml, tmp_path, capsys):
    out = tmp_path / "st"
    assert main(["statics", str(cylinder_arm_yaml), "--grid", "3", "--tool-force",
                 ",".join(map(str, TOOL)), "--payload", str(PAYLOAD), "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    for name in ("statics.csv", "envelope.json", "reactions.csv", "statics.png"):
        assert (out / name).is_file()
    header, table = read_csv_rows(out / "statics.csv")
    assert header == ["pose [-]", "q1 [rad]", "qk2 [m]", "q3 [rad]", "x [m]", "y [m]",
                      "z [m]", "tau_q1 [N*m]", "tau_qk2 [N]", "tau_q3 [N*m]"]
    assert len(table) == 27
    k = 13
    u = table[k, 1:4]
    want = tau_per_state(cylinder_arm, u, np.zeros(3), np.zeros(3))
    assert np.max(np.abs(table[k, 7:10] - want)) < ROUTE_TOL
    import json

    env = json.loads((out / "envelope.json").read_text())["envelope"]
    assert env["qk2"]["max"] == pytest.approx(table[:, 8].max(), abs=1e-9)
    assert env["qk2"]["pull"] == pytest.approx(max(0.0, -table[:, 8].min()), abs=1e-9)
    rh, rt = read_csv_rows(out / "reactions.csv")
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
    _, table = read_csv_rows(out / "statics.csv")
    np.testing.assert_array_equal(table[:, 1:4], [[0.2, 0.1, 0.3], [-0.2, 0.15, 0.0]])
    want = tau_per_state(cylinder_arm, np.array([-0.2, 0.15, 0.0]), np.zeros(3), np.zeros(3))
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


@requires("matplotlib")
def test_statics_at_a_tool_target(tmp_path, capsys):
    """--tool X,Y,Z: one pose whose end effector E, by the paper's closed form (Eq. 37) at the
    state assembled from the u written, is the target."""
    from _arms import FORGING_YAML, paper_equations, paper_order

    import hybrid_pin

    robot = hybrid_pin.load(FORGING_YAML)
    target = np.array([0.5, 0.2, 1.0])
    out = tmp_path / "st"
    assert main(["statics", str(FORGING_YAML), "--tool", "0.5,0.2,1000mm", "--out", str(out),
                 "-q"]) == 0
    capsys.readouterr()
    _, table = read_csv_rows(out / "statics.csv")
    assert table.shape[0] == 1
    s = robot.assemble(table[0, 1:5])
    e = paper_equations().end_effector(paper_order(robot, s))
    assert np.linalg.norm(e - target) < 1e-9  # the paper's form vs our states (test_kinematics)


@requires("matplotlib")
def test_statics_at_a_pose_of_angles(tmp_path, capsys):
    """--pose with the boom angle in degrees: the boom stroke written is the hand triangle's
    (the excavator README's geometry: barrel pin [0.50, -0.30], boom foot [0.30, 0.25], lug
    [1.0, -0.22] on the boom, 0.80 m retracted); a pose with --grid is refused."""
    from _arms import EXCAVATOR_YAML

    out = tmp_path / "st"
    assert main(["statics", str(EXCAVATOR_YAML), "--pose", "q1=0,q2=25deg,stick_stroke=200mm,"
                 "q4=-30deg", "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    _, table = read_csv_rows(out / "statics.csv")
    c, s = np.cos(np.radians(25.0)), np.sin(np.radians(25.0))
    stroke = np.hypot(0.30 + c + 0.22 * s - 0.50, 0.25 + s - 0.22 * c + 0.30) - 0.80
    assert table.shape[0] == 1 and abs(table[0, 2] - stroke) < 1e-12
    assert table[0, 3] == 0.2 and table[0, 4] == pytest.approx(np.radians(-30.0), abs=1e-15)
    assert_refused(["statics", str(EXCAVATOR_YAML), "--grid", "2", "--pose", "q2=25deg",
                    "--out", str(tmp_path / "o"), "-q"], capsys, "--pose", "without --grid")


def test_statics_forging_grid(tmp_path, capsys):
    out = tmp_path / "forging"
    assert main(["statics", str(ROOT / "hybrid_pin" / "paper" / "forging.yaml"), "--grid", "3",
                 "--out", str(out), "-q"]) == 0
    capsys.readouterr()
    header, table = read_csv_rows(out / "statics.csv")
    assert [h for h in header if h.startswith("tau_")] == [
        "tau_q1 [N*m]", "tau_q12 [N]", "tau_q22 [N]", "tau_q4 [N*m]"]
    assert len(table) > 0 and np.all(np.isfinite(table))


def test_statics_reports_where_the_envelope_exceeds_an_effort_limit(tmp_path, capsys):
    """Issue 14 item 6: the description's effort limit (here 50 N on the cylinder) goes into the
    URDF, and statics flags the actuator whose holding-force envelope exceeds it; the oracle is
    the envelope's own largest |τ| against the limit read back from the written JSON."""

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


# statics and dynamics loads, statics poses
@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize(("command", "extra", "words"), [
    ("statics", ["--payload", "1e300"], ("--payload",)),
    ("statics", ["--tool-force", "0,1e300,0"], ("--tool-force fy",)),
    ("dynamics", ["--payload", "1e12"], ("--payload",)),
    ("dynamics", ["--tool-force=-1e300,0,0"], ("--tool-force fx",)),
])
def test_loads_are_bounded(command, extra, words, arm_files, tmp_path, capsys):
    traj = write_csv(tmp_path / "traj.csv", "t,q1,qk2,q3", [f"{k},0,0.1,0" for k in range(4)])
    inputs = ["--trajectory", str(traj)] if command == "dynamics" else ["--grid", "2"]
    assert_refused([command, str(arm_files["arm"]), *inputs, *extra, "--out", str(tmp_path / "out"),
                    "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_statics_poses_are_bounded(arm_files, tmp_path, capsys):
    poses = write_csv(tmp_path / "poses.csv", "q1,qk2,q3", ["0,0.1,0", "0,0.1,-1e300"])
    assert_refused(["statics", str(arm_files["arm"]), "--poses", str(poses), "--out",
                    str(tmp_path / "out"), "-q"], capsys, "--poses row 2 column q3")
    assert not (tmp_path / "out").exists()


def _two_cylinder_yaml(tmp_path):
    from _cylinder_arm import described

    path = tmp_path / "two_cyl.yaml"
    path.write_text(yaml.safe_dump(described()))
    return path


@requires("matplotlib")
def test_statics_reports_holding_pressures_and_the_pull_limit(tmp_path, capsys):
    """Issue 26: hydraulics.csv holds τ / (π d²/4) per pose (written out here, from the
    command's own statics.csv); a tool force chosen so that the lift cylinder pulls midway
    between its pull and push limits is flagged (a symmetric limit, the push, would pass it)."""
    import math

    from hybrid_pin import build_robot, spec_from_dict
    from hybrid_pin.reduction import ExternalLoad, ReducedDynamics

    path = _two_cylinder_yaml(tmp_path)
    robot = build_robot(spec_from_dict(yaml.safe_load(path.read_text())))
    u = np.array([0.3, 0.3, 0.2])
    push = 250e5 * math.pi * 0.11**2 / 4
    pull = 250e5 * math.pi * (0.11**2 - 0.07**2) / 4
    dyn = ReducedDynamics(robot)
    up = (0.0, 0.0, 1.0e4)  # [N], τ is affine in the tool force: scale it to τ_lift = −(pull+push)/2
    t0 = dyn.inverse_dynamics(u, np.zeros(3), np.zeros(3)).tau_u[1]
    t1 = dyn.inverse_dynamics(u, np.zeros(3), np.zeros(3), loads=[ExternalLoad(
        frame=robot.ee_name, force=up, reference="world")]).tau_u[1]
    scale = (-(pull + push) / 2 - t0) / (t1 - t0)
    poses = write_csv(tmp_path / "poses.csv", "q1,lift_stroke,fold_stroke",
                      ["0.3,0.3,0.2", "0.0,0.1,0.1"])
    out = tmp_path / "st"
    force = f"0,0,{float(scale * up[2])!r}"
    assert main(["statics", str(path), "--poses", str(poses), "--tool-force", force, "--out",
                 str(out), "-q"]) == 0
    cap = capsys.readouterr()
    _, table = read_csv_rows(out / "statics.csv")
    tau = table[:, -3:]
    assert tau[0, 1] == pytest.approx(-(pull + push) / 2, rel=1e-9)
    with open(out / "hydraulics.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    for i, row in enumerate(rows):
        for name, k, bore, rod in (("lift", 1, 0.11, 0.07), ("fold", 2, 0.10, 0.06)):
            f = tau[i, k]
            area = math.pi * bore**2 / 4 if f >= 0 else math.pi * (bore**2 - rod**2) / 4
            assert float(row[f"{name} pressure [bar]"]) == pytest.approx(abs(f) / area / 1e5,
                                                                       rel=1e-12)
            assert row[f"{name} chamber"] == ("bore" if f >= 0 else "rod")
    assert rows[0]["lift relief exceeded"] == "1"
    summary = json.loads(cap.out)
    lift = summary["envelope"]["lift_stroke"]
    assert lift["effort_bounds"] == [pytest.approx(-pull, rel=1e-12),
                                     pytest.approx(push, rel=1e-12)]
    assert lift["exceeds_effort_limit"] and abs(lift["min"]) < lift["effort_limit"]
    assert summary["hydraulics"]["lift"]["exceeds_relief"]
    assert summary["hydraulics"]["lift"]["chamber_at_max"] == "rod"
    assert "actuator lift_stroke" in cap.err and "(pull, push)" in cap.err
    assert "cylinder lift" in cap.err and "exceeds its relief 250 bar" in cap.err
