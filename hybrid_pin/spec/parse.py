"""Validate a parsed arm description (a mapping, as read from YAML) into an :class:`ArmSpec`.

Every check raises a :class:`~hybrid_pin.exceptions.SpecError` subclass naming the field
(a dotted path such as ``loops[theta1].lk2.joint.axis``), the value and what was expected.
The input mapping is never mutated. Each link is read by
:mod:`hybrid_pin.spec.links`, the tree is resolved by :mod:`hybrid_pin.spec.tree` and the
loops' closability checked by :mod:`hybrid_pin.spec.geometry`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_pin.exceptions import InputLimitError, MissingReferenceError, UnknownLoopTypeError
from hybrid_pin.spec._fields import (
    FieldContext,
    as_float,
    as_mapping,
    as_name,
    as_ref,
    as_unit_axis,
    as_vec3,
    check_keys,
    origin_from_matrix,
    parse_origin,
)
from hybrid_pin.spec.cylinders import check_cylinder_tree, expand_cylinders
from hybrid_pin.spec.geometry import check_loop_axes, check_loops_closable
from hybrid_pin.spec.limits import MAX_LINKS, MAX_LOOPS, WORLD, check_count
from hybrid_pin.spec.links import parse_link
from hybrid_pin.spec.tree import check_unique_frames, resolve_tree
from hybrid_pin.spec.types import (
    CLOSURE_KINDS,
    LOOP_TYPES,
    MEMBER_PARENTS,
    ArmSpec,
    AssemblyHint,
    ClosureSpec,
    EndEffectorSpec,
    LinkSpec,
    LoopSpec,
    Origin,
)
from hybrid_pin.spec.units import (
    MAX_HINT_ANGLE,
    check_angle,
    check_gravity,
    check_length,
    check_position,
)

__all__ = ["spec_from_dict"]


def spec_from_dict(data: Any, source: str | None = None) -> ArmSpec:
    """Validate a parsed description (see ``robots/forging/forging.yaml``) into an ArmSpec.

    Args:
        data: the mapping read from YAML.
        source: the file it came from, quoted in error messages.
    """
    ctx = FieldContext(source)
    data = as_mapping(data, "<root>", ctx)
    check_keys(data, {"name", "main_links", "loops", "cylinders", "actuated", "end_effector",
                      "gravity"}, "<root>", ctx)
    name = as_name(data.get("name"), "name", ctx)
    gravity = check_gravity(as_vec3(data.get("gravity", [0.0, 0.0, -9.81]), "gravity", ctx),
                            "gravity", ctx.source)

    raw_main = data.get("main_links")
    if not isinstance(raw_main, Sequence) or isinstance(raw_main, str) or not raw_main:
        raise ctx.err("main_links", raw_main, "a non-empty list of links")
    raw_loops = data.get("loops") or []
    if not isinstance(raw_loops, Sequence) or isinstance(raw_loops, str):
        raise ctx.err("loops", raw_loops, "a list of loops")
    check_count(raw_loops, MAX_LOOPS, "loops", "loops", source)
    if len(raw_main) + 2 * len(raw_loops) > MAX_LINKS:
        raise InputLimitError("main_links", f"{len(raw_main)} main links and {len(raw_loops)} "
                              f"loops, {len(raw_main) + 2 * len(raw_loops)} links", MAX_LINKS,
                              "links (main links + 2 per loop)", source)

    dh_tf: dict[str, np.ndarray] = {}  # link -> D_i for DH links (coordinates in O_i)
    main: list[LinkSpec] = []
    for i, raw in enumerate(raw_main):
        parent_hint = raw.get("parent") if isinstance(raw, Mapping) else None
        if not isinstance(parent_hint, str):
            parent_hint = None  # a bad parent is reported by _link
        prev = main[-1].name if main else None
        pdh = dh_tf.get(parent_hint or prev or "")
        link, tf = parse_link(raw, f"main_links[{i}]", ctx, "main", pdh)
        if any(lk.name == link.name for lk in main):
            raise ctx.err(f"main_links[{i}].name", link.name, "a link name used once")
        if tf is not None:
            dh_tf[link.name] = tf
        main.append(link)
    main_names = [lk.name for lk in main]
    cyl_loops, cylinders = expand_cylinders(  # each cylinder: one more type-A loop
        data.get("cylinders"), main, dh_tf,
        [str(r.get("name")) for r in raw_loops if isinstance(r, Mapping)], ctx)
    raw_loops = [*raw_loops, *cyl_loops]
    check_count(raw_loops, MAX_LOOPS, "loops", "loops and cylinders", source)

    loops: list[LoopSpec] = []
    seen_loops: set[str] = set()
    for i, raw in enumerate(raw_loops):
        f = f"loops[{i}]"
        raw = as_mapping(raw, f, ctx)
        check_keys(raw, {"name", "type", "base", "link", "lk1", "lk2", "closure", "assembly_mode",
                         "assembly_hint"}, f, ctx)
        lname = as_name(raw.get("name"), f"{f}.name", ctx)
        f = f"loops[{lname}]"
        if lname in seen_loops:
            raise ctx.err(f"{f}.name", lname, "a loop name used once")
        seen_loops.add(lname)
        ltype = raw.get("type")
        if ltype not in LOOP_TYPES:
            raise UnknownLoopTypeError(f"{f}.type", ltype, f"one of {list(LOOP_TYPES)}", source)
        base = as_ref(raw.get("base"), f"{f}.base", ctx, "link")
        link_name = raw.get("link")
        if not isinstance(link_name, str) or link_name not in main_names:
            raise MissingReferenceError(f"{f}.link", link_name, main_names, source)
        lk1, _ = parse_link(raw.get("lk1"), f"{f}.lk1", ctx, "loop", None)
        lk2, _ = parse_link(raw.get("lk2"), f"{f}.lk2", ctx, "loop", None)
        for which, lk in (("lk1", lk1), ("lk2", lk2)):
            if lk.parent is not None:
                raise ctx.err(f"{f}.{which}.parent", lk.parent,
                              f"no parent: type {ltype} fixes it ({MEMBER_PARENTS[ltype][which]})")
        clo = as_mapping(raw.get("closure"), f"{f}.closure", ctx)
        check_keys(clo, {"joint", "kind", "predecessor", "successor", "axis", "type"},
                    f"{f}.closure", ctx)
        kind = clo.get("kind", "point")
        if kind not in CLOSURE_KINDS:
            raise ctx.err(f"{f}.closure.kind", kind, f"one of {list(CLOSURE_KINDS)}")
        ctype = clo.get("type", "revolute")
        if ctype != "revolute":
            raise ctx.err(f"{f}.closure.type", ctype,
                          "'revolute' (a cut joint is a pin; cut a cylinder at its rod-end pin)")
        closure = ClosureSpec(
            joint=as_name(clo.get("joint"), f"{f}.closure.joint", ctx),
            kind=kind,
            in_predecessor=parse_origin(clo.get("predecessor"), f"{f}.closure.predecessor", ctx),
            in_successor=parse_origin(clo.get("successor"), f"{f}.closure.successor", ctx),
            axis=as_unit_axis(clo.get("axis"), f"{f}.closure.axis", ctx),
        )
        hint = None
        if "assembly_hint" in raw:
            if "assembly_mode" in raw:
                raise ctx.err(f"{f}.assembly_mode", raw["assembly_mode"],
                              f"either {f}.assembly_mode (a sign) or {f}.assembly_hint (a drawn "
                              "pose), not both: the branch is given once")
            hint = _parse_hint(raw["assembly_hint"], f"{f}.assembly_hint", ctx)
            mode = 0  # derived from the hint by hybrid_pin.branch_hint (build_robot)
        else:
            mode = raw.get("assembly_mode", 1)
            if mode not in (1, -1) or isinstance(mode, bool):
                raise ctx.err(f"{f}.assembly_mode", mode, "+1 or -1 (sign of n·(MA × MB))")
        loop = LoopSpec(lname, ltype, base, link_name, lk1, lk2, closure, mode,  # type: ignore[arg-type]
                        hint)
        # successor/predecessor coordinates on a DH link are in O_i: map them.
        succ_tf = dh_tf.get(loop.successor)
        pred_tf = dh_tf.get(loop.predecessor)
        if succ_tf is not None or pred_tf is not None:
            closure = ClosureSpec(
                closure.joint, closure.kind,
                origin_from_matrix(pred_tf @ closure.in_predecessor.matrix())
                if pred_tf is not None else closure.in_predecessor,
                origin_from_matrix(succ_tf @ closure.in_successor.matrix())
                if succ_tf is not None else closure.in_successor,
                closure.axis,
            )
            loop = LoopSpec(lname, ltype, base, link_name, lk1, lk2, closure, mode,  # type: ignore[arg-type]
                            hint)
        loops.append(loop)

    links = resolve_tree(main, loops, ctx, dh_tf)
    check_cylinder_tree(cylinders, loops, links, ctx)
    names = [lk.name for lk in links]
    for lp in loops:
        if lp.base not in names and lp.base != WORLD:
            raise MissingReferenceError(f"loops[{lp.name}].base", lp.base, [WORLD, *names], source)
        if lp.base == lp.link:
            raise ctx.err(f"loops[{lp.name}].base", lp.base, f"a link other than link {lp.link!r}")

    joint_names = [lk.joint.name for lk in links]
    act_raw = data.get("actuated")
    if not isinstance(act_raw, Sequence) or isinstance(act_raw, str) or not act_raw:
        raise ctx.err("actuated", act_raw, "a non-empty list of joint names (u, in order)")
    check_count(act_raw, len(joint_names), "actuated", "joints (one per tree joint)", source)
    for j, a in enumerate(act_raw):
        if not isinstance(a, str) or a not in joint_names:
            raise MissingReferenceError(f"actuated[{j}]", a, joint_names, source)
    if len(set(act_raw)) != len(act_raw):
        raise ctx.err("actuated", list(act_raw), "each joint once")
    seen_cuts: set[str] = set()
    for lp in loops:
        cj = lp.closure.joint
        if cj in joint_names or cj in seen_cuts:
            raise ctx.err(f"loops[{lp.name}].closure.joint", cj,
                          "a cut joint name distinct from other cuts and from tree joints")
        seen_cuts.add(cj)

    main_joint = {lk.name: lk.joint.name for lk in main}
    for lp in loops:
        if lp.assembly_hint is not None:
            _check_hint_references(lp, main_joint[lp.link], tuple(act_raw), ctx)
            _check_hint_units(lp, {lk.joint.name: lk.joint.type for lk in links}, ctx)

    ee = as_mapping(data.get("end_effector"), "end_effector", ctx)
    check_keys(ee, {"name", "link", "xyz", "rpy"}, "end_effector", ctx)
    ee_link = ee.get("link")
    if not isinstance(ee_link, str) or ee_link not in names:
        raise MissingReferenceError("end_effector.link", ee_link, names, source)
    ee_origin = Origin(check_position(as_vec3(ee.get("xyz", [0, 0, 0]), "end_effector.xyz", ctx),
                                      "end_effector.xyz", source),
                       as_vec3(ee.get("rpy", [0, 0, 0]), "end_effector.rpy", ctx))
    if ee_link in dh_tf:
        ee_origin = origin_from_matrix(dh_tf[ee_link] @ ee_origin.matrix())
    ee_name = as_name(ee.get("name", "end_effector"), "end_effector.name", ctx)
    if ee_name in names or ee_name in joint_names:
        raise ctx.err("end_effector.name", ee_name, "a name not used by a link or joint")
    check_unique_frames(main, loops, ee_name, ctx)

    spec = ArmSpec(name, tuple(main), tuple(loops), tuple(act_raw),
                   EndEffectorSpec(ee_name, ee_link, ee_origin), tuple(links), gravity, source,
                   tuple(cylinders))
    check_loop_axes(spec)
    check_loops_closable(spec)
    return spec




def _parse_hint(raw: Any, field: str, ctx: FieldContext) -> AssemblyHint:
    """``assembly_hint: {joint, value, u}`` (names are checked by _check_hint_references)."""
    raw = as_mapping(raw, field, ctx)
    check_keys(raw, {"joint", "value", "u"}, field, ctx)
    if "joint" not in raw or "value" not in raw:
        raise ctx.err(field, dict(raw), "a mapping {joint: <a dependent joint of this loop>, "
                      "value: <its approximate value [rad or m] in the drawn pose>}")
    joint = as_name(raw["joint"], f"{field}.joint", ctx)
    value = as_float(raw["value"], f"{field}.value", ctx)
    u_raw = as_mapping(raw.get("u", {}), f"{field}.u", ctx)
    check_count(u_raw, MAX_LINKS, f"{field}.u", "actuated joints", ctx.source)
    u: list[tuple[str, float]] = []
    for key, val in u_raw.items():
        name = as_name(key, f"{field}.u", ctx)
        u.append((name, as_float(val, f"{field}.u.{name}", ctx)))
    return AssemblyHint(joint, value, tuple(u))


def _check_hint_units(lp: LoopSpec, types: dict[str, str], ctx: FieldContext) -> None:
    """A revolute hint value within ±π (a drawn angle; -30 is degrees and picks a mirror
    branch), its ``u`` angles within a turn, lengths within 100 m (:mod:`hybrid_pin.spec.units`).
    Run once the names are known to be the loop's own (``types``: joint -> its type)."""
    hint = lp.assembly_hint
    assert hint is not None
    field = f"loops[{lp.name}].assembly_hint"
    if types[hint.joint] == "revolute":
        check_angle(hint.value, f"{field}.value", ctx.source, limit=MAX_HINT_ANGLE)
    else:
        check_length(hint.value, f"{field}.value", ctx.source)
    for name, value in hint.u:
        if types[name] == "revolute":
            check_angle(value, f"{field}.u.{name}", ctx.source)
        else:
            check_length(value, f"{field}.u.{name}", ctx.source)


def _check_hint_references(lp: LoopSpec, link_joint: str, actuated: tuple[str, ...],
                           ctx: FieldContext) -> None:
    """The hint names a dependent joint of its own loop, and actuated joints in ``u``."""
    hint = lp.assembly_hint
    assert hint is not None
    field = f"loops[{lp.name}].assembly_hint"
    dependent = [j for j in (link_joint, lp.lk1.joint.name, lp.lk2.joint.name)
                 if j not in actuated]
    if hint.joint not in dependent:
        raise MissingReferenceError(f"{field}.joint", hint.joint, dependent, ctx.source)
    for name, _ in hint.u:
        if name not in actuated:
            raise MissingReferenceError(f"{field}.u.{name}", name, actuated, ctx.source)
