"""The problem file (hybrid_pin.ocp.problem_file): a valid file becomes an OcpSpec in SI units;
every bad field is a SpecError naming it and what was expected."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import FORGING_YAML, ROOT, forging
from _descriptions import excavator_with_boom_stroke

import hybrid_pin

pytest.importorskip("crocoddyl")

from hybrid_pin.exceptions import SpecError  # noqa: E402
from hybrid_pin.ocp import load_problem, problem_from_dict  # noqa: E402

BASE = {"horizon": 2.0, "dt": 0.02, "start": {"u": [0.0, 0.15, 0.12, 0.0]},
        "goal": {"position": [0.46, 0.47, 1.0]}}


def _with(**changes):
    raw = {**BASE, **changes}
    return {k: v for k, v in raw.items() if v is not None}


def test_shipped_problem_files_are_valid():
    a = load_problem(ROOT / "robots" / "forging" / "ocp" / "carry.yaml")
    assert a.knots == 100 and a.frame == "E" and a.robot.name == "forging"
    assert a.robot_path is not None and a.goal_position is not None
    b = load_problem(ROOT / "robots" / "examples" / "mini_excavator" / "ocp" / "dig.yaml")
    assert b.frame == "bucket_tip" and len(b.waypoints) == 2 and b.knots == 100


def test_units_in_poses_and_numbers_as_text():
    spec = problem_from_dict(_with(start={"u": {"q1": "10deg", "q12": "150mm", "q22": 0.12,
                                                "q4": 0.0}},
                                   weights={"goal": "1.0e6"}), robot=forging())
    assert np.allclose(spec.u0, [np.radians(10), 0.15, 0.12, 0.0])
    assert spec.weights.goal == 1e6


@pytest.mark.hostile
@pytest.mark.parametrize(("changes", "words"), [
    ({"horizon": -1.0}, "horizon"),
    ({"horizon": "soon"}, "horizon"),
    ({"dt": 0.03}, "dt.*divisor"),
    ({"dt": 1e-7}, "dt"),
    ({"integrator": "rk45"}, "integrator.*rk4.*euler"),
    ({"frame": "gripper"}, "frame.*'E'"),
    ({"start": {"u": [0.0, 0.15]}}, r"start.u.*4 numbers"),
    ({"start": {"u": [0.0, 0.15, 0.12], "tool": [1, 2, 3]}}, "start"),
    ({"start": {"u": {"q99": 0.0}}}, "q99"),
    ({"goal": {"position": [0, 0, 1], "u": [0, 0, 0, 0]}}, "goal"),
    ({"goal": {"where": [0, 0, 1]}}, "goal.where"),
    ({"goal": {"position": [0, float("nan"), 1]}}, r"goal.position\[1\]"),
    ({"waypoints": [{"time": 3.0, "position": [0, 0, 1]}]}, r"waypoints\[0\].time"),
    ({"waypoints": [{"time": 1.01, "position": [0, 0, 1]}]}, r"waypoints\[0\].time.*multiple"),
    ({"waypoints": [{"time": 1.0, "position": [0, 0]}]}, r"waypoints\[0\].position"),
    ({"waypoints": [{"time": 1.0, "position": [0.4, 0.2, 1.1]},
                    {"time": 1.0, "position": [0.4, 0.3, 1.1]}]},
     r"waypoints\[1\].time.*no other waypoint.*waypoints\[0\] is at 1 s"),
    ({"horizon": 0.02, "waypoints": [{"time": 0.02, "position": [0, 0, 1]}]},
     r"waypoints.*one knot.*at least 2 knots"),
    ({"weights": {"effort": -1.0}}, "weights.effort"),
    ({"weights": {"fun": 1.0}}, "weights.fun"),
    ({"limits": {"forces": "yes"}}, "limits.forces"),
    ({"solver": {"max_iterations": 0}}, "solver.max_iterations"),
    ({"colour": "red"}, "colour"),
    ({"payload": -1.0}, "payload.*mass"),
    ({"tool_force": [0.0, 0.0]}, "tool_force.*3 numbers"),
])
def test_bad_fields_are_named(changes, words):
    with pytest.raises(SpecError, match=words):
        problem_from_dict(_with(**changes), robot=forging())


@pytest.mark.hostile
def test_robot_file_is_checked(tmp_path):
    with pytest.raises(SpecError, match="robot"):
        problem_from_dict(_with(), here=tmp_path)
    with pytest.raises(SpecError, match="robot.*existing file"):
        problem_from_dict(_with(robot="nowhere.yaml"), here=tmp_path)
    spec = problem_from_dict(_with(robot=str(FORGING_YAML)), here=tmp_path)
    assert spec.robot_path == str(FORGING_YAML)


#: a point 10 m from the world origin: beyond the forging robot, whose E stays within ~2 m of
#: its base (the sum of its link lengths, read off forging.yaml, is below 3 m)
FAR = [10.0, 0.0, 1.0]


@pytest.mark.hostile
@pytest.mark.parametrize(("changes", "words"), [
    ({"goal": {"position": FAR}}, r"goal.position.*frame 'E' reaches.*nearest point found"),
    ({"waypoints": [{"time": 1.0, "position": FAR}]},
     r"waypoints\[0\].position.*frame 'E' reaches"),
    ({"goal": {"u": [0.0, 0.5, 0.12, 0.0]}}, r"goal.u\[1\].*q12.*limits \[0, 0.35\]"),
    ({"start": {"u": [0.0, 0.15, -0.1, 0.0]}}, r"start.u\[2\].*q22.*limits \[0, 0.29\]"),
    ({"start": {"tool": FAR}}, r"start.tool.*end effector reaches.*out of reach"),
    ({"goal": {"u": {"q12": "500mm"}}}, r"goal.u.*within the limits.*q12"),
])
def test_unreachable_targets_and_poses_are_named(changes, words):
    """A goal or waypoint out of reach, or a u beyond the actuated joints' limits, is refused
    before any solving, naming the field (before: the solver ran its iterations and the command
    exited 1 with a miss of metres in the summary, or refused the start without a field)."""
    with pytest.raises(SpecError, match=words):
        problem_from_dict(_with(**changes), robot=forging())


@pytest.mark.hostile
def test_a_pose_whose_loop_does_not_close_is_named():
    """The excavator with its boom stroke declared [0.5, 1.5] m closes only up to ~0.809 m
    (``_descriptions.excavator_with_boom_stroke``): a goal u at 1.2 m is within the declared
    limits but cannot be assembled; the error names the field and the loop."""
    robot = hybrid_pin.build_robot(hybrid_pin.spec_from_dict(excavator_with_boom_stroke(0.5, 1.5)))
    raw = {"horizon": 0.3, "dt": 0.03, "start": {"u": [0.0, 0.6, 0.1, -0.5]},
           "goal": {"u": [0.0, 1.2, 0.1, -0.5]}}
    with pytest.raises(SpecError, match=r"goal.u.*boom_cyl"):
        problem_from_dict(raw, robot=robot)


def test_reachable_goals_behind_the_arm_are_accepted():
    """No false refusal: E at poses assembled by the robot itself (Pinocchio's forward
    kinematics there), one behind the turntable, are goals and waypoints the check accepts."""
    robot = forging()
    points = []
    for u in ([3.0, 0.2, 0.2, 0.5], [-2.8, 0.05, 0.28, 0.0]):
        s = robot.assemble(np.array(u))
        pin.framesForwardKinematics(robot.model, robot.data, s)
        points.append(robot.data.oMf[robot.model.getFrameId("E")].translation.tolist())
    spec = problem_from_dict(_with(goal={"position": points[0]},
                                   waypoints=[{"time": 1.0, "position": points[1]}]),
                             robot=robot)
    assert np.allclose(spec.goal_position, points[0])


#: the boom of :func:`_boom_on_a_cylinder`: pivot height and tip radius [m]
BOOM_PIVOT_Z, BOOM_TIP = 0.5, 1.5


def _boom_on_a_cylinder() -> hybrid_pin.HybridRobot:
    """n = 1: a boom on the world (q1 at (0, 0, 0.5)) lifted by a cylinder from the world; its
    tip moves on the circle of radius 1.5 m about the pivot in the x-z plane."""
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict({
        "name": "boom_on_a_cylinder", "actuated": ["lift_stroke"],
        "end_effector": {"name": "tip", "link": "boom", "xyz": [BOOM_TIP, 0, 0]},
        "main_links": [{"name": "boom", "joint": {
            "name": "q1", "type": "revolute", "origin": {"xyz": [0, 0, BOOM_PIVOT_Z]},
            "axis": [0, -1, 0]}, "inertial": {"mass": 30.0, "com": [0.75, 0, 0], "shape": {
                "type": "box", "size": [1.5, 0.1, 0.1]}}}],
        "cylinders": [{"name": "lift", "base": "world", "link": "boom",
                       "base_pin": [0.3, 0, 0.1], "link_pin": [0.6, 0, -0.1],
                       "closed_length": 0.35, "stroke": 0.3, "bore": 0.05, "rod": 0.03,
                       "relief_pressure": 20.0e6, "assembly_mode": -1}]}))


@pytest.mark.hostile
def test_a_waypoint_rounded_beside_the_reach_is_kept_and_one_beyond_refused():
    """The tip of a one-joint boom moves on a circle (hand geometry): a waypoint 0.3 mm outside
    it (a target rounded to the millimetre) is a cost the solver can pull toward, kept; one
    5 mm outside is out of reach, refused naming the field and the distance."""
    robot = _boom_on_a_cylinder()
    s = robot.assemble(np.array([0.15]))
    pin.framesForwardKinematics(robot.model, robot.data, s)
    tip = robot.data.oMf[robot.ee_frame].translation
    radial = (tip - [0, 0, BOOM_PIVOT_Z]) / BOOM_TIP
    assert np.linalg.norm(tip - [0, 0, BOOM_PIVOT_Z]) == pytest.approx(BOOM_TIP, abs=1e-12)
    raw = {"horizon": 1.0, "dt": 0.05, "start": {"u": [0.1]}, "goal": {"u": [0.2]}}
    kept = problem_from_dict({**raw, "waypoints": [
        {"time": 0.5, "position": (tip + 3e-4 * radial).tolist()}]}, robot=robot)
    assert len(kept.waypoints) == 1
    with pytest.raises(SpecError, match=r"waypoints\[0\].position.*0.005 m away"):
        problem_from_dict({**raw, "waypoints": [
            {"time": 0.5, "position": (tip + 5e-3 * radial).tolist()}]}, robot=robot)
