"""The assembly-mode point of loops that solve a pivot and a slide (hybrid_pin/mode_point.py).

Two arms the triangle label n·((A−M)×(B−M)) of two revolute pivots could not serve:

* a telescope: boom q1 on the world, a telescope slide q2 along it (dependent), driven by a
  cylinder from the boom to the telescope: its side of the cut has no revolute pivot (A = B,
  the label 0 everywhere: every assembly was refused as a dead centre);
* a passive strut: a boom lifted by a cylinder from the world, with a passive gas spring from
  the world to the same boom (its barrel angle and stroke dependent): the triangle of the
  spring's pivot, its pin and the boom's pivot flips at a regular pose (a motion through it was
  refused as passing a dead centre);
* an in-line slider-crank driven at its crank (coupler angle and slider dependent): the
  triangle of the crank's ground pivot, the crank pin and the wrist pin is flat wherever the
  crank lies along the slider's line (u = 0 was refused as a dead centre, σ_min = 0.6).

Oracles, independent of the package's label: the closed-form slide of the telescope (the two
roots of |A − M(q2)| = L, the branch the side of the perpendicular foot from A), the
slider-crank's x = r cos q ± sqrt(L² − r² sin² q) over a full turn, and for the strut the
spring's length |M − A| from Pinocchio's placements (it must stay L0 + stroke > 0) and
Pinocchio's ``constraintDynamics`` at a state past the former flip.
"""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
import pytest
from _arms import kkt_dynamics
from _descriptions import COUPLER, CRANK, slider_crank_arm

import hybrid_pin
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.reduction import ReducedDynamics

Y = [0.0, -1.0, 0.0]
#: closure and closed forms agree to the assembly tolerance (1e-12) times a few m of lever
GEOMETRY_TOL = 1e-9
#: KKT vs the minimal form at one state: both solve to round-off on a 1-100 kg arm
KKT_TOL = 1e-9
BARREL = 0.5  # [m] telescope cylinder: barrel length (rod eye at BARREL + stroke)
PIVOT = np.array([0.2, 0.15])  # [m] its barrel pivot on the boom (x, z in the boom frame)
PIN = np.array([0.3, 0.1])  # [m] its rod eye on the telescope (x, z in the telescope frame)
SLIDE0 = 0.5  # [m] the telescope's joint origin along the boom


def _body(mass: float, length: float) -> dict:
    return {"mass": mass, "com": [length / 2, 0, 0],
            "shape": {"type": "box", "size": [length, 0.1, 0.1]}}


def _cylinder(tag: str, base: str, link: str, pivot, barrel: float, stroke: tuple, pin_xyz,
              mode: int, mass: float = 2.0) -> dict:
    return {
        "name": tag, "type": "A", "base": base, "link": link,
        "lk1": {"name": f"{tag}_barrel",
                "joint": {"name": f"{tag}_pivot", "type": "revolute",
                          "origin": {"xyz": list(pivot)}, "axis": Y},
                "inertial": {"mass": mass, "com": [barrel / 2, 0, 0],
                             "shape": {"type": "rod", "radius": 0.03, "length": barrel,
                                       "axis": "x"}}},
        "lk2": {"name": f"{tag}_rod",
                "joint": {"name": f"{tag}_stroke", "type": "prismatic",
                          "origin": {"xyz": [barrel, 0, 0]}, "axis": [1, 0, 0],
                          "limits": {"lower": stroke[0], "upper": stroke[1]}},
                "inertial": {"mass": mass / 2, "com": [-barrel / 2, 0, 0],
                             "shape": {"type": "rod", "radius": 0.02, "length": barrel,
                                       "axis": "x"}}},
        "closure": {"joint": f"{tag}_pin", "kind": "point", "axis": Y,
                    "predecessor": {"xyz": [0, 0, 0]}, "successor": {"xyz": list(pin_xyz)}},
        "assembly_mode": mode,
    }


@functools.cache
def telescope(mode: int) -> hybrid_pin.HybridRobot:
    """Boom q1 (world), telescope slide q2 (dependent), cylinder boom -> telescope."""
    spec = {
        "name": "telescope", "actuated": ["q1", "tele_stroke"],
        "end_effector": {"name": "tip", "link": "l2", "xyz": [1.0, 0, 0]},
        "main_links": [
            {"name": "l1", "joint": {"name": "q1", "type": "revolute",
                                     "origin": {"xyz": [0, 0, 0.5]}, "axis": Y},
             "inertial": _body(100.0, 2.0)},
            {"name": "l2", "joint": {"name": "q2", "type": "prismatic",
                                     "origin": {"xyz": [SLIDE0, 0, 0]}, "axis": [1, 0, 0],
                                     "limits": {"lower": -2.0, "upper": 2.0}},
             "inertial": _body(40.0, 1.0)}],
        "loops": [_cylinder("tele", "l1", "l2", (PIVOT[0], 0, PIVOT[1]), BARREL, (0.0, 1.2),
                            (PIN[0], 0, PIN[1]), mode)],
    }
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))


def _slide_roots(stroke: float) -> tuple[float, float]:
    """The two slides q2 with |A - M(q2)| = BARREL + stroke (in the boom's plane, closed form):
    M = (SLIDE0 + q2 + PIN_x, PIN_z), A = PIVOT; (below, above) the perpendicular foot."""
    length, dz = BARREL + stroke, PIN[1] - PIVOT[1]
    half = np.sqrt(length**2 - dz**2)
    foot = PIVOT[0] - SLIDE0 - PIN[0]  # the q2 whose M lies straight across from A
    return foot - half, foot + half


@pytest.mark.parametrize("stroke", [0.1, 0.45, 0.9])
def test_telescope_assembles_on_the_closed_form_slide_in_both_branches(stroke: float) -> None:
    """Each mode gives one root of the closed form (before: a dead centre at every u)."""
    found = {}
    for mode in (1, -1):
        rob = telescope(mode)
        s = rob.assemble([0.3, stroke])
        found[mode] = float(s[rob.model.joints[rob.model.getJointId("q2")].idx_q])
        assert compute_assembly_modes(rob, s) == {"tele": mode}
    assert sorted(found.values()) == pytest.approx(sorted(_slide_roots(stroke)), abs=GEOMETRY_TOL)
    # the label's sign is the side of the foot: a motion keeps its root, never jumps
    assert found[1] != pytest.approx(found[-1], abs=0.1)


def test_telescope_dynamics_equal_constraint_dynamics() -> None:
    """The assembled telescope's minimal-form dynamics against Pinocchio's KKT solver."""
    rob = telescope(1)
    dyn = ReducedDynamics(rob)
    rng = np.random.default_rng(5)
    u, du, ddu = np.array([0.4, 0.5]), rng.normal(size=2), rng.normal(size=2)
    res = dyn.inverse_dynamics(u, du, ddu)
    tau = np.zeros(rob.nq)
    tau[rob.u_idx] = res.tau_u
    dds = kkt_dynamics(rob, res.s, res.ds, tau)[0]
    np.testing.assert_allclose(dds[rob.u_idx], ddu, atol=KKT_TOL * max(1.0, np.abs(ddu).max()))


@functools.cache
def strut_arm() -> hybrid_pin.HybridRobot:
    """A boom q1 on the world lifted by a cylinder from the world, and a passive spring from
    the world to the same boom (two loops on one main link, both grounded on link 0)."""
    spec = {
        "name": "strut", "actuated": ["lift_stroke"],
        "end_effector": {"name": "tip", "link": "l1", "xyz": [3.0, 0, 0]},
        "main_links": [{"name": "l1", "joint": {"name": "q1", "type": "revolute",
                                                "origin": {"xyz": [0, 0, 1.0]}, "axis": Y},
                        "inertial": _body(500.0, 3.0)}],
        "loops": [_cylinder("lift", "world", "l1", (0.8, 0, 0.2), 0.8, (0.0, 1.1),
                            (1.5, 0, -0.3), -1, mass=20.0),
                  _cylinder("spring", "world", "l1", (-0.5, 0, 0.5), 1.2, (-0.5, 1.0),
                            (1.0, 0, 0.2), -1, mass=0.001)],
    }
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))


def _spring_length(rob, s: np.ndarray) -> tuple[float, float]:
    """(|M - A| from Pinocchio's placements, barrel + stroke) of the spring [m]."""
    model, data = rob.model, rob.data
    pin.framesForwardKinematics(model, data, s)
    lp = rob.loop("spring")
    a = data.oMi[model.getJointId("spring_pivot")].translation
    m = data.oMf[lp.succ_frame].translation
    stroke = s[model.joints[model.getJointId("spring_stroke")].idx_q]
    return float(np.linalg.norm(m - a)), 1.2 + float(stroke)


def test_passive_strut_moves_through_the_pivot_line() -> None:
    """The lift sweeps the boom across the line of the spring's pivot and the boom's pivot
    (a regular pose: the spring's J_z block has σ = 1): the motion is continued, the spring
    keeps its positive length (before: refused as passing a dead centre), and the dynamics
    past it equal constraintDynamics."""
    rob = strut_arm()
    strokes = np.linspace(0.3, 1.05, 16)[:, None]
    S = rob.assemble_trajectory(strokes)
    lengths = np.array([_spring_length(rob, s) for s in S])
    np.testing.assert_allclose(lengths[:, 0], lengths[:, 1], atol=GEOMETRY_TOL)
    assert np.all(lengths[:, 1] > 0.0)
    # the old triangle (spring pivot, pin, boom pivot) does flip along this motion
    lp = rob.loop("spring")
    flips = []
    for s in S:
        pin.framesForwardKinematics(rob.model, rob.data, s)
        a = rob.data.oMi[lp.pivot_pred].translation
        b = rob.data.oMi[lp.pivot_succ].translation
        m = rob.data.oMf[lp.succ_frame].translation
        flips.append(np.sign(np.cross(a - m, b - m) @ np.array(Y)))
    assert len(set(flips)) == 2
    dyn = ReducedDynamics(rob)
    res = dyn.inverse_dynamics(strokes[-1], np.array([0.2]), np.array([-0.3]), guess=S[-1])
    tau = np.zeros(rob.nq)
    tau[rob.u_idx] = res.tau_u
    dds = kkt_dynamics(rob, res.s, res.ds, tau)[0]
    assert dds[rob.u_idx] == pytest.approx([-0.3], abs=KKT_TOL)


@functools.cache
def slider_crank(mode: int, kind: str = "point") -> hybrid_pin.HybridRobot:
    """The in-line slider-crank of ``_descriptions.slider_crank_arm``, closed by ``kind``."""
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(slider_crank_arm(mode, kind)))


@pytest.mark.parametrize("kind", ["point", "6d"])
def test_inline_slider_crank_turns_a_full_turn_on_the_closed_form(kind: str) -> None:
    """Both branches over a full crank turn (through q = 0 and π, the crank along the slider's
    line) follow x = r cos q ± sqrt(L² - r² sin² q) (before: refused as a dead centre at q = 0,
    where σ_min = 0.6), with a point closure and with a 6d weld (whose pin joint is a third
    own coordinate)."""
    q = np.linspace(0.0, 2.0 * np.pi, 49)
    root = np.sqrt(COUPLER**2 - (CRANK * np.sin(q)) ** 2)
    found = []
    for mode in (1, -1):
        rob = slider_crank(mode, kind)
        S = rob.assemble_trajectory(q[:, None])
        found.append(S[:, rob.model.joints[rob.model.getJointId("qk1")].idx_q])
    x_out, x_in = CRANK * np.cos(q) + root, CRANK * np.cos(q) - root
    pair = sorted(found, key=lambda x: float(x[0]))
    np.testing.assert_allclose(pair[1], x_out, atol=GEOMETRY_TOL)
    np.testing.assert_allclose(pair[0], x_in, atol=GEOMETRY_TOL)


def test_only_pivot_and_slide_loops_get_a_mode_point(example_robots, forging_robot) -> None:
    """Every shipped arm keeps the two-pivot label (its declared modes mean what they meant)."""
    for rob in [*example_robots.values(), forging_robot]:
        assert all(lp.mode_b is None for lp in rob.loops), rob
    assert telescope(1).loop("tele").mode_b is not None
    assert strut_arm().loop("spring").mode_b is not None
    assert strut_arm().loop("lift").mode_b is None
    assert slider_crank(1).loop("piston").mode_b is not None


def test_check_does_not_treat_a_passive_struts_stroke_as_an_input(capsys) -> None:
    """``check`` prints the closable range of the spring's own stroke as a dependent one and
    warns about no limit of it (its declared [-0.5, 1] m goes past its closable end, ~0.53 m,
    but no one drives it: the loops set it); the lift cylinder, an input, keeps its line."""
    from hybrid_pin.cli.check import stroke_range_warnings

    rob = strut_arm()
    assert "spring_stroke" in rob.z_names and "lift_stroke" in rob.u_names
    warnings = stroke_range_warnings(rob, rob.assemble(np.array([0.3])))
    out = capsys.readouterr().out
    assert not any("spring_stroke" in w for w in warnings)
    assert "spring_stroke closes for strokes" in out and "(a dependent stroke" in out
    assert "lift_stroke closes for strokes" in out
