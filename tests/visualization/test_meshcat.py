"""Tests of hybrid_pin.visualization._meshcat: meshcat imported on first use (the [viz] extra)."""

from __future__ import annotations

import sys

import pytest
from _arms import run_without

from hybrid_pin import visualization as vis_mod
from hybrid_pin.exceptions import MissingDependencyError


def test_missing_meshcat_raises_with_the_pip_command(forging_robot, monkeypatch):
    """Without meshcat, drawing, recording and serving say how to install the extra."""
    for name in ("meshcat", "meshcat.animation", "meshcat.geometry", "meshcat.servers",
                 "meshcat.servers.zmqserver", "umsgpack"):
        monkeypatch.setitem(sys.modules, name, None)  # import of it raises ImportError
    for call in (lambda: vis_mod.build_scene(forging_robot, vis_mod.compute_default_u(forging_robot)),
                 vis_mod.build_empty_scene_html,
                 vis_mod.LoopbackMeshcatServer,
                 lambda: vis_mod.read_marker_positions("<html></html>")):
        with pytest.raises(MissingDependencyError, match=r"pip install 'hybrid_pin\[viz\]'"):
            call()


def test_package_imports_without_meshcat():
    """``import hybrid_pin.visualization`` needs no meshcat until a scene is drawn."""
    proc = run_without(["meshcat", "umsgpack"], "import hybrid_pin.visualization as v\n"
                       "assert callable(v.run_view) and callable(v.add_view_arguments)\n")
    assert proc.returncode == 0, proc.stderr
