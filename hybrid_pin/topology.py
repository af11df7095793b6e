"""The structure of the loops on the tree: cycles, planarity and rows, own z, blocks of J_z.

Pure functions on a ``pin.Model`` (and a data of it at the neutral configuration) that
:class:`hybrid_pin.model.HybridModel` calls once at build time:

* :func:`loop_cycle`: the tree joints on a cut's cycle (predecessor side, then successor side);
* :func:`is_planar` and :func:`closure_rows`: a loop is planar when its revolute axes are
  parallel to the cut axis n and its prismatic axes perpendicular to it; its independent rows
  are then the two in-plane directions e1 = n × x̂ (or n × ŷ), e2 = n × e1 (plus the moment
  about n for a ``6d`` closure), else all rows (a spatial weld of three dependent revolute
  joints keeps its three angular rows, :func:`spatial_weld_rows`);
* :func:`loop_pivots`: the pivots A and B of the assembly-mode label;
* :func:`assign_own_z`, :func:`assembly_blocks`, :func:`block_groups`: which dependent
  coordinates each loop (or group of loops) solves, i.e. the block structure of J_z
  (:func:`cycle_message` words why a loop's cycle cannot give a square J_z).
"""

from __future__ import annotations

import itertools
import logging
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from hybrid_pin.description.planarity import moves_in_plane
from hybrid_pin.description.urdf_loops import UrdfRecords
from hybrid_pin.description.xacro_gen import dependent_order
from hybrid_pin.exceptions import short_repr
from hybrid_pin.spec import ArmSpec
from hybrid_pin.tolerances import (
    AXIAL_OFFSET_TOL,
    GENERIC_SEED,
    MAX_BLOCK_COMBINATIONS,
    PARALLEL_TOL,
    PIVOT_TOL,
    SPATIAL_AXES_TOL,
)

__all__ = ["cycle_message", "path_to_root", "loop_cycle", "moves_in_plane", "is_planar",
           "plane_directions", "closure_rows", "onto_pin_plane", "cut_constraint",
           "spatial_weld_rows", "loop_pivots", "assign_own_z", "free_dependent_joints",
           "surplus_dependent_joints", "assembly_blocks", "block_groups", "z_order"]

log = logging.getLogger(__name__)


def path_to_root(model: pin.Model, jid: int) -> list[int]:
    """Joint ids from ``jid`` up to the root (0), both included."""
    out = [jid]
    while out[-1] != 0:
        out.append(model.parents[out[-1]])
    return out


def loop_cycle(model: pin.Model, j_pred: int, j_succ: int
               ) -> tuple[list[int], list[int], list[int], int]:
    """(cycle joints, predecessor path, successor path, common ancestor) of a cut between the
    bodies of joints ``j_pred`` and ``j_succ``; the cycle is the predecessor side, then the
    successor side, each from the cut towards the ancestor."""
    up_p, up_s = path_to_root(model, j_pred), path_to_root(model, j_succ)
    anc = next(j for j in up_p if j in up_s)
    side_p, side_s = up_p[: up_p.index(anc)], up_s[: up_s.index(anc)]
    return side_p + side_s, side_p, side_s, anc


def is_planar(model: pin.Model, data: pin.Data, cycle: Sequence[int],
              n_world: np.ndarray) -> bool:
    """:func:`moves_in_plane` for the joints of ``cycle``, their world axes read from the joint
    Jacobians in ``data`` (a revolute column has a unit angular part)."""
    axes = []
    for j in cycle:
        col = data.J[:, model.joints[j].idx_v]
        revolute = bool(np.linalg.norm(col[3:]) > 0.5)
        axes.append((col[3:] if revolute else col[:3], revolute))
    return moves_in_plane(axes, n_world)


def plane_directions(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(e1, e2): e1 = n × x̂ (n × ŷ when n is near x̂), normalised, e2 = n × e1, for the unit
    axis n, so that (e1, e2, n) is right-handed."""
    e1 = np.cross(axis, [1.0, 0.0, 0.0])
    if np.linalg.norm(e1) < 0.5:
        e1 = np.cross(axis, [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    return e1, np.cross(axis, e1)


def onto_pin_plane(model: pin.Model, data: pin.Data, f_pred: int, f_succ: int,
                   axis: np.ndarray, where: str) -> tuple[pin.SE3, float]:
    """The successor's cut frame of a planar loop, moved along the pin onto the plane of the
    predecessor's cut point (``model.frames[f_succ]`` is updated, and the move logged at INFO
    with ``where``): its placement in its joint's frame, and the distance moved [m] (0.0 when
    the two points already lie in one plane).

    A planar loop's pin is a line along its unit axis n (in C): f = P R_Cᵀ (p_succ - p_pred)
    leaves the axial component free, and that component is the same at every configuration,
    since every joint of the cycle moves in the plane. J = P R_Cᵀ (J_succ - J_pred) and the
    drift γ are the derivatives of f only where the two points coincide (otherwise a rotation
    of the predecessor out of the plane, e.g. a slewing base, enters J through R_C), and
    Pinocchio's CONTACT_3D and MuJoCo's ``connect`` close all three components: the successor
    point is therefore taken where the pin meets that plane, which is the same constraint.

    Args:
        model, data: the tree with both cut frames; ``data`` holds ``oMi`` and ``oMf`` at one
            configuration (any: the axial offset is the same at all).
        f_pred, f_succ: the two cut frames.
        axis: unit pin axis in C.
        where: the source and loop, for the log.
    """
    frame = model.frames[f_succ]
    o_pred, o_joint = data.oMf[f_pred], data.oMi[frame.parentJoint]
    n_world = o_pred.rotation @ axis
    offset = float(n_world @ (data.oMf[f_succ].translation - o_pred.translation))
    if abs(offset) > AXIAL_OFFSET_TOL:
        moved = frame.placement.translation - offset * (o_joint.rotation.T @ n_world)
        model.frames[f_succ].placement = pin.SE3(frame.placement.rotation, moved)
        log.info("%s: the successor's cut point is %.6g m along the pin from the "
                 "predecessor's; taken on its plane", where, offset)
        return pin.SE3(model.frames[f_succ].placement), offset
    return pin.SE3(frame.placement), 0.0


def cut_constraint(model: pin.Model, kind: str, name: str, j_pred: int, m_pred: pin.SE3,
                   j_succ: int, m_succ: pin.SE3) -> pin.RigidConstraintModel:
    """Pinocchio's constraint model of a cut: CONTACT_3D at the pin of a ``point`` closure,
    CONTACT_6D for a ``6d`` weld, between the two cut frames (LOCAL)."""
    ctype = pin.ContactType.CONTACT_3D if kind == "point" else pin.ContactType.CONTACT_6D
    cm = pin.RigidConstraintModel(ctype, model, j_pred, m_pred, j_succ, m_succ,
                                  pin.ReferenceFrame.LOCAL)
    cm.name = name
    return cm


def closure_rows(axis: np.ndarray, kind: str, planar: bool) -> np.ndarray:
    """The independent rows of a loop in its closure frame C: (2, 3) or (3, 6) in the plane of
    a planar loop (unit cut axis ``axis`` in C), the identity (3 or 6 rows) otherwise."""
    if not planar:
        return np.eye(3 if kind == "point" else 6)
    e1, e2 = plane_directions(axis)
    if kind == "point":
        return np.vstack([e1, e2])
    rows = np.zeros((3, 6))
    rows[0, :3], rows[1, :3], rows[2, 3:] = e1, e2, axis
    return rows


def spatial_weld_rows(model: pin.Model, data: pin.Data, cycle: Sequence[int],
                      z_set: set[int], revolute: bool) -> np.ndarray | None:
    """The angular rows ``[0 | I3]`` of a spatial 6d weld of revolute joints with three
    dependent ones whose axes span 3D at a generic configuration (a Bennett linkage), else None.

    Its six rows have rank 3; the angular rows are then an independent selection (J_z: the
    axes in C), and the position rows are checked in full wherever a state is accepted
    (``full_check``: another branch of the orientation equations leaves them open). The axes
    are tested at a generic configuration: at the neutral one a DH-built loop lies folded with
    all its axes normal to one line (the Bennett linkage at theta = 0). ``data`` is used as a
    scratch buffer.
    """
    dep = [j for j in cycle if model.joints[j].idx_q in z_set]
    if not (revolute and len(dep) == 3):
        return None
    q_gen = np.random.default_rng(GENERIC_SEED).uniform(-np.pi, np.pi, model.nq)
    pin.computeJointJacobians(model, data, q_gen)
    axes = np.array([data.J[3:, model.joints[j].idx_v] for j in dep])
    if np.linalg.svd(axes, compute_uv=False)[-1] <= SPATIAL_AXES_TOL:
        return None
    rows = np.zeros((3, 6))
    rows[:, 3:] = np.eye(3)
    return rows


def loop_pivots(model: pin.Model, data: pin.Data, side: Sequence[int], frame: int,
                prismatic: Callable[[int], bool], anc: int,
                pin_axis: np.ndarray | None = None,
                other: Sequence[int] = (), other_frame: int | None = None
                ) -> tuple[int, int | None]:
    """(pivot, prismatic q index) of one side of a cut: its first revolute joint that is not
    the cut pin itself (at least :data:`PIVOT_TOL` from the closure frame ``frame``, or from the
    pin's line along the unit world axis ``pin_axis`` of a planar loop: a joint on that line,
    e.g. a 6d loop's pin joint beside its weld point, is the pin), and the configuration index
    of a prismatic joint met before it (a cylinder's stroke), from the placements in ``data``.
    A side with no pivot (type D's base, the common ancestor ``anc``; a 6d weld's pin; a slide
    on the base, the predecessor side of a slider-crank driven at its slider) goes on
    round the loop into the ``other`` side from the cut, past that side's own pivot: its second
    pivot (with the other side's pivot, the two joints whose links the loop solves, so that the
    label's triangle is flat exactly where their 2x2 block of J_z is singular); ``anc`` if
    none. The joints of ``other`` are told from the pin by their distance from that side's
    closure frame ``other_frame`` (where given): the loop is open at s = 0, so a 6d weld's pin
    joint lies at the successor's copy of the cut, away from the predecessor's."""
    stroke = None
    at_cut = data.oMf[frame].translation
    passed = 0  # pivots of ``other`` passed (its first is the other side's own)
    for k, j in enumerate(list(side) + list(other)):
        if prismatic(j):
            if k < len(side):  # (a stroke of this side only)
                stroke = model.joints[j].idx_q
            continue
        at = at_cut if k < len(side) or other_frame is None else data.oMf[other_frame].translation
        off = data.oMi[j].translation - at
        if pin_axis is not None:
            off = off - (off @ pin_axis) * pin_axis
        if np.linalg.norm(off) > PIVOT_TOL:
            if k < len(side) or passed:
                return j, stroke
            passed += 1
    return anc, stroke


def free_dependent_joints(loops: Sequence[Any], z_idx: np.ndarray,
                          z_names: Sequence[str]) -> list[str]:
    """The dependent joints on no loop's cycle (loops: objects with ``cycle_q``).

    Such a joint is neither actuated nor set by a closure: its motion is free, the arm has more
    degrees of freedom than actuated joints and J_z has more columns than rows (no R of
    Eq. 25). The model refuses it at build, naming these joints.
    """
    on_cycle = {int(q) for lp in loops for q in lp.cycle_q}
    return [name for name, q in zip(z_names, z_idx) if int(q) not in on_cycle]


def surplus_dependent_joints(loops: Sequence[Any], z_names: Sequence[str]) -> str:
    """Why J_z has more columns than rows although every dependent joint lies on a loop's
    cycle ("" when it is square, or has fewer: :func:`assembly_blocks` names that loop).

    The loops' rows (objects with ``name`` and ``rank``) then do not set all dependent joints:
    the mechanism has unactuated freedoms, there is no R of Eq. 25. The model refuses it at
    build, saying how many more joints to actuate.
    """
    rows = sum(lp.rank for lp in loops)
    if len(z_names) <= rows:
        return ""
    return (f"{len(z_names) - rows} more of the dependent joints {list(z_names)} actuated: the "
            f"{rows} closure rows of loops {[lp.name for lp in loops]} do not set all "
            f"{len(z_names)} of them (J_z {rows} x {len(z_names)}, no R)")


def assign_own_z(loops: Sequence[Any], z_idx: np.ndarray
                 ) -> tuple[dict[str, tuple[int, ...]], list[str], bool]:
    """The dependent coordinates of each loop's diagonal J_z block.

    Loops (objects with ``name``, ``rank`` and ``cycle_q``) are taken in order; each claims the
    dependent joints of its cycle that no earlier loop claimed. When every loop claims exactly
    as many as it has independent rows, J_z is block lower-triangular in this order (each loop
    couples only to the loops before it).

    Returns:
        ({loop: own z indices}, loop names in claiming order, sequential).
    """
    claimed: set[int] = set()
    z_set = {int(i) for i in z_idx}
    own: dict[str, tuple[int, ...]] = {}
    pending = list(loops)
    order: list[str] = []
    while pending:
        for lp in pending:
            free = [q for q in lp.cycle_q if q in z_set and q not in claimed]
            if len(free) == lp.rank:
                own[lp.name] = tuple(sorted(free))
                claimed.update(free)
                order.append(lp.name)
                pending.remove(lp)
                break
        else:
            for lp in pending:
                own[lp.name] = ()
            order.extend(lp.name for lp in pending)
            pending = []
            log.info("loops are coupled beyond a block-triangular J_z; assembly is global")
    sequential = all(own[lp.name] for lp in loops) and len(claimed) == len(z_set)
    return own, order, sequential


def assembly_blocks(loops: Sequence[Any], z_set: set[int], sequential: bool,
                    loop_order: Sequence[Any], error: Callable[[Any, str], Exception],
                    cycle_message: Callable[[Any, set[int]], str]
                    ) -> tuple[tuple[tuple[Any, ...], np.ndarray], ...]:
    """Groups of loops solved together, in order, with the coordinates each group solves.

    A group of k loops whose cycles hold, beyond the coordinates of earlier groups, exactly
    as many dependent coordinates as the group has rows is a diagonal block of a block
    lower-triangular J_z: it is solved once the earlier groups are. Groups are searched by
    size (1, then 2, ...; at most :data:`MAX_BLOCK_COMBINATIONS` candidate groups per
    step); what remains is one coupled group over the remaining coordinates. For a
    ``sequential`` robot every group is one loop with its ``own_z``, in ``loop_order``.

    Raises:
        Exception: the error ``error(loop record, message)`` builds when a loop, or a group
            of loops, constrains fewer dependent coordinates than it has closure rows (J_z
            singular whatever the configuration); ``cycle_message(loop, its cycle's z)`` words
            it for one loop.
    """
    cycle_z = {lp.name: {q for q in lp.cycle_q if q in z_set} for lp in loops}
    for lp in loops:
        if len(cycle_z[lp.name]) < lp.rank:
            raise error(lp.record, cycle_message(lp, cycle_z[lp.name]))
    if sequential:
        return tuple(((lp,), np.array(lp.own_z, dtype=int)) for lp in loop_order)
    claimed: set[int] = set()
    pending = list(loops)
    blocks = []
    while pending:
        found: tuple[tuple[Any, ...], set[int]] | None = None
        tried = 0
        for k in range(1, len(pending) + 1):
            for group in itertools.combinations(pending, k):
                tried += 1
                free = set().union(*(cycle_z[lp.name] for lp in group)) - claimed
                if len(free) == sum(lp.rank for lp in group):
                    found = group, free
                    break
                if tried >= MAX_BLOCK_COMBINATIONS:
                    break
            if found is not None or tried >= MAX_BLOCK_COMBINATIONS:
                break
        if found is None:  # the rest is one coupled group over all remaining coordinates
            found = tuple(pending), z_set - claimed
        group, free = found
        rows = sum(lp.rank for lp in group)
        if len(free) < rows:
            raise error(group[0].record, f"loops {[lp.name for lp in group]} hold {len(free)} "
                                         f"dependent coordinates for {rows} closure rows: J_z "
                                         "cannot be square and invertible at any configuration")
        blocks.append((tuple(group), np.array(sorted(free), dtype=int)))
        claimed |= free
        pending = [lp for lp in pending if lp not in group]
    return tuple(blocks)


def cycle_message(model: pin.Model, lp: Any, cycle_z: set[int]) -> str:
    """Why the cycle of loop ``lp`` cannot make J_z square (fewer dependent joints than rows).

    Args:
        model: the tree.
        lp: the loop (a :class:`hybrid_pin.model.LoopClosure`).
        cycle_z: configuration indices of the dependent coordinates on its cycle.
    """
    free_names = [model.names[j] for j in range(1, model.njoints)
                  if model.joints[j].idx_q in cycle_z]
    row_kind = "planar rows" if lp.planar else ("rows (spatial loop: all rows kept; a point loop "
                f"is planar when its revolute axes are parallel to its pin axis to {PARALLEL_TOL:g}: "
                "an axis or angle written rounded, such as 1.5708 for pi/2, makes it spatial"
                + "; a weld is planar only with an <axis>, the normal" * (not lp.record.has_axis) + ")")
    return (f"its cycle (predecessor {short_repr(lp.record.predecessor)}, "
            f"successor {short_repr(lp.record.successor)}) holds "
            f"{len(free_names)} dependent joint(s) {free_names} for "
            f"{lp.rank} closure {row_kind}: J_z cannot be square and "
            "invertible, so R (Eq. 25) is undefined at every configuration (a passive joint needs "
            "independent=\"false\" or hp:actuated, a URDF+ joint without it is actuated; does the "
            "cut close a cycle through the loop's own members? over-constrained spatial linkages:"
            " only a 6d weld of revolute joints with three dependent ones, a Bennett linkage)")


def block_groups(loops: Sequence[Any], z_idx: np.ndarray, sequential: bool
                 ) -> list[tuple[tuple[Any, ...], np.ndarray, np.ndarray]]:
    """Diagonal blocks of J_z grouped by size, as index arrays: (loops, rows of J (k, r),
    columns of J_z (k, r)); empty unless ``sequential``."""
    if not sequential:
        return []
    col = {int(q): k for k, q in enumerate(z_idx)}
    by_rank: dict[int, list[Any]] = {}
    for lp in loops:
        by_rank.setdefault(lp.rank, []).append(lp)
    return [
        (tuple(lps),
         np.array([range(lp.row_slice.start, lp.row_slice.stop) for lp in lps], dtype=int),
         np.array([[col[q] for q in lp.own_z] for lp in lps], dtype=int))
        for lps in by_rank.values()
    ]


def z_order(model: pin.Model, records: UrdfRecords, spec: ArmSpec | None,
            joint_names: list[str]) -> list[str]:
    """Dependent joints: main links first (in main order), then loop members, then cuts."""
    act = set(records.actuated)
    roles = records.roles

    def child_link(jname: str) -> str:
        jid = model.getJointId(jname)
        for f in model.frames:
            if f.parentJoint == jid and f.type == pin.FrameType.BODY:
                return f.name
        return ""

    if spec is not None:
        order = dependent_order(spec)
    elif records.dependent:
        order = list(records.dependent)
    else:
        main = [j for j in joint_names if roles.get(child_link(j)) == "main"]
        loop = [j for j in joint_names if roles.get(child_link(j)) == "loop"]
        order = main + loop
    rest = [j for j in joint_names if j not in order]
    return [j for j in order + rest if j not in act]
