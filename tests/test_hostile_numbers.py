"""Bad numbers on the command line and in CSV columns (issue 23, item 7).

Every numeric option and CSV column is checked before any work: a typed error naming the
option (``--dt``, ``--grid``, ``--trajectory column t row 3`` ...), exit 2, one line on stderr,
nothing written. Each case gave exit 3 ("a bug"), ran for minutes, asked for gigabytes or
silently computed nonsense before. The commands run in this process on the type-A cylinder
arm (q1, qk2, q3) and, for a five-actuator grid, the mixed example arm.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
import yaml
from _budget import budget  # noqa: F401 - autouse fixture: 5 s and 500 MB per test

import hybrid_pin
from hybrid_pin import cli, designer, examples, workspace
from hybrid_pin.exceptions import HybridPinError, InputLimitError, SpecError
from hybrid_pin.reduction import ReducedDynamics

pytest.importorskip("matplotlib")

#: a valid pose of the cylinder arm [rad, m, rad] (inside every limit)
POSE = "0,0.1,0"


@pytest.fixture(scope="module")
def arms(tmp_path_factory) -> dict[str, Path]:
    """The cylinder arm (3 actuators) and the mixed arm (5) as YAML files, each loaded once
    here so that no test pays the first build."""
    folder = tmp_path_factory.mktemp("hostile_numbers")
    out = {}
    for name, desc in (("arm", examples.single_loop_arm("A", cylinder=True)),
                       ("mixed", examples.mixed_arm())):
        out[name] = folder / f"{name}.yaml"
        out[name].write_text(yaml.safe_dump(desc))
        hybrid_pin.load(out[name])
    return out


def run(argv: list[str], capsys) -> tuple[int, str]:
    """``hybrid-pin ARGV`` in this process: (exit status, stderr)."""
    try:
        code = cli.main(argv)
    except SystemExit as exc:  # an argparse error: not what these tests want
        code = 100 + int(exc.code or 0)
    return code, capsys.readouterr().err


def assert_refused(argv: list[str], capsys, *words: str) -> str:
    """Exit 2 with one typed line naming ``words``."""
    code, err = run(argv, capsys)
    lines = err.strip().splitlines()
    assert code == 2, (code, err)
    assert len(lines) == 1 and lines[0].startswith("hybrid-pin: error: "), err
    assert "Error:" in lines[0] and "Traceback" not in err, err
    for w in words:
        assert w in err, (w, err)
    return err


def write_csv(path: Path, header: str, rows: list[str]) -> Path:
    path.write_text("\n".join([header, *rows]) + "\n", encoding="utf-8")
    return path


# ---------------------------------------------------------------------------------------------
# simulate
# ---------------------------------------------------------------------------------------------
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
    "tau constant huge": (["--t-end", "0.01", "--u0", POSE, "--tau", "1e300,0,0"], ("--tau", "q1")),
}


@pytest.mark.parametrize("case", list(SIMULATE_CASES))
def test_simulate_refuses_bad_numbers(case, arms, tmp_path, capsys):
    extra, words = SIMULATE_CASES[case]
    argv = ["simulate", str(arms["arm"]), "--tau", "0,0,0", *extra, "--out",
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


@pytest.mark.parametrize("case", list(TAU_CSV_CASES))
def test_simulate_refuses_bad_tau_csv(case, arms, tmp_path, capsys):
    rows, words = TAU_CSV_CASES[case]
    tau = write_csv(tmp_path / "tau.csv", "t,q1,qk2,q3", rows)
    assert_refused(["simulate", str(arms["arm"]), "--tau", str(tau), "--t-end", "0.01",
                    "--u0", POSE, "--out", str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


def test_simulate_library_errors_are_typed():
    """The integrator's own checks raise SpecError (still ValueError), naming the argument."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(
        examples.single_loop_arm("A", cylinder=True)))
    rd, u, zero = ReducedDynamics(robot), np.array([0.0, 0.1, 0.0]), np.zeros(3)
    calls: dict[str, tuple[Callable[[], object], type, str]] = {
        "dt > t_end (0 steps past 1e12)": (lambda: rd.simulate(u, zero, zero, 0.01, 1e300),
                                           SpecError, "dt"),
        "t_end inf": (lambda: rd.simulate(u, zero, zero, np.inf, 1e-3), SpecError, "t_end"),
        "1e300 steps": (lambda: rd.simulate(u, zero, zero, 1.0, 1e-300), InputLimitError,
                        "steps"),
    }
    for name, (call, kind, word) in calls.items():
        with pytest.raises(kind, match=word):
            call()
        assert issubclass(kind, HybridPinError) and issubclass(kind, ValueError), name


# ---------------------------------------------------------------------------------------------
# dynamics: the time column and the values of a trajectory
# ---------------------------------------------------------------------------------------------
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


@pytest.mark.parametrize("case", list(TRAJECTORY_CASES))
def test_dynamics_refuses_bad_trajectory_numbers(case, arms, tmp_path, capsys):
    header, rows, words = TRAJECTORY_CASES[case]
    traj = write_csv(tmp_path / "traj.csv", header, rows)
    assert_refused(["dynamics", str(arms["arm"]), "--trajectory", str(traj), "--out",
                    str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


def test_differentiation_checks_its_times():
    """The library's differentiation (used by studies too) refuses the same times."""
    U = np.zeros((5, 3))
    for t in (np.arange(5) * 5e-324, np.array([0.0, 1.0, 1.0, 2.0, 3.0]),
              np.array([-1.7e308, -1e308, 0.0, 1e308, 1.7e308])):
        with pytest.raises(SpecError, match="column t"):
            designer.differentiate_samples(t, U)
    dU, ddU = designer.differentiate_samples(np.arange(5.0), np.arange(15.0).reshape(5, 3))
    assert np.allclose(dU, 3.0) and np.allclose(ddU, 0.0, atol=1e-9)


# ---------------------------------------------------------------------------------------------
# statics and dynamics loads, statics poses
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("command", "extra", "words"), [
    ("statics", ["--payload", "1e300"], ("--payload",)),
    ("statics", ["--tool-force", "0,1e300,0"], ("--tool-force fy",)),
    ("dynamics", ["--payload", "1e12"], ("--payload",)),
    ("dynamics", ["--tool-force=-1e300,0,0"], ("--tool-force fx",)),
])
def test_loads_are_bounded(command, extra, words, arms, tmp_path, capsys):
    traj = write_csv(tmp_path / "traj.csv", "t,q1,qk2,q3", [f"{k},0,0.1,0" for k in range(4)])
    inputs = ["--trajectory", str(traj)] if command == "dynamics" else ["--grid", "2"]
    assert_refused([command, str(arms["arm"]), *inputs, *extra, "--out", str(tmp_path / "out"),
                    "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


def test_statics_poses_are_bounded(arms, tmp_path, capsys):
    poses = write_csv(tmp_path / "poses.csv", "q1,qk2,q3", ["0,0.1,0", "0,0.1,-1e300"])
    assert_refused(["statics", str(arms["arm"]), "--poses", str(poses), "--out",
                    str(tmp_path / "out"), "-q"], capsys, "--poses row 2 column q3")
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# grids: workspace and statics, bounded by the number of points before anything is built
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("command", "arm", "grid"), [
    ("workspace", "arm", "100000"),          # the issue's: 1e15 points
    ("workspace", "arm", "200"),             # 8e6 points, 47.7 GiB asked
    ("workspace", "mixed", "40"),            # 1e8 points (the 1 GB, 24 s on 4 joints)
    ("workspace", "mixed", "11"),            # 161,051: just past the bound
    ("workspace", "mixed", str(10**4000)),   # a 4,001-digit grid: no huge int is built
    ("statics", "arm", "200"),
    ("statics", "mixed", "12"),
])
def test_grids_are_bounded(command, arm, grid, arms, tmp_path, capsys):
    assert_refused([command, str(arms[arm]), "--grid", grid, "--out", str(tmp_path / "out"),
                    "-q"], capsys, "--grid", f"{workspace.MAX_GRID_POINTS:,}")
    assert not (tmp_path / "out").exists()


def test_grid_bound_in_the_library(arms):
    """The bound counts the swept joints only: a fixed joint takes its axis out."""
    robot = hybrid_pin.load(arms["mixed"])
    with pytest.raises(InputLimitError, match="grid"):
        workspace.compute_sweep_ranges(robot, 11)
    assert len(workspace.compute_sweep_ranges(robot, 10)) == 5  # 10 ** 5: exactly the bound
    axes = workspace.compute_sweep_ranges(robot, 316, {"q1": 0.0, "q3": -1.0, "qd1": 0.0})
    assert sorted(len(v) for v in axes.values()) == [1, 1, 1, 316, 316]  # 99,856 points


@pytest.mark.parametrize(("fix", "words"), [
    ("q1=1e300", ("--fix q1",)),
    ("q1=10", ("--fix q1", "limits")),   # q1's limits are [-3.1, 3.1] rad
    ("qk2=-0.5", ("--fix qk2", "limits")),  # the stroke is [0, 0.25] m
    ("q1=0 --fix q1=1", ("--fix", "q1", "once")),
])
def test_fixed_values_are_bounded(fix, words, arms, tmp_path, capsys):
    fixes = [arg for f in fix.split(" --fix ") for arg in ("--fix", f)]
    assert_refused(["workspace", str(arms["arm"]), "--grid", "2", *fixes, "--out",
                    str(tmp_path / "out"), "-q"], capsys, *words)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------------------------------
# forging, bench, view
# ---------------------------------------------------------------------------------------------
@pytest.mark.parametrize(("argv", "words"), [
    (["forging", "all", "--samples", "1000000000"], ("--samples",)),
    (["bench", "--samples", "1000000000"], ("--samples",)),
    (["bench", "--repeats", "0"], ("--repeats",)),
    (["bench", "--per-state-calls", "-3"], ("--per-state-calls",)),
])
def test_counts_are_bounded(argv, words, tmp_path, capsys):
    out = tmp_path / "out"
    argv = [*argv, "--out", str(out)] if argv[0] == "forging" else [*argv, "--json", str(out)]
    assert_refused(argv, capsys, *words)
    assert not out.exists()


@pytest.mark.parametrize(("option", "value"), [("--pose", "1e300,0.1,0"),
                                               ("--camera", "0,-1e10,1")])
def test_view_numbers_are_bounded(option, value, arms, tmp_path, capsys):
    html = tmp_path / "scene.html"
    assert_refused(["view", str(arms["arm"]), f"{option}={value}", "--html", str(html)], capsys,
                   option)
    assert not html.exists()


def test_a_run_shorter_than_the_default_step_is_one_step(arms, tmp_path, capsys, monkeypatch):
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
    code, err = run(["simulate", str(arms["arm"]), "--tau", "0,0,0", "--t-end", "0.0005",
                     "--u0", POSE, "--out", str(tmp_path / "out"), "-q"], capsys)
    assert code == 2 and "stub: stopped" in err, err
    assert asked == [(0.0005, 0.0005)]
