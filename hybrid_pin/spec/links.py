"""One link of an arm description: its joint (an origin and axis, or the paper's DH row), its
inertial (a tensor or a shape's closed form, :mod:`hybrid_pin.spec.inertia`) and its visuals.

A DH joint (:func:`hybrid_pin.dh.dh_fixed_transform`) gives its link the frame O_i: the
inertial and visual coordinates written in O_i are mapped into the link frame here. Errors
name the field path, as everywhere in :mod:`hybrid_pin.spec`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_pin.dh import dh_fixed_transform
from hybrid_pin.exceptions import InertiaError, InputLimitError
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
from hybrid_pin.spec.inertia import MASS_EXPECTED, shape_inertia, validate_mass_properties
from hybrid_pin.spec.limits import (
    MAX_MAGNITUDE,
    MAX_MESH_LENGTH,
    MAX_NUMBER_CHARS,
    MAX_VISUALS,
    check_count,
    unit_hint,
)
from hybrid_pin.spec.types import (
    DEFAULT_EFFORT,
    DEFAULT_VELOCITY,
    JOINT_TYPES,
    DHRow,
    InertialSpec,
    JointSpec,
    Limits,
    LinkSpec,
    Origin,
    VisualSpec,
)
from hybrid_pin.spec.units import check_angle, check_length, check_position, log_mass_warning

__all__ = ["parse_link", "DEFAULT_REVOLUTE_LIMIT", "DEFAULT_PRISMATIC_LIMIT"]

#: position limit of a loop's revolute joint without limits [rad]: one turn
DEFAULT_REVOLUTE_LIMIT = 2.0 * math.pi  # [rad] loop joints swing freely within one turn
#: position limit of a loop's prismatic joint without limits [m]
DEFAULT_PRISMATIC_LIMIT = 1.0  # [m]


def _joint(
    obj: Any, field: str, ctx: FieldContext, parent_dh: np.ndarray | None
) -> tuple[JointSpec, np.ndarray | None]:
    """Return the joint and, for a DH joint, the matrix D_i mapping O_i coordinates to the link."""
    obj = as_mapping(obj, field, ctx)
    check_keys(obj, {"name", "type", "origin", "axis", "limits", "dh"}, field, ctx)
    name = as_name(obj.get("name"), f"{field}.name", ctx)
    jtype = obj.get("type")
    if jtype not in JOINT_TYPES:
        raise ctx.err(f"{field}.type", jtype, f"one of {list(JOINT_TYPES)}")
    dh = None
    data_tf = None
    if "dh" in obj:
        if "axis" in obj:
            raise ctx.err(f"{field}.axis", obj["axis"], "no axis with a DH row (the axis is z)")
        row = as_mapping(obj["dh"], f"{field}.dh", ctx)
        check_keys(row, {"theta", "d", "a", "alpha"}, f"{field}.dh", ctx)
        dh = DHRow(*(as_float(row.get(k, 0.0), f"{field}.dh.{k}", ctx)
                     for k in ("theta", "d", "a", "alpha")))
        for k in ("theta", "alpha"):  # [rad]: degrees? (spec.units)
            check_angle(getattr(dh, k), f"{field}.dh.{k}", ctx.source)
        for k in ("d", "a"):  # [m]: mm?
            check_length(getattr(dh, k), f"{field}.dh.{k}", ctx.source)
        base = np.eye(4) if parent_dh is None else parent_dh
        extra = parse_origin(obj.get("origin"), f"{field}.origin", ctx).matrix()
        origin = origin_from_matrix(base @ extra)
        axis = (0.0, 0.0, 1.0)
        data_tf = dh_fixed_transform(dh.theta, dh.d, dh.a, dh.alpha)
    else:
        origin = parse_origin(obj.get("origin"), f"{field}.origin", ctx)
        if parent_dh is not None:
            origin = origin_from_matrix(parent_dh @ origin.matrix())
        axis = as_unit_axis(obj.get("axis"), f"{field}.axis", ctx)
    default = DEFAULT_REVOLUTE_LIMIT if jtype == "revolute" else DEFAULT_PRISMATIC_LIMIT
    if "limits" in obj and obj["limits"] is not None and not isinstance(obj["limits"], Mapping):
        raise ctx.err(f"{field}.limits", obj["limits"], "a mapping")
    lim = obj.get("limits") or {}
    lim = as_mapping(lim, f"{field}.limits", ctx)
    check_keys(lim, {"lower", "upper", "effort", "velocity"}, f"{field}.limits", ctx)
    limits = Limits(
        as_float(lim.get("lower", -default), f"{field}.limits.lower", ctx),
        as_float(lim.get("upper", default), f"{field}.limits.upper", ctx),
        as_float(lim.get("effort", DEFAULT_EFFORT), f"{field}.limits.effort", ctx),
        as_float(lim.get("velocity", DEFAULT_VELOCITY), f"{field}.limits.velocity", ctx),
    )
    for end in ("lower", "upper"):  # [rad] or [m]: degrees? mm? (spec.units)
        value = getattr(limits, end)
        if jtype == "revolute":
            check_angle(value, f"{field}.limits.{end}", ctx.source)
        else:
            check_length(value, f"{field}.limits.{end}", ctx.source)
    if limits.lower >= limits.upper:
        raise ctx.err(f"{field}.limits.upper", limits.upper, f"> lower = {limits.lower}")
    if limits.effort <= 0 or limits.velocity <= 0:
        raise ctx.err(f"{field}.limits", dict(lim), "positive effort and velocity")
    return JointSpec(name, jtype, origin, axis, limits, dh), data_tf


def _transform_point(tf: np.ndarray | None, p: tuple[float, float, float]):
    if tf is None:
        return p
    v = tf[:3, :3] @ np.array(p) + tf[:3, 3]
    return (float(v[0]), float(v[1]), float(v[2]))


def _inertial(obj: Any, field: str, ctx: FieldContext, data_tf: np.ndarray | None) -> InertialSpec:
    obj = as_mapping(obj, field, ctx)
    check_keys(obj, {"mass", "com", "inertia", "shape"}, field, ctx)
    mass_raw = obj.get("mass")
    if isinstance(mass_raw, bool) or (isinstance(mass_raw, str)
                                      and len(mass_raw) > MAX_NUMBER_CHARS):
        raise InertiaError(f"{field}.mass", mass_raw, MASS_EXPECTED, ctx.source)
    try:
        mass = float(mass_raw)  # type: ignore[arg-type]
    except (TypeError, ValueError, OverflowError):
        raise InertiaError(f"{field}.mass", mass_raw, MASS_EXPECTED + unit_hint(mass_raw),
                           ctx.source) from None
    if not math.isfinite(mass) or mass <= 0.0 or mass > MAX_MAGNITUDE:
        raise InertiaError(f"{field}.mass", mass_raw, MASS_EXPECTED, ctx.source)
    log_mass_warning(mass, f"{field}.mass", ctx.source)  # grams? warned, not refused
    com = check_position(as_vec3(obj.get("com", [0, 0, 0]), f"{field}.com", ctx),
                         f"{field}.com", ctx.source)
    if ("inertia" in obj) == ("shape" in obj):
        raise ctx.err(field, dict(obj), "exactly one of 'inertia' (tensor) or 'shape'")
    if "inertia" in obj:
        ten = as_mapping(obj["inertia"], f"{field}.inertia", ctx)
        keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
        check_keys(ten, set(keys), f"{field}.inertia", ctx)
        vals = {k: as_float(ten.get(k, 0.0), f"{field}.inertia.{k}", ctx) for k in keys}
        tensor = np.array(
            [
                [vals["ixx"], vals["ixy"], vals["ixz"]],
                [vals["ixy"], vals["iyy"], vals["iyz"]],
                [vals["ixz"], vals["iyz"], vals["izz"]],
            ]
        )
        formula = "given"
    else:
        shape = dict(as_mapping(obj["shape"], f"{field}.shape", ctx))
        try:
            tensor = shape_inertia(mass, shape, f"{field}.shape")
        except InertiaError as exc:
            raise InertiaError(exc.field, exc.value, exc.expected, ctx.source) from None
        _check_shape_lengths(shape, f"{field}.shape", ctx)
        formula = f"shape {shape['type']} " + ", ".join(
            f"{k}={v}" for k, v in sorted(shape.items()) if k != "type"
        )
    try:
        validate_mass_properties(mass, tensor, field)
    except InertiaError as exc:
        raise InertiaError(exc.field, exc.value, exc.expected, ctx.source) from None
    if data_tf is not None:
        com = _transform_point(data_tf, com)
        rot = data_tf[:3, :3]
        tensor = rot @ tensor @ rot.T
    rows = tuple(tuple(float(x) for x in row) for row in tensor)
    return InertialSpec(mass, com, rows, formula)  # type: ignore[arg-type]


def _check_shape_lengths(shape: Mapping[str, Any], field: str, ctx: FieldContext) -> None:
    """The sizes [m] of a shape that :func:`shape_inertia` accepted are lengths: mm? (keys
    its kind does not use are left alone, as it leaves them)."""
    sizes = shape.get("size")
    items = [(f"{field}.{k}", shape[k]) for k in ("radius", "inner_radius", "length")
             if k in shape]
    if isinstance(sizes, Sequence) and not isinstance(sizes, str):
        items += [(f"{field}.size[{i}]", v) for i, v in enumerate(sizes)]
    for name, raw in items:
        if isinstance(raw, bool) or (isinstance(raw, str) and len(raw) > MAX_NUMBER_CHARS):
            continue
        try:
            value = float(raw)
        except (TypeError, ValueError, OverflowError):
            continue
        if math.isfinite(value):
            check_length(value, name, ctx.source)


def _visuals(obj: Any, field: str, ctx: FieldContext, inertial: Mapping[str, Any]) -> tuple[VisualSpec, ...]:
    if obj is None:
        return _visual_from_shape(inertial)
    items = obj if isinstance(obj, Sequence) and not isinstance(obj, str) else [obj]
    check_count(items, MAX_VISUALS, field, "visual shapes", ctx.source)
    out = []
    for i, item in enumerate(items):
        f = f"{field}[{i}]"
        item = as_mapping(item, f, ctx)
        check_keys(item, {"shape", "size", "radius", "length", "origin", "mesh"}, f, ctx)
        shape = item.get("shape")
        dims: tuple[float, ...]
        if shape == "box":
            dims = as_vec3(item.get("size"), f"{f}.size", ctx)
        elif shape == "cylinder":
            dims = (as_float(item.get("radius"), f"{f}.radius", ctx),
                    as_float(item.get("length"), f"{f}.length", ctx))
        elif shape == "sphere":
            dims = (as_float(item.get("radius"), f"{f}.radius", ctx),)
        elif shape == "mesh":
            mesh = item.get("mesh")
            if not isinstance(mesh, str) or not mesh or not mesh.isprintable():
                raise ctx.err(f"{f}.mesh", mesh, "a mesh file name (printable characters)")
            if len(mesh) > MAX_MESH_LENGTH:
                raise InputLimitError(f"{f}.mesh", mesh, MAX_MESH_LENGTH, "characters",
                                      ctx.source)
            dims = ()
        else:
            raise ctx.err(f"{f}.shape", shape, "one of 'box', 'cylinder', 'sphere', 'mesh'")
        if any(d <= 0 for d in dims):
            raise ctx.err(f, dict(item), "positive visual dimensions")
        names = ([f"{f}.size[{i}]" for i in range(3)] if shape == "box"
                 else [f"{f}.radius", f"{f}.length"])
        for name, d in zip(names, dims, strict=False):
            check_length(d, name, ctx.source)  # [m]: mm?
        out.append(VisualSpec(shape, dims, parse_origin(item.get("origin"), f"{f}.origin", ctx),
                              item.get("mesh")))
    return tuple(out)


_AXIS_RPY = {"x": (0.0, math.pi / 2, 0.0), "y": (-math.pi / 2, 0.0, 0.0), "z": (0.0, 0.0, 0.0)}


def _visual_from_shape(inertial: Mapping[str, Any]) -> tuple[VisualSpec, ...]:
    shape = inertial.get("shape")
    com = tuple(float(v) for v in inertial.get("com", [0, 0, 0]))
    if not isinstance(shape, Mapping):
        return (VisualSpec("sphere", (0.03,), Origin(com)),)  # type: ignore[arg-type]
    kind = shape.get("type")
    if kind in ("rod", "cylinder", "tube"):
        rpy = _AXIS_RPY[shape.get("axis", "x")]
        return (VisualSpec("cylinder", (float(shape["radius"]), float(shape["length"])),
                           Origin(com, rpy)),)  # type: ignore[arg-type]
    if kind == "box":
        return (VisualSpec("box", tuple(float(v) for v in shape["size"]), Origin(com)),)  # type: ignore[arg-type]
    return (VisualSpec("sphere", (float(shape["radius"]),), Origin(com)),)  # type: ignore[arg-type]


def parse_link(
    obj: Any, field: str, ctx: FieldContext, role: str, parent_dh: np.ndarray | None
) -> tuple[LinkSpec, np.ndarray | None]:
    """Return the link and, for a DH link, the matrix D_i mapping O_i coordinates to the link
    (the coordinates of its inertial and visuals are mapped with it)."""
    obj = as_mapping(obj, field, ctx)
    name = as_name(obj.get("name"), f"{field}.name", ctx)
    field = f"{field.rsplit('[', 1)[0]}[{name}]" if field.endswith("]") else field
    check_keys(obj, {"name", "joint", "inertial", "visual", "parent"}, field, ctx)
    joint, data_tf = _joint(obj.get("joint"), f"{field}.joint", ctx, parent_dh)
    inertial_raw = as_mapping(obj.get("inertial"), f"{field}.inertial", ctx)
    inertial = _inertial(inertial_raw, f"{field}.inertial", ctx, data_tf)
    visuals = _visuals(obj.get("visual"), f"{field}.visual", ctx, inertial_raw)
    if data_tf is not None:
        visuals = tuple(
            VisualSpec(v.shape, v.dims, origin_from_matrix(data_tf @ v.origin.matrix()), v.mesh)
            for v in visuals
        )
    parent = as_ref(obj.get("parent"), f"{field}.parent", ctx, "link")
    return LinkSpec(name, joint, inertial, visuals, parent, role), data_tf
