"""Tests of hybrid_pin.description.cylinder_element: the ``<hp:cylinder>`` records of a URDF.

Oracles: the push/pull limits written out here (relief · π bore²/4, relief · π (bore² − rod²)/4)
against the generated URDF parsed with lxml, the stroke joint's ``<limit effort>`` (the push);
each hand-edited bad record refused with its line and field.
"""

from __future__ import annotations

import math

import pytest
from _cylinder_arm import described
from lxml import etree

from hybrid_pin import UrdfLoopError, build_robot, spec_from_dict
from hybrid_pin.description.loop_element import HP
from hybrid_pin.description.urdf_loops import read_loop_records

#: written with repr, read back: the same double; the hand product differs by a few ulp
HAND_RTOL = 1e-12


@pytest.fixture(scope="module")
def urdf_text() -> str:
    return build_robot(spec_from_dict(described())).urdf_text


def test_push_and_pull_reach_the_urdf(urdf_text):
    root = etree.fromstring(urdf_text.encode())
    recs = {el.get("name"): el for el in root.findall(f"{{{HP}}}cylinder")}
    assert sorted(recs) == ["fold", "lift"]
    lift = recs["lift"]
    push = 250e5 * math.pi * 0.11**2 / 4
    pull = 250e5 * math.pi * (0.11**2 - 0.07**2) / 4
    assert float(lift.get("push")) == pytest.approx(push, rel=HAND_RTOL)
    assert float(lift.get("pull")) == pytest.approx(pull, rel=HAND_RTOL)
    assert (lift.get("joint"), lift.get("loop")) == ("lift_stroke", "lift")
    assert float(lift.get("relief_pressure")) == 250e5
    joint = next(j for j in root.findall("joint") if j.get("name") == "lift_stroke")
    assert float(joint.find("limit").get("effort")) == pytest.approx(push, rel=HAND_RTOL)


def test_records_read_back(urdf_text):
    recs = read_loop_records("two_cyl.urdf", urdf_text).cylinders
    assert [(r.name, r.loop, r.joint, r.bore, r.rod) for r in recs] == \
        [("lift", "lift", "lift_stroke", 0.11, 0.07), ("fold", "fold", "fold_stroke", 0.1, 0.06)]


def _edit(text: str, old: str, new: str) -> str:
    assert old in text
    return text.replace(old, new, 1)


@pytest.mark.hostile
@pytest.mark.parametrize(("old", "new", "match"), [
    ('loop="lift" name="lift"', 'loop="lifter" name="lift"', r"loop='lifter' is no loop"),
    ('joint="lift_stroke"', 'joint="q2"', r"joint='q2' is no prismatic joint"),
    ('joint="lift_stroke"', 'joint="fold_stroke"', r"moves no member of loop 'lift'"),
    ('rod="0.07"', 'rod="0.2"', r"rod=0.2 m is not less than bore"),
    ('bore="0.11"', 'bore="-0.11"', r"bore='-0.11'; expected a finite number > 0"),
    ('bore="0.11"', 'bore="wide"', r"bore='wide'; expected a number"),
    ('loop="lift" name="lift"', 'loop="lift" colour="red" name="lift"',
     r"unknown attribute 'colour'"),
    ('relief_pressure="25000000.0"', 'relief_pressure="30000000.0"',
     r"push=.* disagrees with relief_pressure"),
    ('loop="fold" name="fold"', 'loop="fold" name="lift"', r"'lift' is recorded twice"),
])
def test_bad_records_are_refused_with_their_line(urdf_text, old, new, match):
    with pytest.raises(UrdfLoopError, match=match) as info:
        read_loop_records("two_cyl.urdf", _edit(urdf_text, old, new))
    assert "hp:cylinder" in str(info.value)


def _strip(text: str, *attrs: str) -> str:
    root = etree.fromstring(text.encode())
    for el in root.findall(f"{{{HP}}}cylinder"):
        for a in attrs:
            el.attrib.pop(a, None)
    return etree.tostring(root, encoding="unicode")


def test_a_record_with_only_the_sizes_derives_push_pull_and_zero_dead_volumes(urdf_text):
    """Another tool writes ``<hp:cylinder name loop joint bore rod relief_pressure/>``: the
    forces follow from relief × area (oracle: the closed forms written here), the dead volumes
    are 0 as in a description. Before, each missing number was "push=None; expected a number"."""
    text = _strip(urdf_text, "push", "pull", "dead_volume_bore", "dead_volume_rod")
    lift = next(r for r in read_loop_records("two_cyl.urdf", text).cylinders if r.name == "lift")
    assert lift.push == pytest.approx(250e5 * math.pi * 0.11**2 / 4, rel=HAND_RTOL)
    assert lift.pull == pytest.approx(250e5 * math.pi * (0.11**2 - 0.07**2) / 4, rel=HAND_RTOL)
    assert (lift.dead_volume_bore, lift.dead_volume_rod) == (0.0, 0.0)


@pytest.mark.hostile
@pytest.mark.parametrize(("attr", "unit"), [("bore", "m"), ("rod", "m"),
                                            ("relief_pressure", "Pa")])
def test_a_record_without_a_size_names_the_missing_attribute(urdf_text, attr, unit):
    with pytest.raises(UrdfLoopError, match=rf"hp:cylinder.*cylinder '(lift|fold)': no {attr} "
                       rf"attribute; expected a number \[{unit}\]"):
        read_loop_records("two_cyl.urdf", _strip(urdf_text, attr))
