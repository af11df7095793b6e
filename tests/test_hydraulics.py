"""Tests of hybrid_pin.hydraulics: chamber pressure, flow, power and relief of described cylinders.

Oracles (the issue's acceptance): a hand calculation — τ of each stroke from the inverse
dynamics (per-state route) divided by π d²/4 written out here — on two cylinders at three poses,
pushing and pulling, to 1e-12 relative; the flow area × stroke rate to 1e-12; the power F·v
(τ_k u̇_k of the same joint); the relief flag against the push/pull written out here; the
records of a URDF loaded without its YAML.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _cylinder_arm import described, hand_written

import hybrid_pin
from hybrid_pin import build_robot, compute_hydraulics, cylinders, spec_from_dict
from hybrid_pin.hydraulics import M3S_PER_LPM, PA_PER_BAR, peak_pressures
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics

#: a quotient or product of two doubles: a few ulp, relative (the issue's 1e-12)
HAND_RTOL = 1e-12
POSES = ([0.0, 0.1, 0.1], [0.4, 0.3, 0.2], [-1.0, 0.5, 0.35])
DU = ([0.1, 0.05, -0.08], [0.0, -0.12, 0.1], [-0.2, 0.02, 0.0])
#: an upward pull on the tip [N] large enough to put both cylinders in tension
LIFT_TIP = (0.0, 0.0, 4.0e4)


@pytest.fixture(scope="module")
def arm():
    return build_robot(spec_from_dict(described()))


def _taus(robot):
    """(6, 3) τ_u at the three poses, with gravity alone and with the tip pulled up."""
    dyn = ReducedDynamics(robot)
    up = [ExternalLoad(frame=robot.ee_name, force=LIFT_TIP, reference="world")]
    rows = []
    for loads in (None, up):
        for u, du in zip(POSES, DU, strict=True):
            rows.append(dyn.inverse_dynamics(np.array(u), np.array(du), np.zeros(3),
                                             loads=loads).tau_u)
    return np.array(rows), np.array(DU + DU, dtype=float)


def test_pressure_is_force_over_area_both_directions(arm):
    tau, du = _taus(arm)
    states = compute_hydraulics(arm, tau, du)
    assert [st.cylinder.name for st in states] == ["lift", "fold"]
    hand = {"lift": (0.11, 0.07, 1), "fold": (0.10, 0.06, 2)}  # bore, rod [m], column of τ_u
    for st in states:
        bore, rod, k = hand[st.cylinder.name]
        force = tau[:, k]
        assert (force > 0).any() and (force < 0).any()  # both chambers are exercised
        for i, f in enumerate(force):
            if f >= 0:
                want, chamber = f / (math.pi * bore**2 / 4), "bore"
            else:
                want, chamber = -f / (math.pi * (bore**2 - rod**2) / 4), "rod"
            assert st.chamber[i] == chamber
            assert st.pressure[i] == pytest.approx(want, rel=HAND_RTOL)


def test_flow_is_area_times_stroke_rate_and_power_is_force_times_rate(arm):
    tau, du = _taus(arm)
    for st in compute_hydraulics(arm, tau, du):
        bore, rod = st.cylinder.bore, st.cylinder.rod
        k = arm.u_names.index(st.cylinder.joint)
        for i, v in enumerate(du[:, k]):
            want = math.pi * bore**2 / 4 * v if v >= 0 else math.pi * (bore**2 - rod**2) / 4 * -v
            assert st.flow[i] == pytest.approx(want, rel=HAND_RTOL, abs=0.0)
            assert st.filling[i] == ("bore" if v >= 0 else "rod")
            assert st.power[i] == pytest.approx(tau[i, k] * v, rel=HAND_RTOL, abs=1e-300)


def test_relief_flag_and_peaks(arm):
    lift = cylinders(arm)[0]
    push, pull = 250e5 * math.pi * 0.11**2 / 4, 250e5 * math.pi * (0.11**2 - 0.07**2) / 4
    assert (lift.push, lift.pull) == (pytest.approx(push, rel=HAND_RTOL),
                                      pytest.approx(pull, rel=HAND_RTOL))
    k = arm.u_names.index("lift_stroke")
    tau = np.zeros((4, 3))
    tau[:, k] = [0.99 * push, 1.01 * push, -0.99 * pull, -1.01 * pull]
    st = compute_hydraulics(arm, tau)[0]
    assert st.relief_exceeded.tolist() == [False, True, False, True]
    assert np.all(st.flow == 0.0) and np.all(st.power == 0.0)  # at rest
    assert peak_pressures(arm, tau)["lift"] == pytest.approx(1.01 * 250e5, rel=HAND_RTOL)
    assert PA_PER_BAR == 1e5 and M3S_PER_LPM * 60e3 == pytest.approx(1.0, rel=HAND_RTOL)


def test_records_survive_a_urdf_loaded_without_its_yaml(arm, tmp_path):
    urdf = tmp_path / "two_cyl.urdf"
    urdf.write_text(arm.urdf_text)
    loaded = hybrid_pin.load(urdf)
    assert cylinders(loaded) == cylinders(arm)
    assert cylinders(build_robot(spec_from_dict(hand_written()))) == ()  # no hydraulic data


@pytest.mark.hostile
def test_bad_shapes_are_refused(arm):
    with pytest.raises(ValueError, match="tau_u"):
        compute_hydraulics(arm, np.zeros(4))
    with pytest.raises(ValueError, match="du"):
        compute_hydraulics(arm, np.zeros((2, 3)), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="NaN"):
        compute_hydraulics(arm, np.array([0.0, np.nan, 0.0]))


def test_a_passive_cylinder_is_listed_but_not_computed():
    arm = described()
    arm["actuated"] = ["q1", "q2", "fold_stroke"]
    robot = build_robot(spec_from_dict(arm))
    assert [c.u_index for c in cylinders(robot)] == [None, 2]
    assert [st.cylinder.name for st in compute_hydraulics(robot, np.ones(3))] == ["fold"]
