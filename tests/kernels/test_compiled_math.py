"""Tests of hybrid_pin.kernels.compiled_math: compiling where numba can keep no cache."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import pytest
from _arms import ROOT


@pytest.mark.hostile
def test_a_read_only_install_starts_and_compiles_without_a_cache(tmp_path):
    """The package copied where numba can keep no cache: its ``__pycache__`` folders are
    files (so even root cannot create them) and HOME, XDG_CACHE_HOME point below a file.
    ``--help`` and a compiled call work; one INFO line says the cache is off."""
    copy = tmp_path / "site"
    shutil.copytree(ROOT / "hybrid_pin", copy / "hybrid_pin",
                    ignore=shutil.ignore_patterns("__pycache__"))
    for folder in [p for p in (copy / "hybrid_pin").rglob("*") if p.is_dir()] + [
            copy / "hybrid_pin"]:
        (folder / "__pycache__").write_text("not a folder\n")
    blocker = tmp_path / "blocker"
    blocker.write_text("a file, not a folder\n")
    env = {k: v for k, v in os.environ.items() if not k.startswith(("NUMBA_", "HYBRID_PIN_"))}
    env.update(PYTHONPATH=str(copy), HOME=str(blocker / "home"),
               XDG_CACHE_HOME=str(blocker / "cache"), PYTHONDONTWRITEBYTECODE="1",
               MPLCONFIGDIR=str(tmp_path / "mpl"))
    help_run = subprocess.run([sys.executable, "-m", "hybrid_pin", "--help"], env=env,
                              cwd=tmp_path, capture_output=True, text=True, timeout=240)
    assert help_run.returncode == 0, help_run.stderr
    script = (
        "import logging, sys; logging.basicConfig(level=logging.INFO, stream=sys.stderr)\n"
        "import hybrid_pin\n"
        "assert hybrid_pin.__file__.startswith(sys.argv[1]), hybrid_pin.__file__\n"
        "from hybrid_pin.kernels import compiled_math as cm\n"
        "import numpy as np\n"
        "a = np.array([[2.0, 1.0], [1.0, 3.0]]); out = np.empty((2, 2))\n"
        "print(cm.NUMBA is not None)\n")
    res = subprocess.run([sys.executable, "-c", script, str(copy)], env=env, cwd=tmp_path,
                         capture_output=True, text=True, timeout=240)
    assert res.returncode == 0, res.stderr
    if res.stdout.strip() == "True":  # numba installed: it said so, once
        assert res.stderr.count("no writable cache folder") == 1, res.stderr
