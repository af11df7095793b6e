"""Tests of hybrid_pin.visualization.html: the standalone HTML page."""

from __future__ import annotations

import numpy as np
from _arms import fig8_input
from _scenes import command_types

from hybrid_pin import visualization as vis_mod


def test_exported_html_is_standalone_and_animation_comes_last(forging_robot):
    t = np.linspace(0.0, 1.0, 5)
    html = vis_mod.build_scene(forging_robot, fig8_input(t), times=t).html
    assert "ws://" not in html.split("hybrid-pin-commands")[1]  # nothing connects to a server
    assert "<script src" not in html  # the viewer script is inlined
    types = command_types(html)
    assert types[-1] == "set_animation" and types.count("set_animation") == 1
    assert types.count("set_object") >= 12 + 2 * len(forging_robot.loops) + 1  # bodies, markers, triad
