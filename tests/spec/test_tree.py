"""Tests of hybrid_pin.spec.tree: one namespace for the names of links, joints and frames."""

from __future__ import annotations

import re

import pytest
from _descriptions import forging_copy, set_at

from hybrid_pin import SpecError, spec_from_dict

CLASHES = [
    ("joint_named_like_link", set_at(("main_links", 1, "joint", "name"), "l1"),
     r"main_links\[l2\]\.joint\.name", r"main_links\[l1\]\.name"),
    ("member_joint_named_like_main_link", set_at(("loops", 0, "lk1", "joint", "name"), "l3"),
     r"loops\[theta1\]\.lk1\.joint\.name", r"main_links\[l3\]\.name"),
    ("cut_named_like_link", set_at(("loops", 0, "closure", "joint"), "l12"),
     r"loops\[theta1\]\.closure\.joint", r"loops\[theta1\]\.lk2\.name"),
    ("end_effector_named_like_cut", set_at(("end_effector", "name"), "m1"),
     r"end_effector\.name", r"loops\[theta1\]\.closure\.joint"),
]


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize(("label", "mutate", "field", "other"),
                         [pytest.param(*c, id=c[0]) for c in CLASHES])
def test_names_are_unique_across_links_joints_and_frames(label, mutate, field, other):
    """A joint named like a link ("Several frames match" in Pinocchio): SpecError naming both."""
    data = forging_copy()
    mutate(data)
    with pytest.raises(SpecError, match=field) as info:
        spec_from_dict(data)
    assert re.search(field, info.value.field)
    assert re.search(other, info.value.expected), info.value.expected


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
def test_derived_frame_names_are_claimed():
    """The generator's ``<end effector>_joint`` and 6d ``<member>__cut`` names collide too."""
    data = forging_copy()
    data["main_links"][3]["joint"]["name"] = "E_joint"
    data["actuated"][3] = "E_joint"
    with pytest.raises(SpecError, match=r"^end_effector\.name.*main_links\[l4\]\.joint\.name "
                                        r"has the end effector's fixed joint 'E_joint'"):
        spec_from_dict(data)
    data = forging_copy()
    data["loops"][0]["closure"]["kind"] = "6d"  # theta1's predecessor l12 is split: l12__cut
    data["end_effector"]["name"] = "l12__cut"
    with pytest.raises(SpecError, match=r"^loops\[theta1\]\.closure\.kind.*end_effector\.name "
                                        r"has the split body of this 6d closure 'l12__cut'"):
        spec_from_dict(data)
