"""Robots, random assembled states and small helpers shared by the tests (robots built once).

Every test module may import from here (never from another test file); the fixtures built on
these are in ``tests/conftest.py``.
"""

from __future__ import annotations

import contextlib
import functools
import importlib.util
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.paper import load_forging
from hybrid_pin.reduction import ReducedDynamics

ROOT = Path(__file__).resolve().parent.parent
FORGING_YAML = ROOT / "robots" / "forging" / "forging.yaml"
FORGING_URDF = ROOT / "robots" / "forging" / "forging.urdf"
EXCAVATOR_DIR = ROOT / "robots" / "examples" / "mini_excavator"
EXCAVATOR_YAML = EXCAVATOR_DIR / "mini_excavator.yaml"
#: the URDF+ files written for the tests (tests/data/urdfplus/)
URDFPLUS_DATA = ROOT / "tests" / "data" / "urdfplus"
#: the arms written for the QA of unseen descriptions (tests/data/arms/)
DATA_ARMS = ROOT / "tests" / "data" / "arms"
ARM_NAMES = ("A", "B", "C", "D", "A_cylinder", "mixed")

#: example arm name -> builder of its description (a fresh dict per call)
EXAMPLE_BUILDERS = {
    "A": lambda: examples.single_loop_arm("A"),
    "B": lambda: examples.single_loop_arm("B"),
    "C": lambda: examples.single_loop_arm("C"),
    "D": lambda: examples.single_loop_arm("D"),
    "A_cylinder": lambda: examples.single_loop_arm("A", cylinder=True),
    "mixed": examples.mixed_arm,
}
EXAMPLE_NAMES = tuple(EXAMPLE_BUILDERS)


def repo_root() -> Path:
    """The repository's root directory (the parent of ``tests/``)."""
    return ROOT


def forging_yaml_path() -> Path:
    """Absolute path of the forging robot's description."""
    return FORGING_YAML


def requires(module: str) -> pytest.MarkDecorator:
    """A mark that skips a test where the optional ``module`` is not installed (what a
    module-level ``pytest.importorskip(module)`` does, for one test)."""
    return pytest.mark.skipif(importlib.util.find_spec(module) is None,
                              reason=f"could not import {module!r}")


@functools.cache
def forging(kind: str = "point") -> hybrid_pin.HybridRobot:
    """The forging robot (cached per closure kind)."""
    if kind == "point":
        return hybrid_pin.load(FORGING_YAML)
    import yaml

    data = yaml.safe_load(FORGING_YAML.read_text())
    for lp in data["loops"]:
        lp["closure"]["kind"] = kind
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(data))


def arm_dict(name: str) -> dict:
    """The description of an example arm by name."""
    if name == "mixed":
        return examples.mixed_arm()
    if name == "A_cylinder":
        return examples.single_loop_arm("A", cylinder=True)
    return examples.single_loop_arm(name)


@functools.cache
def arm(name: str, kind: str = "point") -> hybrid_pin.HybridRobot:
    """An example arm (cached per name and closure kind)."""
    return hybrid_pin.build_robot(
        hybrid_pin.spec_from_dict(examples.set_closure_kind(arm_dict(name), kind)))


def random_u(name: str, rng: np.random.Generator) -> np.ndarray:
    """A random actuated configuration where the arm assembles away from dead centres."""
    if name == "forging":
        return np.array([rng.uniform(-np.pi, np.pi), rng.uniform(0.05, 0.3),
                         rng.uniform(0.05, 0.3), rng.uniform(-np.pi, np.pi)])
    if name == "mixed":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.02, 0.23), rng.uniform(-2.6, -0.5),
                         rng.uniform(-np.pi, np.pi), rng.uniform(-np.pi, np.pi)])
    if name == "A_cylinder":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.02, 0.23), rng.uniform(-3, 3)])
    if name == "B":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.4, 2.7), rng.uniform(-3, 3)])
    return np.array([rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi), rng.uniform(-3, 3)])


def joint_value(robot, s: np.ndarray, joint: str) -> float:
    """The value of ``joint`` in the configuration ``s``."""
    return float(s[robot.model.joints[robot.model.getJointId(joint)].idx_q])


def robot_by_name(name: str, kind: str = "point") -> hybrid_pin.HybridRobot:
    """The forging robot or an example arm."""
    return forging(kind) if name == "forging" else arm(name, kind)


def model_with_point_mass(rob, mass: float):
    """The robot's pin.Model with a point mass [kg] at the end-effector frame origin added to
    its parent body, built here from Pinocchio's own Inertia (the tests' payload oracle)."""
    import pinocchio as pin

    model = pin.Model(rob.model)
    frame = rob.model.frames[rob.ee_frame]
    j = frame.parentJoint
    model.inertias[j] = rob.model.inertias[j] + pin.Inertia(
        mass, frame.placement.translation.copy(), np.zeros((3, 3)))
    return model


#: pin.ProximalSettings of the KKT references (accuracy, mu, iterations): mu = 0 makes
#: constraintDynamics return NaN without an error on the redundant axial row of a point loop
@contextlib.contextmanager
def stepped_route():
    """A block in which sampled motions take the stepped route (the per-state stepper of the
    one closure engine, sample after sample) instead of the compiled walk: the walk's two
    decisions (``walks``, ``walks_states``) say no."""
    import hybrid_pin.assembly.trajectory as assembly_trajectory
    import hybrid_pin.reduction.trajectory as reduction_trajectory

    with pytest.MonkeyPatch.context() as mp:
        for module, name in ((assembly_trajectory, "walks"), (reduction_trajectory, "walks"),
                             (reduction_trajectory, "walks_states")):
            mp.setattr(module, name, lambda robot: False)
        yield


def rel(a, b: np.ndarray) -> float:
    """Largest |a - b| relative to max(1, max |b|) (the per-state tests' comparison)."""
    return float(np.max(np.abs(np.asarray(a) - b)) / max(1.0, float(np.max(np.abs(b)))))


PROX = (1e-14, 1e-12, 50)


def kkt_dynamics(rob, s: np.ndarray, ds: np.ndarray, tau: np.ndarray):
    """Pinocchio's own constrained forward dynamics at (s, ṡ) under the full τ (nq):
    ``(s̈, lambda_c, J_c)`` from ``constraintDynamics`` on a fresh data, J_c its constraint
    Jacobian (the independent reference of the dynamics tests)."""
    data = rob.model.createData()
    cms = rob.constraint_models
    cds = pin.StdVec_RigidConstraintData()
    for cm in cms:
        cds.append(cm.createData())
    pin.initConstraintDynamics(rob.model, data, cms, cds)
    dds = pin.constraintDynamics(rob.model, data, s, ds, tau, cms, cds, pin.ProximalSettings(*PROX))
    jc = pin.getConstraintsJacobian(rob.model, data, cms, cds)
    return dds.copy(), data.lambda_c.copy(), jc.copy()


def run_without(modules: Sequence[str], code: str, cwd: Path = ROOT, timeout: float = 120.0
                ) -> subprocess.CompletedProcess:
    """``code`` in a fresh interpreter in which importing any of ``modules`` fails, as when the
    extra that installs them is missing (nothing of them is imported yet)."""
    prelude = "import sys\n" + "".join(f"sys.modules[{m!r}] = None\n" for m in modules)
    return subprocess.run([sys.executable, "-c", prelude + code], capture_output=True,
                          text=True, cwd=cwd, timeout=timeout, check=False)


def mirror_state(robot, u: np.ndarray, loop: str) -> np.ndarray:
    """A closed state for u with ``loop`` in the other assembly mode (robust solver on a copy
    of the model whose description asks for that mode)."""
    other = robot.with_assembly_modes({loop: -robot.loop(loop).assembly_mode})
    return solve_assembly(other, u, quick=False).s


def paper_equations():
    spec = importlib.util.spec_from_file_location(
        "paper_equations", ROOT / "robots" / "forging" / "paper_equations.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def paper_order(robot, s):
    """s in the paper's order [u, z] = [q1, q12, q22, q4, q2, q3, q11, q21, q31, q32, q41, q42]."""
    names = ["q1", "q12", "q22", "q4", "q2", "q3", "q11", "q21", "q31", "q32", "q41", "q42"]
    return np.array([s[robot.model.joints[robot.model.getJointId(n)].idx_q] for n in names])


EXCAVATOR_POSES = [  # u = (q1 [rad], boom_stroke [m], stick_stroke [m], q4 [rad])
    (0.0, 0.0, 0.0, 0.0),
    (0.5, 0.3, 0.225, -0.9),
    (-1.2, 0.6, 0.45, -2.5),
    (3.0, 0.05, 0.4, 0.7),
    (-3.14, 0.55, 0.02, -1.5),
]


def residual_from_frames(robot: hybrid_pin.HybridRobot, s: np.ndarray,
                         loops: list[str] | None = None) -> float:
    """Largest distance between the two copies of the cut pins of ``loops`` (default all)
    [m] (the test's own oracle)."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, s)
    return max(float(np.linalg.norm(data.oMf[lp.succ_frame].translation
                                    - data.oMf[lp.pred_frame].translation))
               for lp in robot.loops if loops is None or lp.name in loops)


@functools.cache
def forging_and_dynamics():
    robot = load_forging()
    return robot, ReducedDynamics(robot)


def fig8_input(t: np.ndarray) -> np.ndarray:
    """The paper's Fig. 8 input: q1 = pi t/15, q12 = 0.1 + 0.01 t, q22 = 0.15 + 0.005 t, q4 = 0."""
    return np.column_stack([np.pi * t / 15.0, 0.1 + 0.01 * t, 0.15 + 0.005 * t, 0.0 * t])


#: the switch of :func:`cache_xacro_expansions` (``0``: every build runs xacro, as before)
XACRO_CACHE_SWITCH = "HYBRID_PIN_TEST_XACRO_CACHE"
#: URDF texts expanded in this test process, by (instance text, macro file path, its text,
#: instance file name): everything :func:`~hybrid_pin.description.xacro_gen.expand_xacro`'s
#: output depends on
_XACRO: dict[tuple[str, str, str, str], str] = {}
#: test modules about the expansion itself (generating twice gives the same bytes, the
#: instance expands with the macros beside it): xacro runs on every build there
XACRO_UNCACHED = ("tests/description/", "tests/cli/test_generate.py")
#: whether the running test may use the cache (set per test by tests/conftest.py)
XACRO_IN_USE = {"on": True}


def cache_xacro_expansions() -> None:
    """Expand each distinct xacro instance once per test process.

    Building a robot runs xacro on the generated instance (~60 % of a build, ~135 s of CPU
    over a whole run): the same arms are built again and again by fixtures, the designer
    commands run in-process and the studies. ``expand_xacro`` is a pure function of its
    instance text, the macro file and the instance's file name, so the first expansion of
    each is kept and later ones return its text. Not cached: a failing expansion (it raises
    each time), a call while a test has replaced ``xacro.process_file``, the tests of
    :data:`XACRO_UNCACHED`, and any call when the environment sets :data:`XACRO_CACHE_SWITCH`
    to ``0``. The macro file is part of the
    key by path, so a test expanding with another copy of it runs xacro."""
    import os

    import xacro
    from hybrid_pin.description import xacro_gen

    if os.environ.get(XACRO_CACHE_SWITCH) == "0" or hasattr(xacro_gen.expand_xacro, "cached"):
        return
    expand = xacro_gen.expand_xacro
    process_file = xacro.process_file

    @functools.wraps(expand)
    def cached(instance_path: Path, macros: Path | None = None) -> str:
        if not XACRO_IN_USE["on"] or xacro.process_file is not process_file:
            return expand(instance_path, macros)
        instance_path = Path(instance_path)
        mpath = Path(macros or xacro_gen.macros_path())
        key = (instance_path.read_text(encoding="utf-8"), str(mpath),
               mpath.read_text(encoding="utf-8"), instance_path.name)
        if key not in _XACRO:
            _XACRO[key] = expand(instance_path, macros)
        return _XACRO[key]

    cached.cached = True
    xacro_gen.expand_xacro = cached
