"""Benchmark the minimal-form dynamics against the symbolic model, the KKT route and RNEA.

Every method runs in the same process and is timed interleaved: after one warm-up call per
method on a short prefix, R rounds each call every method once (the order rotates by round, the
garbage collector is off while a method runs) and the μs per sample of each method is reported
as the median and spread (min, max, IQR) over the R rounds.

Sections:

1. Inverse dynamics along a trajectory (forging robot, Fig. 10 input over t in [0, 15] s),
   assembly included (warm-started):

   * ``hybrid_pin``: ``ReducedDynamics(robot).inverse_dynamics_trajectory(U, dU, ddU)``;
   * ``symbolic``: the lambdified sympy model (the paper's route): per sample a Newton on its
     closure residual and J warm-started from the previous sample (first-order predictor, as
     hybrid_pin), R from J_u/J_z, s̈ = R ü + Ṙ u̇ (``compute_Rdot_du``), then
     τ_u = Rᵀ (M s̈ + C ṡ + g);
   * ``full_dae``: paper Eq. (10) as one linear system per sample: Pinocchio's crba and
     nonLinearEffects on the tree, J and γ = J̇ ṡ from :mod:`hybrid_pin.closures`, unknowns
     (z̈, τ_u, λ) of ``M s̈ + h + Jᵀ λ = [τ_u; 0]``, ``J s̈ + γ = 0`` (size nq + n_constraints),
     assembly by ``robot.assemble_trajectory`` (timed inside the method);
   * ``floor``: one ``pin.rnea`` plus one ``pin.computeJointJacobians`` per sample at the
     assembled states (no assembly, no closure algebra).

2. Forward dynamics: ü from τ_u by ``ReducedDynamics.forward_dynamics`` (state by state), by
   ``ReducedDynamics.forward_dynamics_trajectory`` (all states in one call) and by
   ``pin.constraintDynamics`` (proximal settings (1e-14, 1e-12, 50)) at the same states.
3. Assembly alone: warm-started ``robot.assemble_trajectory`` vs cold ``solve_assembly`` from
   the neutral configuration.
4. Scaling with the number of loops m on ``hybrid_pin.examples.chain_arm(m)``: hybrid_pin's
   and the floor's μs per sample and the least-squares exponent of log t vs log m.
5. Targets (PASS/MISS): hybrid_pin ≤ 10x floor, ≥ 20x faster than the symbolic route, faster
   than the full DAE, scaling exponent ≤ 1.2; on a miss a cProfile summary of hybrid_pin's batch.
6. Per-state calls (forging robot, Fig. 10 at 1 kHz, :mod:`~.per_state`): warm
   ``inverse_dynamics``, a tracker's ``inverse_dynamics``, warm ``assemble``, ``compute_terms``,
   ``forward_dynamics`` and one ``simulate`` RK4 step (dt 1 ms), call by call in the same pass
   as ``pin.constraintDynamics`` and ``pin.rnea`` at the same states: median, p99, ratio to
   constraintDynamics and the issue-13 and issue-24 targets (PASS/MISS, kept apart from those
   of 5; cold ``robot.assemble(u)`` in ms).
7. Work-precision (forging robot, :mod:`~.work_precision`): 1 s of simulation, ours (RK4 in the
   minimal coordinates) and MuJoCo's on our MJCF export, end-state error against ours at a tiny
   step per dt, and the wall of each at the step it needs for 1e-6 (target: ours <= 0.5x).

Modules: :mod:`~.settings` (every number and target), :mod:`~.timing` (interleaved rounds,
machine), :mod:`~.cases` (robots and motions), :mod:`~.routes` (symbolic, full DAE, floor),
:mod:`~.sections` (1-4), :mod:`~.targets` (5), :mod:`~.per_state` (6),
:mod:`~.work_precision` (7), :mod:`~.report` (the
tables), :mod:`~.run` (the run, the JSON and the command line).

Usage::

    hybrid-pin bench [--quick] [--samples N] [--repeats R] [--json OUT]
                     [--robot forging|A|B|C|D|A_cylinder|mixed] [--profile]

                     [--per-state-calls N]

(``python scripts/bench.py`` takes the same options from a source tree). The symbolic route
needs sympy: ``pip install 'hybrid_pin[symbolic]'``.

Exit status 0 when all methods agree (τ_u and ü), 1 otherwise; missed speed targets are reported
but do not change the exit status.
"""

from __future__ import annotations

from hybrid_pin.benchmarks.cases import chain_robot, lift_states, load_case, motion_of, smooth_motion
from hybrid_pin.benchmarks.per_state import bench_per_state, evaluate_per_state_targets
from hybrid_pin.benchmarks.report import format_report
from hybrid_pin.benchmarks.routes import (
    FullDAE,
    cold_first_sample_us,
    floor_pass,
    symbolic_inverse_dynamics,
    symbolic_model,
)
from hybrid_pin.benchmarks.run import DESCRIPTION, build_parser, main, run_benchmark
from hybrid_pin.benchmarks.sections import (
    bench_assembly,
    bench_forward_dynamics,
    bench_inverse_dynamics,
    bench_scaling,
    fit_exponent,
)
from hybrid_pin.benchmarks.targets import evaluate_targets, profile_hybrid_pin
from hybrid_pin.benchmarks.timing import machine_info, rel_diff, time_interleaved

__all__ = [
    "DESCRIPTION",
    "FullDAE",
    "bench_assembly",
    "bench_forward_dynamics",
    "bench_inverse_dynamics",
    "bench_per_state",
    "bench_scaling",
    "build_parser",
    "chain_robot",
    "cold_first_sample_us",
    "evaluate_per_state_targets",
    "evaluate_targets",
    "fit_exponent",
    "floor_pass",
    "format_report",
    "lift_states",
    "load_case",
    "machine_info",
    "main",
    "motion_of",
    "profile_hybrid_pin",
    "rel_diff",
    "run_benchmark",
    "smooth_motion",
    "symbolic_inverse_dynamics",
    "symbolic_model",
    "time_interleaved",
]
