"""Tests of hybrid_pin._extras: a missing extra is one typed line naming the feature and the
pip command (oracle: the words each command's own figure is called by)."""

from __future__ import annotations

import sys

import pytest
from _arms import FORGING_YAML

from hybrid_pin import cli
from hybrid_pin._extras import PLOTS_INSTALL


@pytest.mark.hostile
@pytest.mark.usefixtures("budget")
@pytest.mark.parametrize("argv, feature", [
    (["simulate", str(FORGING_YAML), "--tau", "0", "--t-end", "0.01"], "the simulate plots"),
    (["dynamics", str(FORGING_YAML), "--trajectory", "none.csv"], "the dynamics plots"),
    (["statics", str(FORGING_YAML)], "the statics plots"),
    (["workspace", str(FORGING_YAML)], "the workspace plot"),
], ids=["simulate", "dynamics", "statics", "workspace"])
def test_a_command_without_matplotlib_names_its_own_plot(argv, feature, tmp_path, capsys,
                                                         monkeypatch) -> None:
    """Each command refuses before computing, naming its own figure (simulate, dynamics and
    statics once said "the workspace plot"), and writes nothing."""
    monkeypatch.setitem(sys.modules, "matplotlib", None)  # import matplotlib -> ImportError
    out = tmp_path / "out"
    assert cli.main([*argv, "--out", str(out)]) == cli.EXIT_BAD_INPUT
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "MissingDependencyError" in err
    assert f"matplotlib is needed for {feature}" in err and PLOTS_INSTALL in err
    assert not out.exists()
