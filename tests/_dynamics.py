"""Robots by name, closure kind and gravity, and seeded assembled states for the dynamics tests.

Robots are built here (cached), independent of the conftest fixtures."""

from __future__ import annotations

import functools

import numpy as np
import pinocchio as pin
from _arms import ARM_NAMES, FORGING_YAML, arm_dict
from _descriptions import forging_description_of_kind

import hybrid_pin
from hybrid_pin import examples
from hybrid_pin.paper import paper_input
from hybrid_pin.reduction import ReducedDynamics

#: Pinocchio's proximal solver: mu = 0 returns NaN silently because a planar loop closed by a
#: 3D point (or 6D) constraint has redundant rows (the axial one is zero); mu = 1e-12 keeps the
#: Delassus matrix invertible and perturbs the answer far below the tolerances above
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-14, 1e-12, 50

ALL_NAMES = ("forging",) + ARM_NAMES
N_STATES = 4


@functools.cache
def robot_named(name: str, kind: str = "point", gravity: tuple | None = None) -> hybrid_pin.HybridRobot:
    """A robot by name (forging or an example arm), closure kind and optional gravity [m/s²]."""
    if name == "forging" and kind == "point" and gravity is None:
        return hybrid_pin.load(FORGING_YAML)
    spec = forging_description_of_kind(kind) if name == "forging" else arm_dict(name)
    if kind != "point" and name != "forging":
        spec = examples.set_closure_kind(spec, kind)
    if gravity is not None:
        spec["gravity"] = list(gravity)
    return hybrid_pin.build_robot(hybrid_pin.spec_from_dict(spec))


@functools.cache
def reduced_named(name: str, kind: str = "point", gravity: tuple | None = None) -> ReducedDynamics:
    return ReducedDynamics(robot_named(name, kind, gravity))


def random_u_assembling(name: str, rng: np.random.Generator) -> np.ndarray:
    """A random u where the robot assembles (away from dead centres)."""
    if name == "forging":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.05, 0.3), rng.uniform(0.05, 0.3),
                         rng.uniform(-3, 3)])
    if name == "B":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.4, 2.7), rng.uniform(-3, 3)])
    if name == "A_cylinder":
        return np.array([rng.uniform(-3, 3), rng.uniform(0.02, 0.23), rng.uniform(-3, 3)])
    if name == "mixed":
        return np.array([0.1, 0.1, -1.0, 0.5, 0.5]) + rng.uniform(-0.05, 0.05, 5)
    return rng.uniform(-3, 3, 3)  # crank-rocker loops driven at the crank close everywhere


def random_states(name: str, kind: str = "point", seed: int = 0):
    """N_STATES tuples (u, du, ddu, s) at assembled configurations, seeded."""
    rng = np.random.default_rng(seed)
    rob = robot_named(name, kind)
    out = []
    for _ in range(N_STATES):
        u = random_u_assembling(name, rng)
        du, ddu = rng.normal(size=rob.n_u), rng.normal(size=rob.n_u)
        out.append((u, du, ddu, rob.assemble(u)))
    return out


def rel_err(a: np.ndarray, b: np.ndarray, floor: float = 1e-300) -> float:
    """max |a - b| / max(max |b|, floor) (max norms)."""
    return float(np.max(np.abs(a - b)) / max(np.max(np.abs(b)), floor))


def constraint_dynamics(rob, s, ds, tau):
    model = rob.model
    data = model.createData()
    pin.initConstraintDynamics(model, data, rob.constraint_models, rob.constraint_datas)
    prox = pin.ProximalSettings(PROX_ACCURACY, PROX_MU, PROX_MAX_ITER)
    dds = pin.constraintDynamics(model, data, s, ds, tau, rob.constraint_models,
                                 rob.constraint_datas, prox)
    return dds.copy(), data.lambda_c.copy()


@functools.cache
def fig10_motion(n_samples: int = 1501, kind: str = "point"):
    t = np.linspace(0.0, 15.0, n_samples)
    U, dU, ddU = paper_input(t)
    tau, S = reduced_named("forging", kind).inverse_dynamics_trajectory(U, dU, ddU)
    return t, U, dU, ddU, tau, S
