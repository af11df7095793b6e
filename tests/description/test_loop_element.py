"""Tests of hybrid_pin.description.loop_element: one ``<loop>`` record of a URDF+ file.

Oracle: the URDF+ form of a loop (predecessor, successor, axis; docs/guide/urdf.md), each
required child removed by hand from the project's four-bar."""

from __future__ import annotations

from pathlib import Path

import pytest
from lxml import etree

from hybrid_pin import UrdfLoopError
from hybrid_pin.description.urdf_loops import read_loop_records

FOUR_BAR = Path(__file__).parents[1] / "data" / "urdfplus" / "four_bar.urdf"


@pytest.mark.hostile
@pytest.mark.parametrize(("child", "what"), [
    ("axis", r'<axis xyz="X Y Z"/>, the pin axis'),
    ("predecessor", r'<predecessor link="LINK"><origin xyz="X Y Z"/></predecessor>, the cut '
                    r"point in that link's frame \[m\]"),
    ("successor", r'<successor link="LINK"><origin xyz="X Y Z"/></successor>'),
])
def test_a_loop_without_a_required_child_says_what_to_write(child, what):
    """A missing ``<axis>`` used to be only "'j4' has no <axis>"; it now shows the element."""
    root = etree.parse(str(FOUR_BAR)).getroot()
    loop = root.find("loop")
    loop.remove(loop.find(child))
    with pytest.raises(UrdfLoopError, match=rf"has no <{child}>; expected {what}"):
        read_loop_records("four_bar.urdf", etree.tostring(root, encoding="unicode"))
