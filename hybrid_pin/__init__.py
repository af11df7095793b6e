"""hybrid_pin: kinematics and minimal-form dynamics of Class III hybrid robots on Pinocchio.

A Class III hybrid robot is a serial arm of n links with m local closed-loop four-bar linkages
appended to it (Chu et al., Appl. Sci. 2020, 10, 2567). This package reads a description of
such an arm, generates its xacro/URDF (a kinematic tree with the loop cuts recorded), builds the
Pinocchio model with one constraint per loop, closes the loops and reduces the dynamics to the
n independent coordinates u.
"""

from hybrid_pin.actuators import effort_bounds
from hybrid_pin.description.xacro_gen import write_urdf
from hybrid_pin.exceptions import (
    AssemblyModeError,
    ConcurrentUseError,
    HybridPinError,
    IncompatibleVelocityError,
    InertiaError,
    InputLimitError,
    JointLimitError,
    LoopClosureError,
    LoopGeometryError,
    MissingDependencyError,
    MissingReferenceError,
    NotAssembledError,
    OutputFileError,
    SingularConfigurationError,
    SolverBudgetError,
    SpecError,
    UnitError,
    UnknownLoopTypeError,
    UnreachableTargetError,
    UrdfLoopError,
)
from hybrid_pin.frames import FrameKinematics, frame_kinematics
from hybrid_pin.hydraulics import compute_hydraulics, cylinders
from hybrid_pin.load_chart import Footprint, LoadChart, compute_load_chart
from hybrid_pin.model import LoopClosure
from hybrid_pin.poses import PoseResult, parse_value, pose_to_u, tool_to_u
from hybrid_pin.reduction import ExternalLoad, ReducedDynamics
from hybrid_pin.robot import HybridRobot, build_robot, load, load_reduced
from hybrid_pin.spec import ArmSpec, load_spec, spec_from_dict

#: the package version
__version__ = "0.1.0"

__all__ = [
    "ArmSpec",
    "AssemblyModeError",
    "ExternalLoad",
    "Footprint",
    "FrameKinematics",
    "HybridPinError",
    "HybridRobot",
    "IncompatibleVelocityError",
    "InertiaError",
    "InputLimitError",
    "JointLimitError",
    "LoadChart",
    "LoopClosure",
    "LoopClosureError",
    "LoopGeometryError",
    "ReducedDynamics",
    "MissingDependencyError",
    "MissingReferenceError",
    "NotAssembledError",
    "OutputFileError",
    "PoseResult",
    "SingularConfigurationError",
    "SolverBudgetError",
    "ConcurrentUseError",
    "SpecError",
    "UnitError",
    "UnknownLoopTypeError",
    "UnreachableTargetError",
    "UrdfLoopError",
    "build_robot",
    "compute_hydraulics",
    "compute_load_chart",
    "cylinders",
    "effort_bounds",
    "frame_kinematics",
    "load",
    "load_reduced",
    "load_spec",
    "parse_value",
    "pose_to_u",
    "spec_from_dict",
    "tool_to_u",
    "write_urdf",
    "__version__",
]
