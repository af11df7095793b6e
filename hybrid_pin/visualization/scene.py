"""The meshcat scene of a hybrid robot: its links, its loop closure markers, its end effector.

The scene holds the URDF's visual shapes (drawn by Pinocchio's ``MeshcatVisualizer``), two
markers per loop — a small sphere at the closure frame C on the predecessor side and a larger,
translucent one at C on the successor side, so that a gap between the two copies of the cut
point shows — and a triad at the end-effector frame. A trajectory of u is assembled frame by
frame and played as a meshcat animation, markers included.

:func:`draw_robot` draws into any ``meshcat.Visualizer`` (live or recorded); :func:`build_scene`
records it as standalone HTML (:mod:`hybrid_pin.visualization.html`);
:func:`read_marker_positions` reads the marker positions back from such a file, one row per
animation frame, for tests and for checking a file someone sent you.
"""

from __future__ import annotations

import logging
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin._files import write_text
from hybrid_pin.exceptions import HybridPinError, short_repr
from hybrid_pin.robot import HybridRobot
from hybrid_pin.visualization._meshcat import require_meshcat
from hybrid_pin.visualization.camera import (
    CAMERA_POSITION,
    camera_in_meshcat_frame,
    fit_camera,
)
from hybrid_pin.visualization.html import SceneRecorder, read_commands

__all__ = [
    "MARKER_ROOT",
    "PRED_MARKER_RADIUS",
    "SUCC_MARKER_RADIUS",
    "PRED_MARKER_COLOUR",
    "SUCC_MARKER_COLOUR",
    "SUCC_MARKER_OPACITY",
    "EE_TRIAD_SCALE",
    "FPS",
    "GHOST_PREFIX",
    "GHOST_OPACITY",
    "GHOST_COLOUR",
    "Scene",
    "build_visual_model",
    "draw_robot",
    "build_scene",
    "build_empty_scene_html",
    "read_marker_positions",
]

log = logging.getLogger(__name__)

#: meshcat node under which the markers are drawn
MARKER_ROOT = "/meshcat/hybrid_pin"
#: marker radii [m]: the successor copy is larger and translucent, so both show when they meet
PRED_MARKER_RADIUS = 0.025
#: radius of the successor's (larger, translucent) pin marker [m]
SUCC_MARKER_RADIUS = 0.035
#: colour of the predecessor's pin marker (red)
PRED_MARKER_COLOUR = 0xD62728  # red
#: colour of the successor's pin marker (gold)
SUCC_MARKER_COLOUR = 0xFFD700  # gold
#: opacity of the successor's pin marker
SUCC_MARKER_OPACITY = 0.45
#: length of the end-effector triad's axes [m]
EE_TRIAD_SCALE = 0.15
#: ``view --branches``: each loop's mirror state is drawn under ``/meshcat/ghost_<loop>``
#: (bodies under ``visuals/``, closure markers under ``closures/<loop>/pred|succ``), one
#: translucent colour
GHOST_PREFIX = "/meshcat/ghost_"
#: opacity of a mirror-branch ghost
GHOST_OPACITY = 0.3
#: colour of a mirror-branch ghost (RGB 0..1)
GHOST_COLOUR = (0.35, 0.55, 0.95)  # light blue (RGB 0..1)
#: animation key rate: key times are t [s] x FPS frames
FPS = 30


@dataclass(frozen=True)
class Scene:
    """An exported scene and what was put in it.

    Attributes:
        html: the standalone HTML page (opens without a server).
        times: (N,) animation key times [s] (``[0.0]`` for a still pose).
        configurations: (N, nq) assembled configurations s, Pinocchio order.
        marker_positions: ``{loop name: (N, 2, 3)}`` world positions [m] of the predecessor-
            and successor-side closure markers at each frame.
        ee_positions: (N, 3) world position [m] of the end-effector frame at each frame.
        camera: (3,) world position [m] of the camera (fitted or given); it looks at the
            origin (:mod:`hybrid_pin.visualization.camera`).
    """

    html: str
    times: np.ndarray
    configurations: np.ndarray
    marker_positions: dict[str, np.ndarray]
    ee_positions: np.ndarray
    camera: np.ndarray

    def write_html(self, path: str | Path, *, inputs: Sequence[str | Path] = (),
                   force: bool = False) -> Path:
        """Write :attr:`html` to ``path`` (parent folders are created) and return the path.

        The write is atomic and refuses a symlink, a directory, one of ``inputs`` and (unless
        ``force``) an existing file that hybrid_pin did not write (:mod:`hybrid_pin._files`).
        """
        path = write_text(path, self.html, inputs=inputs, force=force)
        log.info("wrote %s", path)
        return path


def build_visual_model(robot: HybridRobot) -> pin.GeometryModel:
    """The visual geometry (boxes, cylinders, spheres, meshes) of the robot's URDF.

    A mesh is drawn, and so embedded into a recorded page (``view --html``), only when the file
    Pinocchio resolved lies inside the URDF's folder, symlinks resolved (the loader already
    refuses other mesh file names, :func:`hybrid_pin.description.urdf_checks.check_mesh_filename`;
    this is checked again on the resolved path, so no other file of the machine reaches a page).

    Raises:
        HybridPinError: no URDF text, Pinocchio cannot read the visuals, or a mesh resolved
            outside the URDF's folder (naming the geometry and the path).
    """
    if not robot.urdf_text:
        raise HybridPinError(f"robot {robot.name!r} has no URDF text to take visuals from")
    source = robot.urdf_path if robot.urdf_path is not None else Path(".")
    folder = os.path.realpath(os.path.dirname(os.path.abspath(str(source))))
    try:  # relative meshes and package://PKG/ from the URDF's folder, not the working one
        visual_model = pin.buildGeomFromUrdfString(robot.model, robot.urdf_text,
                                                   pin.GeometryType.VISUAL, package_dirs=[folder])
    except Exception as exc:  # pinocchio raises RuntimeError/ValueError
        raise HybridPinError(
            f"Pinocchio could not read the visuals of {robot.name!r}: {exc} (a mesh is looked "
            f"up from the URDF's folder {short_repr(folder)}: a relative path, or "
            "package://PKG/PATH with PKG a folder there or on ROS_PACKAGE_PATH)") from exc
    for obj in visual_model.geometryObjects:
        mesh = str(obj.meshPath or "")
        if not mesh or ("/" not in mesh and "." not in mesh):  # a primitive ("BOX", ...)
            continue
        real = os.path.realpath(mesh)
        if os.path.commonpath([folder, real]) != folder or real == folder:
            raise HybridPinError(
                f"robot {robot.name!r}: the mesh of visual {short_repr(obj.name)} resolves to "
                f"{short_repr(real)}, outside the URDF's folder {short_repr(folder)}; it is not "
                "drawn nor embedded (a mesh must be a package:// URI or a path inside the "
                "URDF's folder)")
    return visual_model


def _scaled(placement: pin.SE3, geometry: pin.GeometryObject) -> np.ndarray:
    """The (4, 4) meshcat transform of a visual: its world placement with the URDF's mesh
    ``scale`` applied (as Pinocchio's MeshcatVisualizer.display does; a CAD mesh in mm has
    scale 0.001)."""
    return placement.homogeneous @ np.diag([*np.asarray(geometry.meshScale, float), 1.0])


def _set_camera(vis: Any, position: np.ndarray) -> None:
    vis["/Cameras/default/rotated/<object>"].set_property(
        "position", camera_in_meshcat_frame(position))


def draw_robot(vis: Any, robot: HybridRobot, configurations: np.ndarray,
               times: np.ndarray | None = None, camera: Sequence[float] | np.ndarray | None = None,
               ghosts: Mapping[str, np.ndarray] | None = None,
               ) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray]:
    """Draw the robot, its closure markers and the end-effector triad into a meshcat viewer.

    The first configuration is the still scene; with more than one, an animation with one key
    per configuration is set (markers and triad included), keyed at ``times``. The camera
    stands at ``camera`` or, by default, where :func:`~hybrid_pin.visualization.camera.fit_camera`
    puts it so that every joint, frame and visual origin of every configuration is in view.

    Args:
        vis: a ``meshcat.Visualizer`` (live, or over a :class:`SceneRecorder`).
        robot: the hybrid robot.
        configurations: (N, nq) assembled configurations s.
        times: (N,) increasing key times [s]; default ``k / FPS``.
        camera: (3,) world camera position [m]; default: fitted to the robot.
        ghosts: ``{loop: (nq,) s}``: still states drawn translucent (:data:`GHOST_OPACITY`)
            under ``GHOST_PREFIX + loop`` with their closure markers (``view --branches``: the
            state with that loop's branch flipped); the fitted camera keeps them in view.

    Returns:
        ``({loop: (N, 2, 3)}, (N, 3), (3,))``: marker and end-effector world positions [m]
        and the camera's world position [m].

    Raises:
        MissingDependencyError: meshcat is not installed.
    """
    meshcat = require_meshcat()
    mg = meshcat.geometry
    from pinocchio.visualize import MeshcatVisualizer  # imports meshcat itself

    S = np.atleast_2d(np.asarray(configurations, dtype=float))
    if S.shape[1] != robot.nq:
        raise ValueError(f"configurations have {S.shape[1]} columns; robot {robot.name!r} has "
                         f"nq={robot.nq}")
    n = S.shape[0]
    times = np.arange(n, dtype=float) / FPS if times is None else np.asarray(times, float)
    if times.shape != (n,):
        raise ValueError(f"times has shape {times.shape}; expected ({n},)")
    model = robot.model
    visual_model = build_visual_model(robot)
    viz = MeshcatVisualizer(model, None, visual_model)
    viz.initViewer(viewer=vis, loadModel=True)
    markers = vis[MARKER_ROOT]
    for lp in robot.loops:
        markers[f"closures/{lp.name}/pred"].set_object(
            mg.Sphere(PRED_MARKER_RADIUS), mg.MeshLambertMaterial(color=PRED_MARKER_COLOUR))
        markers[f"closures/{lp.name}/succ"].set_object(
            mg.Sphere(SUCC_MARKER_RADIUS),
            mg.MeshLambertMaterial(color=SUCC_MARKER_COLOUR, opacity=SUCC_MARKER_OPACITY,
                                   transparent=True))
    markers["end_effector"].set_object(mg.triad(EE_TRIAD_SCALE))

    data = model.createData()
    geom_data = pin.GeometryData(visual_model)
    geom_nodes = [viz.getViewerNodeName(g, pin.GeometryType.VISUAL)
                  for g in visual_model.geometryObjects]
    marker_pos = {lp.name: np.empty((n, 2, 3)) for lp in robot.loops}
    ee_pos = np.empty((n, 3))
    anim = meshcat.animation.Animation(default_framerate=FPS) if n > 1 else None
    seen: list[np.ndarray] = []  # world points [m] the fitted camera keeps in view

    def place(target: Any, k: int) -> None:
        pin.forwardKinematics(model, data, S[k])
        pin.updateFramePlacements(model, data)
        pin.updateGeometryPlacements(model, data, visual_model, geom_data)
        for node, g, placement in zip(geom_nodes, visual_model.geometryObjects, geom_data.oMg):
            target[node].set_transform(_scaled(placement, g))
        for lp in robot.loops:
            for side, fid in ((0, lp.pred_frame), (1, lp.succ_frame)):
                pos = data.oMf[fid].translation
                marker_pos[lp.name][k, side] = pos
                mat = np.eye(4)
                mat[:3, 3] = pos
                target[f"{MARKER_ROOT}/closures/{lp.name}/{'pred' if side == 0 else 'succ'}"] \
                    .set_transform(mat)
        ee_pos[k] = data.oMf[robot.ee_frame].translation
        seen.append(np.array([m.translation for m in (*data.oMi, *data.oMf, *geom_data.oMg)]))
        target[f"{MARKER_ROOT}/end_effector"].set_transform(data.oMf[robot.ee_frame].homogeneous)

    for loop, s_ghost in (ghosts or {}).items():
        seen.append(_draw_ghost(vis, robot, visual_model, GHOST_PREFIX + loop, s_ghost))
    place(vis, 0)
    if anim is not None:
        for k in range(n):
            place(anim.at_frame(vis, float(times[k] * FPS)), k)
        vis.set_animation(anim, play=True, repetitions=1)
    cam = fit_camera(np.concatenate(seen))[0] if camera is None else np.asarray(camera, float)
    _set_camera(vis, cam)
    return marker_pos, ee_pos, cam


def _draw_ghost(vis: Any, robot: HybridRobot, visual_model: pin.GeometryModel, root: str,
                s: np.ndarray) -> np.ndarray:
    """Draw the still state ``s`` translucent under the node ``root``; its world points [m]."""
    meshcat = require_meshcat()
    mg = meshcat.geometry
    from pinocchio.visualize import MeshcatVisualizer

    model = robot.model
    viz = MeshcatVisualizer(model, None, visual_model)
    viz.initViewer(viewer=vis, loadModel=False)
    viz.loadViewerModel(rootNodeName=root.removeprefix("/meshcat/"),
                        visual_color=[*GHOST_COLOUR, GHOST_OPACITY])
    data = model.createData()
    geom_data = pin.GeometryData(visual_model)
    pin.forwardKinematics(model, data, np.asarray(s, dtype=float))
    pin.updateFramePlacements(model, data)
    pin.updateGeometryPlacements(model, data, visual_model, geom_data)
    for g, placement in zip(visual_model.geometryObjects, geom_data.oMg):
        vis[viz.getViewerNodeName(g, pin.GeometryType.VISUAL)].set_transform(
            _scaled(placement, g))
    for lp in robot.loops:
        for side, fid, radius, colour in ((0, lp.pred_frame, PRED_MARKER_RADIUS,
                                           PRED_MARKER_COLOUR),
                                          (1, lp.succ_frame, SUCC_MARKER_RADIUS,
                                           SUCC_MARKER_COLOUR)):
            node = vis[f"{root}/closures/{lp.name}/{'pred' if side == 0 else 'succ'}"]
            node.set_object(mg.Sphere(radius), mg.MeshLambertMaterial(
                color=colour, opacity=GHOST_OPACITY, transparent=True))
            mat = np.eye(4)
            mat[:3, 3] = data.oMf[fid].translation
            node.set_transform(mat)
    return np.array([m.translation for m in (*data.oMi, *data.oMf, *geom_data.oMg)])


def build_scene(robot: HybridRobot, U: np.ndarray | None = None,
                times: np.ndarray | None = None,
                configurations: np.ndarray | None = None,
                camera: Sequence[float] | np.ndarray | None = None,
                ghosts: Mapping[str, np.ndarray] | None = None) -> Scene:
    """Assemble the loops along a trajectory of u and record the scene as standalone HTML.

    No server is started: the scene is drawn into a :class:`SceneRecorder`.

    Args:
        robot: the hybrid robot.
        U: (N, n_u) actuated coordinates [rad or m] in ``robot.u_names`` order, or one (n_u,)
            pose; assembled with :meth:`HybridRobot.assemble_trajectory`. Omit when passing
            ``configurations``.
        times: (N,) key times [s]; default ``k / FPS``.
        configurations: (N, nq) already assembled configurations s (instead of U).
        camera: (3,) world camera position [m]; default: fitted to the robot over all frames.
        ghosts: still translucent states per loop (see :func:`draw_robot`).

    Raises:
        LoopClosureError, AssemblyModeError: a sample of U cannot be assembled.
        MissingDependencyError: meshcat is not installed.
    """
    meshcat = require_meshcat()
    if configurations is None:
        if U is None:
            raise ValueError("build_scene needs U or configurations")
        U = np.atleast_2d(np.asarray(U, dtype=float))
        if U.shape[1] != robot.n_u:
            raise ValueError(f"U has {U.shape[1]} columns; expected {robot.n_u} for "
                             f"{list(robot.u_names)}")
        configurations = robot.assemble_trajectory(U)
    S = np.atleast_2d(np.asarray(configurations, dtype=float))
    recorder = SceneRecorder()
    vis = meshcat.Visualizer(window=recorder)
    markers, ee, cam = draw_robot(vis, robot, S, times, camera, ghosts)
    t = np.arange(S.shape[0], dtype=float) / FPS if times is None else np.asarray(times, float)
    return Scene(recorder.static_html(title=f"hybrid_pin: {robot.name}"), t, S, markers, ee,
                 cam)


def build_empty_scene_html(camera: Sequence[float] = CAMERA_POSITION) -> str:
    """Standalone HTML of meshcat's empty scene (grid, axes, no robot), camera at ``camera``
    (world [m]; pass a :attr:`Scene.camera` to compare with that scene)."""
    meshcat = require_meshcat()
    recorder = SceneRecorder()
    _set_camera(meshcat.Visualizer(window=recorder), np.asarray(camera, dtype=float))
    return recorder.static_html(title="hybrid_pin: empty scene")


def read_marker_positions(html: str) -> dict[str, np.ndarray]:
    """World positions [m] of every closure marker in an exported scene, per animation frame.

    Args:
        html: the text of a file written by :func:`build_scene` / ``--html``.

    Returns:
        ``{loop name: (N, 2, 3)}``: for each of the N animation frames (1 for a still pose), the
        predecessor-side then the successor-side copy of the loop's cut point, as the file
        states them (from the animation's position tracks when there is an animation, else from
        the markers' transforms).
    """
    prefix = f"{MARKER_ROOT}/closures/"
    static: dict[str, dict[str, np.ndarray]] = {}
    tracks: dict[str, dict[str, np.ndarray]] = {}
    for cmd in read_commands(html):
        if cmd["type"] == "set_transform" and cmd["path"].startswith(prefix):
            loop, side = cmd["path"][len(prefix):].split("/")
            mat = np.asarray(cmd["matrix"], dtype=float).reshape(4, 4).T  # column-major
            static.setdefault(loop, {})[side] = mat[:3, 3][None, :]
        elif cmd["type"] == "set_animation":
            for anim in cmd["animations"]:
                if not anim["path"].startswith(prefix):
                    continue
                loop, side = anim["path"][len(prefix):].split("/")
                for track in anim["clip"]["tracks"]:
                    if track["name"] == ".position":
                        keys = sorted(track["keys"], key=lambda k: k["time"])
                        tracks.setdefault(loop, {})[side] = np.array(
                            [k["value"] for k in keys], dtype=float)
    source = tracks or static
    return {loop: np.stack([sides["pred"], sides["succ"]], axis=1)
            for loop, sides in source.items()}
