"""Tests of hybrid_pin.examples: the example arms are what they claim to be."""

from __future__ import annotations

import math

import pytest

from hybrid_pin import examples


def test_bennett_closed_form_is_a_bennett_relation() -> None:
    """The example obeys the Bennett condition and its output derivative is -sin θ2 / sin θ1."""
    g = examples.BENNETT
    assert math.sin(g["alpha"]) / g["a"] == pytest.approx(math.sin(g["beta"]) / g["b"], rel=1e-15)
    for t1 in (0.3, 1.0, 2.0, -0.7):
        t2, h = examples.bennett_output_angle(t1), 1e-6
        fd = (examples.bennett_output_angle(t1 + h) - examples.bennett_output_angle(t1 - h)) / 2 / h
        assert fd == pytest.approx(-math.sin(t2) / math.sin(t1), rel=1e-8)
