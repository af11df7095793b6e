"""Tests of hybrid_pin.visualization: exported scenes, closure markers, the loopback viewer."""

from __future__ import annotations

import argparse
import ipaddress
import shutil
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import numpy as np
import pytest
from _arms import run_without

from hybrid_pin import visualization as vis_mod
from hybrid_pin.exceptions import HybridPinError, MissingDependencyError

ROOT = Path(__file__).resolve().parents[1]
FORGING = ROOT / "robots" / "forging" / "forging.yaml"

#: two copies of a closed cut point coincide to assembly precision (ASSEMBLY_TOL is 1e-12;
#: positions pass through msgpack as float64), far below anything visible
MARKER_COINCIDENCE_TOL = 1e-9  # [m]
#: a perturbation of 0.05 rad on a loop joint opens its cut by centimetres
VISIBLE_GAP = 1e-3  # [m]
#: a pixel "differs" when one RGB channel changes by more than this (0..1 scale; rendering
#: noise of SwiftShader between identical scenes is 0)
PIXEL_TOL = 0.05
#: half-size of the window checked around a projected robot point [px]
PROBE_HALF = 4

CHROMIUM = shutil.which("chromium")


@pytest.fixture
def robot(forging_robot):
    """The session's forging robot (tests/conftest.py)."""
    return forging_robot


def fig8_input(t: np.ndarray) -> np.ndarray:
    """The paper's Fig. 8 input: q1 = pi t/15, q12 = 0.1 + 0.01 t, q22 = 0.15 + 0.005 t, q4 = 0."""
    return np.column_stack([np.pi * t / 15.0, 0.1 + 0.01 * t, 0.15 + 0.005 * t, 0.0 * t])


# ------------------------------------------------------------------------------ closure markers
def test_closure_markers_coincide_at_every_frame_of_the_exported_scene(robot):
    t = np.linspace(0.0, 2.0, 21)
    scene = vis_mod.build_scene(robot, fig8_input(t), times=t)
    markers = vis_mod.read_marker_positions(scene.html)  # read back from the HTML itself
    assert sorted(markers) == sorted(lp.name for lp in robot.loops)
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


def test_markers_show_a_gap_when_a_loop_is_open(robot):
    s = robot.assemble(fig8_input(np.array([0.0]))[0])
    opened = s.copy()
    q11 = robot.model.joints[robot.model.getJointId("q11")].idx_q
    opened[q11] += 0.05  # the barrel of theta1 turns: its rod tip leaves the pin on l2
    scene = vis_mod.build_scene(robot, configurations=np.vstack([s, opened]),
                                times=np.array([0.0, 1.0]))
    markers = vis_mod.read_marker_positions(scene.html)
    gap = np.linalg.norm(markers["theta1"][:, 0] - markers["theta1"][:, 1], axis=1)
    assert gap[0] < MARKER_COINCIDENCE_TOL
    assert gap[1] > VISIBLE_GAP


def test_still_pose_has_no_animation_and_its_markers_coincide(robot):
    scene = vis_mod.build_scene(robot, np.array([0.3, 0.2, 0.1, 0.0]))
    assert "set_animation" not in _command_types(scene.html)
    for name, pos in vis_mod.read_marker_positions(scene.html).items():
        assert pos.shape == (1, 2, 3)
        assert np.linalg.norm(pos[0, 0] - pos[0, 1]) < MARKER_COINCIDENCE_TOL, name


def _command_types(html: str) -> list[str]:
    import base64
    import json

    import umsgpack

    block = vis_mod.COMMANDS_RE.search(html).group(1)
    return [umsgpack.unpackb(base64.b64decode(c))["type"] for c in json.loads(block)]


def test_exported_html_is_standalone_and_animation_comes_last(robot):
    t = np.linspace(0.0, 1.0, 5)
    html = vis_mod.build_scene(robot, fig8_input(t), times=t).html
    assert "ws://" not in html.split("hybrid-pin-commands")[1]  # nothing connects to a server
    assert "<script src" not in html  # the viewer script is inlined
    types = _command_types(html)
    assert types[-1] == "set_animation" and types.count("set_animation") == 1
    assert types.count("set_object") >= 12 + 2 * len(robot.loops) + 1  # bodies, markers, triad


# ------------------------------------------------------------------------------ inputs
def test_trajectory_csv_picks_actuated_columns_by_name(robot, tmp_path):
    t = np.linspace(0.0, 1.0, 4)
    U = fig8_input(t)
    path = tmp_path / "kinematics.csv"
    lines = ["t,q2,q1,q12,q22,q4"] + [
        f"{float(ti) + 5.0!r},9.0," + ",".join(repr(float(x)) for x in u) for ti, u in zip(t, U)]
    path.write_text("\n".join(lines) + "\n")
    t_read, U_read = vis_mod.load_trajectory_csv(path, robot)
    np.testing.assert_allclose(t_read, t)  # shifted to start at 0
    np.testing.assert_array_equal(U_read, U)


def test_trajectory_csv_missing_column_is_named(robot, tmp_path):
    path = tmp_path / "bad.csv"
    path.write_text("t,q1,q12,q4\n0,0,0.1,0\n")
    with pytest.raises(HybridPinError, match=r"'q22'"):
        vis_mod.load_trajectory_csv(path, robot)


def test_pose_with_wrong_count_names_the_actuated_joints(robot):
    with pytest.raises(HybridPinError, match=r"expected 4 for \['q1', 'q12', 'q22', 'q4'\]"):
        vis_mod.parse_pose("0.1,0.2", robot)


def test_sweep_of_a_cylinder_stays_inside_its_closable_stroke(robot):
    from hybrid_pin.assembly import closable_stroke_range

    u0 = vis_mod.compute_default_u(robot)
    U, S = vis_mod.compute_sweep(robot, "q22", u0, samples=41)
    s0 = robot.assemble(u0)
    _, lo, hi = closable_stroke_range(robot, robot.loop("theta2"), s0)
    stroke = U[:, 2]
    assert stroke.min() >= max(lo, 0.0) and stroke.max() <= min(hi, 0.35)
    assert stroke.max() > 0.25  # it got near the dead centre at 0.3 m
    np.testing.assert_array_equal(U[:, [0, 1, 3]], np.tile(u0[[0, 1, 3]], (len(U), 1)))
    for s in S:
        assert np.max(np.abs(robot.residual(s))) < 1e-10


def test_sweep_of_a_revolute_joint_spans_its_limits(robot):
    U, _ = vis_mod.compute_sweep(robot, "q1", vis_mod.compute_default_u(robot), samples=9)
    assert U[:, 0].min() == pytest.approx(-3.2) and U[:, 0].max() == pytest.approx(3.2)
    assert U[0, 0] == U[-1, 0]  # there and back


def test_sweep_of_a_passive_joint_is_refused_with_the_actuated_list(robot):
    with pytest.raises(HybridPinError, match=r"'q2'.*\['q1', 'q12', 'q22', 'q4'\]"):
        vis_mod.compute_sweep(robot, "q2", vis_mod.compute_default_u(robot))


def test_run_view_writes_html_without_a_server(tmp_path, capsys):
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    out = tmp_path / "sub" / "forging.html"
    args = parser.parse_args([str(FORGING), "--sweep", "q12", "--pose", "0,0.1,0.15,0",
                              "--html", str(out), "--no-browser"])
    assert vis_mod.run_view(args) == 0
    assert "frames" in capsys.readouterr().out
    markers = vis_mod.read_marker_positions(out.read_text(encoding="utf-8"))
    assert markers["theta1"].shape[0] > 10


# ------------------------------------------------------------------------------ the [viz] extra
def test_missing_meshcat_raises_with_the_pip_command(robot, monkeypatch):
    """Without meshcat, drawing, recording and serving say how to install the extra."""
    for name in ("meshcat", "meshcat.animation", "meshcat.geometry", "meshcat.servers",
                 "meshcat.servers.zmqserver", "umsgpack"):
        monkeypatch.setitem(sys.modules, name, None)  # import of it raises ImportError
    for call in (lambda: vis_mod.build_scene(robot, vis_mod.compute_default_u(robot)),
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


# ------------------------------------------------------------------------------ live viewer
def _listening(psutil_process) -> set[tuple[str, int]]:
    return {(c.laddr.ip, c.laddr.port) for c in psutil_process.net_connections(kind="inet")
            if c.status == "LISTEN"}


def _listening_from_proc() -> set[tuple[str, int]]:
    """LISTEN sockets of this process from /proc (when psutil is missing)."""
    import os

    inodes = set()
    for fd in os.listdir("/proc/self/fd"):
        try:
            target = os.readlink(f"/proc/self/fd/{fd}")
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    out = set()
    for table, family in (("/proc/net/tcp", 4), ("/proc/net/tcp6", 6)):
        try:
            rows = Path(table).read_text().splitlines()[1:]
        except OSError:
            continue
        for row in rows:
            cols = row.split()
            if cols[3] != "0A" or cols[9] not in inodes:  # 0A = LISTEN
                continue
            hex_ip, hex_port = cols[1].split(":")
            raw = bytes.fromhex(hex_ip)
            if family == 4:
                ip = str(ipaddress.IPv4Address(raw[::-1]))
            else:  # four little-endian 32-bit words
                ip = str(ipaddress.IPv6Address(b"".join(raw[i:i + 4][::-1]
                                                       for i in range(0, 16, 4))))
            out.add((ip, int(hex_port, 16)))
    return out


def _listening_now() -> set[tuple[str, int]]:
    try:
        import psutil
    except ImportError:
        return _listening_from_proc()
    return _listening(psutil.Process())


def test_viewer_server_listens_on_loopback_only(robot):
    before = _listening_now()
    with vis_mod.LoopbackMeshcatServer() as server:
        opened = _listening_now() - before
        assert len(opened) >= 2, opened  # the ZMQ socket and the web page
        for ip, port in opened:
            assert ipaddress.ip_address(ip).is_loopback, (ip, port)
        web_port = int(server.web_url.rsplit(":", 1)[1].split("/")[0])
        zmq_port = int(server.zmq_url.rsplit(":", 1)[1])
        assert {web_port, zmq_port} <= {port for _, port in opened}
        assert server.web_url.startswith("http://127.0.0.1:")
        vis = server.connect()
        try:
            vis_mod.draw_robot(vis, robot, robot.assemble(np.array([0.0, 0.1, 0.15, 0.0]))[None])
            with urllib.request.urlopen(server.web_url, timeout=5) as page:
                assert b"meshcat-pane" in page.read()
        finally:
            vis_mod.close_client(vis)
    assert not server.running
    # everything was closed; the ZMQ socket's teardown is asynchronous (under load it was seen
    # still listening right after the context manager returned), so poll for it briefly
    for _ in range(50):
        left = _listening_now() - before
        if not left:
            break
        time.sleep(0.1)
    assert not left, left


def test_busy_port_is_reported(robot):
    with vis_mod.LoopbackMeshcatServer() as first:
        port = int(first.web_url.rsplit(":", 1)[1].split("/")[0])
        with pytest.raises(HybridPinError, match=f"port {port}"):
            vis_mod.LoopbackMeshcatServer(port=port)


# ------------------------------------------------------------------------------ Chromium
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
def test_chromium_draws_the_robot(robot, tmp_path):
    from matplotlib.image import imread

    poses = {"a": np.array([0.0, 0.1, 0.15, 0.0]), "b": np.array([0.9, 0.3, 0.05, 1.0])}
    htmls = {"empty": tmp_path / "empty.html"}
    scenes = {}
    cam = vis_mod.build_scene(robot, poses["a"]).camera  # one camera, so the grid is the same
    for key, u in poses.items():
        scenes[key] = vis_mod.build_scene(robot, u, camera=cam)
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
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, s)
        j = robot.model.getJointId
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


# ------------------------------------------------------------------------------------ camera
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


def test_fitted_camera_frames_a_pose_a_trajectory_and_a_larger_arm(robot):
    pose = vis_mod.build_scene(robot, np.array([0.5, 0.1, 0.15, 0.0]))
    t = np.linspace(0.0, 15.0, 16)  # q1 turns by pi: the arm sweeps both sides
    traj = vis_mod.build_scene(robot, fig8_input(t), times=t)
    for scene in (pose, traj):
        pts = _link_origins(robot, scene.configurations)
        assert _angles_from_axis(pts, scene.camera).max() < HALF_FOV
        # meshcat's camera looks from CAMERA_POSITION's direction
        np.testing.assert_allclose(np.cross(scene.camera, vis_mod.CAMERA_POSITION), 0.0,
                                   atol=1e-9)
    # the same arm 5 times larger (link origins scaled about the base) is seen from farther
    pts = _link_origins(robot, pose.configurations)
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


def test_camera_option_overrides_the_fit(robot, tmp_path, capsys):
    from hybrid_pin.cli import main as cli_main

    out = tmp_path / "scene.html"
    assert cli_main(["view", str(FORGING), "--camera=-1.5,-4,2.5", "--html", str(out)]) == 0
    cmds = vis_mod.read_commands(out.read_text(encoding="utf-8"))
    cam = [c for c in cmds if c["type"] == "set_property"
           and c["path"] == "/Cameras/default/rotated/<object>" and c["property"] == "position"]
    assert [c["value"] for c in cam] == [[-1.5, 2.5, 4.0]]  # (x, z, -y) in meshcat's frame
    scene = vis_mod.build_scene(robot, np.array([0.5, 0.1, 0.15, 0.0]), camera=(-1.5, -4, 2.5))
    np.testing.assert_array_equal(scene.camera, [-1.5, -4.0, 2.5])


@pytest.mark.parametrize("text", ["nan,0,1", "1,2", "1,inf,2", "a,b,c", "0,0,0"])
def test_bad_camera_is_a_one_line_error_naming_the_option(tmp_path, capsys, text):
    from hybrid_pin.cli import main as cli_main

    out = tmp_path / "scene.html"
    assert cli_main(["view", str(FORGING), f"--camera={text}", "--html", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "CameraError" in err and "--camera" in err, err
    assert not out.exists()
    with pytest.raises(vis_mod.CameraError, match="--camera") as info:
        vis_mod.parse_camera(text)
    assert info.value.option == "--camera"


# ------------------------------------------------------------------------------ branches
def _arm_yaml(tmp_path: Path, arm: str) -> Path:
    import yaml

    from hybrid_pin import examples

    path = tmp_path / f"arm_{arm}.yaml"
    path.write_text(yaml.safe_dump(examples.single_loop_arm(arm)), encoding="utf-8")
    return path


def _ghost_markers(html: str) -> dict[str, dict[str, np.ndarray]]:
    """``{ghost loop: {loop: (2, 3)}}``: the ghosts' closure markers [m] as the file states."""
    out: dict[str, dict[str, dict[str, np.ndarray]]] = {}
    for cmd in vis_mod.read_commands(html):
        path = cmd.get("path", "")
        if cmd["type"] != "set_transform" or not path.startswith(vis_mod.GHOST_PREFIX):
            continue
        ghost, *rest = path[len(vis_mod.GHOST_PREFIX):].split("/")
        if rest[:1] == ["closures"]:
            mat = np.asarray(cmd["matrix"], dtype=float).reshape(4, 4).T  # column-major
            out.setdefault(ghost, {}).setdefault(rest[1], {})[rest[2]] = mat[:3, 3]
    return {g: {lp: np.stack([s["pred"], s["succ"]]) for lp, s in loops.items()}
            for g, loops in out.items()}


def test_view_prints_each_loops_branch_and_its_source(tmp_path, capsys):
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    args = parser.parse_args([str(FORGING), "--html", str(tmp_path / "f.html")])
    assert vis_mod.run_view(args) == 0
    out = capsys.readouterr().out
    for loop in ("theta1", "theta2", "theta3", "theta4"):
        assert (f"loop {loop}: shown branch (assembly mode) declared +1, measured +1 at this "
                "pose (from the sign assembly_mode)") in out, out
    assert "ghost" not in out  # no --branches: no mirror drawn


def test_view_branches_draws_a_closed_ghost_per_loop(tmp_path, capsys):
    out_html = tmp_path / "a.html"
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    args = parser.parse_args([str(_arm_yaml(tmp_path, "A")), "--branches", "--html",
                              str(out_html)])
    assert vis_mod.run_view(args) == 0
    out = capsys.readouterr().out
    assert "loop fourbar: shown branch (assembly mode) declared +1, measured +1" in out
    assert "loop fourbar: mirror branch -1 closes at this pose" in out
    html = out_html.read_text(encoding="utf-8")
    cmds = vis_mod.read_commands(html)
    ghost = f"{vis_mod.GHOST_PREFIX}fourbar"
    bodies = [c for c in cmds if c["type"] == "set_object"
              and c["path"].startswith(f"{ghost}/visuals/")]
    assert bodies, "the ghost has no bodies"
    assert all(c["object"]["materials"][0]["opacity"] == pytest.approx(vis_mod.GHOST_OPACITY)
               for c in bodies)
    markers = _ghost_markers(html)
    assert sorted(markers) == ["fourbar"]
    pos = markers["fourbar"]["fourbar"]
    assert np.linalg.norm(pos[0] - pos[1]) < MARKER_COINCIDENCE_TOL  # the mirror closes
    # and it is the other branch: its cut point is elsewhere than the shown one's
    shown = vis_mod.read_marker_positions(html)["fourbar"][0]
    assert np.linalg.norm(shown[0] - pos[0]) > VISIBLE_GAP


def test_mirror_state_closes_in_the_flipped_branch(example_robots):
    from hybrid_pin.branch_hint import solve_mirror_branches, with_assembly_modes
    from hybrid_pin.closures import compute_assembly_modes, compute_residual

    rob = example_robots["A"]
    s = rob.assemble(vis_mod.compute_default_u(rob))
    mirror = solve_mirror_branches(rob, s)["fourbar"]
    assert mirror.s is not None and mirror.mode == -1 and mirror.residual < 1e-9
    np.testing.assert_array_equal(mirror.s[rob.u_idx], s[rob.u_idx])  # the same u
    flipped = with_assembly_modes(rob, {"fourbar": -1})
    assert np.abs(compute_residual(flipped, mirror.s)).max() < 1e-9
    assert compute_assembly_modes(rob, mirror.s)["fourbar"] == -1


def test_view_branches_reports_a_mirror_that_does_not_close(tmp_path, capsys, monkeypatch):
    from hybrid_pin import branch_hint
    from hybrid_pin.exceptions import LoopClosureError

    real = branch_hint.solve_assembly

    def refuse_mirror(robot, u, *a, **k):
        if robot.loops[0].assembly_mode == -1:  # only the flipped model fails to close
            raise LoopClosureError("fourbar", 0.2, u, detail="test: no mirror here")
        return real(robot, u, *a, **k)

    monkeypatch.setattr(branch_hint, "solve_assembly", refuse_mirror)
    out_html = tmp_path / "a.html"
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    args = parser.parse_args([str(_arm_yaml(tmp_path, "A")), "--branches", "--html",
                              str(out_html)])
    assert vis_mod.run_view(args) == 0
    out = capsys.readouterr().out
    assert "loop fourbar: mirror branch -1 does not close at this pose (not drawn): " \
        "LoopClosureError" in out
    assert not _ghost_markers(out_html.read_text(encoding="utf-8"))
    assert not any(c.get("path", "").startswith(vis_mod.GHOST_PREFIX)
                   for c in vis_mod.read_commands(out_html.read_text(encoding="utf-8")))


def test_branches_with_a_trajectory_is_refused(tmp_path, capsys):
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    args = parser.parse_args([str(_arm_yaml(tmp_path, "A")), "--branches", "--sweep", "q1",
                              "--html", str(tmp_path / "a.html")])
    assert vis_mod.run_view(args) == 2
    assert "--branches draws a still pose" in capsys.readouterr().err
