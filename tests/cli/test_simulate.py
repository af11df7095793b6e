"""Tests of ``hybrid-pin simulate`` (hybrid_pin.cli.simulate) end to end.

The columns, the first RK4 step against a hand RK4 step on ``ReducedDynamics.forward_dynamics``,
the energy balance from the CSV, CSV forces interpolated, the end stop (exit 2, partial CSV,
joint named); bad numbers and output folders refused with one typed line."""

from __future__ import annotations

import contextlib
import csv
import json
import math
import os
import re
import signal
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest
import yaml
from _arms import EXCAVATOR_YAML, FORGING_YAML, arm, requires
from _cli import assert_refused, run_cli_err, run_cli_typed, write_csv

import hybrid_pin
from hybrid_pin import cli, examples
from hybrid_pin._files import MANIFEST
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.statics import compute_holding_forces

#: a valid pose of the cylinder arm [rad, m, rad] (inside every limit)
POSE = "0,0.1,0"

# simulate
SIMULATE_CASES: dict[str, tuple[list[str], tuple[str, ...]]] = {
    # the examples
    "t_end 1e9 (1e12 steps)": (["--t-end", "1e9"], ("--t-end", "--dt", "steps")),
    "dt 1e-12": (["--t-end", "1", "--dt", "1e-12"], ("--dt",)),
    "dt 1e300 over 0.01 s": (["--t-end", "0.01", "--dt", "1e300"], ("--dt",)),
    "u0 of 2 values": (["--t-end", "0.01", "--u0", "0,0.1"], ("--u0", "3 values")),
    # the rest of the options
    "dt denormal": (["--t-end", "1", "--dt", "5e-324"], ("--dt",)),
    "t_end denormal": (["--t-end", "1e-310"], ("--t-end",)),
    "dt longer than t_end": (["--t-end", "0.01", "--dt", "0.02"], ("--dt", "--t-end")),
    "t_end 1e300": (["--t-end", "1e300", "--dt", "1e300"], ("--t-end",)),
    "steps just past the bound": (["--t-end", "1000.001", "--dt", "0.001"], ("--t-end", "--dt")),
    "du0 of 4 values": (["--t-end", "0.01", "--du0", "0,0,0,0"], ("--du0", "3 values")),
    "u0 huge": (["--t-end", "0.01", "--u0", "1e300,0.1,0"], ("--u0", "q1")),
    "du0 huge": (["--t-end", "0.01", "--u0", POSE, "--du0", "0,1e300,0"], ("--du0", "qk2")),
    "du0 a position unit": (["--t-end", "0.01", "--du0", "qk2=25mm"], ("--du0 qk2", "deg/s")),
    "du0 a unit of the other type": (["--t-end", "0.01", "--du0", "q1=25mm/s"], ("--du0 q1",)),
    "du0 a dependent joint": (["--t-end", "0.01", "--du0", "qk1=1"], ("--du0", "qk2")),
    "du0 twice": (["--t-end", "0.01", "--du0", "q1=1,q1=2"], ("--du0", "once")),
    "tau constant huge": (["--t-end", "0.01", "--u0", POSE, "--tau", "1e300,0,0"], ("--tau", "q1")),
    # loads and holds (issue 26, item 7)
    "payload huge": (["--t-end", "0.01", "--payload", "1e300"], ("--payload",)),
    "tool force huge": (["--t-end", "0.01", "--tool-force", "0,0,1e300"], ("--tool-force fz",)),
    "hold unknown joint": (["--t-end", "0.01", "--hold", "nope"], ("hold[nope]", "qk2")),
    "hold twice": (["--t-end", "0.01", "--hold", "qk2", "--hold", "qk2=1e6"],
                   ("--hold", "once")),
    "hold stiffness huge": (["--t-end", "0.01", "--hold", "qk2=1e300"], ("--hold qk2",)),
    "hold every joint": (["--t-end", "0.01", "--hold", "q1", "--hold", "qk2", "--hold", "q3"],
                         ("hold", "not locked")),
}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize("case", list(SIMULATE_CASES))
def test_simulate_refuses_bad_numbers(case, arm_files, tmp_path, capsys):
    extra, words = SIMULATE_CASES[case]
    argv = ["simulate", str(arm_files["arm"]), "--tau", "0,0,0", *extra, "--out",
            str(tmp_path / "out"), "-q"]
    if "--tau" in extra:  # the case's own --tau replaces the default (the last one wins)
        argv = argv[:2] + argv[4:]
    assert_refused(argv, capsys, *words)
    assert not (tmp_path / "out").exists()


TAU_CSV_CASES: dict[str, tuple[list[str], tuple[str, ...]]] = {
    "time step 5e-324": (["0,0,0,0", "5e-324,0,0,0", "1,0,0,0"], ("--tau column t", "row 2")),
    "time 1.7e308": (["0,0,0,0", "1,0,0,0", "1.7e308,0,0,0"], ("--tau column t", "row 3")),
    "times back": (["0,0,0,0", "1,0,0,0", "0.5,0,0,0", "2,0,0,0"], ("--tau column t", "row 3")),
    "force 1e300": (["0,0,0,0", "1,1e300,0,0"], ("--tau row 2 column q1",)),
}


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
@pytest.mark.parametrize("case", list(TAU_CSV_CASES))
def test_simulate_refuses_bad_tau_csv(case, arm_files, tmp_path, capsys):
    rows, words = TAU_CSV_CASES[case]
    tau = write_csv(tmp_path / "tau.csv", "t,q1,qk2,q3", rows)
    assert_refused(["simulate", str(arm_files["arm"]), "--tau", str(tau), "--t-end", "0.01",
                    "--u0", POSE, "--out", str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@requires("matplotlib")
def test_a_run_shorter_than_the_default_step_is_one_step(arm_files, tmp_path, capsys, monkeypatch):
    """The guard of the dt <= T rule: without ``--dt`` a run shorter than 1 ms is one step of T
    (the default step is min(1 ms, T)), not a refusal; the integrator is stubbed (it is what the
    command hands over that is tested, fast)."""
    asked: list[tuple[float, float]] = []

    class Stub:
        def __init__(self, robot):
            pass

        def simulate(self, u0, du0, tau, t_end, dt, **options):
            asked.append((t_end, dt))
            raise HybridPinError("stub: stopped before integrating")

    monkeypatch.setattr("hybrid_pin.cli.simulate.ReducedDynamics", Stub)
    code, err = run_cli_typed(["simulate", str(arm_files["arm"]), "--tau", "0,0,0", "--t-end", "0.0005",
                               "--u0", POSE, "--out", str(tmp_path / "out"), "-q"], capsys)
    assert code == 2 and "stub: stopped" in err, err
    assert asked == [(0.0005, 0.0005)]


@pytest.mark.parametrize("du0, expected", [
    ("q1=10deg/s,qk2=25mm/s", (10 * math.pi / 180, 0.025, 0.0)),  # by hand: π/18 rad/s, 25e-3 m/s
    ("0.5rad/s,0.03m/s,-90deg/s", (0.5, 0.03, -math.pi / 2)),
    ("0.5,0.03,-1", (0.5, 0.03, -1.0)),  # bare numbers: rad/s and m/s as before
])
def test_du0_takes_names_and_rate_units(arm_files, tmp_path, capsys, monkeypatch, du0, expected):
    """--du0 as --u0: JOINT=RATE items (the others at rest) or one per actuated joint, in
    rad/s, deg/s, m/s or mm/s; the command hands u̇ in SI to the integrator (stubbed)."""
    asked: list[np.ndarray] = []

    class Stub:
        def __init__(self, robot):
            pass

        def simulate(self, u0, du0, tau, t_end, dt, **options):
            asked.append(np.array(du0))
            raise HybridPinError("stub: stopped before integrating")

    monkeypatch.setattr("hybrid_pin.cli.simulate.ReducedDynamics", Stub)
    code, err = run_cli_typed(["simulate", str(arm_files["arm"]), "--tau", "0,0,0", "--t-end",
                               "0.01", "--u0", POSE, "--du0", du0, "--out",
                               str(tmp_path / "out"), "-q"], capsys)
    assert code == 2 and "stub: stopped" in err, err
    np.testing.assert_allclose(asked[0], expected, rtol=1e-15, atol=0)  # exact conversions


#: the hand RK4 step and the command's differ by the assembly tolerance of z only [rad, m]
STEP_TOL = 1e-9
#: |Δ(K + P − W)| over a 0.2 s run at dt = 1 ms: RK4 error, measured ~1e-11 J [J]
ENERGY_TOL = 1e-7
DT = 1e-3


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp("arm") / "arm_A_cylinder.yaml"
    path.write_text(yaml.safe_dump(examples.single_loop_arm("A", cylinder=True)))
    return path


def _read(path: Path) -> tuple[list[str], np.ndarray]:
    with path.open(newline="") as fh:
        rows = list(csv.reader(fh))
    return rows[0], np.array(rows[1:], dtype=float)


def _vec(v) -> str:
    return ",".join(repr(float(x)) for x in v)


def _holding(u0: np.ndarray) -> np.ndarray:
    zero = np.zeros(3)
    return ReducedDynamics(arm("A_cylinder")).inverse_dynamics(u0, zero, zero).tau_u


@requires("matplotlib")
def test_simulate_columns_first_step_and_energy(spec_file: Path, tmp_path: Path, capsys) -> None:
    robot = arm("A_cylinder")
    u0 = np.array([0.0, 0.12, 0.1])
    du0 = np.array([0.5, 0.05, -0.3])
    tau = _holding(u0) + np.array([1.0, 20.0, -0.5])  # near holding: stays inside the stroke
    out = tmp_path / "sim"
    code = cli.main(["simulate", str(spec_file), "--tau", _vec(tau),
                     "--t-end", "0.2", "--dt", repr(DT), "--u0", _vec(u0),
                     "--du0", _vec(du0), "--out", str(out), "-q"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["stopped_at_limit"] is None and summary["steps_recorded"] == 201
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == [
        "simulation.csv", "simulation.json", "simulation.png"]
    header, table = _read(out / "simulation.csv")
    assert header == ["t [s]", "q1 [rad]", "qk2 [m]", "q3 [rad]", "d_q1 [rad/s]",
                      "d_qk2 [m/s]", "d_q3 [rad/s]", "tau_q1 [N*m]", "tau_qk2 [N]",
                      "tau_q3 [N*m]", "kinetic [J]", "potential [J]", "work [J]",
                      "energy_balance [J]", "closure_residual [m or rad]", "sigma_min_Jz [-]"]
    col = {h.split(" ")[0]: table[:, k] for k, h in enumerate(header)}
    assert np.max(col["closure_residual"]) < 1e-10

    # the first step by hand: RK4 on (u, u̇) with ü = forward_dynamics at the assembled state
    rd = ReducedDynamics(robot)

    def f(x: np.ndarray) -> np.ndarray:
        s = robot.assemble(x[:3])
        return np.concatenate([x[3:], rd.forward_dynamics(s, robot.velocity(s, x[3:]), tau)])

    x = np.concatenate([u0, du0])
    k1 = f(x)
    k2 = f(x + DT / 2 * k1)
    k3 = f(x + DT / 2 * k2)
    k4 = f(x + DT * k3)
    x1 = x + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    row1 = np.concatenate([table[1, 1:4], table[1, 4:7]])
    np.testing.assert_allclose(row1, x1, rtol=0, atol=STEP_TOL)

    # energy balance from the CSV's own columns: W(t) − ΔE(t) ≈ 0, W = ∫ τ·u̇ dt by trapezoid
    energy = col["kinetic"] + col["potential"]
    power = np.einsum("ij,j->i", table[:, 4:7], tau)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * DT)])
    scale = max(1.0, float(np.abs(work).max()))
    assert np.abs(work - (energy - energy[0])).max() < 1e-5 * scale  # trapezoid error
    assert np.abs(col["energy_balance"] - col["energy_balance"][0]).max() < ENERGY_TOL
    np.testing.assert_allclose(col["tau_qk2"], tau[1], rtol=0, atol=0)


@requires("matplotlib")
def test_simulate_interpolates_a_force_csv(spec_file: Path, tmp_path: Path, capsys) -> None:
    u0 = np.array([0.0, 0.12, 0.1])
    hold = [float(v) for v in _holding(u0)]
    tau_csv = tmp_path / "tau.csv"
    tau_csv.write_text("t [s],q1 [N*m],qk2 [N],q3 [N*m]\n"
                       f"0,0,{hold[1]!r},{hold[2]!r}\n"
                       f"0.1,2,{hold[1] + 10!r},{hold[2]!r}\n")
    out = tmp_path / "sim"
    assert cli.main(["simulate", str(spec_file), "--tau", str(tau_csv), "--t-end", "0.1",
                     "--dt", "0.01", "--u0", _vec(u0), "--out", str(out),
                     "-q"]) == 0
    capsys.readouterr()
    header, table = _read(out / "simulation.csv")
    k = 5  # t = 0.05 s: half-way between the two rows
    assert table[k, 0] == pytest.approx(0.05)
    np.testing.assert_allclose(table[k, 7:10], [1.0, hold[1] + 5.0, hold[2]], rtol=1e-12)
    # a CSV that does not cover [0, T] is refused (no extrapolation)
    assert cli.main(["simulate", str(spec_file), "--tau", str(tau_csv), "--t-end", "0.2",
                     "--out", str(tmp_path / "sim2"), "-q"]) == 2
    assert "not extrapolated" in capsys.readouterr().err


@requires("matplotlib")
def test_simulate_replays_the_forces_of_a_dynamics_output(spec_file: Path, tmp_path: Path,
                                                          capsys) -> None:
    """``dynamics`` writes τ_u along a trajectory (tau_<joint> columns among ~20 others);
    ``simulate --tau`` reads that file as it is: at each of its sample times the forces the
    run used (simulation.csv's tau_ columns) are the file's, and the replay from the
    trajectory's first state follows the trajectory (the forces are exact at the samples and
    linear between them: measured 1.9e-7, bound 1e-5 m or rad over 0.1 s). A file with only
    some tau_ columns is read by the plain rule and its first unknown column named."""
    t = np.arange(11) * 0.01
    u = np.column_stack([0.2 * t, 0.12 + 0.05 * t, 0.1 + 0.0 * t])
    traj = tmp_path / "traj.csv"
    traj.write_text("t,q1,qk2,q3\n" + "".join(f"{a:.17g},{b:.17g},{c:.17g},{d:.17g}\n"
                                            for a, (b, c, d) in zip(t, u)))
    dyn = tmp_path / "dyn"
    assert cli.main(["dynamics", str(spec_file), "--trajectory", str(traj), "--out", str(dyn),
                     "-q"]) == 0
    header, table = _read(dyn / "dynamics.csv")
    cols = [header.index(h) for h in header if h.startswith("tau_")]
    du0 = table[0, [header.index(h) for h in header if h.startswith("d_")]]
    out = tmp_path / "sim"
    assert cli.main(["simulate", str(spec_file), "--tau", str(dyn / "dynamics.csv"), "--t-end",
                     "0.1", "--dt", "0.01", "--u0", _vec(u[0]), "--du0", _vec(du0), "--out",
                     str(out), "-q"]) == 0
    capsys.readouterr()
    sim_header, sim = _read(out / "simulation.csv")
    np.testing.assert_allclose(sim[:, [sim_header.index(h) for h in sim_header
                                       if h.startswith("tau_")]], table[:, cols], rtol=1e-12)
    assert np.max(np.abs(sim[:, 1:4] - u)) < 1e-5
    partial = tmp_path / "partial.csv"
    partial.write_text("t,tau_q1,qk2,q3\n0,0,0,0\n0.1,0,0,0\n")
    code, err = run_cli_err(["simulate", str(spec_file), "--tau", str(partial), "--t-end",
                             "0.1", "--out", str(tmp_path / "sim2"), "-q"], capsys)
    assert code == 2 and "MissingReferenceError" in err and "'tau_q1'" in err


@requires("matplotlib")
def test_constant_force_to_the_end_stop_names_the_joint(spec_file: Path, tmp_path: Path,
                                                        capsys) -> None:
    """A constant push extends the cylinder to its upper stop (0.25 m): exit 2 with the one-line
    JointLimitError naming qk2, and the CSV holds the run up to the step before."""
    u0 = np.array([0.0, 0.2, 0.0])
    tau = _holding(u0) + np.array([0.0, 2000.0, 0.0])
    out = tmp_path / "sim"
    code = cli.main(["simulate", str(spec_file), "--tau", _vec(tau),
                     "--t-end", "1", "--dt", "0.005", "--u0", _vec(u0),
                     "--out", str(out), "-q"])
    captured = capsys.readouterr()
    assert code == 2
    err = captured.err.strip()
    assert err.count("\n") == 0 and err.startswith("hybrid-pin: error: JointLimitError:")
    assert "'qk2'" in err and "above its upper limit" in err and "limits [0, 0.25]" in err
    summary = json.loads(captured.out)
    stop = summary["stopped_at_limit"]
    assert stop["joint"] == "qk2" and stop["value"] > 0.25 and stop["limits"] == [0.0, 0.25]
    _, table = _read(out / "simulation.csv")
    assert len(table) == stop["step"] and table[-1, 0] == pytest.approx(stop["time [s]"] - 0.005)
    assert np.all(table[:, 2] <= 0.25) and table[-1, 2] > u0[1]
    assert f"{stop['time [s]']:.6g} s" in err


@contextlib.contextmanager
def wall_guard(seconds: float = 60.0) -> Iterator[None]:
    """Fail instead of hanging when a read blocks (the bug these tests catch)."""

    def on_alarm(signum, frame):
        raise TimeoutError(f"blocked for more than {seconds} s")

    previous = signal.signal(signal.SIGALRM, on_alarm)
    signal.setitimer(signal.ITIMER_REAL, seconds)
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, previous)


@pytest.mark.hostile
@pytest.mark.parametrize("kind", ["nested", "fifo", "dev_zero_link"])
def test_a_hostile_manifest_does_not_break_out_commands(tmp_path, capsys, kind):
    """``DIR/.hybrid_pin_outputs.json`` nested 200,000 deep, a FIFO or /dev/zero: the command
    still runs (the manifest is ignored: nothing in the folder counts as ours) and a file of the
    user's under an output's name stays untouched."""
    out = tmp_path / "out"
    out.mkdir()
    manifest = out / MANIFEST
    if kind == "nested":
        manifest.write_text("[" * 200_000 + "]" * 200_000)
    elif kind == "fifo":
        os.mkfifo(manifest)
    else:
        manifest.symlink_to("/dev/zero")
    (out / "simulation.csv").write_text("t,mine\n0,1\n")
    argv = ["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004", "--dt",
            "0.002", "--out", str(out), "-q"]
    with wall_guard():
        code, err = run_cli_err(argv, capsys)
    assert code == 2 and "simulation.csv" in err and "not written by hybrid_pin" in err, err
    assert (out / "simulation.csv").read_text() == "t,mine\n0,1\n"
    (out / "simulation.csv").unlink()
    with wall_guard():
        code, err = run_cli_err(argv, capsys)
    if kind == "dev_zero_link":  # a symlink where the manifest goes: never written through
        assert code == 2 and MANIFEST in err and "symbolic link" in err, err
        assert manifest.is_symlink() and not (out / "simulation.csv").exists()
    else:
        assert code == 0, err


@pytest.mark.hostile
def test_a_symlinked_out_is_refused(tmp_path, capsys):
    real = tmp_path / "real"
    real.mkdir()
    link = tmp_path / "link"
    link.symlink_to(real, target_is_directory=True)
    code, err = run_cli_err(["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004",
                             "--dt", "0.002", "--out", str(link), "-q"], capsys)
    assert code == 2 and "symbolic link" in err, err
    assert list(real.iterdir()) == []


@pytest.mark.hostile
def test_out_may_hold_the_users_files(tmp_path, capsys):
    out = tmp_path / "out"
    out.mkdir()
    (out / "notes.txt").write_text("keep me\n")
    (out / "scripts").mkdir()
    (out / "scripts" / "plot.py").write_text("print(1)\n")
    code, err = run_cli_err(["simulate", str(FORGING_YAML), "--tau", "0,0,0,0", "--t-end", "0.004",
                             "--dt", "0.002", "--out", str(out), "-q"], capsys)
    assert code == 0, err
    assert (out / "notes.txt").read_text() == "keep me\n"
    assert (out / "scripts" / "plot.py").read_text() == "print(1)\n"
    assert (out / "simulation.csv").exists()


def test_simulate_reports_cylinder_pressure_and_flow(tmp_path: Path, capsys) -> None:
    """Issue 26: hydraulics.csv per recorded sample: pressure τ / (π d²/4) and flow = area ×
    stroke rate, with τ and u̇ from the command's own simulation.csv and the areas written out
    here; the summary's ``hydraulics`` holds the peaks."""
    import math

    from _cylinder_arm import described

    from hybrid_pin import build_robot, spec_from_dict

    path = tmp_path / "two_cyl.yaml"
    path.write_text(yaml.safe_dump(described()))
    robot = build_robot(spec_from_dict(described()))
    u0 = np.array([0.0, 0.3, 0.2])
    hold = ReducedDynamics(robot).inverse_dynamics(u0, np.zeros(3), np.zeros(3)).tau_u
    tau = hold + np.array([0.0, 3000.0, -2000.0])  # the lift extends, the fold retracts
    out = tmp_path / "sim"
    code = cli.main(["simulate", str(path), "--tau", ",".join(repr(float(v)) for v in tau),
                 "--t-end", "0.05", "--dt", "0.005", "--u0", "0.0,0.3,0.2", "--out", str(out),
                 "-q"])
    assert code == 0
    summary = json.loads(capsys.readouterr().out)
    with open(out / "simulation.csv", newline="", encoding="utf-8") as fh:
        sim = list(csv.DictReader(fh))
    with open(out / "hydraulics.csv", newline="", encoding="utf-8") as fh:
        hyd = list(csv.DictReader(fh))
    assert len(sim) == len(hyd) == 11
    for name, bore, rod in (("lift", 0.11, 0.07), ("fold", 0.10, 0.06)):
        a_bore, a_ring = math.pi * bore**2 / 4, math.pi * (bore**2 - rod**2) / 4
        for s_row, h_row in zip(sim[1:], hyd[1:], strict=True):
            f, v = float(s_row[f"tau_{name}_stroke [N]"]), float(s_row[f"d_{name}_stroke [m/s]"])
            p = (f / a_bore if f >= 0 else -f / a_ring) / 1e5
            q = (a_bore * v if v >= 0 else -a_ring * v) * 60e3
            assert float(h_row[f"{name} pressure [bar]"]) == pytest.approx(p, rel=1e-12)
            assert float(h_row[f"{name} flow [L/min]"]) == pytest.approx(q, rel=1e-12)
    assert float(sim[-1]["d_lift_stroke [m/s]"]) > 0 > float(sim[-1]["d_fold_stroke [m/s]"])
    assert hyd[-1]["lift filling"] == "bore" and hyd[-1]["fold filling"] == "rod"
    assert summary["hydraulics"]["lift"]["relief_bar"] == 250.0


# ------------------------------------------------- loads and held actuators (issue 26, item 7)
#: the mini excavator's drawn pose [rad, m, m, rad] (its limits' middles, bucket curled)
EXC_U0 = np.array([0.0, 0.3, 0.225, -0.9])
#: a locked valve's force vs the mixed solve on M̄ and b of n + 1 inverse dynamics: round-off
#: of O(1e4 N) forces through solves of condition ~1e3 (CSV values are reprs: exact)
HOLD_RTOL = 1e-8
#: a run started at rest under its exact holding forces: the equilibrium's round-off (~1e-12
#: of the forces) moves it by < 1e-12 over 0.05 s (measured 0); a missing 50 kg payload by cm
REST_TOL = 1e-9
PAYLOAD = 50.0  # [kg]


def _excavator_holding(payload: float | None = None) -> np.ndarray:
    robot = hybrid_pin.build_robot(hybrid_pin.load_spec(EXCAVATOR_YAML))
    return compute_holding_forces(robot, [EXC_U0], payload=payload).tau[0]


def _simulate_csv(tmp_path: Path, name: str, *options: str, t_end: str = "0.05"
                  ) -> tuple[dict[str, np.ndarray], dict]:
    out = tmp_path / name
    code = cli.main(["simulate", str(EXCAVATOR_YAML), "--u0", _vec(EXC_U0), "--t-end", t_end,
                     "--dt", "2e-3", *options, "--out", str(out), "-q"])
    assert code == 0
    header, table = _read(out / "simulation.csv")
    summary = json.loads((out / "simulation.json").read_text())
    return {h.split(" ")[0]: table[:, k] for k, h in enumerate(header)}, summary


@requires("matplotlib")
def test_simulate_payload_or_tool_force_at_the_statics_holding_force_stays_at_rest(
        tmp_path: Path, capsys) -> None:
    """τ = the statics holding force for a 50 kg payload at u0 (hybrid_pin.statics): the run
    with ``--payload 50`` stays at rest, and so does one with the payload's weight as a tool
    force (``--tool-force 0,0,-490.5``: at rest a point mass is its weight, by hand); without
    either the same forces lift the arm (the loads reached the simulator)."""
    tau = _excavator_holding(PAYLOAD)
    weight = f"0,0,{-PAYLOAD * 9.81!r}"
    joints = ("q1", "boom_stroke", "stick_stroke", "q4")
    for name, options in (("payload", ("--payload", repr(PAYLOAD))),
                          ("tool", ("--tool-force", weight))):
        col, summary = _simulate_csv(tmp_path, name, "--tau", _vec(tau), *options)
        moved = max(np.abs(col[j] - EXC_U0[k]).max() for k, j in enumerate(joints))
        assert moved < REST_TOL, (name, moved)
        assert summary["payload [kg]"] == (PAYLOAD if name == "payload" else None)
    col, _ = _simulate_csv(tmp_path, "none", "--tau", _vec(tau))
    assert max(np.abs(col[j] - EXC_U0[k]).max() for k, j in enumerate(joints)) > 1e-3
    capsys.readouterr()


@requires("matplotlib")
def test_simulate_hold_reports_the_locked_boom_force(tmp_path: Path, capsys) -> None:
    """``--hold boom_stroke`` with the bucket let go: the boom stroke column is constant to
    the last bit while the bucket swings, and the boom's tau column at every 5th row is the
    force the inverse dynamics needs to keep ü_boom = 0 under the others' input forces (M̄
    and b from n + 1 inverse dynamics at the CSV's own (u, u̇)); the input columns are as
    given."""
    tau = _excavator_holding()
    tau[3] = 0.0  # the bucket let go
    col, summary = _simulate_csv(tmp_path, "held", "--tau", _vec(tau), "--hold", "boom_stroke",
                                 t_end="0.1")
    assert summary["hold"] == {"boom_stroke": "locked valve"}
    assert np.all(col["boom_stroke"] == EXC_U0[1]) and np.all(col["d_boom_stroke"] == 0.0)
    assert np.ptp(col["q4"]) > 0.01
    for k, j in ((0, "q1"), (2, "stick_stroke"), (3, "q4")):
        assert np.all(col[f"tau_{j}"] == tau[k])
    robot = hybrid_pin.build_robot(hybrid_pin.load_spec(EXCAVATOR_YAML))
    dyn = ReducedDynamics(robot)
    names = robot.u_names
    free = [0, 2, 3]
    for row in range(0, len(col["t"]), 5):
        u = np.array([col[n][row] for n in names])
        du = np.array([col[f"d_{n}"][row] for n in names])
        b = dyn.inverse_dynamics(u, du, np.zeros(4)).tau_u
        m_bar = np.column_stack([dyn.inverse_dynamics(u, du, e).tau_u - b for e in np.eye(4)])
        ddu_f = np.linalg.solve(m_bar[np.ix_(free, free)], tau[free] - b[free])
        expected = m_bar[1, free] @ ddu_f + b[1]
        assert col["tau_boom_stroke"][row] == pytest.approx(expected, rel=HOLD_RTOL), row
    capsys.readouterr()


@pytest.mark.hostile
def test_simulate_hold_stiffness_must_be_positive(arm_files, tmp_path, capsys) -> None:
    code, err = run_cli_typed(["simulate", str(arm_files["arm"]), "--tau", "0,0,0", "--t-end",
                               "0.01", "--hold", "qk2=-5", "--out", str(tmp_path / "o")], capsys)
    assert code == 102 and "--hold" in err and "stiffness K > 0" in err, err


#: a boom angle given in degrees: the pose_to_u solve closes it to ~1e-12 rad
POSE_ANGLE_TOL = 1e-9
#: radians(degrees(x)) and mm / 1000 round off by an ulp or two
UNIT_TOL = 1e-15


@requires("matplotlib")
def test_simulate_u0_takes_units_and_joint_names(tmp_path: Path, capsys) -> None:
    """``--u0`` as ``--pose`` (issue 26, item 4): positional values with units, and
    JOINT=VALUE items, start the run at the same u as the SI numbers (300 mm = 0.3 m and
    -51.566 deg = -0.9 rad by hand); a boom angle q2 (a dependent joint) with the others left
    at the reference pose starts at a state whose q2 is that angle."""
    deg = math.degrees(EXC_U0[3])
    starts = {"positional": f"0deg,300mm,225mm,{deg!r}deg",
              "named": f"q4={deg!r}deg,stick_stroke=225mm,boom_stroke=300mm,q1=0"}
    for name, text in starts.items():
        out = tmp_path / name
        code = cli.main(["simulate", str(EXCAVATOR_YAML), "--u0", text, "--tau",
                         _vec(_excavator_holding()), "--t-end", "0.004", "--dt", "2e-3",
                         "--out", str(out), "-q"])
        assert code == 0
        header, table = _read(out / "simulation.csv")
        col = {h.split(" ")[0]: table[:, k] for k, h in enumerate(header)}
        got = [col[j][0] for j in ("q1", "boom_stroke", "stick_stroke", "q4")]
        np.testing.assert_allclose(got, [0.0, 0.300, 0.225, -0.9], rtol=UNIT_TOL, atol=UNIT_TOL)
    out = tmp_path / "boom_angle"
    code = cli.main(["simulate", str(EXCAVATOR_YAML), "--u0", "q2=30deg", "--tau",
                     "0,0,0,0", "--t-end", "0.002", "--dt", "2e-3", "--out", str(out), "-q"])
    assert code == 0
    header, table = _read(out / "simulation.csv")
    col = {h.split(" ")[0]: table[:, k] for k, h in enumerate(header)}
    robot = hybrid_pin.build_robot(hybrid_pin.load_spec(EXCAVATOR_YAML))
    u = np.array([col[j][0] for j in robot.u_names])
    s = robot.assemble(u)
    assert s[robot.z_idx[robot.z_names.index("q2")]] == pytest.approx(math.radians(30.0),
                                                                      abs=POSE_ANGLE_TOL)
    capsys.readouterr()


@pytest.mark.hostile
@requires("matplotlib")
@pytest.mark.parametrize(("u0", "words"), [
    ("0deg,300deg,225mm,0", ("--u0[boom_stroke]", "prismatic")),
    ("q1=0,nope=3", ("--u0 joint", "nope", "boom_stroke")),
    ("0,300 mm,225mm,0", ("--u0",)),
])
def test_simulate_u0_bad_units_are_named(u0, words, tmp_path, capsys):
    assert_refused(["simulate", str(EXCAVATOR_YAML), "--u0", u0, "--tau", "0,0,0,0",
                    "--t-end", "0.01", "--out", str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


# ------------------------------------------------- a cylinder's own oil column (issue 26, item 7)
CRANE_YAML = EXCAVATOR_YAML.parents[1] / "loader_crane" / "loader_crane.yaml"
#: K by hand vs the command's: the same five products in another order (round-off)
OIL_RTOL = 1e-12


def test_simulate_hold_oil_uses_the_cylinders_own_oil_columns(tmp_path: Path, capsys) -> None:
    """``--hold lift_stroke=oil:1.2e9`` on the crane: the summary's K is β (A_b²/V_b + A_r²/V_r)
    with V_b = A_b q0, V_r = A_r (1.10 − q0) and the areas of bore 110 / rod 70 mm written out
    here (the crane has no dead volumes); the run is the one of ``--hold lift_stroke=K`` with
    that number; at the end of the stroke (no oil in the bore) the oil hold is refused."""
    import math

    a_b, a_r = math.pi * 0.110**2 / 4, math.pi * (0.110**2 - 0.070**2) / 4
    q0, beta = 0.5, 1.2e9
    k_hand = beta * (a_b**2 / (a_b * q0) + a_r**2 / (a_r * (1.10 - q0)))
    u0 = "q_slew=0,lift_stroke=500mm,fold_stroke=300mm,q_tele=0.5m"
    runs = {}
    for name, hold in (("oil", "lift_stroke=oil:1.2e9"), ("k", f"lift_stroke={k_hand!r}")):
        out = tmp_path / name
        code = cli.main(["simulate", str(CRANE_YAML), "--u0", u0, "--tau", "0,0,0,0",
                         "--hold", hold, "--hold", "fold_stroke", "--hold", "q_tele",
                         "--t-end", "0.02", "--dt", "2e-3", "--out", str(out), "-q"])
        assert code == 0
        summary = json.loads((out / "simulation.json").read_text())
        runs[name] = (_read(out / "simulation.csv")[1], summary["hold"]["lift_stroke"])
    k_cmd = float(re.search(r"K = (\S+)", runs["oil"][1])[1])
    assert k_cmd == pytest.approx(k_hand, rel=1e-6)  # the summary prints 6 digits
    from hybrid_pin.hydraulics import oil_column_stiffness
    crane = hybrid_pin.load(CRANE_YAML)
    assert oil_column_stiffness(crane, "lift_stroke", q0, beta) == pytest.approx(k_hand,
                                                                                rel=OIL_RTOL)
    np.testing.assert_allclose(runs["oil"][0], runs["k"][0], rtol=1e-9, atol=1e-12)
    lift = [h.split(" ")[0] for h in _read(tmp_path / "oil" / "simulation.csv")[0]].index(
        "lift_stroke")
    assert np.ptp(runs["oil"][0][:, lift]) > 0  # the oil column gives: the boom sags
    code, err = run_cli_typed(["simulate", str(CRANE_YAML), "--u0",
                               "q_slew=0,lift_stroke=0mm,fold_stroke=300mm,q_tele=0.5m",
                               "--tau", "0,0,0,0", "--hold", "lift_stroke=oil", "--t-end",
                               "0.01", "--out", str(tmp_path / "end")], capsys)
    assert code == 2 and "dead_volume" in err and "lift_stroke" in err, err  # typed, one line
    code, err = run_cli_typed(["simulate", str(CRANE_YAML), "--tau", "0,0,0,0", "--hold",
                               "q_tele=oil", "--t-end", "0.01", "--out", str(tmp_path / "nc")],
                              capsys)
    assert code == 2 and "'lift_stroke'" in err and "'fold_stroke'" in err, err


@requires("matplotlib")
def test_a_loop_that_stops_closing_stops_the_run_with_what_was_simulated(tmp_path, capsys):
    """The excavator with its boom stroke declared [0.5, 1.5] m (its loop closes up to ~0.809 m:
    the closed form of ``check``): a constant push drives the stroke to that end. The command
    exits 2 with the loop's one-line error, the summary's ``stopped_by`` names the loop and the
    time, and the CSV holds the run up to the step before (before: no file was written)."""
    from _descriptions import excavator_with_boom_stroke

    spec = tmp_path / "wide.yaml"
    spec.write_text(yaml.safe_dump(excavator_with_boom_stroke(0.5, 1.5)))
    robot = hybrid_pin.load(spec)
    u0 = np.array([0.0, 0.75, 0.225, 0.0])
    tau = ReducedDynamics(robot).inverse_dynamics(u0, np.zeros(4), np.zeros(4)).tau_u
    tau[robot.u_names.index("boom_stroke")] += 1e5
    out = tmp_path / "sim"
    code = cli.main(["simulate", str(spec), "--tau", _vec(tau), "--t-end", "2", "--dt", "0.002",
                     "--u0", _vec(u0), "--hold", "q1", "--hold", "stick_stroke", "--hold", "q4",
                     "--out", str(out), "-q"])
    captured = capsys.readouterr()
    err = captured.err.strip()
    assert code == 2 and err.count("\n") == 0 and "LoopClosureError" in err and "boom_cyl" in err
    summary = json.loads(captured.out)
    stop = summary["stopped_by"]
    assert summary["stopped_at_limit"] is None
    assert stop["error"] == "LoopClosureError" and stop["loop"] == "boom_cyl"
    assert 0.0 < stop["time [s]"] < 2.0
    header, table = _read(out / "simulation.csv")
    k = header.index(next(h for h in header if h.startswith("boom_stroke")))
    assert len(table) == summary["steps_recorded"] >= 2 and table[-1, 0] < stop["time [s]"]
    assert 0.8 < table[-1, k] < 0.81 and np.all(np.diff(table[:, k]) > 0)
