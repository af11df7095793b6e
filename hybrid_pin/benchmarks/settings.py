"""Settings of the benchmark: run sizes, solver settings, tolerances and the speed targets.

Every number the benchmark uses is here, with its reason; the other modules of
:mod:`hybrid_pin.benchmarks` import them.
"""

from __future__ import annotations

from pathlib import Path

#: default JSON output, relative to the working directory (``scripts/bench.py`` passes the
#: source tree's ``out/bench.json``)
DEFAULT_JSON = Path("out") / "bench.json"

#: trajectory samples of a full and of a quick run (``--quick``)
FULL_SAMPLES, QUICK_SAMPLES = 10_000, 1_000
#: timed rounds per method of a full and of a quick run
FULL_REPEATS, QUICK_REPEATS = 5, 3
#: loop counts m of the scaling section (chain_arm(m))
FULL_M, QUICK_M = (1, 2, 4, 8, 16, 32), (1, 2, 4, 8)
#: states (calls of each per-state method) of section 6 in a full and a quick run: Fig. 10 at
#: 1 kHz from t = 0, so 4 s and 0.5 s of the motion (the issue asks for >= 2,000)
FULL_PER_STATE_CALLS, QUICK_PER_STATE_CALLS = 4_000, 500
#: walks along the motion of section 6 in a full and a quick run (each figure: the median over
#: the walks of that walk's statistic, so that one slow spell of a shared machine moves one
#: walk, not the figure)
FULL_PER_STATE_PASSES, QUICK_PER_STATE_PASSES = 5, 1
#: samples of the warm-up call of every method (its result is discarded)
WARMUP_SAMPLES = 50
#: samples of the cProfile run of hybrid_pin's batch
PROFILE_SAMPLES = 300
#: functions listed by the profile (top by own time)
PROFILE_TOP = 15
#: Newton iterations allowed to the symbolic route's warm-started assembly
SYMBOLIC_MAX_NEWTON = 20
#: proximal settings of pin.constraintDynamics: mu = 0 gives NaN on the redundant rows of
#: planar point closures, a tiny mu with many iterations converges to round-off
PROX_ACCURACY, PROX_MU, PROX_MAX_ITER = 1e-14, 1e-12, 50
#: methods must agree to this |a - b| / max(1, |b|_inf) per component (the convention of
#: scripts/compare_symbolic.py): all are exact models of the same tree at the same states
TOL_SAME = 1e-9

TARGET_FLOOR_RATIO = 10.0      # hybrid_pin ID with assembly at most this many floors
TARGET_SYMBOLIC_SPEEDUP = 20.0  # hybrid_pin at least this many times faster than symbolic
TARGET_EXPONENT = 1.2          # t(m) ~ m^p with p at most this

STROKE_MID, STROKE_AMP = 0.03, 0.02   # [m] chain_arm strokes 0.03 + 0.02 sin(t + φ)
JOINT_AMP, JOINT_RATE = 0.3, 0.4      # [rad], [rad/s] other joints 0.3 sin(0.4 t + φ)
