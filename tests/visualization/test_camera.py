"""Tests of hybrid_pin.visualization.camera: the fitted camera and ``--camera``."""

from __future__ import annotations

import numpy as np
import pytest
from _arms import fig8_input

from hybrid_pin import visualization as vis_mod

#: the fitted points use this fraction of the half field of view; the test allows all of it
HALF_FOV = np.radians(vis_mod.MESHCAT_FOV_DEG) / 2.0  # [rad]


def _link_origins(robot, S: np.ndarray) -> np.ndarray:
    import pinocchio as pin

    data = robot.model.createData()
    out = []
    for s in np.atleast_2d(S):
        pin.framesForwardKinematics(robot.model, data, s)
        out.extend(m.translation.copy() for m in data.oMi)
        out.extend(m.translation.copy() for m in data.oMf)
    return np.array(out)


def _angles_from_axis(points: np.ndarray, cam: np.ndarray) -> np.ndarray:
    axis = (np.asarray(vis_mod.CAMERA_TARGET) - cam) / np.linalg.norm(cam)
    d = points - cam
    return np.arccos(np.clip(d @ axis / np.linalg.norm(d, axis=1), -1.0, 1.0))


def test_fitted_camera_frames_a_pose_a_trajectory_and_a_larger_arm(forging_robot):
    pose = vis_mod.build_scene(forging_robot, np.array([0.5, 0.1, 0.15, 0.0]))
    t = np.linspace(0.0, 15.0, 16)  # q1 turns by pi: the arm sweeps both sides
    traj = vis_mod.build_scene(forging_robot, fig8_input(t), times=t)
    for scene in (pose, traj):
        pts = _link_origins(forging_robot, scene.configurations)
        assert _angles_from_axis(pts, scene.camera).max() < HALF_FOV
        # meshcat's camera looks from CAMERA_POSITION's direction
        np.testing.assert_allclose(np.cross(scene.camera, vis_mod.CAMERA_POSITION), 0.0,
                                   atol=1e-9)
    # the same arm 5 times larger (link origins scaled about the base) is seen from farther
    pts = _link_origins(forging_robot, pose.configurations)
    big, _ = vis_mod.fit_camera(5.0 * pts)
    small, _ = vis_mod.fit_camera(pts)
    assert np.linalg.norm(big) > 4.0 * np.linalg.norm(small)
    assert _angles_from_axis(5.0 * pts, big).max() < HALF_FOV


def test_fit_camera_keeps_every_point_inside_the_cone():
    rng = np.random.default_rng(14)
    pts = rng.uniform(-3.0, 3.0, (200, 3))
    cam, target = vis_mod.fit_camera(pts, direction=(1.0, -1.0, 0.5))
    np.testing.assert_array_equal(target, vis_mod.CAMERA_TARGET)
    assert _angles_from_axis(pts, cam).max() < HALF_FOV * vis_mod.CAMERA_MARGIN + 1e-12
    with pytest.raises(vis_mod.CameraError, match="direction"):
        vis_mod.fit_camera(pts, direction=(0.0, 0.0, 0.0))
