"""A model with its data: what every numeric function of the package takes.

Pinocchio passes ``(model, data)``; hybrid_pin passes one object that holds both, the *robot*:
a :class:`ModelData` holds one immutable :class:`~hybrid_pin.model.HybridModel`
(``hybrid_model``) and one :class:`~hybrid_pin.model.HybridData` made for it
(``hybrid_data``), and forwards what callers read of either as read-only attributes (``model``,
``loops``, ``u_idx``, ..., ``data``, ``constraint_datas``). Every ``compute_*``/``solve_*``
function of the closures, assembly, kinematics and reduction takes such a robot and writes only
into its data; a bare :class:`~hybrid_pin.model.HybridModel` has no data and is not accepted.
:class:`hybrid_pin.robot.HybridRobot` is the ModelData with the user's methods.

Threads: robots built on one shared model (``HybridRobot(robot.hybrid_model)``) have their own
data each and may run in parallel; one robot is used by one thread at a time.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pinocchio as pin

from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.model import HybridData, HybridModel, LoopClosure
from hybrid_pin.spec import ArmSpec

__all__ = ["ModelData"]


class ModelData:
    """One :class:`~hybrid_pin.model.HybridModel` with one fresh
    :class:`~hybrid_pin.model.HybridData` of its own (see the module docstring).

    Args:
        hybrid_model: the model (shared, never changed).
    """

    def __init__(self, hybrid_model: HybridModel) -> None:
        self._hybrid_model = hybrid_model
        self._hybrid_data = hybrid_model.create_data()

    # ------------------------------------------------------------------ model and data
    @property
    def hybrid_model(self) -> HybridModel:
        """The immutable model (tree, loops, u/z)."""
        return self._hybrid_model

    @property
    def hybrid_data(self) -> HybridData:
        """This robot's buffers (written by every numeric call on it)."""
        return self._hybrid_data

    @property
    def data(self) -> pin.Data:
        """The Pinocchio data of :attr:`hybrid_data` (of :attr:`model`)."""
        return self._hybrid_data.pin

    @property
    def constraint_datas(self) -> pin.StdVec_RigidConstraintData:
        """One ``RigidConstraintData`` per loop (of :attr:`constraint_models`)."""
        return self._hybrid_data.constraint_datas

    @property
    def zero_v(self) -> np.ndarray:
        """(nv,) zeros, s̈ = 0 for the drift (read-only)."""
        return self._hybrid_data.zero_v

    # ------------------------------------------------------------------ the model's attributes
    @property
    def model(self) -> pin.Model:
        """The tree with the closure frames (:attr:`HybridModel.model`)."""
        return self._hybrid_model.model

    @property
    def spec(self) -> ArmSpec | None:
        """The description the model was generated from, if any."""
        return self._hybrid_model.spec

    @property
    def records(self) -> UrdfRecords:
        """The loop records and joint lists of the URDF."""
        return self._hybrid_model.records

    @property
    def urdf_path(self) -> Path | None:
        """Where the URDF came from."""
        return self._hybrid_model.urdf_path

    @property
    def urdf_text(self) -> str | None:
        """The URDF's text."""
        return self._hybrid_model.urdf_text

    @property
    def name(self) -> str:
        """The robot's name (of its URDF)."""
        return self._hybrid_model.name

    @property
    def u_names(self) -> tuple[str, ...]:
        """Names of the independent (actuated) joints, the order of u."""
        return self._hybrid_model.u_names

    @property
    def u_idx(self) -> np.ndarray:
        """(n,) indices of u in the configuration s."""
        return self._hybrid_model.u_idx

    @property
    def z_names(self) -> tuple[str, ...]:
        """Names of the dependent joints, the order of z."""
        return self._hybrid_model.z_names

    @property
    def z_idx(self) -> np.ndarray:
        """(nq - n,) indices of z in the configuration s."""
        return self._hybrid_model.z_idx

    @property
    def joint_types(self) -> dict[str, str]:
        """``revolute`` or ``prismatic`` by joint name."""
        return self._hybrid_model.joint_types

    @property
    def ee_name(self) -> str:
        """The end-effector link."""
        return self._hybrid_model.ee_name

    @property
    def ee_frame(self) -> int:
        """Pinocchio frame id of the end-effector link."""
        return self._hybrid_model.ee_frame

    @property
    def loops(self) -> tuple[LoopClosure, ...]:
        """One :class:`~hybrid_pin.model.LoopClosure` per loop."""
        return self._hybrid_model.loops

    @property
    def n_constraints(self) -> int:
        """Number of independent closure rows of all loops."""
        return self._hybrid_model.n_constraints

    @property
    def full_check_loops(self) -> tuple[LoopClosure, ...]:
        """Loops whose rows do not imply closure (accepted states are checked on all rows)."""
        return self._hybrid_model.full_check_loops

    @property
    def sequential(self) -> bool:
        """Whether J_z is block-triangular with one diagonal block per loop."""
        return self._hybrid_model.sequential

    @property
    def loop_order(self) -> tuple[LoopClosure, ...]:
        """The loops in the order they are solved."""
        return self._hybrid_model.loop_order

    @property
    def assembly_blocks(self) -> tuple[tuple[tuple[LoopClosure, ...], np.ndarray], ...]:
        """Groups of loops solved together, with the coordinates each group solves."""
        return self._hybrid_model.assembly_blocks

    @property
    def block_groups(self) -> list[tuple[tuple[LoopClosure, ...], np.ndarray, np.ndarray]]:
        """Diagonal blocks of J_z grouped by size (:func:`hybrid_pin.topology.block_groups`)."""
        return self._hybrid_model.block_groups

    @property
    def constraint_models(self) -> pin.StdVec_RigidConstraintModel:
        """Pinocchio's constraint model of every loop."""
        return self._hybrid_model.constraint_models

    @property
    def nq(self) -> int:
        """Number of generalized coordinates n + 2m (+1 per 6d cut)."""
        return self._hybrid_model.nq

    @property
    def n_u(self) -> int:
        """Number of independent coordinates u."""
        return self._hybrid_model.n_u

    def s_from(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Configuration vector from u and z (:meth:`HybridModel.s_from`)."""
        return self._hybrid_model.s_from(u, z)

    def loop(self, name: str) -> LoopClosure:
        """The loop called ``name`` (KeyError listing the loops)."""
        return self._hybrid_model.loop(name)

    def loop_at_row(self, row: int) -> LoopClosure:
        """The loop whose closure rows include ``row`` (of f, J, λ)."""
        return self._hybrid_model.loop_at_row(row)

    def __repr__(self) -> str:
        return repr(self._hybrid_model).replace(type(self._hybrid_model).__name__,
                                                type(self).__name__, 1)
