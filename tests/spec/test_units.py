"""Unit guards (hybrid_pin.spec.units; issue 26, item 5): a value right in degrees, millimetres
or grams is refused (angles, lengths) or warned about (masses) where it is read, naming its
field path and the conversion meant.

The oracle of each hint is the conversion by hand (180 deg = π rad = 3.1416 rad, 2500 mm =
2.5 m), written out in the expected text; every case of the issue is listed once.
"""

from __future__ import annotations

import copy
import logging
import re
from collections.abc import Callable
from typing import Any

import pytest
from _descriptions import dh_arm_description, with_hint

from hybrid_pin import examples
from hybrid_pin.exceptions import SpecError, UnitError
from hybrid_pin.spec import spec_from_dict
from hybrid_pin.spec.units import MAX_ANGLE, check_angle, check_length, mass_warning


def _arm() -> dict:
    """single_loop_arm("A", cylinder=True): main links l1 (q1), l2 (q2), l3 (q3); loop cyl
    with the barrel k1 (qk1) and the rod k2 (prismatic qk2)."""
    return examples.single_loop_arm("A", cylinder=True)


def _set(path: tuple, value: Any) -> Callable[[dict], dict]:
    def edit(data: dict) -> dict:
        out = copy.deepcopy(data)
        node = out
        for key in path[:-1]:
            node = node[key]
        node[path[-1]] = value
        return out

    return edit


def _hint(hint: dict) -> Callable[[dict], dict]:
    return lambda data: with_hint(data, "cyl", hint)


def _prismatic_hint(data: dict) -> dict:
    """The rod stroke qk2 dependent (q2 drives the boom) and hinted at 120 (mm meant)."""
    out = with_hint(data, "cyl", {"joint": "qk2", "value": 120})
    out["actuated"] = ["q1", "q2", "q3"]
    return out


ML, LP = "main_links", "loops"
#: (id, edit of _arm(), the field path named, the hint by hand)
CASES = [
    ("revolute-limit", _set((ML, 0, "joint", "limits"), {"lower": -180, "upper": 180}),
     "main_links[l1].joint.limits.lower", "degrees? -180 deg = -3.1416 rad"),
    ("loop-revolute-limit", _set((LP, 0, "lk1", "joint", "limits"),
                                 {"lower": -1.0, "upper": 360}),
     "loops[cyl].lk1.joint.limits.upper", "degrees? 360 deg = 6.2832 rad"),
    ("stroke-limit", _set((LP, 0, "lk2", "joint", "limits"), {"lower": 0, "upper": 250}),
     "loops[cyl].lk2.joint.limits.upper", "mm? 250 mm = 0.25 m"),
    ("joint-origin", _set((ML, 1, "joint", "origin", "xyz"), [0, 0, 300]),
     "main_links[l2].joint.origin.xyz[2]", "mm? 300 mm = 0.3 m"),
    ("joint-rpy", _set((ML, 1, "joint", "origin", "rpy"), [90, 0, 0]),
     "main_links[l2].joint.origin.rpy[0]", "degrees? 90 deg = 1.5708 rad"),
    ("loop-joint-origin", _set((LP, 0, "lk1", "joint", "origin", "xyz"), [-400, 0, 300]),
     "loops[cyl].lk1.joint.origin.xyz[0]", "mm? -400 mm = -0.4 m"),
    ("closure-successor", _set((LP, 0, "closure", "successor", "xyz"), [300, 0, 0]),
     "loops[cyl].closure.successor.xyz[0]", "mm? 300 mm = 0.3 m"),
    ("closure-predecessor", _set((LP, 0, "closure", "predecessor", "xyz"), [0, 0, 150]),
     "loops[cyl].closure.predecessor.xyz[2]", "mm? 150 mm = 0.15 m"),
    ("end-effector", _set(("end_effector", "xyz"), [400, 0, 0]),
     "end_effector.xyz[0]", "mm? 400 mm = 0.4 m"),
    ("com", _set((ML, 1, "inertial", "com"), [300, 0, 0]),
     "main_links[l2].inertial.com[0]", "mm? 300 mm = 0.3 m"),
    ("shape-length", _set((ML, 1, "inertial", "shape", "length"), 600),
     "main_links[l2].inertial.shape.length", "mm? 600 mm = 0.6 m"),
    ("shape-radius", _set((LP, 0, "lk1", "inertial", "shape", "radius"), 300),
     "loops[cyl].lk1.inertial.shape.radius", "mm? 300 mm = 0.3 m"),
    ("box-size", _set((ML, 0, "inertial", "shape"), {"type": "box", "size": [0.2, 0.2, 300]}),
     "main_links[l1].inertial.shape.size[2]", "mm? 300 mm = 0.3 m"),
    ("visual-size", _set((ML, 1, "visual"), [{"shape": "box", "size": [600, 0.04, 0.04]}]),
     "main_links[l2].visual[0].size[0]", "mm? 600 mm = 0.6 m"),
    ("visual-length", _set((ML, 1, "visual"), [{"shape": "cylinder", "radius": 0.02,
                                                "length": 600}]),
     "main_links[l2].visual[0].length", "mm? 600 mm = 0.6 m"),
    ("hint-degrees", _hint({"joint": "q2", "value": -30}),
     "loops[cyl].assembly_hint.value", "degrees? -30 deg = -0.5236 rad"),
    ("hint-beyond-pi", _hint({"joint": "qk1", "value": 3.5}),
     "loops[cyl].assembly_hint.value", "half a turn); degrees? 3.5 deg = 0.061087 rad"),
    ("hint-u-angle", _hint({"joint": "q2", "value": 0.5, "u": {"q1": 90}}),
     "loops[cyl].assembly_hint.u.q1", "degrees? 90 deg = 1.5708 rad"),
    ("hint-u-stroke", _hint({"joint": "q2", "value": 0.5, "u": {"qk2": 120}}),
     "loops[cyl].assembly_hint.u.qk2", "mm? 120 mm = 0.12 m"),
    ("prismatic-hint", _prismatic_hint,
     "loops[cyl].assembly_hint.value", "mm? 120 mm = 0.12 m"),
    ("gravity-cm", _set(("gravity",), [0, 0, -981]),
     "gravity", "cm/s²? norm 981 cm/s² = 9.81 m/s²"),
    ("gravity-mm", _set(("gravity",), [0, -9810, 0]),
     "gravity", "in mm/s² 9.81 m/s²"),
]


@pytest.mark.hostile
@pytest.mark.parametrize(("edit", "field", "hint"), [c[1:] for c in CASES],
                         ids=[c[0] for c in CASES])
def test_a_value_in_the_wrong_unit_is_refused_naming_its_field_and_the_conversion(
        edit, field, hint) -> None:
    with pytest.raises(UnitError, match=re.escape(field) + ".*" + re.escape(hint)):
        spec_from_dict(edit(_arm()))


DH_CASES = [("theta", 90.0, "degrees? 90 deg = 1.5708 rad"),
            ("alpha", -90.0, "degrees? -90 deg = -1.5708 rad"),
            ("d", 400.0, "mm? 400 mm = 0.4 m"),
            ("a", 2500.0, "mm? 2500 mm = 2.5 m")]


@pytest.mark.hostile
@pytest.mark.parametrize(("key", "value", "hint"), DH_CASES, ids=[c[0] for c in DH_CASES])
def test_a_dh_row_in_degrees_or_mm_is_refused(key, value, hint) -> None:
    data = dh_arm_description()
    data["main_links"][1]["joint"]["dh"][key] = value
    with pytest.raises(UnitError, match=re.escape(f"main_links[l2].joint.dh.{key}") + ".*"
                       + re.escape(hint)):
        spec_from_dict(data)


def test_a_unit_error_is_a_spec_error() -> None:
    """Callers that catch SpecError (the CLI's exit 2) catch it too."""
    assert issubclass(UnitError, SpecError)


@pytest.mark.parametrize("value", [MAX_ANGLE, -MAX_ANGLE, 6.3, -6.3])
def test_one_turn_and_the_forging_grippers_rounded_turn_pass(value) -> None:
    """±2π (the default loop-joint limit) and ±6.3 (the forging gripper's) are angles."""
    data = _arm()
    data["main_links"][0]["joint"]["limits"] = {"lower": -abs(value), "upper": abs(value)}
    spec = spec_from_dict(data)
    assert spec.main_links[0].joint.limits.upper == abs(value)


def test_a_hint_within_half_a_turn_passes() -> None:
    spec = spec_from_dict(with_hint(_arm(), "cyl", {"joint": "qk1", "value": -3.0}))
    assert spec.loops[0].assembly_hint.value == -3.0


@pytest.mark.hostile
def test_the_checks_name_any_field_they_are_given() -> None:
    """The functions the CLI's pose options share (``--fix q1=180``)."""
    with pytest.raises(UnitError, match=r"--fix q1: got 180.*degrees\? 180 deg = 3\.1416 rad"):
        check_angle(180.0, "--fix q1")
    with pytest.raises(UnitError, match=r"--fix qk2: got 2500.*mm\? 2500 mm = 2\.5 m"):
        check_length(2500.0, "--fix qk2")
    assert check_angle(-3.0, "x") == -3.0 and check_length(99.0, "x") == 99.0


@pytest.mark.hostile
def test_a_mass_in_grams_is_warned_about_not_refused(caplog) -> None:
    """2e6 (a 2 t body in grams) may be a real 2000 t body: parsed, with a WARNING naming the
    field and 2e6 g = 2000 kg; 1e6 kg itself passes silently."""
    data = _arm()
    data["main_links"][1]["inertial"]["mass"] = 2.0e6
    with caplog.at_level(logging.WARNING, logger="hybrid_pin.spec.units"):
        spec = spec_from_dict(data)
    assert spec.main_links[1].inertial.mass == 2.0e6
    assert any("main_links[l2].inertial.mass" in r.message and "grams? 2e+06 g = 2000 kg"
               in r.message for r in caplog.records), caplog.text
    assert mass_warning(1.0e6, "m") is None


@pytest.mark.parametrize("g", [[0, 0, -9.81], [0, 0, 0], [0, -24.79, 0], [60, 0, -80]])
def test_gravity_up_to_ten_g_passes(g) -> None:
    """Earth, none, Jupiter's 24.79 m/s², and a norm of exactly 100 m/s² (the bound) pass."""
    data = _arm()
    data["gravity"] = g
    assert spec_from_dict(data).gravity == tuple(float(v) for v in g)
