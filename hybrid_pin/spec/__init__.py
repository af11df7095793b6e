"""Arm descriptions: frozen dataclasses, YAML reading and validation (with the input limits
and the name rule of :mod:`hybrid_pin.spec.limits`).

Modules, lowest first (each imports only the ones above it): ``limits`` (bounds and the name
rule), ``hydraulic`` (a cylinder's areas and force limits), ``types`` (the dataclasses),
``inertia`` (mass properties), ``geometry`` (a loop's cycle and closability), ``_fields``
(field readers), ``links`` (one link: joint, inertial, visuals), ``tree`` (parents and tree
order), ``cylinders`` (a ``cylinders:`` entry → a type-A loop), ``parse`` (mapping →
:class:`ArmSpec`), ``io`` (bounded file and YAML reading).
"""

from hybrid_pin.spec.hydraulic import CylinderSpec, cylinder_areas
from hybrid_pin.spec.io import load_spec
from hybrid_pin.spec.limits import WORLD, check_name, check_number
from hybrid_pin.spec.parse import spec_from_dict
from hybrid_pin.spec.types import (
    CLOSURE_KINDS,
    CUT_SIDES,
    DEFAULT_EFFORT,
    DEFAULT_VELOCITY,
    JOINT_TYPES,
    LOOP_TYPES,
    ArmSpec,
    AssemblyHint,
    ClosureSpec,
    DHRow,
    EndEffectorSpec,
    InertialSpec,
    JointSpec,
    Limits,
    LinkSpec,
    LoopSpec,
    Origin,
    VisualSpec,
)

__all__ = [
    "WORLD",
    "load_spec",
    "spec_from_dict",
    "check_name",
    "check_number",
    "CLOSURE_KINDS",
    "CUT_SIDES",
    "DEFAULT_EFFORT",
    "DEFAULT_VELOCITY",
    "JOINT_TYPES",
    "LOOP_TYPES",
    "ArmSpec",
    "ClosureSpec",
    "CylinderSpec",
    "cylinder_areas",
    "DHRow",
    "EndEffectorSpec",
    "InertialSpec",
    "JointSpec",
    "Limits",
    "LinkSpec",
    "AssemblyHint",
    "LoopSpec",
    "Origin",
    "VisualSpec",
]
