"""Hostile and third-party URDF+ files (issue 23 items 1 and 6).

* bounded reads: a FIFO named ``.urdf`` is refused at once (it used to hang), a ``.urdf``
  symlinked to ``/dev/zero`` is refused within the hostile budget (it used to grow to GBs),
  through ``hybrid_pin.load``, ``check`` and ``export-mjcf`` (exit 2, not 3);
* URDF+ from others: ``<mimic>`` refused naming the joint, ``lower > upper`` refused as YAML
  refuses it, a mesh at an absolute path or a ``file://`` URI outside the URDF's folder refused
  (never embedded into a ``view --html`` page), a description name that a derived cut frame
  takes (``closing_<loop>_1``) refused at the spec;
* a loop at a dead centre at the file's zero configuration loads (grbda-style four-bar and
  six-bar written here, ``tests/data/urdfplus/grbda_*.urdf``); its branch comes from a given
  state, ``load(..., assembly_modes=...)`` or ``--assembly-mode``; the assembled states are
  checked against closed forms written here (circle intersection of the dyad, the
  Freudenstein equation of the four-bar).
"""

from __future__ import annotations

import math
import os
import struct
from pathlib import Path

import numpy as np
import pytest
from _budget import hostile_budget
from conftest import EXAMPLE_BUILDERS
from lxml import etree

import hybrid_pin
from hybrid_pin import SpecError, UrdfLoopError
from hybrid_pin.assembly import BranchUnknownError
from hybrid_pin.cli import main as cli_main
from hybrid_pin.closures import compute_assembly_modes
from hybrid_pin.description.urdf_loops import MAX_URDF_BYTES, read_loop_records
from hybrid_pin.exceptions import InputLimitError, MissingReferenceError

DATA = Path(__file__).resolve().parent / "data" / "urdfplus"
FOUR_BAR = DATA / "grbda_four_bar.urdf"
SIX_BAR = DATA / "grbda_six_bar.urdf"
LOOP = "constraint1"
#: assembled joint values against the closed forms [rad]: the assembly closes to 1e-12 [m]
#: and the poses tested keep σ_min(J_z) above ~0.02 m/rad, so angles agree to ~1e-10
ANGLE_TOL = 1e-9
#: the Freudenstein equation at an assembled state (dimensionless, O(1) terms; round-off)
FREUDENSTEIN_TOL = 1e-9
#: four-bar: crank a, coupler b, rocker c, ground d [m] (the file's comment)
A, B, C, D = 0.1, 0.3, 0.2, 0.2
#: six-bar: chain link lengths and dyad lengths [m]
CHAIN = (0.1, 0.2, 0.3)
DYAD = (0.4, 0.2)
EXIT_BAD_INPUT = 2


def _cross(p: np.ndarray, q: np.ndarray) -> float:
    return float(p[0] * q[1] - p[1] * q[0])


def _meet(p: np.ndarray, rp: float, q: np.ndarray, rq: float, mode: int,
          pivot_pred: np.ndarray | None = None, pivot_succ: np.ndarray | None = None
          ) -> np.ndarray:
    """The point M with |M - p| = rp and |M - q| = rq (circle intersection, by hand), the one
    of the two whose README assembly mode sign(z · ((A - M) × (B - M))) is ``mode``, with A and
    B the pivots of the predecessor and successor sides."""
    e = float(np.linalg.norm(p - q))
    unit = (p - q) / e
    x = (rq * rq - rp * rp + e * e) / (2.0 * e)  # from q along unit
    h = math.sqrt(max(rq * rq - x * x, 0.0))
    normal = np.array([-unit[1], unit[0]])
    for sign in (1.0, -1.0):
        m = q + x * unit + sign * h * normal
        if np.sign(_cross(pivot_pred - m, pivot_succ - m)) == mode:
            return m
    raise AssertionError("no intersection in this branch")


def _wrap(x: float) -> float:
    return math.remainder(x, 2.0 * math.pi)


def four_bar_closed_form(u: float, mode: int) -> tuple[float, float]:
    """(joint2, joint3) of the grbda-style four-bar at crank angle u in branch ``mode``: the
    coupler's end M meets the rocker's end (pred side: the rocker, pivot R; succ side: the
    coupler, pivot P)."""
    p = A * np.array([math.cos(u), math.sin(u)])
    r = np.array([D, 0.0])
    m = _meet(p, B, r, C, mode, pivot_pred=r, pivot_succ=p)
    q3 = math.atan2(m[1] - r[1], m[0] - r[0])
    q2 = math.atan2(m[1] - p[1], m[0] - p[0]) - u
    return _wrap(q2), _wrap(q3)


def freudenstein_residual(theta: float, psi: float) -> float:
    """K1 cos ψ - K2 cos θ + K3 - cos(θ - ψ) for crank angle θ and rocker angle ψ (both from
    the ground line): zero on every closed state of the four-bar."""
    k1, k2 = D / A, D / C
    k3 = (A * A - B * B + C * C + D * D) / (2.0 * A * C)
    return k1 * math.cos(psi) - k2 * math.cos(theta) + k3 - math.cos(theta - psi)


def six_bar_closed_form(u: np.ndarray, mode: int) -> tuple[float, float]:
    """(joint4, joint5) of the grbda-style six-bar: the chain's end T (three links, relative
    angles u) is reached by the dyad from the origin (elbow E, |E| = 0.4, |T - E| = 0.2); the
    pred side is link3 (pivot joint3), the succ side link5 (pivot joint5 at E)."""
    angles = np.cumsum(u)
    points = [np.zeros(2)]
    for length, ang in zip(CHAIN, angles, strict=True):
        points.append(points[-1] + length * np.array([math.cos(ang), math.sin(ang)]))
    t, j3 = points[3], points[2]
    # E is the meeting point of |E - 0| = DYAD[0] and |E - T| = DYAD[1]; the mode is of the
    # triangle (j3, T, E): solve for E, then label it by the cut point M = T
    e_pt = None
    for cand_mode in (1, -1):
        cand = _meet(np.zeros(2), DYAD[0], t, DYAD[1], cand_mode,
                     pivot_pred=np.zeros(2), pivot_succ=t)
        if np.sign(_cross(j3 - t, cand - t)) == mode:
            e_pt = cand
    assert e_pt is not None
    q4 = math.atan2(e_pt[1], e_pt[0])
    q5 = math.atan2(t[1] - e_pt[1], t[0] - e_pt[0]) - q4
    return _wrap(q4), _wrap(q5)


def _four_bar_state(u: float, mode: int) -> np.ndarray:
    return np.array([u, *four_bar_closed_form(u, mode)])


def _six_bar_state(u: np.ndarray, mode: int) -> np.ndarray:
    return np.array([*u, *six_bar_closed_form(u, mode)])


def _angles_close(got: np.ndarray, want: np.ndarray) -> float:
    return max(abs(_wrap(float(g - w))) for g, w in zip(got, want, strict=True))


# ------------------------------------------------------------------ item 1: bounded reads
def _cli(argv: list[str], capsys) -> tuple[int, str]:
    status = cli_main(argv)
    return status, capsys.readouterr().err


def test_fifo_urdf_is_refused_without_blocking(tmp_path, capsys):
    """A FIFO named .urdf (no writer) is refused at once by load, check and export-mjcf."""
    fifo = tmp_path / "robot.urdf"
    os.mkfifo(fifo)
    with hostile_budget():
        with pytest.raises(SpecError, match=r"URDF.*robot\.urdf.*pipe \(FIFO\)"):
            hybrid_pin.load(fifo)
        with pytest.raises(SpecError, match="pipe"):
            read_loop_records(fifo)
        for argv in (["check", str(fifo)],
                     ["export-mjcf", str(fifo), "-o", str(tmp_path / "x.xml"), "--no-check"]):
            status, err = _cli(argv, capsys)
            assert status == EXIT_BAD_INPUT, err
            assert "SpecError" in err and "pipe" in err
    assert not (tmp_path / "x.xml").exists()


def test_dev_zero_urdf_is_refused_within_the_budget(tmp_path, capsys):
    """A .urdf symlinked to /dev/zero is refused (a device) within 500 MB and 5 s; before,
    the whole-file read grew to GBs and ended in MemoryError (exit 3)."""
    link = tmp_path / "zero.urdf"
    link.symlink_to("/dev/zero")
    with hostile_budget():
        with pytest.raises(SpecError, match="a device"):
            hybrid_pin.load(link)
        for argv in (["check", str(link)],
                     ["export-mjcf", str(link), "-o", str(tmp_path / "z.xml"), "--no-check"]):
            status, err = _cli(argv, capsys)
            assert status == EXIT_BAD_INPUT, err
            assert "a device" in err


def test_oversized_urdf_keeps_its_limit(tmp_path):
    """The 20 MB limit of a URDF is kept (InputLimitError naming it)."""
    path = tmp_path / "big.urdf"
    with path.open("wb") as fh:
        fh.truncate(MAX_URDF_BYTES + 1)
    with hostile_budget(), pytest.raises(InputLimitError, match=rf"at most {MAX_URDF_BYTES}"):
        hybrid_pin.load(path)


def test_bom_urdf_is_read(tmp_path):
    """A UTF-8 byte-order mark before the XML declaration is dropped."""
    path = tmp_path / "bom.urdf"
    path.write_bytes(b"\xef\xbb\xbf" + FOUR_BAR.read_bytes())
    assert hybrid_pin.load(path).u_names == ("joint1",)


# ------------------------------------------------------------------ item 6: URDF+ from others
def _edit(src: Path, edit, dest: Path) -> Path:
    root = etree.parse(str(src)).getroot()
    edit(root)
    dest.write_bytes(etree.tostring(root, xml_declaration=True, encoding="utf-8"))
    return dest


def test_mimic_is_refused_naming_the_joint(tmp_path):
    """<mimic> made the joint a free dependent joint silently; now UrdfLoopError names it."""
    def add_mimic(root):
        joint = root.find("joint[@name='joint3']")
        etree.SubElement(joint, "mimic", joint="joint1", multiplier="1", offset="0")

    path = _edit(FOUR_BAR, add_mimic, tmp_path / "mimic.urdf")
    with pytest.raises(UrdfLoopError, match=r"<mimic>.*joint 'joint3'.*<mimic joint='joint1'>"):
        hybrid_pin.load(path)


def _spec_urdf(tmp_path: Path, case: str = "A") -> Path:
    spec = hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS[case]())
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "arm.urdf")
    return urdf


def test_lower_above_upper_is_refused(tmp_path):
    """A <limit> with lower > upper (YAML refuses it) raises UrdfLoopError naming the joint."""
    urdf = _spec_urdf(tmp_path)
    root = etree.parse(str(urdf)).getroot()
    joint = next(j for j in root.findall("joint")
                 if j.get("type") == "revolute" and j.find("limit") is not None)
    name = joint.get("name")

    def swap(root):
        lim = root.find(f"joint[@name='{name}']/limit")
        lim.set("lower", "1.0")
        lim.set("upper", "-1.0")

    path = _edit(urdf, swap, tmp_path / "swapped.urdf")
    with pytest.raises(UrdfLoopError, match=rf"<limit>: joint '{name}': lower=1 > upper=-1"):
        hybrid_pin.load(path)


def _stl(path: Path) -> Path:
    """A one-triangle binary STL."""
    path.parent.mkdir(parents=True, exist_ok=True)
    with path.open("wb") as fh:
        fh.write(b"\0" * 80 + struct.pack("<I", 1))
        fh.write(struct.pack("<12fH", 0, 0, 1, 0, 0, 0, 0.1, 0, 0, 0, 0.1, 0, 0))
    return path


def _with_mesh(filename: str, dest: Path) -> Path:
    def add(root):
        link = root.find("link[@name='link2']")
        visual = etree.SubElement(link, "visual")
        etree.SubElement(etree.SubElement(visual, "geometry"), "mesh", filename=filename)

    return _edit(FOUR_BAR, add, dest)


@pytest.mark.parametrize("kind", ["absolute", "file_uri", "dotdot", "symlink", "http"])
def test_mesh_outside_the_folder_is_refused(kind, tmp_path, capsys):
    """A mesh at an absolute path, a file:// URI outside the URDF's folder, '..' above it, a
    symlink out of it or another scheme is refused at load (and so never embedded into a
    view --html page); view exits 2."""
    outside = _stl(tmp_path / "secret" / "private.stl")
    folder = tmp_path / "robot"
    folder.mkdir()
    filename = {"absolute": str(outside), "file_uri": outside.as_uri(),
                "dotdot": "../secret/private.stl", "symlink": "meshes/link.stl",
                "http": "http://example.com/a.stl"}[kind]
    if kind == "symlink":
        (folder / "meshes").mkdir()
        (folder / "meshes" / "link.stl").symlink_to(outside)
    path = _with_mesh(filename, folder / "robot.urdf")
    with pytest.raises(UrdfLoopError, match=r"<mesh>: link 'link2': mesh filename=.*refused"):
        hybrid_pin.load(path)
    page = folder / "page.html"
    status, err = _cli(["view", str(path), "--html", str(page),
                        "--assembly-mode", f"{LOOP}=1"], capsys)
    assert status == EXIT_BAD_INPUT, err
    assert "UrdfLoopError" in err and not page.exists()


@pytest.mark.parametrize("kind", ["relative", "absolute_inside", "file_uri_inside", "package"])
def test_mesh_inside_the_folder_is_accepted(kind, tmp_path):
    """package:// URIs and paths inside the URDF's folder (also absolute or file://) load."""
    folder = tmp_path / "robot"
    inside = _stl(folder / "meshes" / "a.stl")
    filename = {"relative": "meshes/a.stl", "absolute_inside": str(inside),
                "file_uri_inside": inside.as_uri(), "package": "package://pkg/meshes/a.stl"}[kind]
    robot = hybrid_pin.load(_with_mesh(filename, folder / "robot.urdf"))
    assert robot.u_names == ("joint1",)


def test_visual_model_never_resolves_a_mesh_outside(tmp_path):
    """The second guard: a URDF text with a mesh outside its folder (handed over in memory,
    past the loader) is refused by the scene before meshcat could embed the file."""
    pytest.importorskip("meshcat")
    from hybrid_pin.exceptions import HybridPinError
    from hybrid_pin.visualization.scene import build_visual_model

    outside = _stl(tmp_path / "secret" / "private.stl")
    robot = hybrid_pin.load(FOUR_BAR, assembly_modes={LOOP: 1})
    text = robot.urdf_text.replace(
        '<link name="link2">',
        f'<link name="link2"><visual><geometry><mesh filename="{outside}"/></geometry></visual>')
    robot.urdf_text = text  # as a caller could build it; the loader would refuse the file
    robot.urdf_path = tmp_path / "robot" / "robot.urdf"
    with pytest.raises(HybridPinError, match=r"outside the URDF's folder.*not drawn"):
        build_visual_model(robot)


@pytest.mark.parametrize("where", ["end_effector", "member", "closure_joint", "main_joint"])
def test_cut_frame_names_are_reserved_in_a_description(where, tmp_path):
    """A name a derived cut frame takes (closing_<loop>_1/_2 and their _joint) is refused at
    the spec, naming the field: generate --cut-frames never writes a URDF check refuses."""
    data = EXAMPLE_BUILDERS["A"]()
    loop = data["loops"][0]
    name = loop["name"]
    field = {"end_effector": "end_effector.name",
             "member": f"loops[{name}].lk2.name",
             "closure_joint": f"loops[{name}].closure.joint",
             "main_joint": f"main_links[{data['main_links'][0]['name']}].joint.name"}[where]
    if where == "end_effector":
        data["end_effector"]["name"] = f"closing_{name}_1"
    elif where == "member":
        loop["lk2"]["name"] = f"closing_{name}_2"
    elif where == "closure_joint":
        loop["closure"]["joint"] = f"closing_{name}_1_joint"
    else:
        old = data["main_links"][0]["joint"]["name"]
        data["main_links"][0]["joint"]["name"] = f"closing_{name}_2_joint"
        data["actuated"] = [f"closing_{name}_2_joint" if j == old else j
                            for j in data["actuated"]]
    with pytest.raises(SpecError, match=rf"{re_escape(field)}: got 'closing_{name}_"
                                        r".*reserved for hybrid-pin generate --cut-frames"):
        hybrid_pin.spec_from_dict(data)


def re_escape(text: str) -> str:
    import re

    return re.escape(text)


def test_cut_frames_round_trip_through_check(tmp_path, capsys):
    """A description's generate --cut-frames output passes its own check (exit 0)."""
    spec = hybrid_pin.spec_from_dict(EXAMPLE_BUILDERS["A"]())
    urdf, _ = hybrid_pin.write_urdf(spec, tmp_path / "cut.urdf", cut_frames=True)
    status, err = _cli(["check", str(urdf)], capsys)
    assert status == 0, err


# ------------------------------------------------------------------ item 6: dead centres
@pytest.mark.parametrize("path", [FOUR_BAR, SIX_BAR], ids=["four_bar", "six_bar"])
def test_dead_centre_files_load_with_the_branch_unknown(path):
    """grbda-style files at a dead centre at q = 0 load; the branch is unknown until needed,
    and an assembly that needs it without a state names the loop and the three ways."""
    robot = hybrid_pin.load(path)
    assert [lp.name for lp in robot.loops] == [LOOP]
    assert compute_assembly_modes(robot, np.zeros(robot.nq)) == {LOOP: 0}  # the dead centre
    assert [lp.assembly_mode for lp in robot.loops] == [0]
    u = np.full(robot.n_u, 0.5)
    with pytest.raises(BranchUnknownError, match=rf"assembly_modes\[{LOOP}\].*dead centre.*"
                                                 rf"--assembly-mode {LOOP}=1") as info:
        robot.assemble(u)
    assert info.value.loop == LOOP
    with pytest.raises(BranchUnknownError, match="also at the state given"):
        robot.assemble(u, guess=np.zeros(robot.nq))  # the given state is the dead centre
    with pytest.raises(BranchUnknownError):
        robot.assemble_trajectory(np.tile(u, (3, 1)))


@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("u", [0.5, 1.2, 2.5, -0.8, -2.9])
def test_four_bar_branches_against_the_closed_form(mode, u):
    """load(..., assembly_modes) and a given state both assemble the branch of the closed
    form; the Freudenstein equation holds at the state."""
    by_option = hybrid_pin.load(FOUR_BAR, assembly_modes={LOOP: mode})
    want = _four_bar_state(u, mode)
    s = by_option.assemble([u])
    assert _angles_close(s, want) < ANGLE_TOL
    assert abs(freudenstein_residual(s[0], s[2])) < FREUDENSTEIN_TOL
    assert compute_assembly_modes(by_option, s) == {LOOP: mode}
    free = hybrid_pin.load(FOUR_BAR)  # branch from the given state (z off by 0.1 rad)
    guess = want + np.array([0.0, 0.1, -0.1])
    s_free = free.assemble([u], guess=guess)
    assert _angles_close(s_free, want) < ANGLE_TOL


@pytest.mark.parametrize("mode", [1, -1])
def test_four_bar_trajectory_from_a_given_state(mode):
    """assemble_trajectory from a state in one branch stays in it (each sample checked
    against the closed form); the robot keeps its chosen branch with with_assembly_modes."""
    robot = hybrid_pin.load(FOUR_BAR)
    U = np.linspace(0.3, 2.8, 40)[:, None]
    S = robot.assemble_trajectory(U, guess=_four_bar_state(0.3, mode))
    for u, s in zip(U[:, 0], S, strict=True):
        assert _angles_close(s, _four_bar_state(u, mode)) < ANGLE_TOL
    fixed = robot.with_assembly_modes(compute_assembly_modes(robot, S[-1]))
    assert [lp.assembly_mode for lp in fixed.loops] == [mode]
    assert _angles_close(fixed.assemble([1.0]), _four_bar_state(1.0, mode)) < ANGLE_TOL


@pytest.mark.parametrize("mode", [1, -1])
@pytest.mark.parametrize("u", [(0.2, 0.3, -0.1), (-0.5, 0.4, 0.6), (1.0, -0.7, 0.2)])
def test_six_bar_branches_against_the_closed_form(mode, u):
    """The six-bar (a 3-link chain closed by a dyad, extended at q = 0) in both branches."""
    u = np.array(u)
    want = _six_bar_state(u, mode)
    by_option = hybrid_pin.load(SIX_BAR, assembly_modes={LOOP: mode})
    assert by_option.u_names == ("joint1", "joint2", "joint3")
    s = by_option.assemble(u)
    assert _angles_close(s, want) < ANGLE_TOL
    free = hybrid_pin.load(SIX_BAR)
    s_free = free.assemble(u, guess=want + np.array([0, 0, 0, 0.1, -0.1]))
    assert _angles_close(s_free, want) < ANGLE_TOL


def test_assembly_modes_argument_is_checked():
    """An unknown loop or a mode other than ±1 is refused naming assembly_modes."""
    with pytest.raises(MissingReferenceError, match=r"assembly_modes.*'nope'.*constraint1"):
        hybrid_pin.load(FOUR_BAR, assembly_modes={"nope": 1})
    for bad in (0, 2, True, "1"):
        with pytest.raises(SpecError, match=rf"assembly_modes\[{LOOP}\]"):
            hybrid_pin.load(FOUR_BAR, assembly_modes={LOOP: bad})


@pytest.mark.parametrize("path", [FOUR_BAR, SIX_BAR], ids=["four_bar", "six_bar"])
def test_cli_assembly_mode_option(path, tmp_path, capsys):
    """check without a branch exits 2 naming --assembly-mode; with it, check passes and
    export-mjcf writes the model; a malformed option is exit 2."""
    status, err = _cli(["check", str(path)], capsys)
    assert status == EXIT_BAD_INPUT and f"--assembly-mode {LOOP}=1" in err, err
    status, err = _cli(["check", str(path), "--assembly-mode", f"{LOOP}=-1"], capsys)
    assert status == 0, err
    out = tmp_path / "m.xml"
    status, err = _cli(["export-mjcf", str(path), "-o", str(out), "--no-check",
                        "--assembly-mode", f"{LOOP}=+1"], capsys)
    assert status == 0 and out.exists(), err
    for bad in (f"{LOOP}=2", LOOP, "nope=1"):
        status, err = _cli(["check", str(path), "--assembly-mode", bad], capsys)
        assert status == EXIT_BAD_INPUT, (bad, err)
    status, err = _cli(["check", str(path), "--assembly-mode", f"{LOOP}=1",
                        "--assembly-mode", f"{LOOP}=-1"], capsys)
    assert status == EXIT_BAD_INPUT and "twice" in err
