"""Tests of hybrid_pin.visualization.scene: the arm, its closure markers, its meshes."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest
from _arms import fig8_input
from _descriptions import FOUR_BAR, GRBDA_LOOP, write_stl
from _scenes import command_types

import hybrid_pin
from hybrid_pin import visualization as vis_mod
from hybrid_pin.description.urdfplus import build_tree_model
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.model import HybridModel
from hybrid_pin.robot import HybridRobot

#: two copies of a closed cut point coincide to assembly precision (ASSEMBLY_TOL is 1e-12;
#: positions pass through msgpack as float64), far below anything visible
MARKER_COINCIDENCE_TOL = 1e-9  # [m]
#: a perturbation of 0.05 rad on a loop joint opens its cut by centimetres
VISIBLE_GAP = 1e-3  # [m]


def test_closure_markers_coincide_at_every_frame_of_the_exported_scene(forging_robot):
    t = np.linspace(0.0, 2.0, 21)
    scene = vis_mod.build_scene(forging_robot, fig8_input(t), times=t)
    markers = vis_mod.read_marker_positions(scene.html)  # read back from the HTML itself
    assert sorted(markers) == sorted(lp.name for lp in forging_robot.loops)
    for name, pos in markers.items():
        assert pos.shape == (t.size, 2, 3), name
        gap = np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1)
        assert gap.max() < MARKER_COINCIDENCE_TOL, (name, gap.max())
        np.testing.assert_array_equal(pos, scene.marker_positions[name])
    # the markers do move with the arm (q1 turns by 0.42 rad), so the animation is real
    moved = np.linalg.norm(markers["theta1"][-1, 0] - markers["theta1"][0, 0])
    assert moved > 0.05


@pytest.mark.parametrize("arm", ["A", "B", "C", "D", "A_cylinder", "mixed"])
def test_closure_markers_coincide_for_every_loop_type(example_robots, arm):
    rob = example_robots[arm]
    u0 = vis_mod.compute_default_u(rob)
    U = np.tile(u0, (5, 1))
    k = next(i for i, n in enumerate(rob.u_names) if rob.joint_types[n] == "revolute")
    U[:, k] += np.linspace(0.0, 0.2, 5)  # turn the first actuated revolute joint
    scene = vis_mod.build_scene(rob, U)
    markers = vis_mod.read_marker_positions(scene.html)
    assert sorted(markers) == sorted(lp.name for lp in rob.loops)
    for name, pos in markers.items():
        assert pos.shape == (5, 2, 3)
        assert np.linalg.norm(pos[:, 0] - pos[:, 1], axis=1).max() < MARKER_COINCIDENCE_TOL, name


def test_markers_show_a_gap_when_a_loop_is_open(forging_robot):
    s = forging_robot.assemble(fig8_input(np.array([0.0]))[0])
    opened = s.copy()
    q11 = forging_robot.model.joints[forging_robot.model.getJointId("q11")].idx_q
    opened[q11] += 0.05  # the barrel of theta1 turns: its rod tip leaves the pin on l2
    scene = vis_mod.build_scene(forging_robot, configurations=np.vstack([s, opened]),
                                times=np.array([0.0, 1.0]))
    markers = vis_mod.read_marker_positions(scene.html)
    gap = np.linalg.norm(markers["theta1"][:, 0] - markers["theta1"][:, 1], axis=1)
    assert gap[0] < MARKER_COINCIDENCE_TOL
    assert gap[1] > VISIBLE_GAP


def test_still_pose_has_no_animation_and_its_markers_coincide(forging_robot):
    scene = vis_mod.build_scene(forging_robot, np.array([0.3, 0.2, 0.1, 0.0]))
    assert "set_animation" not in command_types(scene.html)
    for name, pos in vis_mod.read_marker_positions(scene.html).items():
        assert pos.shape == (1, 2, 3)
        assert np.linalg.norm(pos[0, 0] - pos[0, 1]) < MARKER_COINCIDENCE_TOL, name


@pytest.mark.hostile
def test_visual_model_never_resolves_a_mesh_outside(tmp_path):
    """The second guard: a URDF text with a mesh outside its folder (handed over in memory,
    past the loader) is refused by the scene before meshcat could embed the file."""
    pytest.importorskip("meshcat")
    from hybrid_pin.visualization.scene import build_visual_model

    outside = write_stl(tmp_path / "secret" / "private.stl")
    robot = hybrid_pin.load(FOUR_BAR, assembly_modes={GRBDA_LOOP: 1})
    text = robot.urdf_text.replace(
        '<link name="link2">',
        f'<link name="link2"><visual><geometry><mesh filename="{outside}"/></geometry></visual>')
    # a model as a caller could build it (the loader would refuse the file)
    model = HybridModel(build_tree_model(text, "robot.urdf"), robot.records,
                        urdf_path=tmp_path / "robot" / "robot.urdf", urdf_text=text)
    with pytest.raises(HybridPinError, match=r"outside the URDF's folder.*not drawn"):
        build_visual_model(HybridRobot(model))


#: the recorded transforms pass through msgpack as float32 or float64; both agree far below this
SCALE_TOL = 1e-6  # [-] and [m]


def _recorded_matrix(recorder, path: str) -> np.ndarray:
    import umsgpack

    data = umsgpack.unpackb(recorder._node(path).transform)
    return np.asarray(data["matrix"], dtype=float).reshape(4, 4).T  # meshcat: column-major


@pytest.mark.parametrize("filename", ["meshes/part.stl", "package://hand_arm/meshes/part.stl"])
def test_a_scaled_mesh_is_drawn_at_its_urdf_scale_as_pinocchio_draws_it(tmp_path, filename):
    """A CAD mesh in millimetres carries ``scale="0.001 ..."`` in the URDF: the scene draws it
    at that scale. Oracle: Pinocchio's own MeshcatVisualizer.display, recorded the same way
    (it applies ``meshScale`` to each visual's transform); before the fix the scene sent the
    bare placement, so the mesh came out 1000 times too large. The mesh is found from the
    URDF's folder (a relative path, a package beside the URDF), not from the working folder
    (pytest's): before, both were "could not be found"."""
    meshcat = pytest.importorskip("meshcat")
    from pinocchio.visualize import MeshcatVisualizer

    from hybrid_pin.visualization.html import SceneRecorder
    from hybrid_pin.visualization.scene import build_visual_model, draw_robot

    write_stl(tmp_path / filename.removeprefix("package://"))
    text = FOUR_BAR.read_text(encoding="utf-8").replace(
        '<link name="link2">',
        '<link name="link2"><visual><origin xyz="0.1 0 0" rpy="0.3 0 0.2"/><geometry>'
        f'<mesh filename="{filename}" scale="0.001 0.002 0.003"/></geometry></visual>', 1)
    urdf = tmp_path / "scaled.urdf"
    urdf.write_text(text, encoding="utf-8")
    robot = hybrid_pin.load(urdf, assembly_modes={GRBDA_LOOP: 1})
    s = robot.assemble(np.full(robot.n_u, 0.2))
    ours = SceneRecorder()
    draw_robot(meshcat.Visualizer(window=ours), robot, s[None, :])
    theirs = SceneRecorder()
    viz = MeshcatVisualizer(robot.model, None, build_visual_model(robot))
    viz.initViewer(viewer=meshcat.Visualizer(window=theirs), loadModel=True)
    viz.display(s)
    mesh = next(g for g in viz.visual_model.geometryObjects if g.meshPath.endswith(".stl"))
    path = "/meshcat/" + viz.getViewerNodeName(mesh, pin.GeometryType.VISUAL)
    expected = _recorded_matrix(theirs, path)
    np.testing.assert_allclose(np.linalg.norm(expected[:3, :3], axis=0), [0.001, 0.002, 0.003],
                               rtol=SCALE_TOL)  # the oracle does scale
    np.testing.assert_allclose(_recorded_matrix(ours, path), expected, atol=SCALE_TOL)
