"""The CLI from an installed wheel, outside the source tree (issue 12, item 5).

Builds a wheel of a clean copy of the package (``pip wheel --no-deps``), installs it into a fresh
virtual environment under tmp, and runs ``hybrid-pin forging all`` and ``hybrid-pin bench
--quick`` from a folder outside the source tree. Offline and quick: the wheel is built without
build isolation (the running environment's setuptools) and the fresh venv takes the
dependencies (pinocchio, numpy, sympy, matplotlib ...) from the running environment through a
``.pth`` file (``site.addsitedir``, so their own ``.pth`` files, e.g. cmeel's, apply), while
``hybrid_pin`` itself is the wheel's (asserted).
"""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys
import sysconfig
import zipfile
from pathlib import Path

import pytest
from _arms import ROOT

#: what a wheel build needs from the source tree (the xacro macros' symlink is dereferenced)
BUILD_INPUTS = ("pyproject.toml", "README.md", "hybrid_pin")
#: a wheel build, a venv, an install or one CLI run [s]; generous for two shared cores
STEP_TIMEOUT = 600.0
#: package data the CLI needs at run time
PACKAGE_DATA = ("hybrid_pin/paper/forging.yaml", "hybrid_pin/description/data/hybrid_arm.xacro",
                "hybrid_pin/py.typed")
FORGING_OUTPUTS = ("kinematics.csv", "inverse_kinematics.csv", "fig8.png", "fig9.png",
                   "dynamics.csv", "fig10.png")

pytestmark = pytest.mark.slow


def run(cmd: list[str], cwd: Path, env: dict[str, str] | None = None
        ) -> subprocess.CompletedProcess:
    """Run ``cmd``; fail the test with its output unless it exits 0."""
    proc = subprocess.run(cmd, cwd=cwd, env=env, capture_output=True, text=True,
                          timeout=STEP_TIMEOUT, check=False)
    assert proc.returncode == 0, f"{cmd} -> {proc.returncode}\n{proc.stdout}\n{proc.stderr}"
    return proc


def clean_source_copy(dest: Path) -> Path:
    """The build inputs copied to ``dest`` (no build/, egg-info or caches of the live tree)."""
    dest.mkdir()
    for name in BUILD_INPUTS:
        src = ROOT / name
        if src.is_dir():
            shutil.copytree(src, dest / name, symlinks=False,
                            ignore=shutil.ignore_patterns("__pycache__", "*.pyc"))
        else:
            shutil.copy2(src, dest / name)
    return dest


@pytest.fixture(scope="module")
def installed(tmp_path_factory) -> dict[str, Path]:
    """A fresh venv with the wheel installed: its python, its hybrid-pin, the wheel."""
    tmp = tmp_path_factory.mktemp("wheel")
    src = clean_source_copy(tmp / "src")
    dist = tmp / "dist"
    run([sys.executable, "-m", "pip", "wheel", "--no-deps", "--no-build-isolation", "-q",
         "-w", str(dist), str(src)], cwd=tmp)
    wheels = list(dist.glob("hybrid_pin-*.whl"))
    assert len(wheels) == 1, wheels
    venv = tmp / "venv"
    run([sys.executable, "-m", "venv", "--without-pip", str(venv)], cwd=tmp)
    python = venv / "bin" / "python"
    run([sys.executable, "-m", "pip", "--python", str(python), "install", "--no-deps",
         "--no-index", "-q", str(wheels[0])], cwd=tmp)
    site = Path(run([str(python), "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
                    cwd=tmp).stdout.strip())
    deps = sorted({sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"]})
    (site / "zz_test_wheel_deps.pth").write_text(
        "".join(f"import site; site.addsitedir({d!r})\n" for d in deps), encoding="utf-8")
    return {"python": python, "hybrid_pin": venv / "bin" / "hybrid-pin", "wheel": wheels[0],
            "site": site}


@pytest.fixture()
def outside(tmp_path) -> tuple[Path, dict[str, str]]:
    """A working folder outside the source tree and an environment without PYTHONPATH."""
    work = tmp_path / "work"
    work.mkdir()
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "PYTHONHOME")}
    return work, env


def test_wheel_ships_the_package_data_and_no_stale_modules(installed):
    names = set(zipfile.ZipFile(installed["wheel"]).namelist())
    for name in PACKAGE_DATA:
        assert name in names, name
    assert "hybrid_pin/cli/__init__.py" in names and "hybrid_pin/cli.py" not in names
    assert "hybrid_pin/benchmarks/run.py" in names
    shipped = installed["site"] / "hybrid_pin" / "paper" / "forging.yaml"
    assert shipped.read_bytes() == (ROOT / "robots" / "forging" / "forging.yaml").read_bytes()


def test_installed_package_is_the_wheel_not_the_source_tree(installed, outside):
    work, env = outside
    proc = run([str(installed["python"]), "-c",
                "import hybrid_pin, hybrid_pin.paper as p; print(hybrid_pin.__file__); "
                "print(p.forging_spec_path())"], cwd=work, env=env)
    module, spec = (Path(line) for line in proc.stdout.split())
    assert module.is_relative_to(installed["site"]), module
    assert spec.is_relative_to(installed["site"]) and spec.is_file(), spec


def test_forging_all_runs_from_the_wheel(installed, outside):
    work, env = outside
    out = work / "forging"
    proc = run([str(installed["hybrid_pin"]), "forging", "all", "--out", str(out)], cwd=work,
               env=env)
    summary = json.loads(proc.stdout)
    assert set(summary) == {"kinematics", "dynamics"}
    for name in FORGING_OUTPUTS:
        assert (out / name).stat().st_size > 0, name
    assert max(summary["kinematics"]["max_abs_ik_error"].values()) < 1e-8


def test_bench_quick_runs_from_the_wheel(installed, outside):
    work, env = outside
    proc = run([str(installed["hybrid_pin"]), "bench", "--quick"], cwd=work, env=env)
    assert "1. inverse dynamics" in proc.stdout and "5. targets" in proc.stdout
    result = json.loads((work / "out" / "bench.json").read_text(encoding="utf-8"))
    assert result["agree"] is True
    assert result["config"]["quick"] is True
