"""The hybrid model: a Pinocchio tree, its loop closures and the u/z partition, immutable.

:class:`HybridModel` is built once from a ``pin.Model`` and the loop records of its URDF
(:mod:`hybrid_pin.description.urdf_loops`) and holds

* ``model`` (``pin.Model``, the tree of all n + 2m bodies, with the two closure frames of every
  cut added to a copy of the model given: the caller's model is never changed);
* ``u_names``/``u_idx`` and ``z_names``/``z_idx``: the independent and dependent coordinates
  and their indices in the configuration vector ``s`` (Pinocchio's ``q``, all joints are 1-dof
  so ``nq == nv``);
* ``loops``: one frozen :class:`LoopClosure` per loop, each with its Pinocchio constraint model
  (``RigidConstraintModel`` CONTACT_3D at the cut pin for ``point`` closures, CONTACT_6D weld for
  ``6d``), its two closure frames, its independent constraint rows and its own z;
* the block structure of J_z (:mod:`hybrid_pin.topology`): ``sequential``, ``loop_order``,
  ``assembly_blocks``, ``block_groups``; ``unknown_branches``, the loops of mode 0;
* ``ee_frame``: the end-effector frame.

Model and data, as in Pinocchio: a :class:`HybridModel` is not changed after the build (its
attributes cannot be set) and holds no buffers; :meth:`HybridModel.create_data` makes a fresh
:class:`HybridData` (Pinocchio data, constraint datas, the kernels' arrays). The package's rule:
every numeric function takes the *robot*, a :class:`hybrid_pin.model_data.ModelData` (a
:class:`hybrid_pin.robot.HybridRobot` is one), i.e. one model with the one data it writes into.
A model may be shared (threads, copies); a data belongs to one robot, one thread at a time.

Configurations ``s`` are always in Pinocchio's order; ``s[u_idx]`` is u and ``s[z_idx]`` is z.
"""

from __future__ import annotations

import dataclasses
import functools
import logging
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.description.urdf_loops import LoopRecord, UrdfRecords, read_urdf_text
from hybrid_pin.description.urdfplus import build_tree_model
from hybrid_pin.exceptions import (
    HybridPinError,
    InputLimitError,
    MissingReferenceError,
    SpecError,
    UrdfLoopError,
    short_repr,
)
from hybrid_pin.mode_point import with_mode_points
from hybrid_pin.model_checks import check_joint_list, check_loop_records, check_names, check_numbers
from hybrid_pin.spec import ArmSpec
from hybrid_pin.spec.limits import MAX_LINKS
from hybrid_pin.tolerances import (  # noqa: F401 (PARALLEL_TOL, SPATIAL_AXES_TOL: old names)
    MAX_BLOCK_COMBINATIONS,
    MIN_AXIS_NORM,
    PARALLEL_TOL,
    SPATIAL_AXES_TOL,
)
from hybrid_pin.topology import (
    assembly_blocks,
    assign_own_z,
    block_groups,
    closure_rows,
    cut_constraint,
    cycle_message,
    free_dependent_joints,
    is_planar,
    loop_cycle,
    loop_pivots,
    onto_pin_plane,
    spatial_weld_rows,
    surplus_dependent_joints,
    z_order,
)

__all__ = ["LoopClosure", "HybridModel", "HybridData", "MAX_JOINTS"]

log = logging.getLogger(__name__)

#: most joints of a model (one per link but the root), checked before any ``pin.Data`` is
#: made: the description's link limit (Pinocchio's data grows as links²)
MAX_JOINTS = MAX_LINKS


def _se3(origin) -> pin.SE3:
    return pin.SE3(origin.matrix())


@dataclass(frozen=True)
class LoopClosure:
    """One loop's closure as the numeric kernels need it.

    Attributes:
        name: the loop's spec name (e.g. ``theta1``).
        loop_type: A, B, C or D.
        kind: ``point`` or ``6d``.
        assembly_mode: +1 or -1, see :mod:`hybrid_pin.assembly`; 0 while unknown
            (:mod:`hybrid_pin.assembly.branches`).
        cut: name of the cut joint (the pin).
        pred_frame, succ_frame: Pinocchio frame ids of the closure frame C on each side.
        rows: (r, 3) or (r, 6) selection of independent rows, in the frame C of the
            predecessor (from the loop's plane; identity for a spatial loop, the three
            angular rows ``[0 | I3]`` for a spatial weld with ``full_check``).
        constraint_model: Pinocchio's constraint model of this loop.
        cycle_q: configuration indices of the tree joints on the loop's cycle.
        own_z: configuration indices of the dependent coordinates this loop solves
            (its diagonal block of J_z).
        pivot_pred, pivot_succ: joint ids of the nearest revolute pivots on either side of the
            cut (the points A and B of the assembly-mode label; ``mode_b``, if set, replaces them).
        planar: whether the loop moves in one plane (rows chosen from the plane).
        prismatic_pred: configuration index of a prismatic joint on the predecessor side
            (a cylinder's stroke), else None.
        full_check: the rows are a rank-complete selection that does not imply closure: a
            spatial ``6d`` weld of revolute joints with three dependent ones (a Bennett
            linkage) keeps its three angular rows, and a state that closes them may still
            leave the position gap open (another branch of the orientation equations); every
            accepted state is then checked on all six components
            (the closure engine's :meth:`~hybrid_pin.kernels.compiled.CompiledKernel.full_gap`).
        pin_offset: how far [m] the description's successor point lay from the predecessor's
            along the pin of a planar loop (it was moved onto that plane: the same pin).
    """

    name: str
    loop_type: str
    kind: str
    assembly_mode: int
    cut: str
    pred_frame: int
    succ_frame: int
    rows: np.ndarray
    constraint_model: pin.RigidConstraintModel
    cycle_q: tuple[int, ...]
    record: LoopRecord
    own_z: tuple[int, ...] = ()
    pivot_pred: int = 0
    pivot_succ: int = 0
    mode_b: tuple[int, int, np.ndarray] | None = None  # (R, slide, d): hybrid_pin.mode_point
    planar: bool = True
    prismatic_pred: int | None = None
    full_check: bool = False
    pin_offset: float = 0.0
    row_slice: slice = field(default_factory=lambda: slice(0, 0))

    @property
    def rank(self) -> int:
        """Number of independent constraint rows of this loop (2 for a planar point closure)."""
        return int(self.rows.shape[0])


class HybridData:
    """The buffers of one :class:`HybridModel` (overwritten by every numeric call): made by
    :meth:`HybridModel.create_data`, held by one :class:`~hybrid_pin.model_data.ModelData`.

    Attributes:
        pin: the Pinocchio data of the model (frames included).
        constraint_datas: one ``RigidConstraintData`` per loop.
        zero_v: (nv,) zeros, s̈ = 0 for the drift (read-only).
        kernels: the kernels' own buffers by name (:mod:`hybrid_pin.kernels`), made on first use.
    """

    def __init__(self, model: HybridModel) -> None:
        self.pin = model.model.createData()
        self.constraint_datas = pin.StdVec_RigidConstraintData()
        for cm in model.constraint_models:
            self.constraint_datas.append(cm.createData())
        self.zero_v = np.zeros(model.model.nv)
        self.kernels: dict[str, Any] = {}


class HybridModel:
    """A Class III hybrid robot's model: tree, loop closures, u/z (see the module docstring);
    immutable, without data (:meth:`create_data`).

    Args:
        model: the tree (not changed: the closure frames are added to a copy).
        records: the loop records and joint lists of its URDF.
        spec: the description it was generated from, if any (keeps its loop order).
        urdf_path, urdf_text: where the URDF came from (for messages and :meth:`copy`).
    """

    def __init__(
        self,
        model: pin.Model,
        records: UrdfRecords,
        spec: ArmSpec | None = None,
        urdf_path: Path | None = None,
        urdf_text: str | None = None,
    ) -> None:
        model = model.copy()  # the closure frames are added to our own copy
        self.model = model
        self.spec = spec
        self.records = records
        self.urdf_path = urdf_path
        self.urdf_text = urdf_text
        self.name = records.name
        self._source = str(urdf_path) if urdf_path is not None else records.name
        if model.njoints - 1 > MAX_JOINTS:  # before any data is made for it
            raise InputLimitError("joints", f"<{model.njoints - 1} joints>", MAX_JOINTS,
                                  "joints (one per link but the root)", self._source)
        names = list(model.names)
        for j in range(1, model.njoints):
            if model.joints[j].nq != 1 or model.joints[j].nv != 1:
                raise HybridPinError(
                    f"joint {short_repr(names[j])} has nq={model.joints[j].nq}: only revolute "
                    "and prismatic joints are supported (build the tree with "
                    "hybrid_pin.description.urdfplus.build_tree_model: a continuous joint is "
                    "then an unbounded revolute one)"
                )
        joint_names = names[1:]
        check_names(model, joint_names, self._source)
        check_numbers(model, joint_names, self._source)
        check_joint_list("hp:actuated", records.actuated, joint_names, self._source)
        check_joint_list("hp:dependent", records.dependent, joint_names, self._source)
        if both := set(records.actuated) & set(records.dependent):
            raise SpecError("hp:dependent", sorted(both)[0],
                            "a joint not also listed in hp:actuated", self._source)
        self.u_names = tuple(records.actuated)
        self.u_idx = np.array([model.joints[self._joint_id(n, "hp:actuated")].idx_q
                               for n in self.u_names], dtype=int)
        self.z_names = tuple(z_order(model, records, spec, joint_names))
        self.z_idx = np.array([model.joints[self._joint_id(n, "dependent joints")].idx_q
                               for n in self.z_names], dtype=int)
        self.joint_types = {
            n: ("prismatic" if model.joints[model.getJointId(n)].shortname().startswith(
                "JointModelP") else "revolute") for n in joint_names
        }
        ee = records.end_effector
        if ee is None or not model.existFrame(ee, pin.FrameType.BODY):
            raise HybridPinError(f"the URDF names no end-effector link (hp:role=\"end_effector\"); "
                                 f"got {short_repr(ee)}")
        self.ee_name = ee
        self.ee_frame = model.getFrameId(ee, pin.FrameType.BODY)
        check_loop_records(records.loops, self._loop_error)
        recs = list(records.loops)
        if spec is not None:  # keep the description's loop order
            order = [lp.name for lp in spec.loops]
            recs.sort(key=lambda r: order.index(r.loop) if r.loop in order else len(order))
        loops = [self._build_loop(rec) for rec in recs]
        start = 0
        for k, lp in enumerate(loops):
            loops[k] = dataclasses.replace(lp, row_slice=slice(start, start + lp.rank))
            start += lp.rank
        self.n_constraints = start
        if free := free_dependent_joints(loops, self.z_idx, self.z_names):
            raise SpecError("actuated" if spec else "hp:actuated", list(self.u_names), "the "
                            f"joints on no loop actuated: nothing sets {free} (list them, or close "
                            "a loop through them)", self._source)
        own_z, order, self.sequential = assign_own_z(loops, self.z_idx)
        self.loops = with_mode_points(model, loops, own_z, self.joint_types, self.sequential)
        self.full_check_loops = tuple(lp for lp in self.loops if lp.full_check)  # (all rows)
        self.unknown_branches = tuple(lp.name for lp in self.loops if not lp.assembly_mode)
        self.loop_order = tuple(self.loop(name) for name in order)
        self.assembly_blocks = assembly_blocks(
            self.loops, {int(q) for q in self.z_idx}, self.sequential, self.loop_order,
            self._loop_error, functools.partial(cycle_message, model))
        if surplus := surplus_dependent_joints(self.loops, self.z_names):  # (J_z square)
            raise SpecError("hp:actuated", list(self.u_names), surplus, self._source)
        self.block_groups = block_groups(self.loops, self.z_idx, self.sequential)
        self.constraint_models = pin.StdVec_RigidConstraintModel()
        for lp in self.loops:
            self.constraint_models.append(lp.constraint_model)
        self._built = True  # from here on, nothing is set (__setattr__)

    def __setattr__(self, name: str, value: Any) -> None:
        if getattr(self, "_built", False):
            raise AttributeError(f"a HybridModel is immutable: {name!r} cannot be set (build "
                                 "another, e.g. with HybridModel.copy(records=...))")
        object.__setattr__(self, name, value)

    def create_data(self) -> HybridData:
        """A fresh set of buffers for this model (nothing shared with any other data)."""
        return HybridData(self)

    def copy(self, records: UrdfRecords | None = None) -> HybridModel:
        """This model built again from its URDF: its own ``pin.Model`` (gravity kept), with
        ``records`` in place of its loop records when given (e.g. other assembly modes)."""
        tree = self._fresh_model()
        tree.gravity = self.model.gravity
        return HybridModel(tree, self.records if records is None else records, self.spec,
                           self.urdf_path, self.urdf_text)

    # ------------------------------------------------------------------ construction helpers
    def _loop_error(self, rec: LoopRecord, message: str) -> UrdfLoopError:
        """UrdfLoopError naming the loop record (its line only when read from a URDF file)."""
        line = rec.line if self.spec is None else None
        return UrdfLoopError(self._source, line, "loop",
                             f"loop {short_repr(rec.loop)} (cut {short_repr(rec.cut)}): {message}")

    def _joint_id(self, name: str, what: str) -> int:
        """Pinocchio id of the joint ``name``, or MissingReferenceError naming it."""
        jid = self.model.getJointId(name)
        if jid >= self.model.njoints:
            raise MissingReferenceError(what, name, list(self.model.names)[1:], self._source)
        return int(jid)

    def _joint_of_link(self, link: str) -> int:
        if link == "world" or link == self.model.names[0]:
            return 0
        if not self.model.existFrame(link, pin.FrameType.BODY):
            raise UrdfLoopError(self._source, None, "loop",
                                f"names unknown link {short_repr(link)}")
        return self.model.frames[self.model.getFrameId(link, pin.FrameType.BODY)].parentJoint

    def _build_loop(self, rec: LoopRecord) -> LoopClosure:
        model = self.model
        j_pred = self._joint_of_link(rec.predecessor)
        j_succ = self._joint_of_link(rec.successor)
        if j_pred == j_succ:
            raise self._loop_error(
                rec, f"predecessor {short_repr(rec.predecessor)} and successor "
                     f"{short_repr(rec.successor)} are the same rigid body: the cut closes no "
                     "cycle")
        body = pin.FrameType.BODY
        link_frame_p = model.frames[model.getFrameId(rec.predecessor, body)].placement \
            if j_pred else pin.SE3.Identity()
        link_frame_s = model.frames[model.getFrameId(rec.successor, body)].placement \
            if j_succ else pin.SE3.Identity()
        m_pred = link_frame_p * _se3(rec.pred_origin)
        m_succ = link_frame_s * _se3(rec.succ_origin)
        f_pred = model.addFrame(pin.Frame(f"{rec.cut}@{rec.predecessor}", j_pred,
                                          m_pred, pin.FrameType.OP_FRAME))
        f_succ = model.addFrame(pin.Frame(f"{rec.cut}@{rec.successor}", j_succ,
                                          m_succ, pin.FrameType.OP_FRAME))
        cyc, side_p, side_s, anc = loop_cycle(model, j_pred, j_succ)
        cycle_q = tuple(model.joints[j].idx_q for j in cyc)
        q0 = pin.neutral(model)
        data = model.createData()
        pin.computeJointJacobians(model, data, q0)
        pin.updateFramePlacements(model, data)
        n_world = data.oMf[f_pred].rotation @ np.array(rec.axis, dtype=float)
        planar = rec.has_axis and is_planar(model, data, cyc, n_world / np.linalg.norm(n_world))
        if rec.planar is not None and rec.planar != planar:  # the flag is for other tools
            log.warning("%s: loop %r says hp:planar=%s; its joints at s = 0 say %s (used)",
                        self._source, rec.loop, rec.planar, planar)
        axis_c = np.array(rec.axis, dtype=float) / np.linalg.norm(rec.axis)
        m_succ, offset = onto_pin_plane(  # a planar loop's pin is a line: points onto one plane
            model, data, f_pred, f_succ, axis_c, f"{self._source}: loop {rec.loop!r}"
        ) if planar else (m_succ, 0.0)
        cm = cut_constraint(model, rec.closure, rec.loop, j_pred, m_pred, j_succ, m_succ)
        rows = closure_rows(axis_c, rec.closure, planar)
        full_check = False
        if not planar and rec.closure == "6d":
            revolute = all(self.joint_types[model.names[j]] == "revolute" for j in cyc)
            weld = spatial_weld_rows(model, data, cyc, {int(q) for q in self.z_idx}, revolute)
            if weld is not None:
                rows, full_check = weld, True
        # pivots for the assembly-mode label: first revolute joint on each side off the cut pin
        pin.framesForwardKinematics(model, data, q0)
        n_pin = data.oMf[f_pred].rotation @ axis_c if planar else None
        prismatic = {j for j in range(1, model.njoints)
                     if self.joint_types[model.names[j]] == "prismatic"}.__contains__
        piv_p, pris_p = loop_pivots(model, data, side_p, f_pred, prismatic, anc, n_pin, side_s,
                                    f_succ)
        piv_s, _ = loop_pivots(model, data, side_s, f_succ, prismatic, anc, n_pin, side_p, f_pred)
        return LoopClosure(
            name=rec.loop, loop_type=rec.loop_type, kind=rec.closure,
            assembly_mode=rec.assembly_mode, cut=rec.cut_joint, pred_frame=f_pred,
            succ_frame=f_succ, rows=rows, constraint_model=cm, cycle_q=cycle_q, record=rec,
            pivot_pred=piv_p, pivot_succ=piv_s, planar=planar, prismatic_pred=pris_p,
            full_check=full_check, pin_offset=offset,
        )

    @property
    def nq(self) -> int:
        """Number of generalized coordinates n + 2m (+1 per 6d cut)."""
        return int(self.model.nq)

    @property
    def n_u(self) -> int:
        """Number of independent coordinates u."""
        return len(self.u_names)

    def s_from(self, u: np.ndarray, z: np.ndarray) -> np.ndarray:
        """Configuration vector from u and z (each in this robot's stated order)."""
        s = np.zeros(self.nq)
        s[self.u_idx] = u
        s[self.z_idx] = z
        return s

    def loop(self, name: str) -> LoopClosure:
        """The loop called ``name``."""
        for lp in self.loops:
            if lp.name == name:
                return lp
        raise KeyError(f"no loop {name!r}; loops: {[lp.name for lp in self.loops]}")

    def _fresh_model(self) -> pin.Model:
        text = self.urdf_text if self.urdf_text else read_urdf_text(Path(str(self.urdf_path)))
        return build_tree_model(text, self._source)

    def loop_at_row(self, row: int) -> LoopClosure:
        """The loop whose closure rows include ``row`` (of f, J, λ)."""
        return next(lp for lp in self.loops if lp.row_slice.start <= row < lp.row_slice.stop)

    def __repr__(self) -> str:
        return (f"{type(self).__name__}({self.name!r}, nq={self.nq}, u={list(self.u_names)}, "
                f"loops={[lp.name for lp in self.loops]})")


