"""Robots, random states and the central-difference oracles of the derivative tests.

Shared by ``tests/reduction/test_derivatives.py`` and ``tests/test_frames.py``. The
oracles call only the package's own ``inverse_dynamics`` / ``forward_dynamics`` and Pinocchio,
never the code under test.
"""

from __future__ import annotations

import functools
from pathlib import Path

import numpy as np
from _arms import EXCAVATOR_YAML, arm, forging, random_u

import hybrid_pin
from hybrid_pin import build_robot, examples, spec_from_dict
from hybrid_pin.assembly import solve_assembly
from hybrid_pin.exceptions import AssemblyModeError, LoopClosureError, SingularConfigurationError

#: arms written for other tests (tests/data/arms: unequal B, D last, a DH twist, a knuckle,
#: a cylinder on a rail, two loops sharing a link, a slider on its base), "data:<stem>"
DATA_ARMS = Path(__file__).resolve().parent / "data" / "arms"
DATA_ARM_NAMES = tuple(f"data:{p.stem}" for p in sorted(DATA_ARMS.glob("*.yaml")))

#: every example arm of the issue: types A-D, cylinder, mixed, 6d closures, the Bennett weld,
#: the coupled bipod, a chain of cylinders, a loop-free arm, the forging robot, the excavator
DERIVATIVE_ARMS = ("forging", "excavator", "A", "B", "C", "D", "A_cylinder", "mixed", "A:6d",
                   "mixed:6d", "forging:6d", "bennett", "bipod", "chain2", "serial")


@functools.cache
def robot_of(name: str) -> hybrid_pin.HybridRobot:
    """The robot of a name of :data:`DERIVATIVE_ARMS` (built once)."""
    if name == "excavator":
        return hybrid_pin.load(EXCAVATOR_YAML)
    if name == "bennett":
        return build_robot(spec_from_dict(examples.bennett_arm()))
    if name == "bipod":
        return build_robot(spec_from_dict(examples.coupled_arm()))
    if name == "chain2":
        return build_robot(spec_from_dict(examples.chain_arm(2)))
    if name == "serial":
        return build_robot(spec_from_dict(examples.serial_arm(3)))
    if name.startswith("data:"):  # an arm of tests/data/arms (written for other tests)
        return hybrid_pin.load(DATA_ARMS / f"{name[5:]}.yaml")
    base, _, kind = name.partition(":")
    return forging(kind or "point") if base == "forging" else arm(base, kind or "point")


def state_u(name: str, rng: np.random.Generator) -> np.ndarray:
    """A random u of the arm, inside its limits by more than a difference step and away from
    dead centres (ranges of the other property tests)."""
    base = name.partition(":")[0]
    if base == "data":  # 15-85 % of each actuated range, redrawn where it does not close
        robot = robot_of(name)
        lo = robot.model.lowerPositionLimit[list(robot.u_idx)]
        hi = robot.model.upperPositionLimit[list(robot.u_idx)]
        for _ in range(BIPOD_DRAWS):
            u = lo + (hi - lo) * rng.uniform(0.15, 0.85, robot.n_u)
            try:
                solve_assembly(robot, u)
            except (LoopClosureError, AssemblyModeError, SingularConfigurationError):
                continue
            return u
        raise AssertionError(f"no closable state of {name} in {BIPOD_DRAWS} draws")
    if base == "forging":
        return np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.05, 0.25),
                         rng.uniform(0.05, 0.25), rng.uniform(-3.0, 3.0)])
    if base == "excavator":
        return np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.05, 0.55),
                         rng.uniform(0.03, 0.42), rng.uniform(-2.4, 0.6)])
    if base == "bennett":
        return np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.3, 2.9)])
    if base == "bipod":  # both strokes drawn at once: redraw where the pair does not close
        for _ in range(BIPOD_DRAWS):
            u = np.array([rng.uniform(-3.0, 3.0), rng.uniform(0.05, 0.5), rng.uniform(0.05, 0.5)])
            try:
                solve_assembly(robot_of(name), u)
            except (LoopClosureError, AssemblyModeError, SingularConfigurationError):
                continue
            return u
        raise AssertionError(f"no closable bipod state in {BIPOD_DRAWS} draws")
    if base == "chain2":
        return np.concatenate([[rng.uniform(-3.0, 3.0)], rng.uniform(0.0, 0.12, 2),
                               rng.uniform(-3.0, 3.0, 3)])
    if base == "serial":
        return rng.uniform(-3.0, 3.0, 3)
    return random_u(base, rng)


def loads_of(robot) -> list:
    """One world-axes and one local-axes wrench at the end effector (both kinds of load)."""
    name = robot.model.frames[robot.ee_frame].name
    return [hybrid_pin.ExternalLoad(frame=name, force=(30.0, -20.0, 40.0), moment=(2.0, -3.0, 1.0),
                                    reference="world"),
            hybrid_pin.ExternalLoad(frame=name, force=(-10.0, 15.0, 5.0), moment=(1.0, 0.5, -2.0),
                                    reference="local")]


#: the central-difference step, relative to max(1, |x|), extrapolated (Richardson) from h and
#: h/2: truncation O(h⁴) and round-off ~ε |f| / (h |f′|) ~ 1e-11 relative. A plain central
#: difference at 1e-6 erred by 1.6e-6 on a small ∂ü/∂u̇ (round-off) and at 1e-5 by 1.8e-5 near
#: a bipod dead centre (truncation ∝ h², the analytic value the limit of both)
STEP = 2e-5
#: random draws of the coupled bipod's strokes before giving up (most of them close)
BIPOD_DRAWS = 50


def central_differences(fun, x: np.ndarray) -> np.ndarray:
    """(m, n) ∂fun/∂x by central differences with steps h = STEP · max(1, |x_k|) and h/2,
    extrapolated: (4 D(h/2) - D(h)) / 3."""
    cols = []
    for k in range(x.size):
        h = STEP * max(1.0, abs(float(x[k])))
        e = np.zeros(x.size)
        e[k] = h
        d1 = (fun(x + e) - fun(x - e)) / (2.0 * h)
        d2 = (fun(x + e / 2) - fun(x - e / 2)) / h
        cols.append((4.0 * d2 - d1) / 3.0)
    return np.column_stack(cols)


def inverse_fd(dyn, u, du, ddu, s0, **opts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Central differences of ``dyn.inverse_dynamics`` in u, u̇ and ü (warm-started from s0)."""
    def tau(a, b, c):
        return dyn.inverse_dynamics(a, b, c, guess=s0, **opts).tau_u
    return (central_differences(lambda x: tau(x, du, ddu), u),
            central_differences(lambda x: tau(u, x, ddu), du),
            central_differences(lambda x: tau(u, du, x), ddu))


def forward_fd(dyn, u, du, tau_u, s0, **opts) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Central differences of ``dyn.forward_dynamics`` at the state assembled for (u, u̇) by
    ``inverse_dynamics`` (warm-started from s0), in u, u̇ and τ_u."""
    def ddu(a, b, c):
        st = dyn.inverse_dynamics(a, b, np.zeros(a.size), guess=s0, **opts)
        return dyn.forward_dynamics(st.s, st.ds, c, **opts)
    return (central_differences(lambda x: ddu(x, du, tau_u), u),
            central_differences(lambda x: ddu(u, x, tau_u), du),
            central_differences(lambda x: ddu(u, du, x), tau_u))


def rel_norm(a: np.ndarray, b: np.ndarray) -> float:
    """‖a - b‖ / max(‖b‖, 1e-12): the norm-wise relative error of a matrix (b the oracle)."""
    return float(np.linalg.norm(a - b) / max(float(np.linalg.norm(b)), 1e-12))
