"""Tests of hybrid_pin.branch_hint: a loop's branch from a drawn pose (issue 14 item 8).

``assembly_hint`` instead of ``assembly_mode``: the sign derived from a dependent joint's value in
the drawn pose and written to the URDF; the mirror branch. Oracles: the sign the descriptions
state by hand (README arm, mini excavator), and the law of cosines for the angle between the
two branches of a cylinder loop."""

from __future__ import annotations

import copy
import math
import re

import _closure_oracle as closure_oracle
import numpy as np
import pytest
from _arms import joint_value
from _descriptions import excavator_description, mode_of, readme_arm, with_hint

from hybrid_pin import visualization as vis_mod
from hybrid_pin.branch_hint import drawn_u
from hybrid_pin.exceptions import LoopClosureError, SpecError
from hybrid_pin.robot import build_robot
from hybrid_pin.spec import spec_from_dict

#: the assembled angle and the law of cosines agree to the solver's closure tolerance (1e-10 m
#: on ~1 m links) times the conditioning of the triangle; 1e-7 rad leaves a wide margin
ANGLE_TOL = 1e-7
#: a hint this far [rad] from the branch it names (a drawing read roughly, ~3 deg)
HINT_OFFSET = 0.05

#: (description, loop, hint joint, barrel pivot A and shoulder B in the base frame, pin M in
#: the link frame, retracted pin-to-pin length [m]); plane x-z, axes along -y
CASES = {
    "readme": (readme_arm, "lift", "q2", (-0.05, 0.05), (0.0, 0.3), (0.25, 0.0), 0.28),
    "excavator": (excavator_description, "boom_cyl", "q2", (0.50, -0.30), (0.30, 0.25), (1.0, -0.22), 0.80),
}


def _with_mode(data: dict, loop: str, mode: int) -> dict:
    out = copy.deepcopy(data)
    for lp in out["loops"]:
        if lp["name"] == loop:
            lp["assembly_mode"] = mode
    return out


def _urdf_mode(robot, loop: str) -> str:
    m = re.search(rf'<loop[^>]*hp:loop="{loop}"[^>]*>', robot.urdf_text, flags=re.S)
    if m is None:  # attribute order: find the element holding the loop's name
        m = next(e for e in re.finditer(r"<loop\b[^>]*>", robot.urdf_text, flags=re.S)
                 if f'"{loop}"' in e.group(0))
    return re.search(r'hp:assembly_mode="(-?1)"', m.group(0)).group(1)


@pytest.mark.parametrize("case", sorted(CASES))
def test_hint_near_drawn_pose_gives_the_stated_sign(case):
    make, loop, joint, *_ = CASES[case]
    data = make()
    signed = build_robot(spec_from_dict(data))
    lp = next(x for x in signed.spec.loops if x.name == loop)
    u = drawn_u(signed, lp)
    drawn = joint_value(signed, signed.assemble(u), joint)
    hinted = build_robot(spec_from_dict(
        with_hint(data, loop, {"joint": joint, "value": drawn + HINT_OFFSET})))
    got = next(x for x in hinted.spec.loops if x.name == loop)
    assert got.assembly_mode == mode_of(data, loop)
    assert _urdf_mode(hinted, loop) == _urdf_mode(signed, loop)
    assert "assembly_hint" not in hinted.urdf_text  # the URDF carries the sign only
    assert got.assembly_hint is not None
    assert got.assembly_hint.assembled == pytest.approx(drawn, abs=ANGLE_TOL)


@pytest.mark.parametrize("case", sorted(CASES))
def test_hint_near_mirror_branch_gives_the_other_sign(case):
    make, loop, joint, a, b, m_link, retracted = CASES[case]
    data = make()
    mode = mode_of(data, loop)
    signed = build_robot(spec_from_dict(data))
    lp = next(x for x in signed.spec.loops if x.name == loop)
    u = drawn_u(signed, lp)
    q_drawn = joint_value(signed, signed.assemble(u), joint)
    mirror = build_robot(spec_from_dict(_with_mode(data, loop, -mode)))
    q_mirror = joint_value(mirror, mirror.assemble(u), joint)
    # law of cosines: the two branches put the pin at ±β about the line B-A
    stroke = float(u[list(signed.u_names).index(lp.lk2.joint.name)])
    side_ab = math.dist(a, b)
    r = math.hypot(*m_link)
    length = retracted + stroke
    beta = math.acos((side_ab**2 + r**2 - length**2) / (2 * side_ab * r))
    assert abs(math.remainder(q_drawn - q_mirror, 2 * math.pi)) == pytest.approx(
        abs(math.remainder(2 * beta, 2 * math.pi)), abs=ANGLE_TOL)
    hinted = build_robot(spec_from_dict(
        with_hint(data, loop, {"joint": joint, "value": q_mirror - HINT_OFFSET})))
    got = next(x for x in hinted.spec.loops if x.name == loop)
    assert got.assembly_mode == -mode
    assert _urdf_mode(hinted, loop) == str(-mode)
    assert got.assembly_hint.assembled == pytest.approx(
        math.remainder(q_mirror, 2 * math.pi), abs=ANGLE_TOL)


def test_hint_with_drawn_u():
    """``u`` sets the drawn pose of actuated joints (the others at mid-range)."""
    data = readme_arm()
    signed = build_robot(spec_from_dict(data))
    u = np.array([0.0, 0.05, 0.0])
    q = joint_value(signed, signed.assemble(u), "q2")
    hinted = build_robot(spec_from_dict(with_hint(
        data, "lift", {"joint": "q2", "value": q + 0.01, "u": {"qk2": 0.05}})))
    got = hinted.spec.loops[0]
    assert got.assembly_mode == -1
    assert got.assembly_hint.assembled == pytest.approx(q, abs=ANGLE_TOL)


def test_hint_where_neither_branch_closes_names_the_loop():
    data = with_hint(readme_arm(), "lift", {"joint": "q2", "value": 0.1, "u": {"qk2": 5.0}})
    with pytest.raises(LoopClosureError, match="lift"):
        build_robot(spec_from_dict(data))


def test_hint_equally_near_both_branches_asks_for_a_sign():
    data = readme_arm()
    signed = build_robot(spec_from_dict(data))
    u = drawn_u(signed, signed.spec.loops[0])
    q_a = joint_value(signed, signed.assemble(u), "q2")
    mirror = build_robot(spec_from_dict(_with_mode(data, "lift", 1)))
    q_b = joint_value(mirror, mirror.assemble(u), "q2")
    middle = q_a + 0.5 * math.remainder(q_b - q_a, 2 * math.pi)
    with pytest.raises(SpecError, match=r"loops\[lift\]\.assembly_mode"):
        build_robot(spec_from_dict(with_hint(data, "lift", {"joint": "q2", "value": middle})))


def test_mirror_state_closes_in_the_flipped_branch(example_robots):
    from hybrid_pin.branch_hint import solve_mirror_branches, with_assembly_modes
    from hybrid_pin.closures import compute_assembly_modes

    rob = example_robots["A"]
    s = rob.assemble(vis_mod.compute_default_u(rob))
    mirror = solve_mirror_branches(rob, s)["fourbar"]
    assert mirror.s is not None and mirror.mode == -1 and mirror.residual < 1e-9
    np.testing.assert_array_equal(mirror.s[rob.u_idx], s[rob.u_idx])  # the same u
    flipped = with_assembly_modes(rob, {"fourbar": -1})
    assert np.abs(closure_oracle.residual(flipped, mirror.s)).max() < 1e-9
    assert compute_assembly_modes(rob, mirror.s)["fourbar"] == -1


def test_hint_on_one_loop_names_the_other_loop_that_cannot_close():
    """Issue 26, item 6: the boom rod reversed ([-1, 0, 0], limits [0.2, 0.6] m: the loop closes
    only up to 0.361 m, below the mid-stroke 0.4 m), and a hint on stick_cyl: the drawn u puts
    the boom at mid-stroke, and the error names boom_cyl (whose stroke is out of range) with its
    range, not the hinted stick_cyl."""
    data = excavator_description()
    joint = data["loops"][0]["lk2"]["joint"]
    joint["axis"] = [-1.0, 0.0, 0.0]
    joint["limits"].update(lower=0.2, upper=0.6)
    hinted = with_hint(data, "stick_cyl", {"joint": "stick_pivot", "value": 0.3})
    with pytest.raises(LoopClosureError, match=r"loop 'boom_cyl' cannot close.*boom_stroke"
                       r".*loops\[stick_cyl\] from its assembly_hint") as info:
        build_robot(spec_from_dict(hinted))
    assert info.value.loop == "boom_cyl"
    assert info.value.closable_range[0] == "boom_stroke"
    assert info.value.closable_range[2] < 0.4


def test_branch_source_of_a_plain_urdfplus_loop_says_where_its_sign_came_from() -> None:
    """A URDF+ loop without hp:assembly_mode takes its branch at the file's zero
    configuration, and an assembly_modes option overrides a file's sign: ``check`` said
    "from the URDF's hp:assembly_mode" for both. Oracle: the file holds no such attribute."""
    from _descriptions import urdfplus_path

    import hybrid_pin
    from hybrid_pin.branch_hint import branch_source

    path = urdfplus_path("four_bar")
    assert "assembly_mode" not in path.read_text()
    robot = hybrid_pin.load(path)
    (loop,) = [lp.name for lp in robot.loops]
    assert "zero configuration" in branch_source(robot, loop)
    mode = robot.loop(loop).assembly_mode
    assert "assembly_modes" in branch_source(hybrid_pin.load(path, {loop: mode}), loop)
    assert "assembly_modes" in branch_source(robot.with_assembly_modes({loop: -mode}), loop)
