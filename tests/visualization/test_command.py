"""Tests of hybrid_pin.visualization.command: ``run_view`` and its branches view."""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import pytest
from _arms import FORGING_YAML

from hybrid_pin import visualization as vis_mod

#: two copies of a closed cut point coincide to assembly precision (ASSEMBLY_TOL is 1e-12;
#: positions pass through msgpack as float64), far below anything visible
MARKER_COINCIDENCE_TOL = 1e-9  # [m]
#: a perturbation of 0.05 rad on a loop joint opens its cut by centimetres
VISIBLE_GAP = 1e-3  # [m]


def test_run_view_writes_html_without_a_server(tmp_path, capsys):
    parser = vis_mod.add_view_arguments(argparse.ArgumentParser())
    out = tmp_path / "sub" / "forging.html"
    args = parser.parse_args([str(FORGING_YAML), "--sweep", "q12", "--pose", "0,0.1,0.15,0",
                              "--html", str(out), "--no-browser"])
    assert vis_mod.run_view(args) == 0
    assert "frames" in capsys.readouterr().out
    markers = vis_mod.read_marker_positions(out.read_text(encoding="utf-8"))
    assert markers["theta1"].shape[0] > 10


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
    args = parser.parse_args([str(FORGING_YAML), "--html", str(tmp_path / "f.html")])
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
