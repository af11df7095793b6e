"""Fill numba's compile cache of the checkout before the test workers start (``conftest.py``'s
``pytest_configure``, on the xdist controller of a whole run).

On a fresh clone every process that first calls a compiled kernel compiles it (the robot's
entry points and the trajectory walk ~20 s, the derivative algebra 15-45 s): the two workers,
and the CLI, benchmark and docs subprocesses they start, at the same time, each for itself.
Compiled here once, they read numba's cache (``__pycache__`` of the checkout, stamped by
``hybrid_pin/kernels/compiled_cache.py``) instead. Run as ``python tests/_warm.py PART``: the
parts run in two processes side by side (:data:`PARTS`). Nothing here checks a result; a part
that fails only leaves its kernels to be compiled by the tests (which report the failure).
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
#: the parts, run side by side: "walk" (the robot's compiled entry points, then the trajectory
#: walk: ~75 s of a fresh clone's compiles on this host) and "derivatives" (the derivative
#: algebra only, ~50 s: its robot's per-state path runs in Python, so that this part does not
#: compile the engine's entry points a second time beside "walk", which made the workers wait
#: 100 s instead of 75)
PARTS = ("walk", "derivatives")
#: a part that takes longer has hung; the tests then compile what it did not [s]
PART_TIMEOUT = 300


def warm_walk() -> None:
    """The compiled entry points of a point-loop robot and the compiled projections
    (``CompiledKernel.compile_calls``, run when a robot's compiled kernel is first used), then
    the trajectory walk, the batch inverse/forward dynamics, the warm step with a guess and a
    payload, and the simulator's stages."""
    import numpy as np
    from _arms import forging

    from hybrid_pin.paper import kinematic_input
    from hybrid_pin.reduction import ReducedDynamics

    robot = forging()
    dyn = ReducedDynamics(robot)
    t = np.linspace(0.0, 1.0, 11)
    u, du, ddu = kinematic_input(t)
    dyn.inverse_dynamics(u[0], du[0], ddu[0])
    robot.assemble_trajectory(u)
    tau, S = dyn.inverse_dynamics_trajectory(u, du, ddu)
    dS = np.array([robot.velocity(s, v) for s, v in zip(S, du, strict=True)])
    dyn.forward_dynamics_trajectory(S, dS, tau)
    dyn.forward_dynamics(S[0], dS[0], tau[0])
    dyn.inverse_dynamics(u[1], du[1], ddu[1], guess=S[0], payload=1.0)
    dyn.compute_multipliers(S[0], dS[0], ddu[0])
    dyn.simulate(u[0], du[0], tau[0], t_end=0.01, dt=0.005)


def warm_derivatives() -> None:
    """The derivative algebra (closure rows, closure forces, the projection), with a payload
    too."""
    import numpy as np
    from _arms import forging

    from hybrid_pin.reduction import ReducedDynamics

    robot = forging("6d")
    # the engine's compiled step is "walk"'s to compile (the same signatures); here its Python
    # twin lifts the states (a kernel whose compiled form is "none": :attr:`LoopKernel.compiled`)
    robot.kernel._compiled = None
    dyn = ReducedDynamics(robot)
    u, du = np.array([0.5, 0.1, 0.15, 0.0]), np.full(4, 0.1)
    dyn.inverse_dynamics_derivatives(u, du, du)
    dyn.forward_dynamics_derivatives(u, du, np.zeros(4), payload=1.0)


def warm_cache(env: dict[str, str]) -> None:
    """Compile the kernels into the checkout's cache, :data:`PARTS` side by side (each in a
    process of its own, from the checkout's root). Errors and timeouts are ignored."""
    procs = [subprocess.Popen([sys.executable, __file__, part], env=env, cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
             for part in PARTS]
    for proc in procs:
        try:
            proc.wait(timeout=PART_TIMEOUT)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


if __name__ == "__main__":
    {"walk": warm_walk, "derivatives": warm_derivatives}[sys.argv[1]]()
