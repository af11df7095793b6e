"""The loader crane example (robots/examples/loader_crane): a description on ``cylinders:``.

Oracles: ``check`` passes on the description and on its committed URDF; the URDF loaded
without the YAML has the same cylinders and assembles to the same states; the boom angles from
the law of cosines on each cylinder triangle (pins and closed length + stroke written out here).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from _arms import ROOT
from _cli import run_cli

import hybrid_pin
from hybrid_pin import cylinders

FOLDER = ROOT / "robots" / "examples" / "loader_crane"
YAML, URDF = FOLDER / "loader_crane.yaml", FOLDER / "loader_crane.urdf"
#: assembly converges to 1e-12 on the closure; angles follow to round-off [rad]
ANGLE_TOL = 1e-9
STROKES = ((0.0, 0.0), (0.55, 0.325), (1.1, 0.65))


@pytest.fixture(scope="module")
def crane():
    return hybrid_pin.load(YAML)


def test_check_passes_on_the_description_and_its_urdf(capsys):
    for path in (YAML, URDF):
        code, out, _ = run_cli(["check", str(path)], capsys)
        assert code == 0 and "loop lift" in out and "loop fold" in out


def test_the_committed_urdf_is_the_description(crane):
    loaded = hybrid_pin.load(URDF)
    assert cylinders(loaded) == cylinders(crane)
    assert loaded.u_names == crane.u_names
    for lift, fold in STROKES:
        u = np.array([0.3, lift, fold, 0.7])
        assert np.max(np.abs(loaded.assemble(u) - crane.assemble(u))) < ANGLE_TOL


def _triangle_angle(pivot, base_pin, lever, length):
    """Joint angle [rad] of a link on a four-bar whose cylinder spans base_pin (in the base
    frame) to lever (in the link frame) at pin-to-pin ``length``: the angle at the pivot from
    the law of cosines, minus the pins' own angles (the branch with the lever turned up)."""
    d1 = math.hypot(base_pin[0] - pivot[0], base_pin[1] - pivot[1])
    d2 = math.hypot(*lever)
    alpha1 = math.atan2(base_pin[1] - pivot[1], base_pin[0] - pivot[0])
    beta = math.atan2(lever[1], lever[0])
    return alpha1 + math.acos((d1 * d1 + d2 * d2 - length * length) / (2 * d1 * d2)) - beta


def test_boom_angles_follow_the_cylinder_triangles(crane):
    iz = {n: crane.z_idx[k] for k, n in enumerate(crane.z_names)}
    for lift, fold in STROKES:
        s = crane.assemble(np.array([0.0, lift, fold, 0.0]))
        q_main = _triangle_angle((0.15, 2.0), (0.25, 0.2), (0.9, -0.25), 1.50 + lift)
        q_outer = _triangle_angle((2.5, 0.0), (1.0, -0.3), (0.35, -0.15), 1.18 + fold)
        assert s[iz["q_main"]] == pytest.approx(q_main, abs=ANGLE_TOL)
        assert s[iz["q_outer"]] == pytest.approx(q_outer, abs=ANGLE_TOL)
    # the commented ranges: main boom -15 .. +70 deg, outer boom -125 .. -7.6 deg
    lo = crane.assemble(np.zeros(4))
    hi = crane.assemble(np.array([0.0, 1.1, 0.65, 0.0]))
    assert math.degrees(lo[iz["q_main"]]) == pytest.approx(-15.1, abs=0.1)
    assert math.degrees(hi[iz["q_main"]]) == pytest.approx(70.25, abs=0.1)
    assert math.degrees(lo[iz["q_outer"]]) == pytest.approx(-125.2, abs=0.1)
    assert math.degrees(hi[iz["q_outer"]]) == pytest.approx(-7.6, abs=0.1)
