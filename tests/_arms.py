"""Robots and random assembled states shared by the closure/assembly tests (built once)."""

from __future__ import annotations

import contextlib
import functools
import subprocess
import sys
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import pinocchio as pin

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.kernels import stacked_kernel
from hybrid_pin.kernels.compiled import ENV_SWITCH, reread_switch

ROOT = Path(__file__).resolve().parent.parent
FORGING_YAML = ROOT / "robots" / "forging" / "forging.yaml"
ARM_NAMES = ("A", "B", "C", "D", "A_cylinder", "mixed")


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
def compiled_switched_off(monkeypatch):
    """A block with HYBRID_PIN_COMPILED=0 (kernels built in it, and the compiled algebra while
    it lasts, are off: Pinocchio and numpy only); the switch is read again on both ends."""
    monkeypatch.setenv(ENV_SWITCH, "0")
    try:
        assert not reread_switch()
        yield
    finally:
        monkeypatch.delenv(ENV_SWITCH)
        reread_switch()


def pinocchio_robot(robot, monkeypatch):
    """A copy of ``robot`` whose kernels are built with the compiled kernel switched off (its
    dynamics then run on Pinocchio and numpy only, even outside ``compiled_switched_off``)."""
    with compiled_switched_off(monkeypatch):
        other = robot.copy()
        assert stacked_kernel(other).compiled is None
    return other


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
