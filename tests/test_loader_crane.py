"""The loader crane example (robots/examples/loader_crane): a description on ``cylinders:``.

Oracles: ``check`` passes on the description and on its committed URDF; the URDF loaded
without the YAML has the same cylinders and assembles to the same states; the boom angles from
the law of cosines on each cylinder triangle (pins and closed length + stroke written out here);
the committed load chart is what its README command writes (a regression of a committed
artefact), and one chart point by virtual work (tests/_virtual_work.py) with the fold
cylinder's push written out here (250 bar × π 0.100²/4); the pin study's file validates.
"""

from __future__ import annotations

import csv
import math

import numpy as np
import pytest
from _arms import ROOT, requires
from _cli import run_cli
from _virtual_work import virtual_work_tau

import hybrid_pin
from hybrid_pin import cylinders

FOLDER = ROOT / "robots" / "examples" / "loader_crane"
YAML, URDF = FOLDER / "loader_crane.yaml", FOLDER / "loader_crane.urdf"
#: assembly converges to 1e-12 on the closure; angles follow to round-off [rad]
ANGLE_TOL = 1e-9
STROKES = ((0.0, 0.0), (0.55, 0.325), (1.1, 0.65))


@pytest.fixture(scope="module")
def crane():
    return hybrid_pin.load(YAML)


def test_check_passes_on_the_description_and_its_urdf(capsys):
    for path in (YAML, URDF):
        code, out, _ = run_cli(["check", str(path)], capsys)
        assert code == 0 and "loop lift" in out and "loop fold" in out


def test_the_committed_urdf_is_the_description(crane):
    loaded = hybrid_pin.load(URDF)
    assert cylinders(loaded) == cylinders(crane)
    assert loaded.u_names == crane.u_names
    for lift, fold in STROKES:
        u = np.array([0.3, lift, fold, 0.7])
        assert np.max(np.abs(loaded.assemble(u) - crane.assemble(u))) < ANGLE_TOL


def _triangle_angle(pivot, base_pin, lever, length):
    """Joint angle [rad] of a link on a four-bar whose cylinder spans base_pin (in the base
    frame) to lever (in the link frame) at pin-to-pin ``length``: the angle at the pivot from
    the law of cosines, minus the pins' own angles (the branch with the lever turned up)."""
    d1 = math.hypot(base_pin[0] - pivot[0], base_pin[1] - pivot[1])
    d2 = math.hypot(*lever)
    alpha1 = math.atan2(base_pin[1] - pivot[1], base_pin[0] - pivot[0])
    beta = math.atan2(lever[1], lever[0])
    return alpha1 + math.acos((d1 * d1 + d2 * d2 - length * length) / (2 * d1 * d2)) - beta


def test_boom_angles_follow_the_cylinder_triangles(crane):
    iz = {n: crane.z_idx[k] for k, n in enumerate(crane.z_names)}
    for lift, fold in STROKES:
        s = crane.assemble(np.array([0.0, lift, fold, 0.0]))
        q_main = _triangle_angle((0.15, 2.0), (0.25, 0.2), (0.9, -0.25), 1.50 + lift)
        q_outer = _triangle_angle((2.5, 0.0), (1.0, -0.3), (0.35, -0.15), 1.18 + fold)
        assert s[iz["q_main"]] == pytest.approx(q_main, abs=ANGLE_TOL)
        assert s[iz["q_outer"]] == pytest.approx(q_outer, abs=ANGLE_TOL)
    # the commented ranges: main boom -15 .. +70 deg, outer boom -125 .. -7.6 deg
    lo = crane.assemble(np.zeros(4))
    hi = crane.assemble(np.array([0.0, 1.1, 0.65, 0.0]))
    assert math.degrees(lo[iz["q_main"]]) == pytest.approx(-15.1, abs=0.1)
    assert math.degrees(hi[iz["q_main"]]) == pytest.approx(70.25, abs=0.1)
    assert math.degrees(lo[iz["q_outer"]]) == pytest.approx(-125.2, abs=0.1)
    assert math.degrees(hi[iz["q_outer"]]) == pytest.approx(-7.6, abs=0.1)


# --- the committed load chart (load_chart/) ---------------------------------------------------
CHART_DIR = FOLDER / "load_chart"
#: the exact command of the crane README (run from the repository root)
CHART_COMMAND = (
    "hybrid-pin load-chart robots/examples/loader_crane/loader_crane.yaml --fix q_tele=1.5 "
    "--radius 1.0:6.5:12 --height=0.0:7.0:8 "
    '"--footprint=2.1,0;0.9,1.2;-0.9,1.2;-2.1,0;-0.9,-3.0;0.9,-3.0" '
    "--carrier-mass 7500 --carrier-com=0,-1.2,0.9 --out robots/examples/loader_crane/load_chart")
#: the code is deterministic: a rerun gives the committed numbers up to their repr round trip
REGRESSION_RTOL = 1e-9
#: virtual work against the chart's rnea route (forces ~1e5 N, round-off)
VIRTUAL_WORK_RTOL = 1e-9
#: the IK places the hook at the grid point to this [m]
TOOL_TOL = 1e-8
#: the fold cylinder's push at 250 bar, bore 100 mm [N]
FOLD_PUSH = 250e5 * math.pi * 0.100**2 / 4


def _read_chart(path):
    with open(path, newline="", encoding="utf-8") as fh:
        header, *rows = list(csv.reader(fh))
    return header, rows


def test_the_readme_holds_the_chart_command():
    text = " ".join((FOLDER / "README.md").read_text().replace("\\\n", " ").split())
    assert CHART_COMMAND in text


@requires("matplotlib")
def test_the_committed_load_chart_is_reproduced(tmp_path, capsys):
    argv = CHART_COMMAND.replace('"', "").split()[1:]
    argv[argv.index("--out") + 1] = str(tmp_path / "chart")
    argv[1] = str(YAML)
    code, _, err = run_cli([*argv, "-q"], capsys)
    assert code == 0, err
    header, rows = _read_chart(tmp_path / "chart" / "load_chart.csv")
    want_header, want = _read_chart(CHART_DIR / "load_chart.csv")
    assert header == want_header and len(rows) == len(want) == 96
    g = header.index("governing")
    for got, ref in zip(rows, want, strict=True):
        assert got[g] == ref[g]
        a = np.array([float(v) for k, v in enumerate(got) if k != g])
        b = np.array([float(v) for k, v in enumerate(ref) if k != g])
        np.testing.assert_allclose(a, b, rtol=REGRESSION_RTOL, atol=0.0, equal_nan=True)


def test_a_chart_point_by_virtual_work(crane):
    header, rows = _read_chart(CHART_DIR / "load_chart.csv")
    row = next(r for r in rows if float(r[0]) == 6.0 and float(r[1]) == 2.0)
    assert row[header.index("governing")] == "fold_stroke:push"
    u = np.array([float(row[header.index(f"{n} [{'rad' if n == 'q_slew' else 'm'}]")])
                  for n in crane.u_names])
    s = crane.assemble(u)
    np.testing.assert_allclose(crane.frame_position(s), [6.0, 0.0, 2.0], atol=TOOL_TOL)
    cap = float(row[header.index("capacity [kg]")])
    tau = virtual_work_tau(crane, s, cap)
    k = crane.u_names.index("fold_stroke")
    assert tau[k] == pytest.approx(FOLD_PUSH, rel=VIRTUAL_WORK_RTOL)  # at its push limit
    for j, n in enumerate(crane.u_names):
        assert tau[j] == pytest.approx(float(row[header.index(f"tau_{n} at capacity "
                                                              f"[{'N*m' if n == 'q_slew' else 'N'}]")]),
                                       rel=VIRTUAL_WORK_RTOL, abs=1e-6)


# --- the lift-pin study (studies/lift_pins.yaml) -----------------------------------------------
def test_the_pin_study_validates_and_its_closed_length_keeps_the_lowest_boom_angle():
    from hybrid_pin.study import build_candidate, candidates, load_study

    study = load_study(FOLDER / "studies" / "lift_pins.yaml")
    assert len(candidates(study)) == 30
    assert {"peak_pressure:lift", "min_transmission_deg:lift", "rated_capacity:5.0"} <= \
        set(study.metric_columns())
    for cand in candidates(study)[::7]:  # the derived closed length: retracted at -15.1 deg
        robot = build_candidate(study, cand)
        iz = {n: robot.z_idx[k] for k, n in enumerate(robot.z_names)}
        s = robot.assemble(np.zeros(4))
        assert math.degrees(s[iz["q_main"]]) == pytest.approx(-15.1, abs=0.1), cand.values
