"""Tests of ``hybrid-pin load-chart`` (hybrid_pin.cli.load_chart) end to end."""

from __future__ import annotations

import csv
import json

import numpy as np
import pinocchio as pin
import pytest
from _arms import EXCAVATOR_YAML, requires, run_without
from _cli import assert_refused, run_cli
from _virtual_work import virtual_work_tau

from hybrid_pin import load_chart
from hybrid_pin.actuators import effort_bounds

#: virtual work against the chart's rnea route, read back from the CSV's reprs
VIRTUAL_WORK_RTOL = 1e-9
#: a moment balance of a few terms against the chart's sums
BALANCE_RTOL = 1e-12
FRONT_X = 1.2  # [m]
FOOTPRINT = f"--footprint=-1,-0.8;{FRONT_X},-0.8;{FRONT_X},0.8;-1,0.8"
CARRIER_MASS, CARRIER_X = 300.0, -0.4  # [kg], [m]
SAFETY = 1.3
#: a CLI run in a fresh interpreter (pinocchio import, one command) [s]; generous on 2 cores
SUBPROCESS_TIMEOUT = 60.0


@requires("matplotlib")
def test_chart_files_against_virtual_work_and_a_moment_balance(excavator, tmp_path, capsys):
    out = tmp_path / "chart"
    code, stdout, err = run_cli(
        ["load-chart", str(EXCAVATOR_YAML), "--radius", "1.7:2.6:3", "--height", "0.0:0.6:2",
         "--fix", "q4=0", FOOTPRINT, "--carrier-mass", str(CARRIER_MASS),
         f"--carrier-com={CARRIER_X},0,0.3", "--safety", str(SAFETY), "--out", str(out),
         "-q"], capsys)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["safety"] == SAFETY and summary["points"] == 6
    assert sorted(p.name for p in out.iterdir() if not p.name.startswith(".")) == \
        sorted(load_chart.OUTPUT_FILES)
    data = json.loads((out / "load_chart.json").read_text())
    assert data["units"]["capacity"] == "kg" and len(data["capacity_kg"]) == 2
    with open(out / "load_chart.csv", newline="", encoding="utf-8") as fh:
        header, *table = list(csv.reader(fh))
    assert header[4] == "governing"
    gov = [r[4] for r in table]
    rows = np.array([[float(v) for k, v in enumerate(r) if k != 4] for r in table])
    header = header[:4] + header[5:]
    u_cols = [header.index(f"{u} [{'m' if 'stroke' in u else 'rad'}]")
              for u in excavator.u_names]
    tau_cols = [i for i, h in enumerate(header) if h.startswith("tau_")]
    lower, upper = effort_bounds(excavator)
    kinds = set()
    for row, g in zip(rows, gov, strict=True):
        if row[2] != 1.0:
            continue
        s = excavator.assemble(row[u_cols])
        cap = row[3]
        tau = virtual_work_tau(excavator, s, cap)
        scale = np.maximum(np.abs(lower), np.abs(upper))
        assert np.allclose(row[tau_cols], tau, rtol=0, atol=VIRTUAL_WORK_RTOL * scale.max())
        assert np.all(tau <= upper * (1 + VIRTUAL_WORK_RTOL))
        assert np.all(tau >= lower * (1 + VIRTUAL_WORK_RTOL))
        if g.startswith("tipping:"):
            assert g == "tipping:c2-c3"
            data_ = excavator.model.createData()
            com = pin.centerOfMass(excavator.model, data_, s)
            tool_x = excavator.frame_position(s)[0]
            hand = -(data_.mass[0] * (com[0] - FRONT_X) + CARRIER_MASS * (CARRIER_X - FRONT_X)) \
                / (SAFETY * (tool_x - FRONT_X))
            assert cap == pytest.approx(hand, rel=BALANCE_RTOL)
        else:
            name, side = g.split(":")
            k = excavator.u_names.index(name)
            limit = upper[k] if side in ("push", "positive") else lower[k]
            assert abs(tau[k] - limit) <= VIRTUAL_WORK_RTOL * abs(limit)
        kinds.add(g.split(":")[0])
    assert "tipping" in kinds and len(kinds) >= 2, gov



@requires("matplotlib")
def test_an_outreach_inside_the_tools_lateral_offset_is_explained(tmp_path, capsys):
    """A tool 0.2 m beside the boom's plane (the tooth moved sideways): the 0.1 m column is
    unreachable and stdout and load_chart.json say why; the rest is reached."""
    import yaml

    data = yaml.safe_load(EXCAVATOR_YAML.read_text())
    data["end_effector"]["xyz"] = [0.45, 0.2, 0.0]
    arm = tmp_path / "side_tool.yaml"
    arm.write_text(yaml.safe_dump(data))
    out = tmp_path / "chart"
    code, stdout, err = run_cli(["load-chart", str(arm), "--radius", "0.1:2.2:2", "--height",
                                 "0.0:0.5:2", "--fix", "q4=0", "--out", str(out), "-q"], capsys)
    assert code == 0, err
    summary = json.loads(stdout)
    assert summary["reachable"] == 2 and summary["lateral_offset_m"] == pytest.approx([0.2] * 2)
    sentence = ("the tool point keeps a lateral offset of 0.2 m from the boom's plane through "
                "the slew axis (free: boom_stroke, stick_stroke; held: q4 = 0 rad, q1 = 0 "
                "rad): outreach below 0.2 m is unreachable")
    assert summary["unreachable"] == [{"points": 2, "reason": sentence}]
    written = json.loads((out / "load_chart.json").read_text())
    assert [row[0] for row in written["unreachable_reason"]] == [sentence, sentence]
    assert [row[1] for row in written["unreachable_reason"]] == [None, None]


#: the first joint's axis tilted by this [rad] towards x (rpy-free: the axis itself)
AXIS_TILT = 0.2


@requires("matplotlib")
@pytest.mark.parametrize("tilted", [False, True], ids=["vertical", "tilted"])
def test_a_slew_axis_off_the_vertical_is_said(tilted, tmp_path, capsys):
    """The excavator's first joint about (sin a, 0, cos a): stderr says the axis is a (in deg)
    from the vertical and how outreach and height are then measured; load_chart.json's summary
    and stdout carry the angle. A vertical axis: 0 and no note."""
    import yaml

    data = yaml.safe_load(EXCAVATOR_YAML.read_text())
    a = AXIS_TILT if tilted else 0.0
    data["main_links"][0]["joint"]["axis"] = [float(np.sin(a)), 0.0, float(np.cos(a))]
    arm = tmp_path / "arm.yaml"
    arm.write_text(yaml.safe_dump(data))
    code, stdout, err = run_cli(["load-chart", str(arm), "--radius", "1.5:2.0:2", "--height",
                                 "0.0:0.5:2", "--fix", "q4=0", "--out", str(tmp_path / "c"), "-q"],
                                capsys)
    assert code == 0, err
    assert json.loads(stdout)["slew_axis_tilt_deg"] == pytest.approx(np.degrees(a), abs=1e-9)
    note = f"the slew axis (joint 'q1') is {np.degrees(AXIS_TILT):.3g} deg from the vertical"
    assert (note in err) == tilted, err
    if tilted:
        assert "outreach is measured from the vertical through its point, height as world z" in err


@pytest.mark.hostile
@requires("matplotlib")
@pytest.mark.parametrize(("extra", "words"), [
    ([FOOTPRINT, "--carrier-com", "0,0,0"], ["--carrier-mass", "together"]),
    ([FOOTPRINT, "--carrier-mass", "10", "--carrier-com", "0,0,0", "--safety", "0.9"],
     ["--safety", "at least 1"]),
    ([FOOTPRINT, "--carrier-mass", "nan", "--carrier-com", "0,0,0"], ["--carrier-mass"]),
    (["--fix", "q4=0", "--safety", "nan"], ["--safety"]),
    (["--radius", "1:2:200", "--height", "0:1:200"], ["--radius/--height", "10,000"]),
    (["--fix", "q4=0", "--fix", "q4=0.1"], ["--fix", "each joint fixed once"]),
    (["--fix", "nope=0"], ["--fix", "nope", "'q4'"]),
    (["--fix", "q4=180"], ["--fix q4", "degrees?"]),  # as workspace --fix (one check)
    (["--fix", "q4=30mm"], ["--fix q4", "revolute"]),
    (["--footprint=0,0;1,0;1,1;0.9,0.1", "--carrier-mass", "1", "--carrier-com", "0,0,0"],
     ["--footprint", "convex"]),
])
def test_bad_options_are_refused_before_work(extra, words, tmp_path, capsys):
    out = tmp_path / "o"
    grid = [] if "--radius" in extra else ["--radius", "2:2.5:2", "--height", "0:0.5:2"]
    assert_refused(["load-chart", str(EXCAVATOR_YAML), *grid, *extra, "--out", str(out), "-q"],
                   capsys, *words)
    assert not out.exists()


@pytest.mark.hostile
@pytest.mark.parametrize("value", ["2:1:3", "1:2:1", "1:2", "a:b:c", "1:inf:3"])
def test_bad_ranges_are_argparse_errors(value, tmp_path, capsys):
    code, _, err = run_cli(["load-chart", str(EXCAVATOR_YAML), "--radius", value, "--out",
                            str(tmp_path / "o")], capsys)
    assert code == 2 and "START:STOP:N" in err


@pytest.mark.hostile
def test_without_matplotlib_the_extra_is_named(tmp_path):
    out = tmp_path / "o"
    argv = ["load-chart", str(EXCAVATOR_YAML), "--out", str(out)]
    proc = run_without(["matplotlib"], f"from hybrid_pin.cli import main\nsys.exit(main({argv!r}))",
                       cwd=tmp_path, timeout=SUBPROCESS_TIMEOUT)
    assert proc.returncode == 2, proc.stderr
    assert "MissingDependencyError" in proc.stderr and "hybrid_pin[plots]" in proc.stderr
    assert not out.exists()
