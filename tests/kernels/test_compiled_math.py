"""Tests of hybrid_pin.kernels.compiled_math: the compiled closure engine against Pinocchio
(tests/_closure_oracle.py: placements, frame Jacobians, classical accelerations, log3) on every
example arm, and compiling where numba can keep no cache."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys

import _closure_oracle as oracle
import numpy as np
import pinocchio as pin
import pytest
from _arms import ARM_NAMES, EXCAVATOR_YAML, ROOT, arm, forging, rel
from _spatial import bennett, bennett_motion, bipod

from hybrid_pin import build_robot, examples, load, spec_from_dict
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import compiled_available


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


# ----------------------------------------------------------------------------- the engine
#: the engine's placements, f, J, γ and full gap against Pinocchio's: the same products in
#: another order, relative to the size of the quantity
ENGINE_TOL = 1e-12
#: [rad] 6d states are drawn with every relative rotation below this angle: closer to π
#: Pinocchio's own log3 (the oracle) loses digits (tests/kernels/test_compiled_linalg.py)
ORACLE_ANGLE = 2.8


#: every arm the package ships as an example, with both closure kinds where it has them
ENGINE_ROBOTS = {
    **{name: (lambda n=name: arm(n)) for name in ARM_NAMES},
    **{f"{name}_6d": (lambda n=name: arm(n, "6d")) for name in ("A", "B", "C", "D", "mixed")},
    "forging": forging, "forging_6d": lambda: forging("6d"),
    "bennett": bennett, "bipod": bipod,
    "chain3": lambda: build_robot(spec_from_dict(examples.chain_arm(3))),
    "mini_excavator": lambda: load(EXCAVATOR_YAML),
}


def _state(robot, rng: np.random.Generator) -> np.ndarray:
    """A random configuration whose 6d loops turn by less than ORACLE_ANGLE."""
    while True:
        s = rng.uniform(-np.pi, np.pi, robot.nq)
        data = robot.model.createData()
        pin.framesForwardKinematics(robot.model, data, s)
        if all(np.linalg.norm(oracle.loop_gap(data, lp)[3:]) < ORACLE_ANGLE
               for lp in robot.loops if lp.kind == "6d"):
            return s


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
@pytest.mark.parametrize("name", list(ENGINE_ROBOTS))
def test_engine_equals_pinocchio_on_every_example_arm(name):
    """At random configurations and velocities (closed or not): the placements of every joint,
    f, J, γ and, for a loop with ``full_check``, the full gap, from Pinocchio's placements,
    frame Jacobians, classical accelerations and log3 (tests/_closure_oracle.py)."""
    robot = ENGINE_ROBOTS[name]()
    ck = stacked_kernel(robot).compiled
    assert ck is not None, f"{name}: the compiled engine serves every arm the package accepts"
    nc, nv = robot.n_constraints, robot.model.nv
    f, jac = np.zeros(nc), np.zeros((nc, nv))
    rng = np.random.default_rng(17)
    for _ in range(10):
        s, ds = _state(robot, rng), rng.normal(size=nv)
        ck.rows(s, f, jac)
        for j, placement in enumerate(oracle.placements(robot, s)[1:], start=1):
            assert rel(ck.kw[j, :9].reshape(3, 3), placement.rotation) < ENGINE_TOL
            assert rel(ck.kw[j, 9:12], placement.translation) < ENGINE_TOL
        assert rel(f, oracle.residual(robot, s)) < ENGINE_TOL
        assert rel(jac, oracle.jacobian(robot, s)) < ENGINE_TOL
        loop, gap = ck.full_gap()
        ref_loop, ref_gap = oracle.full_gap(robot, s)
        assert loop == ref_loop and abs(gap - ref_gap) < ENGINE_TOL * max(1.0, ref_gap)
        assert rel(ck.drift(ds), oracle.drift(robot, s, ds)) < ENGINE_TOL


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_full_gap_sees_a_closed_orientation_with_an_open_position():
    """A spatial 4R that is not a Bennett linkage (one side 0.31 m instead of 0.3): at the
    Bennett's closed-form angles its orientation rows close (a spherical four-bar: they do not
    depend on the lengths), its position does not; the engine's f is zero to round-off and its
    full gap is the position gap (Pinocchio's), so no state of it is ever accepted."""
    desc = examples.bennett_arm()
    desc["loops"][0]["lk2"]["joint"]["origin"]["xyz"] = [-0.31, 0.0, 0.0]
    robot = build_robot(spec_from_dict(desc))
    ck = stacked_kernel(robot).compiled
    assert ck is not None
    s = bennett_motion(robot.model, 0.4, 1.0, 0.0, 0.0)[0]
    f, jac = np.zeros(robot.n_constraints), np.zeros((robot.n_constraints, robot.model.nv))
    ck.rows(s, f, jac)
    assert np.abs(f).max() < ENGINE_TOL
    loop, gap = ck.full_gap()
    assert loop == "bennett" and gap > 1e-3
    assert abs(gap - oracle.full_gap(robot, s)[1]) < ENGINE_TOL
