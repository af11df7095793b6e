"""Receding-horizon optimal control (MPC) of the forging robot on hybrid_pin's own simulator.

Every replan (50 Hz by default) crocoddyl's FDDP runs a few iterations on a short horizon in
minimal coordinates (:mod:`hybrid_pin.ocp`: state [u, u̇], control τ_u, analytic derivatives),
warm-started from the previous plan shifted by one knot, from the measured state; between
replans a 1 kHz controller applies the plan's first force with its Riccati feedback,
τ_u = τ_plan − K (x − x_plan(t)) (x_plan interpolated along the first knot interval), clipped to
the actuators' force limits (:func:`hybrid_pin.actuators.effort_bounds`). The plant is the
exact model integrated with RK4 in minimal coordinates at the control rate (each stage the
per-state forward dynamics of the plant's own tracker, as in ``ReducedDynamics.simulate``),
τ_u held over the tick. The task: track u_ref(t) = u_c + a sin(2π t / T) (every joint moving,
T = 4 s), costs on u − u_ref, u̇ − u̇_ref and τ_u / τ_max at every knot.

Usage::

    python scripts/mpc.py [--duration 4] [--rate 1000] [--replan 50] [--knots 10]
                          [--iterations 1] [--json OUT]

Prints the tracking error, the solve time per replan (median, p99) against the replan period,
the plant's time per step, both also in units of one ``pin.constraintDynamics`` timed in the
same run (the machine's speed: a loaded machine slows all of them alike), and whether the loop
ran faster than real time. Exit status 0 if it
tracked (error over the last second below 1e-2 rad / m) and kept up (p99 replan time below the
replan period, and the whole loop faster than real time), 1 otherwise.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import crocoddyl
import numpy as np
import pinocchio as pin

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.ocp import DifferentialActionModelMinimal, MinimalState, effort_scale_of
from hybrid_pin.paper import load_forging
from hybrid_pin.simulation import rk4_step

#: the reference: centre, amplitude [rad, m, m, rad] and period [s]
U_CENTRE = np.array([0.0, 0.17, 0.15, 0.0])
U_AMPLITUDE = np.array([0.4, 0.03, 0.03, 0.5])
PERIOD = 4.0
#: cost weights per joint on u − u_ref and u̇ − u̇_ref [1/rad², 1/m², ...] and on (τ/τ_max)²
W_U = np.array([1e3, 1e5, 1e5, 1e3])
W_DU = np.array([1.0, 1e2, 1e2, 1.0])
W_EFFORT = 1.0
#: a run tracks if its largest error over the last second is below this [rad or m]
TRACK_TOL = 1e-2


class KktClock:
    """Times one ``pin.constraintDynamics`` at the robot's state (the unit the benchmarks use
    to compare runs on machines of different load)."""

    def __init__(self, robot) -> None:
        self.robot = robot
        self.data = robot.model.createData()
        self.cms = robot.constraint_models
        self.cds = pin.StdVec_RigidConstraintData()
        for cm in self.cms:
            self.cds.append(cm.createData())
        pin.initConstraintDynamics(robot.model, self.data, self.cms, self.cds)
        self.prox = pin.ProximalSettings(1e-14, 1e-12, 50)
        self.tau = np.zeros(robot.model.nv)

    def time(self, x: np.ndarray) -> float:
        """Seconds of one call at the state assembled for x's u (ṡ = R u̇)."""
        n = self.robot.n_u
        s = self.robot.assemble(x[:n])
        ds = self.robot.velocity(s, x[n:])
        t0 = time.perf_counter()
        pin.constraintDynamics(self.robot.model, self.data, s, ds, self.tau, self.cms, self.cds,
                               self.prox)
        return time.perf_counter() - t0


def reference(t: float) -> np.ndarray:
    """x_ref(t) = [u_ref, u̇_ref] (8,)."""
    w = 2.0 * np.pi / PERIOD
    return np.concatenate([U_CENTRE + U_AMPLITUDE * np.sin(w * t),
                           U_AMPLITUDE * w * np.cos(w * t)])


def build(state: MinimalState, knots: int, dt: float):
    """(problem, solver, tracking residuals per knot, terminal's last)."""
    n = state.n
    scale = effort_scale_of(state.robot)
    lo, hi = effort_bounds(state.robot)
    residuals = []

    def costs(terminal: bool):
        c = crocoddyl.CostModelSum(state, n)
        res = crocoddyl.ResidualModelState(state, reference(0.0), n)
        act = crocoddyl.ActivationModelWeightedQuad(np.concatenate([W_U, W_DU]))
        c.addCost("track", crocoddyl.CostModelResidual(state, act, res), 1.0)
        if not terminal:
            c.addCost("effort", crocoddyl.CostModelResidual(
                state, crocoddyl.ActivationModelWeightedQuad(scale ** -2.0),
                crocoddyl.ResidualModelControl(state, n)), W_EFFORT)
        residuals.append(res)
        return c

    models = []
    for _ in range(knots):
        dam = DifferentialActionModelMinimal(state, costs(False))
        dam.u_lb, dam.u_ub = lo, hi
        models.append(crocoddyl.IntegratedActionModelEuler(dam, dt))
    terminal = crocoddyl.IntegratedActionModelEuler(
        DifferentialActionModelMinimal(state, costs(True)), 0.0)
    problem = crocoddyl.ShootingProblem(reference(0.0), models, terminal)
    return problem, crocoddyl.SolverBoxFDDP(problem), residuals


def run(duration: float, rate: float, replan: float, knots: int, iterations: int) -> dict:
    """The closed loop; its figures as a dict."""
    robot = load_forging()
    dt = 1.0 / rate
    per_replan = int(round(rate / replan))
    dt_knot = per_replan * dt  # one knot per replan period: a replan shifts the plan by one
    steps = int(round(duration * rate))
    state = MinimalState(robot)
    problem, solver, residuals = build(state, knots, dt_knot)
    lo, hi = effort_bounds(robot)
    x = reference(0.0)
    n = robot.n_u
    plant = MinimalState(robot).tracker  # the plant's own warm start
    tau_g = state.dynamics.inverse_dynamics(x[:n], x[n:], np.zeros(n)).tau_u
    xs = [x.copy() for _ in range(knots + 1)]
    us = [tau_g.copy() for _ in range(knots)]
    solve_times, plant_times, err = [], np.empty(steps), np.empty(steps)
    kkt = KktClock(robot)
    kkt_times = []
    plan_xs = plan_us = gain = None
    t_plan = 0.0
    wall0 = time.perf_counter()
    for k in range(steps):
        t = k * dt
        if k % per_replan == 0:
            for i, res in enumerate(residuals):
                res.reference = reference(t + i * dt_knot)
            problem.x0 = x
            xs[0] = x
            t0 = time.perf_counter()
            solver.solve(xs, us, iterations, False)
            solve_times.append(time.perf_counter() - t0)
            kkt_times.append(kkt.time(x))  # the machine's speed, in the same pass
            plan_xs, plan_us, gain = list(solver.xs), list(solver.us), np.array(solver.K[0])
            t_plan = t
            xs = plan_xs[1:] + [plan_xs[-1]]  # the warm start of the next replan
            us = plan_us[1:] + [plan_us[-1]]
        assert plan_xs is not None and plan_us is not None and gain is not None
        a = (t - t_plan) / dt_knot
        x_plan = (1.0 - a) * plan_xs[0] + a * plan_xs[1]
        tau = np.clip(plan_us[0] - gain @ (x - x_plan), lo, hi)
        t1 = time.perf_counter()
        x = rk4_step(lambda _t, y, tau=tau: np.concatenate(
            [y[n:], plant.forward_dynamics(y[:n], y[n:], tau)]), t, x, dt)
        plant_times[k] = time.perf_counter() - t1
        err[k] = float(np.max(np.abs(x[:n] - reference(t + dt)[:n])))
    wall = time.perf_counter() - wall0
    last = err[-int(rate):] if steps > rate else err
    st = np.array(solve_times)
    period = dt_knot  # the replan period the loop ran: round(rate / replan) control steps
    kkt_median = float(np.median(kkt_times))
    return {
        "duration_s": duration, "rate_hz": rate, "replan_hz": replan, "knots": knots,
        "knot_dt_s": dt_knot, "horizon_s": knots * dt_knot, "iterations_per_replan": iterations,
        "tracking_error_max": float(err.max()),
        "tracking_error_last_second_max": float(last.max()),
        "replan_ms": {"median": float(np.median(st) * 1e3),
                      "p99": float(np.percentile(st, 99) * 1e3), "max": float(st.max() * 1e3),
                      "period": period * 1e3},
        "plant_step_us": {"median": float(np.median(plant_times) * 1e6),
                          "p99": float(np.percentile(plant_times, 99) * 1e6)},
        "constraint_dynamics_us": kkt_median * 1e6,
        "replan_median_in_constraint_dynamics": float(np.median(st)) / kkt_median,
        "plant_step_in_constraint_dynamics": float(np.median(plant_times)) / kkt_median,
        "wall_s": wall, "faster_than_real_time": bool(wall < duration),
        "p99_below_period": bool(np.percentile(st, 99) < period),
        "rejected_trial_states": state.rejected,
        "tracks": bool(last.max() < TRACK_TOL),
    }


def build_parser() -> argparse.ArgumentParser:
    """The script's argument parser."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=4.0, help="simulated time [s]")
    ap.add_argument("--rate", type=float, default=1000.0, help="control rate [Hz]")
    ap.add_argument("--replan", type=float, default=50.0, help="replan rate [Hz]")
    ap.add_argument("--knots", type=int, default=10,
                    help="knots of the horizon (one per replan period)")
    ap.add_argument("--iterations", type=int, default=1, help="FDDP iterations per replan")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to this file")
    return ap


def main(argv: list[str] | None = None) -> int:
    """Run the loop, print the figures (and write the JSON); 0 if it tracked and kept up."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not (args.duration > 0 and args.rate > 0 and 0 < args.replan <= args.rate
            and args.knots >= 2 and args.iterations >= 1):
        parser.error("--duration, --rate > 0; 0 < --replan <= --rate; --knots >= 2; "
                     "--iterations >= 1")
    res = run(args.duration, args.rate, args.replan, args.knots, args.iterations)
    print(f"MPC (FDDP, {res['knots']} knots of {res['knot_dt_s'] * 1e3:g} ms, "
          f"{res['iterations_per_replan']} iterations per replan), forging robot, "
          f"{res['duration_s']:g} s: control {res['rate_hz']:g} Hz, replan {res['replan_hz']:g} Hz")
    print(f"  tracking error: max {res['tracking_error_max']:.2e}, last second "
          f"{res['tracking_error_last_second_max']:.2e} [rad, m]")
    r = res["replan_ms"]
    print(f"  solve per replan: median {r['median']:.1f} ms, p99 {r['p99']:.1f} ms, max "
          f"{r['max']:.1f} ms (period {r['period']:.0f} ms)")
    print(f"  plant per step (RK4): median {res['plant_step_us']['median']:.0f} us, p99 "
          f"{res['plant_step_us']['p99']:.0f} us")
    print(f"  pin.constraintDynamics in the same run: {res['constraint_dynamics_us']:.0f} us "
          f"(replan = {res['replan_median_in_constraint_dynamics']:.0f}x, plant step = "
          f"{res['plant_step_in_constraint_dynamics']:.1f}x)")
    print(f"  loop: {res['wall_s']:.2f} s wall for {res['duration_s']:g} s simulated: "
          f"{'faster' if res['faster_than_real_time'] else 'SLOWER'} than real time")
    if args.json is not None:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=2) + "\n", encoding="utf-8")
        print(f"wrote {args.json}")
    ok = res["tracks"] and res["p99_below_period"] and res["faster_than_real_time"]
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
