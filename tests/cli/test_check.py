"""Tests of ``hybrid-pin check`` (hybrid_pin.cli.check).

What ``check`` tells a designer: the closable stroke range (closed form from the cylinder's
triangle), the reference pose and tool point (the planar arm's forward kinematics), the
branch of each loop and its source, the dead-centre margin (σ_min of a central-difference
∂f/∂z), the mobility of URDF+ files; its exit statuses and one-line errors."""

from __future__ import annotations

import math
import re

import numpy as np
import pytest
import yaml
from _arms import EXAMPLE_BUILDERS, EXCAVATOR_YAML, FORGING_URDF, FORGING_YAML, ROOT, joint_value
from _cli import assert_one_line_error, run_cli, run_cli_err
from _descriptions import (
    FOUR_BAR,
    GRBDA_LOOP,
    SIX_BAR,
    URDFPLUS_FILES,
    excavator_description,
    tilted_arm,
    urdfplus_path,
    with_hint,
)

import hybrid_pin
from hybrid_pin import cli, examples
from hybrid_pin.branch_hint import drawn_u
from hybrid_pin.cli import main
from hybrid_pin.cli import main as cli_main
from hybrid_pin.examples import single_loop_arm
from hybrid_pin.robot import build_robot
from hybrid_pin.spec import spec_from_dict

#: printed values carry 6 significant digits
PRINT_RTOL = 1e-5
#: σ_min of a loop block within ~1e-4 of a dead centre: κ·1e-4 with κ ~ 1 m (0.16 at the
#: forging robot's reference pose)
FORGING_DEAD_SIGMA = 1e-3
#: the dead centre is located to half the final bracket (DEAD_CENTRE_TOL / 2) plus the band
#: ~1e-5 rad where the solver refuses to close (SINGULAR_TOL); printed to 4 significant digits
DEAD_CENTRE_ATOL = 2e-4
#: pitch [rad] given to both ground pivots' joints of the parallelogram: it moves the change
#: point off q2 = 0 (the geometry, a parallelogram, is unchanged)
PITCH = -0.3
#: tool point from printed joint values: ≤ 5e-6 rad per angle times lever arms ≤ 1 m, 3 joints
POSE_ATOL = 2e-5

FD_STEP = 1e-6


def run(argv: list[str], capsys) -> tuple[int, str, str]:
    code = cli.main(argv)
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def write(tmp_path, arm: dict, name: str = "arm.yaml"):
    path = tmp_path / name
    path.write_text(yaml.safe_dump(arm), encoding="utf-8")
    return path


def cylinder_triangle() -> tuple[float, float, float]:
    """(d, r, offset) of single_loop_arm("A", cylinder=True) from its numbers: A = qk1's origin
    (-0.4, 0, H) on l1, B = q2's origin (0, 0, H); the pin M sits 0.3 m out on l2; the rod tip
    is 0.35 m from A at zero stroke (qk2's origin along the barrel, the tip at the rod origin)."""
    arm = examples.single_loop_arm("A", cylinder=True)
    lp = arm["loops"][0]
    a = np.array(lp["lk1"]["joint"]["origin"]["xyz"])
    b = np.array(arm["main_links"][1]["joint"]["origin"]["xyz"])
    r = float(np.linalg.norm(lp["closure"]["successor"]["xyz"]))
    offset = float(np.linalg.norm(lp["lk2"]["joint"]["origin"]["xyz"]))
    return float(np.linalg.norm(a - b)), r, offset


def printed_pose(out: str) -> dict[str, float]:
    return {m[0]: float(m[1]) for m in re.findall(r"^  (\w+) \[[uz]\] = (\S+) (?:rad|m)", out,
                                                  re.M)}


def test_check_prints_the_closable_stroke_range_and_warns_on_a_limit_beyond(tmp_path, capsys):
    """An upper stroke limit of 2.5 m where the triangle closes only up to d + r - offset: the
    range printed is the closed form, the limit is a WARNING and the exit status 1."""
    d, r, offset = cylinder_triangle()
    lo_c, hi_c = abs(d - r) - offset, d + r - offset
    arm = examples.single_loop_arm("A", cylinder=True)
    code, out, err = run(["check", str(write(tmp_path, arm))], capsys)
    assert code == 0, err
    m = re.search(r"loop cyl: qk2 closes for strokes \[(\S+), (\S+)\] m; declared limits "
                  r"\[0, 0.25\] m", out)
    assert m, out
    assert float(m[1]) == pytest.approx(lo_c, rel=PRINT_RTOL)
    assert float(m[2]) == pytest.approx(hi_c, rel=PRINT_RTOL)
    arm["loops"][0]["lk2"]["joint"]["limits"]["upper"] = 2.5
    code, out, err = run(["check", str(write(tmp_path, arm, "long.yaml"))], capsys)
    assert code == cli.EXIT_PROBLEM
    assert re.search(r"WARNING: loop cyl: upper limit of qk2 2.5 m exceeds the closable range",
                     err), err
    print(f"closable stroke range [{lo_c:.4f}, {hi_c:.4f}] m (closed form)")


def test_check_says_the_cut_points_were_brought_onto_one_plane(tmp_path, capsys):
    """The rod eye 0.12 m beside the lug along the pin (y): check names the loop and the
    offset, and still exits 0 (the same pin); the closable range is that of the coplanar
    arm, computed in closed form (the offset changes no in-plane length)."""
    arm = examples.single_loop_arm("A", cylinder=True)
    arm["loops"][0]["closure"]["successor"]["xyz"][1] += 0.12
    code, out, err = run(["check", str(write(tmp_path, arm))], capsys)
    assert code == 0, err
    m = re.search(r"loop cyl: the cut points lie (\S+) m apart along the pin; the successor's "
                  r"is taken on the predecessor's plane", out)
    assert m, out
    assert abs(float(m[1])) == pytest.approx(0.12, rel=PRINT_RTOL)
    d, r, offset = cylinder_triangle()
    assert f"qk2 closes for strokes [{abs(d - r) - offset:.6g}, {d + r - offset:.6g}] m" in out


def test_check_warns_of_a_dependent_joint_beyond_its_limits(tmp_path, capsys):
    """Arm A's q2 (dependent) given [1.3, 1.9] rad while the actuated ranges move it over
    ~1.1-2.1 rad: a WARNING names q2, the value and the pose, exit 1; the value is that of a
    cold assembly at the printed pose (evaluated here), outside [1.3, 1.9]. With q2's range
    left open, no such warning."""
    arm = examples.single_loop_arm("A", cylinder=True)
    code, out, err = run(["check", str(write(tmp_path, arm))], capsys)
    assert code == 0 and "dependent joint" not in err, err
    arm["main_links"][1]["joint"]["limits"] = {"lower": 1.3, "upper": 1.9}
    code, out, err = run(["check", str(write(tmp_path, arm, "narrow.yaml"))], capsys)
    assert code == cli.EXIT_PROBLEM
    m = re.search(r"WARNING: dependent joint q2 reaches (\S+) rad, outside its limits "
                  r"\[1.3, 1.9\] rad, at u = \[([^\]]+)\]", err)
    assert m, err
    robot = build_robot(spec_from_dict(arm))
    s = robot.assemble(np.array([float(v) for v in m[2].split(",")]))
    assert joint_value(robot, s, "q2") == pytest.approx(float(m[1]), abs=1e-5)
    assert not 1.3 <= float(m[1]) <= 1.9


def test_check_prints_the_reference_pose_and_the_tool_point(tmp_path, capsys):
    """Every joint with its unit, and the tool point = the planar arm's forward kinematics
    from the printed joint values and the link lengths (l2 0.6 m, l3 to the tool 0.4 m)."""
    code, out, _ = run(["check", str(write(tmp_path, examples.single_loop_arm("A", True)))],
                       capsys)
    assert code == 0
    pose = printed_pose(out)
    assert set(pose) == {"q1", "q2", "q3", "qk1", "qk2"}
    assert re.search(r"^  qk2 \[u\] = \S+ m$", out, re.M)
    assert re.search(r"^  q2 \[z\] = \S+ rad \(\S+ deg\)$", out, re.M)
    q1, q2, q3 = pose["q1"], pose["q2"], pose["q3"]
    x = 0.6 * math.cos(q2) + 0.4 * math.cos(q2 + q3)
    z = examples.H + 0.6 * math.sin(q2) + 0.4 * math.sin(q2 + q3)
    expected = np.array([math.cos(q1) * x, math.sin(q1) * x, z])
    m = re.search(r"tool point 'tool' in world \[m\]: \[(\S+), (\S+), (\S+)\]", out)
    assert m, out
    assert np.allclose([float(v) for v in m.groups()], expected, rtol=0.0, atol=POSE_ATOL)


def test_a_wrong_assembly_mode_that_closes_is_visible(tmp_path, capsys):
    """Both branches of the cylinder loop close at the reference stroke: the flipped mode is
    accepted (exit 0, as before) but the pose it assembled and its branch are printed, and the
    boom angle differs between the two (mirror images about the line A B)."""
    poses = {}
    for mode in (1, -1):
        arm = examples.single_loop_arm("A", cylinder=True)
        arm["loops"][0]["assembly_mode"] = mode
        code, out, _ = run(["check", str(write(tmp_path, arm, f"m{mode}.yaml"))], capsys)
        assert code == 0
        assert f"loop cyl: branch (assembly mode) declared {mode:+d}, measured {mode:+d}" in out
        poses[mode] = printed_pose(out)
    assert abs(poses[1]["q2"] - poses[-1]["q2"]) > 0.1
    print(f"boom q2 in the two branches: {poses[1]['q2']:.4f}, {poses[-1]['q2']:.4f} rad")


def test_check_prints_the_dead_centre_margin(tmp_path, capsys):
    """σ_min(J_z) at the printed pose = σ_min of the central-difference ∂f/∂z there."""
    code, out, _ = run(["check", str(write(tmp_path, examples.single_loop_arm("A", True)))],
                       capsys)
    assert code == 0
    m = re.search(r"dead-centre margin sigma_min\(J_z\) = (\S+) \(per loop: cyl (\S+)\)", out)
    assert m, out
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(examples.single_loop_arm("A", True)))
    pose = printed_pose(out)
    u = np.array([pose[n] for n in robot.u_names])
    s = robot.assemble(u)
    jz = np.empty((robot.n_constraints, len(robot.z_idx)))
    for k, iq in enumerate(robot.z_idx):
        e = np.zeros(robot.nq)
        e[iq] = FD_STEP
        jz[:, k] = (robot.residual(s + e) - robot.residual(s - e)) / (2 * FD_STEP)
    sigma = np.linalg.svd(jz, compute_uv=False)[-1]
    assert float(m[1]) == pytest.approx(sigma, rel=1e-3)  # printed to 4 digits
    assert float(m[2]) == pytest.approx(sigma, rel=1e-3)  # one loop: its block is J_z


def test_closable_range_is_not_claimed_for_pivots_on_different_bodies(tmp_path, capsys):
    """The coupled bipod's cylinders run from the turntable to the forearm: the triangle rule
    does not hold there, so no range (and no warning) is printed for them."""
    code, out, err = run(["check", str(write(tmp_path, examples.coupled_arm()))], capsys)
    assert "loop lift: closable range not computed" in out
    assert "closable range [" not in err, err
    # its declared strokes [0, 0.7] m do reach poses where a loop leaves its declared mode
    # (the only warnings; located in tests/assembly/test_dead_centres.py)
    assert all("leaves its declared assembly mode" in w for w in err.splitlines()
               if "WARNING" in w), err


def test_check_of_an_axis_typo_is_a_one_line_error(tmp_path, capsys):
    code, _, err = run(["check", str(write(tmp_path, tilted_arm([0.0, 0.0, 1.0])))], capsys)
    assert code == cli.EXIT_BAD_INPUT
    assert err.count("\n") == 1 and "LoopGeometryError" in err and "lk1.joint.axis" in err


def test_check_names_the_hint(tmp_path, capsys):
    data = excavator_description()
    signed = build_robot(spec_from_dict(data))
    u = drawn_u(signed, signed.spec.loops[0])
    q = joint_value(signed, signed.assemble(u), "q2")
    path = tmp_path / "hinted.yaml"
    path.write_text(yaml.safe_dump(with_hint(data, "boom_cyl",
                                             {"joint": "q2", "value": round(q, 2)})))
    cli.main(["check", str(path)])
    out = capsys.readouterr().out
    line = next(ln for ln in out.splitlines() if ln.startswith("loop boom_cyl: branch"))
    assert "from assembly_hint: q2 drawn ~" in line and f"{round(q, 2):.6g}" in line
    assert f"assembled {q:.6g}" in line and "declared -1" in line
    other = next(ln for ln in out.splitlines() if ln.startswith("loop stick_cyl: branch"))
    assert "from the sign assembly_mode" in other


def test_check_passes(capsys):
    assert main(["check", str(EXCAVATOR_YAML)]) == 0
    out = capsys.readouterr().out
    assert "mobility = nq - rank(J) = 8 - 4 = 4" in out
    assert "WARNING" not in out
    assert "boom_stroke closes for strokes" in out and "stick_stroke closes for strokes" in out


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_check_exits_1_when_no_reference_configuration_closes(tmp_path, capsys):
    """Arm B's parallelogram with its input limited to the dead centre q2 = 0."""
    arm = single_loop_arm("B")
    arm["main_links"][1]["joint"]["limits"] = {"lower": -1e-13, "upper": 1e-13}
    path = tmp_path / "dead_centre.yaml"
    path.write_text(yaml.safe_dump(arm), encoding="utf-8")
    code, _, err = run_cli(["check", str(path)], capsys)
    assert code == 1
    assert "WARNING: no reference u in the joint limits closed every loop" in err


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_check_of_the_forging_robot_names_its_dead_centre(capsys):
    """The forging description: mobility 4, every stroke limit inside its closable range
    (q22's limit was 0.35 m, beyond theta2's dead centre at 0.30 m, until issue 14's check
    reported it). Its only warnings: loop theta4 passes a dead centre in the corner of small
    strokes (q12 = 0 and q22 ≈ 0.04 m, q22 = 0 and q12 ≈ 0.07 m: between the sampled poses);
    at each printed pose the smallest singular value of theta4's own J_z block, computed here,
    is FORGING_DEAD_SIGMA or less (0.16 at the reference pose)."""
    code, out, err = run_cli(["check", str(FORGING_URDF)], capsys)
    assert code == 1 and "mobility = nq - rank(J) = 12 - 8 = 4" in out
    warnings = [w for w in err.splitlines() if w.strip()]
    poses = [re.search(r"WARNING: loop theta4 reaches a dead centre at q(12|22) ≈ \S+ m inside "
                       r"the actuated range \[0, 0.(35|29)\] \(sigma_min -> 0, \S+ within 1e-4 of "
                       r"it, at u = \[([^\]]+)\]", w) for w in warnings]
    assert warnings and all(poses), err
    robot = hybrid_pin.load(FORGING_URDF)
    lp = next(lp for lp in robot.loops if lp.name == "theta4")
    cols = [list(robot.z_idx).index(q) for q in lp.own_z]
    for m in poses:
        s = robot.assemble(np.array([float(v) for v in m[3].split(",")]))
        jz = robot.split_jacobian(s)[1]
        assert np.linalg.svd(jz[lp.row_slice][:, cols], compute_uv=False)[-1] <= FORGING_DEAD_SIGMA


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_unreadable_inputs_are_one_line_errors(tmp_path, capsys):
    bad = tmp_path / "latin1.yaml"
    bad.write_bytes(FORGING_YAML.read_bytes().replace(b"name: forging", b"name: forg\xe9", 1))
    cases = [["check", str(tmp_path / "missing.yaml")], ["check", str(tmp_path)],
             ["check", str(bad)], ["generate", str(bad), "-o", str(tmp_path / "x.urdf")]]
    for argv in cases:
        code, _, err = run_cli(argv, capsys)
        assert code == 2, (argv, err)
        assert_one_line_error(err, "hybrid-pin")
    assert not (tmp_path / "x.urdf").exists()


EXIT_BAD_INPUT = 2


@pytest.mark.hostile
def test_cut_frames_round_trip_through_check(tmp_path, capsys):
    """A description's generate --cut-frames output passes its own check (exit 0)."""
    spec = hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS["A"]())
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "cut.urdf", cut_frames=True)
    status, err = run_cli_err(["check", str(urdf)], capsys)
    assert status == 0, err


@pytest.mark.hostile
@pytest.mark.parametrize("path", [FOUR_BAR, SIX_BAR], ids=["four_bar", "six_bar"])
def test_cli_assembly_mode_option(path, tmp_path, capsys):
    """check without a branch exits 2 naming --assembly-mode; with it, check passes and
    export-mjcf writes the model; a malformed option is exit 2."""
    status, err = run_cli_err(["check", str(path)], capsys)
    assert status == EXIT_BAD_INPUT and f"--assembly-mode {GRBDA_LOOP}=1" in err, err
    status, err = run_cli_err(["check", str(path), "--assembly-mode", f"{GRBDA_LOOP}=-1"], capsys)
    assert status == 0, err
    out = tmp_path / "m.xml"
    status, err = run_cli_err(["export-mjcf", str(path), "-o", str(out), "--no-check",
                               "--assembly-mode", f"{GRBDA_LOOP}=+1"], capsys)
    assert status == 0 and out.exists(), err
    for bad in (f"{GRBDA_LOOP}=2", GRBDA_LOOP, "nope=1"):
        status, err = run_cli_err(["check", str(path), "--assembly-mode", bad], capsys)
        assert status == EXIT_BAD_INPUT, (bad, err)
    status, err = run_cli_err(["check", str(path), "--assembly-mode", f"{GRBDA_LOOP}=1",
                               "--assembly-mode", f"{GRBDA_LOOP}=-1"], capsys)
    assert status == EXIT_BAD_INPUT and "twice" in err


@pytest.mark.parametrize("name", URDFPLUS_FILES)
def test_plain_urdfplus_check_reports_the_right_mobility(name, capsys):
    """``hybrid-pin check`` assembles it and finds mobility 1 = the one actuated joint."""
    assert cli_main(["check", str(urdfplus_path(name))]) == 0
    out = capsys.readouterr().out
    assert re.search(r"mobility = nq - rank\(J\) = \d+ - \d+ = 1 at an assembled", out), out


#: the mini excavator's boom cylinder by hand (its YAML): barrel pivot A = (0.5, 0, -0.3) and
#: boom foot B = (0.3, 0, 0.25) on the turntable, pin M = (1.0, 0, -0.22) on the boom, the rod
#: eye 0.80 m from A at zero stroke
EXC_A, EXC_B, EXC_M, EXC_L0 = (0.5, -0.3), (0.3, 0.25), (1.0, -0.22), 0.80


def _reversed_boom_rod(data: dict, lower: float, upper: float) -> dict:
    """The excavator with its boom rod axis pointing back ([-1, 0, 0]): strokes shorten it."""
    joint = data["loops"][0]["lk2"]["joint"]
    joint["axis"] = [-1.0, 0.0, 0.0]
    joint["limits"].update(lower=lower, upper=upper)
    return data


def test_check_of_a_reversed_rod_axis_prints_its_range_and_warns(tmp_path, capsys):
    """Issue 26, item 6: with the boom rod axis [-1, 0, 0] and limits [0, 0.6] m the loop
    closes for q in L0 - [d + r, |d - r|] (the triangle by hand); `check` printed that range
    with its sign flipped and passed. Now it prints the hand range, which the assembly confirms
    (1 cm inside the upper end closes, 1 mm beyond it is refused), and warns: exit 1."""
    d = math.dist(EXC_A, EXC_B)
    r = math.hypot(*EXC_M)
    lo_c, hi_c = EXC_L0 - (d + r), EXC_L0 - abs(d - r)
    data = _reversed_boom_rod(excavator_description(), 0.0, 0.6)
    code, out, err = run(["check", str(write(tmp_path, data))], capsys)
    m = re.search(r"loop boom_cyl: boom_stroke closes for strokes \[(\S+), (\S+)\] m; declared "
                  r"limits \[0, 0.6\] m", out)
    assert m, out
    assert float(m[1]) == pytest.approx(lo_c, rel=PRINT_RTOL)
    assert float(m[2]) == pytest.approx(hi_c, rel=PRINT_RTOL)
    assert code == cli.EXIT_PROBLEM
    assert re.search(r"WARNING: loop boom_cyl: upper limit of boom_stroke 0.6 m exceeds the "
                     r"closable range", err), err
    robot = build_robot(spec_from_dict(data))
    k = list(robot.u_names).index("boom_stroke")
    u = drawn_u(robot, robot.spec.loops[0])
    u[k] = hi_c - 0.01
    robot.assemble(u)
    u[k] = hi_c + 1e-3
    with pytest.raises(hybrid_pin.LoopClosureError, match="loop 'boom_cyl'"):
        robot.assemble(u)


def test_check_of_a_reversed_rod_axis_within_its_range_passes(tmp_path, capsys):
    """The same cylinder drawn the other way round (limits [-0.6, 0] m, the lengths of the
    original [0, 0.6] m): inside its range, no warning (today's code warned here)."""
    data = _reversed_boom_rod(excavator_description(), -0.6, 0.0)
    code, out, err = run(["check", str(write(tmp_path, data))], capsys)
    assert code == 0, err
    assert "WARNING" not in err


@pytest.mark.hostile
def test_check_warns_about_a_mass_in_grams(tmp_path, capsys):
    """Issue 26, item 5: a boom of 4000 g written as 4e6 (kg) builds, but `check` names the
    field with the conversion (4e6 g = 4000 kg) and exits 1; a degrees limit is refused."""
    arm = examples.single_loop_arm("A", cylinder=True)
    arm["main_links"][1]["inertial"]["mass"] = 4.0e6
    code, _, err = run(["check", str(write(tmp_path, arm))], capsys)
    assert code == cli.EXIT_PROBLEM
    assert re.search(r"WARNING: main_links\[l2\]\.inertial\.mass: mass 4e\+06 kg is above "
                     r"1e\+06 kg; grams\? 4e\+06 g = 4000 kg", err), err
    arm = examples.single_loop_arm("A", cylinder=True)
    arm["main_links"][0]["joint"]["limits"] = {"lower": -180, "upper": 180}
    code, _, err = run(["check", str(write(tmp_path, arm, "deg.yaml"))], capsys)
    assert code == cli.EXIT_BAD_INPUT
    assert_one_line_error(err, "UnitError", "main_links[l1].joint.limits.lower",
                          "degrees? -180 deg = -3.1416 rad")


# the loader crane's lift cylinder (robots/examples/loader_crane), column frame [m]
CRANE_PIVOT, CRANE_BASE_PIN, CRANE_LUG, CRANE_L0 = (0.15, 2.0), (0.25, 0.2), (0.9, -0.25), 1.50
CRANE_YAML = ROOT / "robots" / "examples" / "loader_crane" / "loader_crane.yaml"
#: the mirrored loop and the expanded cylinder assemble to the same hook (closures ~1e-12) [m]
SAME_GEOMETRY_ATOL = 1e-9


def _crane_with_a_hand_written_lift(rod_x: float, lower: float, upper: float) -> dict:
    """The loader crane with its lift cylinder written as a type-A loop (what ``cylinders:``
    expands to), the rod axis reversed ([-1, 0, 0]) and the rod eye at ``rod_x`` on the
    barrel's x axis: pin-to-pin = -rod_x + stroke for rod_x < 0 (mirrored: the description's
    geometry), rod_x - stroke for rod_x > 0."""
    data = yaml.safe_load(CRANE_YAML.read_text(encoding="utf-8"))
    data["cylinders"] = [c for c in data["cylinders"] if c["name"] != "lift"]
    zero_line = math.atan2(CRANE_PIVOT[1] + CRANE_LUG[1] - CRANE_BASE_PIN[1],
                           CRANE_PIVOT[0] + CRANE_LUG[0] - CRANE_BASE_PIN[0])
    side = -1.0 if rod_x < 0 else 1.0  # the masses on the cylinder's side of the barrel pin
    data["loops"] = [{
        "name": "lift", "type": "A", "base": "column", "link": "main_boom",
        "lk1": {"name": "lift_barrel",
                "joint": {"name": "lift_pivot", "type": "revolute", "axis": [0, -1, 0],
                          "origin": {"xyz": [CRANE_BASE_PIN[0], 0, CRANE_BASE_PIN[1]],
                                     "rpy": [0, -zero_line, 0]}},
                "inertial": {"mass": 49.2, "com": [side * 0.75, 0, 0],
                             "shape": {"type": "tube", "radius": 0.066, "inner_radius": 0.055,
                                       "length": 1.5, "axis": "x"}}},
        "lk2": {"name": "lift_rod",
                "joint": {"name": "lift_stroke", "type": "prismatic", "axis": [-1, 0, 0],
                          "origin": {"xyz": [rod_x, 0, 0]},
                          "limits": {"lower": lower, "upper": upper, "effort": 237582.9,
                                     "velocity": 0.15}},
                "inertial": {"mass": 39.3, "com": [-side * 0.65, 0, 0],
                             "shape": {"type": "rod", "radius": 0.035, "length": 1.3,
                                       "axis": "x"}}},
        "closure": {"joint": "lift_pin", "kind": "point", "axis": [0, -1, 0],
                    "predecessor": {"xyz": [0, 0, 0]},
                    "successor": {"xyz": [CRANE_LUG[0], 0, CRANE_LUG[1]]}},
        "assembly_mode": -1}]
    return data


def test_check_on_the_crane_with_a_reversed_rod_axis_warns(tmp_path, capsys):
    """Issue 26's acceptance test: the crane's lift rod axis reversed with the eye left at
    +L0 (pin-to-pin L0 - q) and the description's limits [0, 1.1] m, which exceed the closable
    range L0 - [d + r, |d - r|] (the triangle by hand): `check` passed before H2's fix (it
    printed the range of the unreversed cylinder) and now warns, naming the loop and the range
    (exit 1), which the assembly confirms. With the eye mirrored to -L0 (the description's
    geometry) the range is the unreversed one and [0, 1.1] m passes."""
    d = math.dist(CRANE_PIVOT, CRANE_BASE_PIN)
    r = math.hypot(*CRANE_LUG)
    lo_c, hi_c = CRANE_L0 - (d + r), CRANE_L0 - abs(d - r)
    data = _crane_with_a_hand_written_lift(CRANE_L0, 0.0, 1.1)
    code, out, err = run(["check", str(write(tmp_path, data))], capsys)
    m = re.search(r"loop lift: lift_stroke closes for strokes \[(\S+), (\S+)\] m; declared "
                  r"limits \[0, 1.1\] m", out)
    assert m, out
    assert float(m[1]) == pytest.approx(lo_c, rel=PRINT_RTOL)
    assert float(m[2]) == pytest.approx(hi_c, rel=PRINT_RTOL)
    assert code == cli.EXIT_PROBLEM
    assert re.search(r"WARNING: loop lift: upper limit of lift_stroke 1.1 m exceeds the "
                     r"closable range \[-1.2368\d*, 0.6313\d*\] m", err), err
    robot = build_robot(spec_from_dict(data))
    k = list(robot.u_names).index("lift_stroke")
    u = np.array([0.0, hi_c - 0.01, 0.3, 0.0])
    robot.assemble(u)
    u[k] = hi_c + 1e-3
    with pytest.raises(hybrid_pin.LoopClosureError, match="loop 'lift'"):
        robot.assemble(u)
    # mirrored: the same geometry as the description, so its range and a pass
    data = _crane_with_a_hand_written_lift(-CRANE_L0, 0.0, 1.1)
    code, out, err = run(["check", str(write(tmp_path, data, "mirrored.yaml"))], capsys)
    assert code == 0, err
    m = re.search(r"loop lift: lift_stroke closes for strokes \[(\S+), (\S+)\] m", out)
    assert m, out
    assert float(m[1]) == pytest.approx(abs(d - r) - CRANE_L0, rel=PRINT_RTOL)
    assert float(m[2]) == pytest.approx(d + r - CRANE_L0, rel=PRINT_RTOL)
    crane, mirrored = hybrid_pin.load(CRANE_YAML), build_robot(spec_from_dict(data))
    for stroke in (0.0, 0.55, 1.1):
        u = np.array([0.0, stroke, 0.3, 0.0])
        np.testing.assert_allclose(mirrored.frame_position(mirrored.assemble(u)),
                                   crane.frame_position(crane.assemble(u)),
                                   atol=SAME_GEOMETRY_ATOL)



def _parallelogram_change_point(arm: dict, lower: float, upper: float) -> float:
    """q2 where l2 (hence the coupler's opposite side) is parallel to the ground link O-G, in
    closed form from the description: l2's direction is R_y(pitch) R_y(-q2) x (axis -y), of
    angle pitch - q2 in the arm plane; the ground link's angle is that of G - O."""
    q2 = arm["main_links"][1]["joint"]
    k1 = arm["loops"][0]["lk1"]["joint"]
    o, g = np.array(q2["origin"]["xyz"], float), np.array(k1["origin"]["xyz"], float)
    pitch = q2["origin"]["rpy"][1]
    phi = math.atan2(-(g - o)[2], (g - o)[0])  # angle of G - O from x, positive towards -z
    roots = [pitch - phi + k * math.pi for k in range(-3, 4)]
    inside = [r for r in roots if lower < r < upper]
    assert len(inside) == 1, roots
    return inside[0]


def test_check_locates_a_dead_centre_inside_an_actuated_range(tmp_path, capsys):
    """Arm B's parallelogram with both ground pivots pitched by PITCH and q2 given [-0.4, 1.2]:
    its change point lies inside q2's range. check exits 1 naming the loop and q2 at the
    closed-form change point; a straight motion through it is refused by the trajectory solver
    (its branch check, a second algorithm). With the example's own range, no such warning."""
    arm = examples.single_loop_arm("B")
    code, out, err = run(["check", str(write(tmp_path, arm))], capsys)
    assert code == 0 and "dead centre" not in err, err
    for joint in (arm["main_links"][1]["joint"], arm["loops"][0]["lk1"]["joint"]):
        joint["origin"]["rpy"] = [0.0, PITCH, 0.0]
    arm["main_links"][1]["joint"]["limits"] = {"lower": -0.4, "upper": 1.2}
    code, out, err = run(["check", str(write(tmp_path, arm, "wide.yaml"))], capsys)
    assert code == cli.EXIT_PROBLEM
    m = re.search(r"WARNING: loop parallelogram reaches a dead centre at q2 ≈ (\S+) rad inside "
                  r"the actuated range \[-0.4, 1.2\].*motions through it change branch", err)
    assert m, err
    expected = _parallelogram_change_point(arm, -0.4, 1.2)
    assert float(m[1]) == pytest.approx(expected, abs=DEAD_CENTRE_ATOL)
    robot = build_robot(spec_from_dict(arm))
    s_ref = robot.assemble(np.array([0.0, 0.4, 0.0]))
    U = np.zeros((41, 3))
    U[:, 1] = np.linspace(0.4, -0.4, 41)
    with pytest.raises(hybrid_pin.HybridPinError, match="parallelogram"):
        robot.assemble_trajectory(U, s_ref)


def test_a_cylinder_whose_push_differs_from_its_effort_limit_is_warned_about(tmp_path, capsys):
    """The loader crane's URDF with its lift stroke's ``<limit effort>`` edited to 2000 N while
    its ``<hp:cylinder>`` pushes 237.6 kN (relief 25 MPa on a 110 mm bore): ``check`` says
    that the cylinder's push and pull are the force bounds used (before: not a word). The
    unedited file gets no such warning."""
    from lxml import etree

    src = ROOT / "robots" / "examples" / "loader_crane" / "loader_crane.urdf"
    root = etree.parse(str(src)).getroot()
    limit = next(j for j in root.iter("joint") if j.get("name") == "lift_stroke").find("limit")
    limit.set("effort", "2000")
    edited = tmp_path / "edited.urdf"
    edited.write_bytes(etree.tostring(root, xml_declaration=True, encoding="utf-8"))
    assert main(["check", str(edited)]) == cli.EXIT_PROBLEM
    err = capsys.readouterr().err
    push = 25e6 * math.pi * 0.11**2 / 4  # relief pressure x bore area [N]
    line = next(w for w in err.splitlines() if w.startswith("WARNING: cylinder lift:"))
    assert f"push {push:.6g} N" in line and 'effort="2000"' in line
    main(["check", str(src)])
    assert "WARNING: cylinder" not in capsys.readouterr().err
