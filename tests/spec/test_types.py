"""Tests of hybrid_pin.spec.types: the frozen description and its reserved names."""

from __future__ import annotations

import re

import pytest
from _arms import EXAMPLE_BUILDERS

import hybrid_pin
from hybrid_pin import SpecError, examples


@pytest.mark.hostile
@pytest.mark.parametrize("where", ["end_effector", "member", "closure_joint", "main_joint"])
def test_cut_frame_names_are_reserved_in_a_description(where, tmp_path):
    """A name a derived cut frame takes (closing_<loop>_1/_2 and their _joint) is refused at
    the spec, naming the field: generate --cut-frames never writes a URDF check refuses."""
    data = EXAMPLE_BUILDERS["A"]()
    loop = data["loops"][0]
    name = loop["name"]
    field = {"end_effector": "end_effector.name",
             "member": f"loops[{name}].lk2.name",
             "closure_joint": f"loops[{name}].closure.joint",
             "main_joint": f"main_links[{data['main_links'][0]['name']}].joint.name"}[where]
    if where == "end_effector":
        data["end_effector"]["name"] = f"closing_{name}_1"
    elif where == "member":
        loop["lk2"]["name"] = f"closing_{name}_2"
    elif where == "closure_joint":
        loop["closure"]["joint"] = f"closing_{name}_1_joint"
    else:
        old = data["main_links"][0]["joint"]["name"]
        data["main_links"][0]["joint"]["name"] = f"closing_{name}_2_joint"
        data["actuated"] = [f"closing_{name}_2_joint" if j == old else j
                            for j in data["actuated"]]
    with pytest.raises(SpecError, match=rf"{re_escape(field)}: got 'closing_{name}_"
                                        r".*reserved for hybrid-pin generate --cut-frames"):
        hybrid_pin.spec_from_dict(data)


def re_escape(text: str) -> str:

    return re.escape(text)


def test_spec_is_frozen():
    """Specs are frozen dataclasses."""
    spec = hybrid_pin.spec_from_dict(examples.single_loop_arm("A"))
    with pytest.raises(AttributeError):
        spec.name = "other"  # type: ignore[misc]
