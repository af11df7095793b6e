"""Tests of hybrid_pin.spec.links: a link's joint (origin and axis, or a DH row)."""

from __future__ import annotations

import copy

import numpy as np
import pytest
from _descriptions import dh_arm_description

import hybrid_pin
from hybrid_pin import SpecError


def test_dh_row_with_axis_is_rejected():
    """A DH joint turns about z by definition: an explicit axis is an error naming it."""
    data = dh_arm_description()
    data["main_links"][1]["joint"]["axis"] = [0, 0, 1]
    with pytest.raises(SpecError, match=r"main_links\[l2\]\.joint\.axis"):
        hybrid_pin.spec_from_dict(data)


def test_an_origin_beside_a_dh_row_is_a_placement_before_the_row():
    """A DH joint's ``origin`` is applied before its row (the guide's "base offset"): a pure
    translation t on the first joint moves the tool by exactly t at any u (oracle: the two
    arms' forward kinematics, Pinocchio's)."""
    plain = dh_arm_description()
    offset = copy.deepcopy(plain)
    offset["main_links"][0]["joint"]["origin"] = {"xyz": [0.1, 0.0, 0.5]}
    r0, r1 = (hybrid_pin.build_robot(hybrid_pin.spec_from_dict(d)) for d in (plain, offset))
    for u in (np.zeros(3), np.array([0.3, -0.2, 0.1]), np.array([-1.2, 0.7, 0.05])):
        shift = r1.frame_position(r1.assemble(u)) - r0.frame_position(r0.assemble(u))
        assert np.allclose(shift, [0.1, 0.0, 0.5], rtol=0.0, atol=1e-12)
