"""Closing the loops: z from u, one solver family.

* :mod:`~hybrid_pin.assembly.robust`: the robust damped Newton over seeds, group after group
  of loops (:func:`solve_assembly`; budgets and the assembly-mode label in its docstring);
* :mod:`~hybrid_pin.assembly.stepper`: a trajectory sample after sample (the compiled warm
  step: predictor, the one quick Newton; the robust solver as fallback);
* :mod:`~hybrid_pin.assembly.branches`: loops whose branch is not known yet (a dead centre at
  the URDF's zero configuration): the branch of the state an assembly starts from;
* :mod:`~hybrid_pin.assembly.trajectory`: :func:`solve_assembly_trajectory`: the compiled walk
  over the samples where the det signs decide the robot's branches, else the stepper.

Forward and inverse kinematics built on it are in :mod:`hybrid_pin.kinematics`.
"""

from hybrid_pin.assembly.branches import BranchUnknownError, unknown_branches
from hybrid_pin.assembly.ranges import pose_free_stroke_range, swept_stroke_range
from hybrid_pin.assembly.robust import (
    ASSEMBLY_TOL,
    AssemblyResult,
    closable_stroke_range,
    compute_assembly_modes,
    solve_assembly,
)
from hybrid_pin.assembly.stepper import TrajectoryStepper
from hybrid_pin.assembly.trajectory import solve_assembly_trajectory
from hybrid_pin.tolerances import (
    MAX_COUPLED_STARTS,
    MAX_GRID_STARTS,
    MODE_FLAT_TOL,
)

__all__ = [
    "ASSEMBLY_TOL",
    "MAX_COUPLED_STARTS",
    "MAX_GRID_STARTS",
    "MODE_FLAT_TOL",
    "AssemblyResult",
    "BranchUnknownError",
    "TrajectoryStepper",
    "closable_stroke_range",
    "compute_assembly_modes",
    "pose_free_stroke_range",
    "solve_assembly",
    "solve_assembly_trajectory",
    "swept_stroke_range",
    "unknown_branches",
]
