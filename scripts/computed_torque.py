"""Computed-torque control of the forging robot on hybrid_pin's own simulator, in real time.

The controller is hybrid_pin's inverse dynamics on a model whose masses and inertias are all
1 % too large (a second robot built from the forging description, every link inertia scaled):
τ_u = ID_model(u, u̇, ü_d + K_d (u̇_d - u̇) + K_p (u_d - u)) at the measured state, one call per
tick through a tracker (``ReducedDynamics.tracker``, its own warm start). The plant is the
exact model, integrated with RK4 in minimal coordinates (each stage the per-state forward
dynamics of the plant's own tracker, as in ``ReducedDynamics.simulate``), τ_u held over the
tick. The reference is the Fig. 10 motion (``hybrid_pin.paper.paper_input``).

Usage::

    python scripts/computed_torque.py [--duration 10] [--rate 1000] [--json OUT]

Prints the tracking error, the controller's time per tick (median, p99), the simulator's time
per step and whether the loop ran faster than real time. Exit status 0 if it tracked (final
error below 1 mm / 1 mrad), 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import pinocchio as pin

from hybrid_pin.paper import load_forging, paper_input
from hybrid_pin.reduction import ReducedDynamics
from hybrid_pin.simulation import rk4_step

#: relative error of every link's mass and rotational inertia in the controller's model
MASS_ERROR = 0.01
#: PD gains of the outer loop: ω = 20 rad/s, critically damped [1/s², 1/s]
KP, KD = 400.0, 40.0
#: a run tracks if the largest error over its last second is below this [rad or m]
TRACK_TOL = 1e-3


def scaled_robot(factor: float):
    """The forging robot with every link inertia (mass, first and second moments) scaled."""
    robot = load_forging().copy()
    model = robot.model
    for j in range(model.njoints):
        inertia = model.inertias[j]
        model.inertias[j] = pin.Inertia(inertia.mass * factor, inertia.lever,
                                        inertia.inertia * factor)
    return robot


def run(duration: float, rate: float) -> dict:
    """The closed loop over ``duration`` [s] at ``rate`` [Hz]; figures as a dict."""
    dt = 1.0 / rate
    steps = int(round(duration * rate))
    plant = ReducedDynamics(load_forging())
    ctrl_dyn = ReducedDynamics(scaled_robot(1.0 + MASS_ERROR))
    u, du, _ = paper_input(0.0)
    ctrl = ctrl_dyn.tracker(u)
    sim = plant.tracker(u)
    t_ctrl = np.empty(steps)
    t_sim = np.empty(steps)
    err = np.empty(steps)
    x_u, x_du = u.copy(), du.copy()
    n = len(x_u)
    wall0 = time.perf_counter()
    for k in range(steps):
        t = k * dt
        ud, dud, ddud = paper_input(t)
        t0 = time.perf_counter()
        cmd = ddud + KD * (dud - x_du) + KP * (ud - x_u)
        tau = ctrl.inverse_dynamics(x_u, x_du, cmd).tau_u
        t1 = time.perf_counter()
        x = rk4_step(lambda _t, y, tau=tau: np.concatenate(
            [y[n:], sim.forward_dynamics(y[:n], y[n:], tau)]), 0.0, np.concatenate([x_u, x_du]), dt)
        x_u, x_du = x[:n], x[n:]
        t2 = time.perf_counter()
        t_ctrl[k], t_sim[k] = t1 - t0, t2 - t1
        err[k] = float(np.max(np.abs(paper_input(t + dt)[0] - x_u)))
    wall = time.perf_counter() - wall0
    last = err[-int(rate):] if steps > rate else err
    return {
        "duration_s": duration, "rate_hz": rate, "steps": steps, "mass_error": MASS_ERROR,
        "gains": {"kp": KP, "kd": KD},
        "tracking_error_max": float(err.max()), "tracking_error_last_second_max":
            float(last.max()), "tracking_error_final": float(err[-1]),
        "controller_us": {"median": float(np.median(t_ctrl) * 1e6),
                          "p99": float(np.percentile(t_ctrl, 99) * 1e6)},
        "simulator_step_us": {"median": float(np.median(t_sim) * 1e6),
                              "p99": float(np.percentile(t_sim, 99) * 1e6)},
        "wall_s": wall, "faster_than_real_time": bool(wall < duration),
        "controller_fallbacks": ctrl.fallbacks, "simulator_fallbacks": sim.fallbacks,
        "tracks": bool(last.max() < TRACK_TOL),
    }


def build_parser() -> argparse.ArgumentParser:
    """The script's argument parser."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="simulated time [s]")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the loop, print the figures (and write the JSON); 0 if it tracked."""
    args = build_parser().parse_args(argv)
    if not (args.duration > 0 and args.rate > 0):
        build_parser().error("--duration and --rate must be positive")
    res = run(args.duration, args.rate)
    print(f"computed torque, forging robot, Fig. 10 motion, {res['duration_s']:g} s at "
          f"{res['rate_hz']:g} Hz, model masses +{100 * MASS_ERROR:g} %")
    print(f"  tracking error: max {res['tracking_error_max']:.2e}, last second "
          f"{res['tracking_error_last_second_max']:.2e}, final {res['tracking_error_final']:.2e}"
          " [rad, m]")
    print(f"  controller per tick: median {res['controller_us']['median']:.0f} us, p99 "
          f"{res['controller_us']['p99']:.0f} us")
    print(f"  simulator per step (RK4): median {res['simulator_step_us']['median']:.0f} us, "
          f"p99 {res['simulator_step_us']['p99']:.0f} us")
    print(f"  loop: {res['wall_s']:.2f} s wall for {res['duration_s']:g} s simulated: "
          f"{'faster' if res['faster_than_real_time'] else 'SLOWER'} than real time")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    return 0 if res["tracks"] else 1


if __name__ == "__main__":
    raise SystemExit(main())
