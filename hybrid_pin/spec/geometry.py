"""Geometry of a loop's cycle in the tree, and the four-bar closure condition.

A loop closes for some input only if its polygon can be formed: with side lengths
ℓ_1..ℓ_4 between consecutive pivots (projected on the loop plane), the longest side must not
exceed the sum of the other three (Grashof's assembly condition). A hydraulic cylinder's side
varies with its stroke over the prismatic joint's limits.

A loop closed at a point (``kind: point``) must also be planar: every revolute joint of its
cycle turns about the pin axis (:func:`check_loop_axes`). A four-bar with one axis off is a
spatial linkage that is rigid in general (an axis typo, e.g. ``[0, 0, 1]`` among ``[0, -1, 0]``,
would otherwise send the assembly solver on a long, hopeless search). Spatial loops are
described with a ``6d`` weld.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from hybrid_pin.dh import dh_fixed_transform
from hybrid_pin.exceptions import LoopGeometryError
from hybrid_pin.spec._fields import origin_from_matrix
from hybrid_pin.spec.limits import WORLD
from hybrid_pin.spec.types import ArmSpec, LinkSpec, LoopSpec
from hybrid_pin.tolerances import PARALLEL_TOL

#: an axis error below this [deg] comes from a rounded angle, not from a spatial design
ROUNDED_ANGLE_DEG = 0.01

__all__ = ["LoopCycle", "loop_cycle", "check_loops_closable", "check_loop_axes",
           "four_bar_sides"]

#: number of stroke samples when a side's length varies with a prismatic joint.
STROKE_SAMPLES = 401
#: relative slack on the closure condition (a flat, degenerate polygon still closes).
CLOSE_RTOL = 1e-9


@dataclass(frozen=True)
class LoopCycle:
    """The links and tree joints of a loop's cycle, from the predecessor round to the successor.

    ``bodies`` runs predecessor → ... → common ancestor → ... → successor; ``joints`` holds the
    tree joints on the cycle (the cut closes it).
    """

    bodies: tuple[str, ...]
    joints: tuple[str, ...]
    ancestor: str


def _chain_to_root(spec: ArmSpec, name: str) -> list[str]:
    chain = [name]
    parents = {lk.name: lk.parent for lk in spec.links}
    while chain[-1] in parents:
        chain.append(parents[chain[-1]])  # type: ignore[arg-type]
    return chain


def loop_cycle(spec: ArmSpec, loop: LoopSpec) -> LoopCycle:
    """Return the cycle that the cut of ``loop`` closes in the tree."""
    up_p = _chain_to_root(spec, loop.predecessor)
    up_s = _chain_to_root(spec, loop.successor)
    ancestor = next(b for b in up_p if b in up_s)
    side_p = up_p[: up_p.index(ancestor)]
    side_s = up_s[: up_s.index(ancestor)]
    bodies = (*side_p, ancestor, *reversed(side_s))
    joints = tuple(spec.link(b).joint.name for b in (*side_p, *reversed(side_s)))
    return LoopCycle(bodies, joints, ancestor)


def _rot(lk: LinkSpec) -> np.ndarray:
    return lk.joint.origin.matrix()[:3, :3]


def four_bar_sides(spec: ArmSpec, loop: LoopSpec) -> list[np.ndarray] | None:
    """Side lengths [m] of the loop's polygon (a four-bar, or a triangle when a cylinder's
    barrel and rod form one side of variable length), one array per side.

    A constant side is an array of one value; a side through a prismatic joint holds its length
    sampled over the joint's limits. Returns ``None`` when the cycle is not a four-bar (other
    than four pivots, or more than one prismatic joint), for which no check is made.
    """
    cyc = loop_cycle(spec, loop)
    links = {lk.name: lk for lk in spec.links}
    types = [links[b].joint.type for b in cyc.bodies if b != cyc.ancestor]
    n_rev, n_pri = types.count("revolute"), types.count("prismatic")
    if not ((n_rev == 3 and n_pri <= 1) or (n_rev == 2 and n_pri == 1)):
        return None
    n_axis = np.array(loop.closure.axis)
    # each body: its two cycle points in its own frame, and its plane normal in its frame.
    anc = cyc.ancestor
    i_anc = cyc.bodies.index(anc)
    segs: list[tuple[str, np.ndarray, np.ndarray]] = []
    for i, b in enumerate(cyc.bodies):
        if i < i_anc:  # predecessor side: (toward cut / child) -> own joint
            a = (loop.closure.in_predecessor.xyz if i == 0
                 else links[cyc.bodies[i - 1]].joint.origin.xyz)
            segs.append((b, np.array(a), np.zeros(3)))
        elif i == i_anc:
            left = (np.array(loop.closure.in_predecessor.xyz) if i == 0
                    else np.array(links[cyc.bodies[i - 1]].joint.origin.xyz))
            right = (np.array(loop.closure.in_successor.xyz) if i == len(cyc.bodies) - 1
                     else np.array(links[cyc.bodies[i + 1]].joint.origin.xyz))
            segs.append((b, left, right))
        else:
            c = (loop.closure.in_successor.xyz if i == len(cyc.bodies) - 1
                 else links[cyc.bodies[i + 1]].joint.origin.xyz)
            segs.append((b, np.zeros(3), np.array(c)))

    def normal_in(b: str) -> np.ndarray:
        """The loop plane's normal in the frame of body b: the axis of a revolute cycle joint
        on b (its own joint, unless b is the common ancestor, whose own joint is not on the
        cycle), else the closure axis."""
        lk = links.get(b)
        if lk is not None and lk.joint.type == "revolute" and lk.joint.name in cyc.joints:
            return np.array(lk.joint.axis)
        for other in links.values():
            if other.parent == b and other.name in cyc.bodies and other.joint.type == "revolute":
                return _rot(other) @ np.array(other.joint.axis)
        return n_axis

    def planar(v: np.ndarray, n: np.ndarray) -> float:
        n = n / np.linalg.norm(n)
        return float(np.linalg.norm(v - n * (v @ n)))

    sides: list[np.ndarray] = []
    skip = False
    for k, (b, p0, p1) in enumerate(segs):
        if skip:
            skip = False
            continue
        lk = links.get(b)
        # a prismatic joint couples this body with its cycle neighbour into one variable side
        nxt = segs[k + 1][0] if k + 1 < len(segs) else None
        if nxt is not None and links.get(nxt) is not None and links[nxt].joint.type == "prismatic" \
                and links[nxt].parent == b:
            ch = links[nxt]
            q = np.linspace(ch.joint.limits.lower, ch.joint.limits.upper, STROKE_SAMPLES)
            r = _rot(ch)
            far = segs[k + 1][2]
            pts = (np.array(ch.joint.origin.xyz)[None, :]
                   + (q[:, None] * (r @ np.array(ch.joint.axis))[None, :]) + (r @ far)[None, :])
            n = normal_in(b)
            sides.append(np.array([planar(pt - p0, n) for pt in pts]))
            skip = True
            continue
        if lk is not None and lk.joint.type == "prismatic" and nxt is not None \
                and nxt == lk.parent:
            # predecessor side: the sliding body comes first, its parent next
            q = np.linspace(lk.joint.limits.lower, lk.joint.limits.upper, STROKE_SAMPLES)
            r = _rot(lk)
            other = segs[k + 1][2]
            pts = (np.array(lk.joint.origin.xyz)[None, :]
                   + (q[:, None] * (r @ np.array(lk.joint.axis))[None, :]) + (r @ p0)[None, :])
            n = normal_in(nxt)
            sides.append(np.array([planar(pt - other, n) for pt in pts]))
            skip = True
            continue
        sides.append(np.array([planar(p1 - p0, normal_in(b))]))
    return sides if len(sides) in (3, 4) else None


def check_loops_closable(spec: ArmSpec) -> None:
    """Raise :class:`LoopGeometryError` for a four-bar loop whose sides can never close."""
    for loop in spec.loops:
        sides = four_bar_sides(spec, loop)
        if sides is None:
            continue
        n = max(len(s) for s in sides)
        full = np.array([np.broadcast_to(s, (n,)) for s in sides])  # (4, n)
        total = full.sum(axis=0)
        longest = full.max(axis=0)
        ok = longest <= (total - longest) * (1.0 + CLOSE_RTOL)
        if not np.any(ok):
            k = int(np.argmin(2 * longest - total))
            lengths = [float(v) for v in full[:, k]]
            bodies = " → ".join(loop_cycle(spec, loop).bodies)
            raise LoopGeometryError(
                f"loops[{loop.name}]",
                [round(v, 9) for v in lengths],
                "four-bar side lengths [m] whose longest side is at most the sum of the others "
                "(for some stroke within the prismatic joint's limits; sides in the loop plane, "
                f"one per body along the cycle {bodies}, a cylinder's barrel and rod as one)",
                spec.source,
            )


def _joint_field(spec: ArmSpec, body: str) -> str:
    """The description field of the joint that attaches ``body`` (a main link or a member)."""
    for i, lk in enumerate(spec.main_links):
        if lk.name == body:
            return f"main_links[{i}].joint.axis"
    for lp in spec.loops:
        for role in ("lk1", "lk2"):
            if lp.member(role) == body:
                return f"loops[{lp.name}].{role}.joint.axis"
    return f"links[{body}].joint.axis"  # pragma: no cover - every body is one of the above


def check_loop_axes(spec: ArmSpec) -> None:
    """Raise :class:`LoopGeometryError` for a point-closed loop whose axes are not parallel.

    At s = 0, with the joint origins' rotations composed from the world, every revolute joint
    on the loop's cycle and the pin axis (in the cut frame C, i.e. the predecessor's frame
    turned by the closure's ``predecessor.rpy``) must be parallel (sine of the angle at most
    :data:`~hybrid_pin.tolerances.PARALLEL_TOL`, the planarity rule of the model). The
    direction most of them share is taken as right and the first one off it is named, with
    its angle. Prismatic joints (a cylinder's rod, perpendicular to the pin) are not axes of
    rotation and are not checked here; ``6d`` welds (spatial loops such as a Bennett linkage)
    are not checked at all.
    """
    links = {lk.name: lk for lk in spec.links}
    rot: dict[str, np.ndarray] = {WORLD: np.eye(3)}

    def world(name: str) -> np.ndarray:
        if name not in rot:
            lk = links[name]
            rot[name] = world(lk.parent or WORLD) @ _rot(lk)
        return rot[name]

    def parallel(a: np.ndarray, b: np.ndarray) -> bool:
        return bool(np.linalg.norm(np.cross(a, b)) <= PARALLEL_TOL)

    for loop in spec.loops:
        cyc = loop_cycle(spec, loop)
        c = loop.closure
        pin_axis = world(loop.predecessor) @ c.in_predecessor.matrix()[:3, :3] @ np.array(c.axis)
        items = [(f"loops[{loop.name}].closure.axis", f"pin {c.joint!r}", c.axis, pin_axis)]
        for b in cyc.bodies:
            lk = links.get(b)
            if b == cyc.ancestor or lk is None or lk.joint.type != "revolute":
                continue
            items.append((_joint_field(spec, b), f"joint {lk.joint.name!r}", lk.joint.axis,
                          world(b) @ np.array(lk.joint.axis)))
        units = [v / np.linalg.norm(v) for *_, v in items]
        if c.kind != "point":
            if all(parallel(a, units[0]) for a in units):  # a planar loop closed by a weld
                c_world = world(loop.predecessor) @ c.in_predecessor.matrix()[:3, :3]
                _check_weld_pin(spec, loop, world(loop.successor), units[0], c_world)
            continue

        votes = [sum(parallel(a, b) for b in units) for a in units]
        ref = units[int(np.argmax(votes))]  # ties: the pin axis, listed first
        for (fld, what, given, _), a in zip(items, units, strict=True):
            if parallel(a, ref):
                continue
            angle = float(np.degrees(np.arctan2(np.linalg.norm(np.cross(a, ref)), abs(a @ ref))))
            rounded = (" (so small an angle is a rounded number: an rpy or DH angle such as "
                       "1.5708 for pi/2 is 3.7e-06 rad off; the axes must agree to "
                       f"{PARALLEL_TOL:g}: write it to full precision, 1.5707963267948966)"
                       if angle < ROUNDED_ANGLE_DEG else "")
            raise LoopGeometryError(
                fld,
                [float(v) for v in given],
                f"the axis of {what} parallel to the loop's other axes ({np.round(ref, 9).tolist()} "
                f"in the world at s = 0); it is {angle:.3g} deg off{rounded}: a point-closed loop "
                "whose joint axes are not parallel is not a planar four-bar (describe a spatial "
                "loop with closure kind '6d')",
                spec.source,
            )


def _check_weld_pin(spec: ArmSpec, loop, succ_world: np.ndarray, n: np.ndarray,
                    c_world: np.ndarray) -> None:
    """Raise :class:`LoopGeometryError` for a planar ``6d`` loop whose pin joint (``axis`` in
    the successor's copy of C, turned by ``closure.successor.rpy``) does not turn about the
    loop's axis ``n`` (world, s = 0): the two copies of C must coincide up to a rotation about
    the axis, which a point closure never reads but the weld's pin joint is built from.

    The rpy given and the one to write (the predecessor's copy of C at s = 0, ``c_world``
    being its rotation in the world) are stated in the successor's coordinates as written: its
    paper frame O_i on a DH link, whose rotation D_i the parser folded into ``in_successor``.
    """
    c = loop.closure
    axis = succ_world @ c.in_successor.matrix()[:3, :3] @ np.array(c.axis)
    sine = float(np.linalg.norm(np.cross(axis / np.linalg.norm(axis), n)))
    if sine <= PARALLEL_TOL:
        return
    row = spec.link(loop.successor).joint.dh
    written = np.eye(3) if row is None else dh_fixed_transform(*dataclasses.astuple(row))[:3, :3]

    def rpy_written(rot: np.ndarray) -> list[float]:
        frame = np.eye(4)
        frame[:3, :3] = written.T @ rot
        return [round(v, 12) + 0.0 for v in origin_from_matrix(frame).rpy]

    given = rpy_written(c.in_successor.matrix()[:3, :3])
    want = rpy_written(succ_world.T @ c_world)
    raise LoopGeometryError(
        f"loops[{loop.name}].closure.successor.rpy", given,
        f"a successor copy of the cut frame C in which the pin axis {list(c.axis)} turns about "
        f"the loop's axis ({np.round(n, 9).tolist()} in the world at s = 0); it is "
        f"{float(np.degrees(np.arcsin(min(sine, 1.0)))):.3g} deg off: a 6d closure builds its "
        f"pin joint in the successor's copy of C, which must coincide with the predecessor's "
        f"up to a rotation about the axis (write rpy {want}, the predecessor's copy at s = 0"
        + ("" if row is None else f" in the paper frame O_i of the DH link {loop.successor!r}")
        + ")",
        spec.source,
    )
