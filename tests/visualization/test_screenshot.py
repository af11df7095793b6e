"""Tests of hybrid_pin.visualization.screenshot: headless Chromium draws the robot."""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

import numpy as np
import pytest

from hybrid_pin import visualization as vis_mod

#: a pixel "differs" when one RGB channel changes by more than this (0..1 scale; rendering
#: noise of SwiftShader between identical scenes is 0)
PIXEL_TOL = 0.05
#: half-size of the window checked around a projected robot point [px]
PROBE_HALF = 4

CHROMIUM = shutil.which("chromium")


def _screenshot(html: Path, png: Path, profile: Path) -> subprocess.Popen:
    return subprocess.Popen(
        [CHROMIUM, "--headless", "--no-sandbox", "--enable-unsafe-swiftshader", "--disable-gpu",
         "--disable-background-networking", "--disable-component-update", "--disable-sync",
         "--no-first-run", f"--user-data-dir={profile}", "--window-size=800,600",
         "--virtual-time-budget=8000", f"--screenshot={png}", html.resolve().as_uri()],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)


def _project(points: np.ndarray, width: int, height: int, cam: np.ndarray) -> np.ndarray:
    """Pixels of world points [m] seen by meshcat's default perspective camera (fov 75 deg)
    placed at ``cam`` and looking at the origin with z up."""
    cam = np.asarray(cam, dtype=float)
    fwd = -cam / np.linalg.norm(cam)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, fwd)
    d = points - cam
    depth = d @ fwd
    tan_half = np.tan(np.radians(75.0) / 2.0)
    x_ndc = (d @ right) / (depth * tan_half * width / height)
    y_ndc = (d @ up) / (depth * tan_half)
    return np.column_stack([(x_ndc + 1.0) / 2.0 * width, (1.0 - y_ndc) / 2.0 * height])


@pytest.mark.skipif(shutil.which("chromium") is None,
                    reason="Chromium is not installed (.ci/run installs Debian chromium)")
def test_chromium_draws_the_robot(forging_robot, tmp_path):
    from matplotlib.image import imread

    poses = {"a": np.array([0.0, 0.1, 0.15, 0.0]), "b": np.array([0.9, 0.3, 0.05, 1.0])}
    htmls = {"empty": tmp_path / "empty.html"}
    scenes = {}
    cam = vis_mod.build_scene(forging_robot, poses["a"]).camera  # one camera, so the grid is the same
    for key, u in poses.items():
        scenes[key] = vis_mod.build_scene(forging_robot, u, camera=cam)
        htmls[key] = scenes[key].write_html(tmp_path / f"{key}.html")
    htmls["empty"].write_text(vis_mod.build_empty_scene_html(cam), encoding="utf-8")
    procs = {k: _screenshot(h, tmp_path / f"{k}.png", tmp_path / f"profile_{k}")
             for k, h in htmls.items()}
    for key, proc in procs.items():
        assert proc.wait(timeout=120) == 0, key
    img = {k: imread(tmp_path / f"{k}.png")[..., :3] for k in htmls}
    height, width = img["empty"].shape[:2]
    assert (width, height) == (800, 600)
    for key in poses:
        changed = np.abs(img[key] - img["empty"]).max(axis=2) > PIXEL_TOL
        # points on the bodies: column middle, boom middle, gripper centre
        import pinocchio as pin

        s = scenes[key].configurations[0]
        data = forging_robot.model.createData()
        pin.framesForwardKinematics(forging_robot.model, data, s)
        j = forging_robot.model.getJointId
        pts = np.array([
            [0.0, 0.0, 0.15],
            0.5 * (data.oMi[j("q2")].translation + data.oMi[j("q3")].translation),
            data.oMi[j("q4")].act(np.array([0.1, 0.0, 0.0])),
        ])
        for (px, py), pt in zip(_project(pts, width, height, cam), pts):
            x, y = int(round(px)), int(round(py))
            window = changed[y - PROBE_HALF:y + PROBE_HALF + 1, x - PROBE_HALF:x + PROBE_HALF + 1]
            assert window.size and window.mean() > 0.5, (key, pt, (x, y), window.mean())
    diff_ab = np.abs(img["a"] - img["b"]).max(axis=2) > PIXEL_TOL
    assert diff_ab.mean() > 0.005  # the two poses are drawn differently
