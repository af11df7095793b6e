"""Tests of ``hybrid-pin dynamics`` (hybrid_pin.cli.dynamics) end to end.

Oracle: the command's τ_u on a cubic motion against the per-state inverse dynamics with u̇, ü
in closed form; bad trajectories and bad numbers are one typed line, exit 2, nothing written."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from _arms import requires
from _cli import PAYLOAD, TOOL, assert_refused, read_csv_rows, tau_per_state, write_csv

from hybrid_pin.cli import main

#: batch and per-state routes of the same inverse dynamics agree to round-off [N, N·m]
ROUTE_TOL = 1e-7
#: the local cubic fit differentiates a cubic motion exactly (ü to 2e-13): only the route
#: difference remains (measured 2.9e-10 N) [N, N·m]
CUBIC_DIFF_TOL = 1e-7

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
    head, got = read_csv_rows(out / "dynamics.csv")
    assert head[:13] == ["t [s]", "q1 [rad]", "qk2 [m]", "q3 [rad]", "d_q1 [rad/s]",
                         "d_qk2 [m/s]", "d_q3 [rad/s]", "dd_q1 [rad/s^2]", "dd_qk2 [m/s^2]",
                         "dd_q3 [rad/s^2]", "tau_q1 [N*m]", "tau_qk2 [N]", "tau_q3 [N*m]"]
    assert "pin cyl fx [N]" in head and "joint qk2 mz [N*m]" in head
    assert np.max(np.abs(got[:, 4:7] - dU)) < 1e-9 and np.max(np.abs(got[:, 7:10] - ddU)) < 1e-8
    want = np.array([tau_per_state(cylinder_arm, U[k], dU[k], ddU[k]) for k in range(len(t))])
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


# dynamics: the time column and the values of a trajectory
TRAJECTORY_CASES: dict[str, tuple[str, list[str], tuple[str, ...]]] = {
    # the examples
    "t near +-1.7e308": ("t,q1,qk2,q3", ["-1.7e308,0,0.1,0", "-1e308,0,0.1,0", "1e308,0,0.1,0",
                                         "1.7e308,0,0.1,0"], ("--trajectory column t", "row 1")),
    "steps of 5e-324": ("t,q1,qk2,q3", [f"{k * 5e-324!r},0,0.1,0" for k in range(5)],
                        ("--trajectory column t", "row 2")),
    # the rest
    "a step of 1e-10 of the span": ("t,q1,qk2,q3", ["0,0,0.1,0", "1e-6,0,0.1,0", "1,0,0.1,0",
                                                    "2,0,0.1,0", "1e4,0,0.1,0"],
                                    ("--trajectory column t", "row 2", "span")),
    "steps of 5e-324 with derivatives given": (
        "t,q1,qk2,q3,d_q1,d_qk2,d_q3,dd_q1,dd_qk2,dd_q3",
        [f"{k * 5e-324!r},0,0.1,0,0,0,0,0,0,0" for k in range(5)], ("--trajectory column t",)),
    "u 1e300": ("t,q1,qk2,q3", ["0,0,0.1,0", "1,1e300,0.1,0", "2,0,0.1,0", "3,0,0.1,0"],
                ("--trajectory row 2 column q1",)),
    "du 1e300": ("t,q1,qk2,q3,d_q1,d_qk2,d_q3,dd_q1,dd_qk2,dd_q3",
                 [f"{k},0,0.1,0,0,{'1e300' if k == 2 else '0'},0,0,0,0" for k in range(4)],
                 ("--trajectory row 3 column d_qk2",)),
}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize("case", list(TRAJECTORY_CASES))
def test_dynamics_refuses_bad_trajectory_numbers(case, arm_files, tmp_path, capsys):
    header, rows, words = TRAJECTORY_CASES[case]
    traj = write_csv(tmp_path / "traj.csv", header, rows)
    assert_refused(["dynamics", str(arm_files["arm"]), "--trajectory", str(traj), "--out",
                    str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


@requires("matplotlib")
def test_dynamics_reports_pressure_flow_and_power(tmp_path, capsys):
    """Issue 26: hydraulics.csv per sample: pressure τ / (π d²/4), flow = area × stroke rate of
    the trajectory given here, power τ·v (areas written out here; τ from dynamics.csv)."""
    import json
    import math

    import yaml
    from _cylinder_arm import described

    path = tmp_path / "two_cyl.yaml"
    path.write_text(yaml.safe_dump(described()))
    t = np.linspace(0.0, 1.0, 9)
    lift = 0.3 + 0.1 * np.sin(2 * np.pi * t)  # extends, then retracts [m]
    d_lift = 0.2 * np.pi * np.cos(2 * np.pi * t)
    fold = 0.2 - 0.05 * t
    U = np.column_stack([0.2 * t, lift, fold])
    dU = np.column_stack([np.full_like(t, 0.2), d_lift, np.full_like(t, -0.05)])
    ddU = np.column_stack([np.zeros_like(t), -0.4 * np.pi**2 * np.sin(2 * np.pi * t),
                           np.zeros_like(t)])
    traj = tmp_path / "traj.csv"
    names = ["q1", "lift_stroke", "fold_stroke"]
    _write(traj, ["t", *names, *(f"d_{n}" for n in names), *(f"dd_{n}" for n in names)],
           np.column_stack([t, U, dU, ddU]))
    out = tmp_path / "dyn"
    assert main(["dynamics", str(path), "--trajectory", str(traj), "--out", str(out), "-q"]) == 0
    summary = json.loads(capsys.readouterr().out)
    head, got = read_csv_rows(out / "dynamics.csv")
    tau = got[:, head.index("tau_lift_stroke [N]")], got[:, head.index("tau_fold_stroke [N]")]
    with open(out / "hydraulics.csv", newline="", encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(t)
    for name, f_all, v_all, bore, rod in (("lift", tau[0], dU[:, 1], 0.11, 0.07),
                                          ("fold", tau[1], dU[:, 2], 0.10, 0.06)):
        a_bore, a_ring = math.pi * bore**2 / 4, math.pi * (bore**2 - rod**2) / 4
        for row, f, v in zip(rows, f_all, v_all, strict=True):
            flow = (a_bore * v if v >= 0 else a_ring * -v) * 60e3  # [L/min]
            assert float(row[f"{name} flow [L/min]"]) == pytest.approx(flow, rel=1e-12)
            p = (f / a_bore if f >= 0 else -f / a_ring) / 1e5
            assert float(row[f"{name} pressure [bar]"]) == pytest.approx(p, rel=1e-12)
            assert float(row[f"{name} power [kW]"]) == pytest.approx(f * v / 1e3, rel=1e-12)
    peak = summary["hydraulics"]["lift"]
    assert peak["max_flow_lpm"] == pytest.approx(
        max(float(r["lift flow [L/min]"]) for r in rows), rel=1e-12)
    assert peak["relief_bar"] == 250.0 and not peak["exceeds_relief"]
