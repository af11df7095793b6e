"""Tests of hybrid_pin.spec.links: a link's joint (origin and axis, or a DH row)."""

from __future__ import annotations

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
