"""A model with its data: what every numeric function of the package takes.

Pinocchio passes ``(model, data)``; hybrid_pin passes one object that holds both, the *robot*:
a :class:`ModelData` holds one immutable :class:`~hybrid_pin.model.HybridModel`
(``hybrid_model``) and one :class:`~hybrid_pin.model.HybridData` made for it
(``hybrid_data``), and forwards what callers read of either as read-only attributes (``model``,
``loops``, ``u_idx``, ..., ``data``, ``constraint_datas``). Every ``compute_*``/``solve_*``
function of the closures, assembly, kinematics and reduction takes such a robot and writes into
its data, never into the model; a bare :class:`~hybrid_pin.model.HybridModel` has no data and
is not accepted. :class:`hybrid_pin.robot.HybridRobot` is the ModelData with the user's methods.

Threads: robots built on one shared model (``HybridRobot(robot.hybrid_model)``) have their own
data each and may run in parallel; one robot is used by one thread at a time.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.exceptions import HybridPinError
from hybrid_pin.model import HybridData, HybridModel, LoopClosure
from hybrid_pin.spec import ArmSpec

__all__ = ["DATA_ATTRIBUTES", "MODEL_ATTRIBUTES", "ModelData"]


#: the model's attributes a robot reads as its own (the same objects, never copies)
MODEL_ATTRIBUTES = (
    "model", "spec", "records", "urdf_path", "urdf_text", "name", "u_names", "u_idx",
    "z_names", "z_idx", "joint_types", "ee_name", "ee_frame", "loops", "n_constraints",
    "full_check_loops", "unknown_branches", "sequential", "loop_order", "assembly_blocks",
    "block_groups",
    "constraint_models", "nq", "n_u",
)
#: what a robot holds of its data, and the data and model themselves
DATA_ATTRIBUTES = ("hybrid_model", "hybrid_data", "data", "constraint_datas", "zero_v")


class ModelData:
    """One :class:`~hybrid_pin.model.HybridModel` with one fresh
    :class:`~hybrid_pin.model.HybridData` of its own (see the module docstring).

    The attributes below are read-only (setting one raises AttributeError). They are plain
    instance attributes, bound once to the model's and the data's own objects, so the hot
    paths read them at attribute speed (a property costs ~4x more per read, and an assembly
    reads ~70 of them).

    Args:
        hybrid_model: the model (shared, never changed).

    Raises:
        HybridPinError: ``hybrid_model`` is not a HybridModel (a ``pin.Model``, say).
    """

    #: the immutable model (tree, loops, u/z)
    hybrid_model: HybridModel
    #: this robot's buffers (written by every numeric call on it)
    hybrid_data: HybridData
    #: the Pinocchio data of ``hybrid_data`` (of ``model``)
    data: pin.Data
    #: one ``RigidConstraintData`` per loop (of ``constraint_models``)
    constraint_datas: pin.StdVec_RigidConstraintData
    #: (nv,) zeros, s̈ = 0 for the drift (read-only)
    zero_v: np.ndarray
    #: the tree with the closure frames (``HybridModel.model``)
    model: pin.Model
    #: the description the model was generated from, if any
    spec: ArmSpec | None
    #: the loop records and joint lists of the URDF
    records: UrdfRecords
    #: where the URDF came from
    urdf_path: Path | None
    #: the URDF's text
    urdf_text: str | None
    #: the robot's name (of its URDF)
    name: str
    #: names of the independent (actuated) joints, the order of u
    u_names: tuple[str, ...]
    #: (n,) indices of u in the configuration s
    u_idx: np.ndarray
    #: names of the dependent joints, the order of z
    z_names: tuple[str, ...]
    #: (nq - n,) indices of z in the configuration s
    z_idx: np.ndarray
    #: ``revolute`` or ``prismatic`` by joint name
    joint_types: dict[str, str]
    #: the end-effector link
    ee_name: str
    #: Pinocchio frame id of the end-effector link
    ee_frame: int
    #: one :class:`~hybrid_pin.model.LoopClosure` per loop
    loops: tuple[LoopClosure, ...]
    #: number of independent closure rows of all loops
    n_constraints: int
    #: loops whose rows do not imply closure (accepted states are checked on all rows)
    full_check_loops: tuple[LoopClosure, ...]
    #: names of the loops whose branch is not known (assembly_mode 0)
    unknown_branches: tuple[str, ...]
    #: whether J_z is block-triangular with one diagonal block per loop
    sequential: bool
    #: the loops in the order they are solved
    loop_order: tuple[LoopClosure, ...]
    #: groups of loops solved together, with the coordinates each group solves
    assembly_blocks: tuple[tuple[tuple[LoopClosure, ...], np.ndarray], ...]
    #: diagonal blocks of J_z grouped by size (:func:`hybrid_pin.topology.block_groups`)
    block_groups: list[tuple[tuple[LoopClosure, ...], np.ndarray, np.ndarray]]
    #: Pinocchio's constraint model of every loop
    constraint_models: pin.StdVec_RigidConstraintModel
    #: number of generalized coordinates n + 2m (+1 per 6d cut)
    nq: int
    #: number of independent coordinates u
    n_u: int

    def __init__(self, hybrid_model: HybridModel) -> None:
        if not isinstance(hybrid_model, HybridModel):
            raise HybridPinError(
                f"{type(self).__name__}(hybrid_model) takes a hybrid_pin.model.HybridModel, got "
                f"{type(hybrid_model).__name__}: build it with HybridModel(model, records, ...) "
                "(or load a robot with hybrid_pin.load)")
        data = hybrid_model.create_data()
        bound = {name: getattr(hybrid_model, name) for name in MODEL_ATTRIBUTES}
        bound.update(hybrid_model=hybrid_model, hybrid_data=data, data=data.pin,
                     constraint_datas=data.constraint_datas, zero_v=data.zero_v)
        self.__dict__.update(bound)

    def __setattr__(self, name: str, value: Any) -> None:
        if name in _READ_ONLY:
            raise AttributeError(f"a robot's {name!r} is its model's or its data's and cannot be "
                                 "set (build a robot on another model: HybridRobot(model))")
        object.__setattr__(self, name, value)

    def s_from(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Configuration vector from u and z (:meth:`hybrid_pin.model.HybridModel.s_from`)."""
        return self.hybrid_model.s_from(u, z)

    def loop(self, name: str) -> LoopClosure:
        """The loop called ``name`` (KeyError listing the loops)."""
        return self.hybrid_model.loop(name)

    def loop_at_row(self, row: int) -> LoopClosure:
        """The loop whose closure rows include ``row`` (of f, J, λ)."""
        return self.hybrid_model.loop_at_row(row)

    def __repr__(self) -> str:
        return repr(self.hybrid_model).replace(type(self.hybrid_model).__name__,
                                               type(self).__name__, 1)


_READ_ONLY = frozenset(MODEL_ATTRIBUTES + DATA_ATTRIBUTES)
