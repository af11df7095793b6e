"""Every numeric tolerance and budget of the numeric core, each with its one-line reason.

The modules that use a value import it from here (some re-export it under its old name, e.g.
``hybrid_pin.assembly.ASSEMBLY_TOL``). The assembly's time cap is read from this module at
call time, so a test may patch it here. Description limits (sizes, magnitudes of a YAML or
URDF) stay with the readers in :mod:`hybrid_pin.spec.limits`.
"""

from __future__ import annotations

import numpy as np

# --------------------------------------------------------------------- closure and states
#: closure residual (max abs) below which a loop is closed [m, rad]; ~1e4 x machine precision
#: at the 1 m scale of these arms, so that reached states are exact to double precision.
ASSEMBLY_TOL = 1e-12
#: a loop block of J_z whose smallest singular value is below this is a dead centre [m/rad].
#: Near a dead centre the residual grows quadratically, r ≈ κδ²/2 and σ_min ≈ κδ (κ ~ 1 m):
#: a closure residual of 1e-12 m (ASSEMBLY_TOL) then leaves z uncertain by δ ~ 1e-6 rad, with
#: σ_min ~ 1e-6; 1e-5 flags every state closer than ~1e-5 rad to a dead centre.
SINGULAR_TOL = 1e-5
#: largest closure residual [m, rad] of a state given to the dynamics (assembled states have
#: below ASSEMBLY_TOL = 1e-12; this leaves room for states assembled by other tools)
STATE_TOL = 1e-9
#: largest |J ṡ| accepted for a velocity given to the dynamics, relative to max(1, |ṡ|)
#: (ṡ = R u̇ gives round-off, ~1e-16)
VELOCITY_TOL = 1e-9
#: a |mode| value n·((A - M) × (B - M)) below this is a flat triangle AMB (dead centre) [m²]
MODE_FLAT_TOL = 1e-12


def velocity_tol(ds_absmax):
    """The |J ṡ| accepted for a velocity whose largest entry is ``ds_absmax`` (or an array
    of them, one per state)."""
    return VELOCITY_TOL * np.maximum(1.0, ds_absmax)


# --------------------------------------------------------------------- model building
#: two axes are parallel when the sine of their angle is below this (planarity test)
PARALLEL_TOL = 1e-9
#: shortest loop axis accepted [-]: the axis is normalised, so only its direction counts, but a
#: zero (or round-off) vector has none
MIN_AXIS_NORM = 1e-9
#: smallest singular value of the three dependent (unit) joint axes of a spatial 6d weld at
#: a generic configuration for its angular rows to be selected (below it the axes are nearly
#: coplanar and the angular rows would make J_z singular) [-]
SPATIAL_AXES_TOL = 1e-6
#: seed of the generic configuration at which those axes are tested (fixed: a model builds
#: the same rows every time)
GENERIC_SEED = 17
#: a pivot closer than this to the cut point is the cut pin itself, not a pivot A or B [m]
PIVOT_TOL = 1e-12
#: cut points of a planar loop farther apart than this along the pin axis are brought onto
#: one plane (:func:`hybrid_pin.topology.onto_pin_plane`) [m]
AXIAL_OFFSET_TOL = 1e-12
#: most candidate groups of loops tried per step when splitting a coupled J_z into blocks
#: (all groups of up to 3 among 20 loops); beyond, the rest is solved as one coupled group
MAX_BLOCK_COMBINATIONS = 1500

# --------------------------------------------------------------------- robust assembly
#: largest Newton step on the dependent coordinates [rad or m]
MAX_STEP = 0.3
#: damped Newton iterations per seed (quadratic convergence closes a loop in ~10 from a seed
#: in its basin)
MAX_ITER = 60
#: a seed stops early when its cost |f|² has not fallen by STALL_REL (0.1 %) of itself for
#: STALL_ITER iterations while the loop is still open: it creeps in a valley or sits in a
#: least-squares minimum that does not close (a converging seed, even linearly at a dead
#: centre, falls by far more). A loop that cannot close at this u spent 60 iterations per seed.
STALL_ITER = 8
STALL_REL = 1e-3
#: grid values per revolute (over a full turn) and per prismatic coordinate (over its limits)
GRID_REVOLUTE = 12
GRID_PRISMATIC = 7
#: largest product grid of seeds [starts]: 12 x 12 for a loop with two revolute coordinates,
#: so that every single loop keeps its full grid (a hopeless one-loop search: 0.2-0.7 s)
MAX_GRID_STARTS = 144
#: seeds of a coupled group whose grid would exceed MAX_GRID_STARTS [starts]: a few dozen
#: well-spread starts (Halton points), each converging to one of the 2^m branch combinations
MAX_COUPLED_STARTS = 64
#: a one-loop four-bar or cylinder whose pivot distance is outside its closed-form range by
#: more than this [m] is refused before any seed (hybrid_pin.assembly.ranges); a closed state
#: leaves an in-plane gap below sqrt(2) ASSEMBLY_TOL, so 1e-9 (700x that, far above round-off)
#: never refuses one the search could close, and a range end (a dead centre) is left to it
CLOSED_FORM_TOL = 1e-9
#: safety cap on one group's seeded search [s of the calling thread's CPU time, which other
#: processes and threads do not advance], checked between seeds; only it raises
#: SolverBudgetError. The counts bound a group at 1 + MAX_GRID_STARTS = 145 starts (65 for a
#: coupled group) of at most MAX_ITER + 1 evaluations of its residual and Jacobian. Measured
#: with every start forced through all its iterations (stall rule off; forging theta1,
#: mixed-arm A_cyl, the coupled theta1+theta3 group of the theta3 B->C mutation; 2-core
#: machine of issue 24): 1.2-2.2 s of CPU per group, idle or with both cores busy (wall time
#: 1.2 s idle, 2.7-5.3 s busy); 0.2-0.7 s with the stall rule. 60 s is over 25x that (and
#: ~10x a coupled group of all MAX_LOOPS = 32 loops: 65 x 61 x 32 x ~50 us = ~6 s), so the
#: counts decide every outcome. Inverse kinematics reads no clock: max_iter bounds it.
ASSEMBLY_TIME_BUDGET = 60.0
#: revolute joint values beyond this mean the iteration ran off (wrapping many turns) [rad]
RUNAWAY = 4.0 * np.pi

# --------------------------------------------------------------------- quick Newton
#: Newton iterations of the per-state quick assembly before the robust solver takes over
QUICK_NEWTON_ITERS = 6
#: a quick-Newton state closed below ASSEMBLY_TOL but above this [m, rad] gets one more Newton
#: step, so that quick states are exact to double precision like the robust solver's polished
#: ones (quadratic convergence: from 1e-12 one step reaches round-off, ~1e-16)
QUICK_POLISH_TOL = 1e-14
#: a quick-Newton residual above this [m] means the predictor was off: use the robust solver
QUICK_MAX_RESIDUAL = 0.1
#: samples of a trajectory walked per compiled call (bounds the memory of the (N, nq, n) R)
CHUNK = 2048
#: a sweep (workspace, studies, view) stops this fraction of a stroke's closable range short of
#: an end of that range inside the stroke's limits: the end is a dead centre (σ_min = 0), where
#: no pose is assembled; 1e-6 of a ~1 m range puts σ_min ~1e-3 there, far above SINGULAR_TOL
CLOSABLE_END_MARGIN = 1e-6

# --------------------------------------------------------------------- simulation
#: most RK4 steps a simulation accepts (t_end / dt)
MAX_SIM_STEPS = 1e7
