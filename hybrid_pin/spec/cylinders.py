"""A hydraulic cylinder described as a part (``cylinders:``), expanded into a type-A loop.

A designer names the two pins, the retracted pin-to-pin length, the stroke, the bore and rod
diameters and the relief pressure; :func:`expand_cylinders` writes the loop a hand-written
description would hold (``robots/examples/mini_excavator``'s ``boom_cyl``), which is then read
by the ordinary loop parser, so the URDF and everything after it are those of a hand-written
type-A loop:

* base ← barrel (revolute pivot at ``base_pin``) ← rod (prismatic stroke) | cut at the rod eye,
  pinned to ``link`` at ``link_pin``;
* the barrel frame sits at ``base_pin``; its x axis points along the pin-to-pin line at the
  description's zero pose (the link's joint at 0), made perpendicular to the pin axis; when
  the base's x axis is perpendicular to the pin axis the barrel frame is the base frame turned
  about the pin axis (the pin axis keeps its coordinates), else x = pin line, z = pin axis;
* the rod's frame is the rod eye: ``closed_length`` + stroke along the barrel's x; stroke
  limits [0, ``stroke``]; τ > 0 on the stroke joint extends the cylinder (pushes);
* masses and inertias from the geometry where not given: the barrel a steel tube of bore
  ``bore`` and wall ``wall`` (default :data:`DEFAULT_WALL_RATIO` × bore), ``closed_length`` long
  from the base pin; the rod a solid steel bar of diameter ``rod``, (``closed_length`` +
  ``stroke``)/2 long (the stroke plus half the dead length for piston, gland and eye), reaching
  back from the eye (steel :data:`STEEL_DENSITY`; oil and end caps not counted);
* force limits: push = relief × A_bore, pull = relief × A_annulus
  (:func:`~hybrid_pin.spec.hydraulic.cylinder_areas`); the URDF's ``<limit effort>`` of the stroke
  joint is the push (the larger: a tool that knows one symmetric limit then never clips a force
  the cylinder can give); hybrid_pin reads both from the URDF's ``<hp:cylinder>``.

Units are SI: lengths and diameters [m], ``relief_pressure`` [Pa] (250 bar = 25e6 Pa),
``velocity`` [m/s], ``dead_volume`` [m³], masses [kg]. Pins are given as loops' origins are:
``base_pin`` in the base's frame (like a loop's ``lk1`` joint origin), ``link_pin`` in the
link's frame (like ``closure.successor``), both in O_i on a DH link; ``axis`` in the base's frame
(O_i on a DH base; default: the link joint's axis).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from hybrid_pin.exceptions import MissingReferenceError
from hybrid_pin.spec._fields import (
    FieldContext,
    as_float,
    as_mapping,
    as_name,
    as_unit_axis,
    as_vec3,
    check_keys,
    origin_from_matrix,
)
from hybrid_pin.spec.hydraulic import CylinderSpec
from hybrid_pin.spec.limits import MAX_LOOPS, check_count
from hybrid_pin.spec.types import DEFAULT_VELOCITY, LinkSpec, LoopSpec
from hybrid_pin.spec.units import check_length, check_position

__all__ = ["expand_cylinders", "check_cylinder_tree", "STEEL_DENSITY", "DEFAULT_WALL_RATIO",
           "MIN_RELIEF_PRESSURE", "MAX_BORE"]

#: density of the steel of barrels and rods [kg/m³]
STEEL_DENSITY = 7850.0
#: default barrel wall thickness as a fraction of the bore (a 250-bar mill tube) [-]
DEFAULT_WALL_RATIO = 0.1
#: smallest relief pressure accepted [Pa] (1 bar): a smaller value is bar written as Pa
MIN_RELIEF_PRESSURE = 1.0e5
#: largest bore accepted [m]: a larger value is millimetres written as metres
MAX_BORE = 2.0
#: distance along the pin axis [m] beyond which the two pins are not in one plane
PIN_PLANE_TOL = 1e-9

_KEYS = {"name", "base", "link", "base_pin", "link_pin", "axis", "closed_length", "stroke",
         "bore", "rod", "mass_barrel", "mass_rod", "wall", "dead_volume", "relief_pressure",
         "velocity", "assembly_mode", "assembly_hint", "names"}
_NAME_KEYS = ("barrel", "rod", "pivot", "stroke", "pin")


def _positive(raw: Mapping[str, Any], key: str, field: str, ctx: FieldContext,
              unit: str) -> float:
    if key not in raw:
        raise ctx.err(f"{field}.{key}", None, f"a positive number [{unit}]")
    val = as_float(raw[key], f"{field}.{key}", ctx)
    if val <= 0.0:
        raise ctx.err(f"{field}.{key}", raw[key], f"a positive number [{unit}]")
    if unit == "m":  # mm? named here, not at the loop field it expands into
        check_length(val, f"{field}.{key}", ctx.source)
    return val


def _rotation_about(axis: np.ndarray, angle: float) -> np.ndarray:
    """Rodrigues: the rotation by ``angle`` [rad] about the unit ``axis``."""
    k = np.array([[0.0, -axis[2], axis[1]], [axis[2], 0.0, -axis[0]], [-axis[1], axis[0], 0.0]])
    return np.eye(3) + math.sin(angle) * k + (1.0 - math.cos(angle)) * (k @ k)


def barrel_frame(line: np.ndarray, axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3x3 rotation of the barrel frame in the base frame, the pin axis in the barrel frame).

    Args:
        line: (3,) unit pin-to-pin direction, perpendicular to ``axis``, base frame.
        axis: (3,) unit pin axis, base frame.
    """
    if abs(axis[0]) < 1e-12:  # the base's x is in the plane of motion: turn about the axis
        ex = np.array([1.0, 0.0, 0.0])
        angle = math.atan2(float(np.cross(ex, line) @ axis), float(ex @ line))
        rot = _rotation_about(axis, angle)
        return rot, rot.T @ axis
    rot = np.column_stack([line, np.cross(axis, line), axis])
    return rot, np.array([0.0, 0.0, 1.0])


def expand_cylinders(raw: Any, main: Sequence[LinkSpec], dh_tf: Mapping[str, np.ndarray],
                     loop_names: Sequence[str], ctx: FieldContext
                     ) -> tuple[list[dict[str, Any]], list[CylinderSpec]]:
    """The raw loops (mappings, as a description's ``loops:`` entries) and the hydraulic data
    of a description's ``cylinders:`` list.

    Args:
        raw: the ``cylinders`` value (a list of mappings; None for none).
        main: the parsed main links (the cylinder's ``link`` is one of them).
        dh_tf: link -> D_i (O_i coordinates to link frame) of the DH links.
        loop_names: names of the hand-written loops (a cylinder's name is its loop's).
        ctx: the file being parsed.

    Raises:
        SpecError: naming ``cylinders[NAME].FIELD`` for a bad or missing value.
    """
    if raw is None:
        return [], []
    if not isinstance(raw, Sequence) or isinstance(raw, str):
        raise ctx.err("cylinders", raw, "a list of cylinders")
    check_count(raw, MAX_LOOPS, "cylinders", "cylinders", ctx.source)
    links = {lk.name: lk for lk in main}
    taken = set(loop_names)
    loops: list[dict[str, Any]] = []
    specs: list[CylinderSpec] = []
    for i, item in enumerate(raw):
        item = as_mapping(item, f"cylinders[{i}]", ctx)
        name = as_name(item.get("name"), f"cylinders[{i}].name", ctx)
        f = f"cylinders[{name}]"
        check_keys(item, _KEYS, f, ctx)
        if name in taken:
            raise ctx.err(f"{f}.name", name, "a name used once among loops and cylinders")
        taken.add(name)
        loop, spec = _expand_one(item, name, f, links, dh_tf, ctx)
        loops.append(loop)
        specs.append(spec)
    return loops, specs


def _expand_one(item: Mapping[str, Any], name: str, f: str, links: Mapping[str, LinkSpec],
                dh_tf: Mapping[str, np.ndarray], ctx: FieldContext
                ) -> tuple[dict[str, Any], CylinderSpec]:
    base = item.get("base")
    if not isinstance(base, str):
        raise ctx.err(f"{f}.base", base, "the name of the body holding the barrel pin")
    link_name = item.get("link")
    if not isinstance(link_name, str) or link_name not in links:
        raise MissingReferenceError(f"{f}.link", link_name, list(links), ctx.source)
    link = links[link_name]
    if link_name == base:
        raise ctx.err(f"{f}.link", link_name, f"a link other than base {base!r}: a cylinder "
                      "spans the joint between its base and its link")
    order = list(links)  # main_links in order: one without a parent hangs from one before it
    if link.parent is None and base in links and order.index(base) > order.index(link_name):
        raise ctx.err(f"{f}.base", base, f"a body that link {link_name!r} hangs from ({base!r} "
                      "comes after it in main_links): a cylinder spans the joint between its "
                      "base and its link")
    if link.parent is not None and link.parent != base:
        raise ctx.err(f"{f}.base", base, f"the parent of link {link_name!r} ({link.parent!r}): "
                      "a cylinder spans the joint between its base and its link")
    names_raw = as_mapping(item.get("names", {}), f"{f}.names", ctx)
    check_keys(names_raw, set(_NAME_KEYS), f"{f}.names", ctx)
    names = {k: as_name(names_raw.get(k, f"{name}_{k}"), f"{f}.names.{k}", ctx)
             for k in _NAME_KEYS}
    if len(set(names.values())) != len(names):
        raise ctx.err(f"{f}.names", dict(names), "five distinct names")
    closed = _positive(item, "closed_length", f, ctx, "m")
    stroke = _positive(item, "stroke", f, ctx, "m")
    if stroke >= closed:
        raise ctx.err(f"{f}.stroke", item["stroke"], f"less than closed_length = {closed} m "
                      "(the rod retracts into the barrel)")
    bore = _positive(item, "bore", f, ctx, "m")
    if bore > MAX_BORE:
        raise ctx.err(f"{f}.bore", item["bore"], f"a diameter [m] of at most {MAX_BORE} (mm? "
                      f"a bore of 110 mm is 0.11)")
    rod = _positive(item, "rod", f, ctx, "m")
    if rod >= bore:
        raise ctx.err(f"{f}.rod", item["rod"], f"a rod diameter [m] less than bore = {bore}")
    relief = _positive(item, "relief_pressure", f, ctx, "Pa")
    if relief < MIN_RELIEF_PRESSURE:
        raise ctx.err(f"{f}.relief_pressure", item["relief_pressure"],
                      f"a pressure [Pa] of at least {MIN_RELIEF_PRESSURE:g} (bar? 250 bar is "
                      "25e6 Pa)")
    wall = _positive(item, "wall", f, ctx, "m") if "wall" in item else DEFAULT_WALL_RATIO * bore
    velocity = _positive(item, "velocity", f, ctx, "m/s") if "velocity" in item \
        else DEFAULT_VELOCITY
    dead = as_mapping(item.get("dead_volume", {}), f"{f}.dead_volume", ctx)
    check_keys(dead, {"bore", "rod"}, f"{f}.dead_volume", ctx)
    dead_v = {}
    for side in ("bore", "rod"):
        v = as_float(dead.get(side, 0.0), f"{f}.dead_volume.{side}", ctx)
        if v < 0.0:
            raise ctx.err(f"{f}.dead_volume.{side}", dead[side], "a volume >= 0 [m^3]")
        dead_v[side] = v

    # the geometry below is in the base's and the link's link frames; on a DH link the
    # description's coordinates are in O_i (D_i maps them), as for any loop origin
    base_tf = dh_tf.get(base)
    base_pin = np.array(check_position(as_vec3(item.get("base_pin"), f"{f}.base_pin", ctx),
                                       f"{f}.base_pin", ctx.source))
    if base_tf is not None:
        base_pin = base_tf[:3, :3] @ base_pin + base_tf[:3, 3]
    link_pin_raw = check_position(as_vec3(item.get("link_pin"), f"{f}.link_pin", ctx),
                                  f"{f}.link_pin", ctx.source)
    pin_in_link = np.array(link_pin_raw)
    if link_name in dh_tf:
        pin_in_link = dh_tf[link_name][:3, :3] @ pin_in_link + dh_tf[link_name][:3, 3]
    link_in_base = link.joint.origin.matrix()  # the link's joint at 0: the zero pose
    if "axis" in item:
        axis = np.array(as_unit_axis(item["axis"], f"{f}.axis", ctx))
        if base_tf is not None:
            axis = base_tf[:3, :3] @ axis
    else:
        axis = link_in_base[:3, :3] @ np.array(link.joint.axis)
    pin_in_base = link_in_base[:3, :3] @ pin_in_link + link_in_base[:3, 3]
    gap = pin_in_base - base_pin
    along = float(gap @ axis)
    if abs(along) > PIN_PLANE_TOL:
        raise ctx.err(f"{f}.link_pin", list(link_pin_raw),
                      f"a pin in the plane of base_pin normal to the pin axis {axis.tolist()} "
                      f"(it is {along:.6g} m along the axis from base_pin)")
    line = gap - along * axis
    dist = float(np.linalg.norm(line))
    if dist < PIN_PLANE_TOL:
        raise ctx.err(f"{f}.link_pin", list(link_pin_raw),
                      "a pin distinct from base_pin (at the zero pose they coincide)")
    rot, axis_b = barrel_frame(line / dist, axis)
    mat = np.eye(4)
    mat[:3, :3], mat[:3, 3] = rot, base_pin
    if base_tf is not None:  # the barrel's joint origin is read in O_base, as any loop link's
        mat = np.linalg.inv(base_tf) @ mat
    barrel = origin_from_matrix(mat)

    r_in, r_out = bore / 2.0, bore / 2.0 + wall
    barrel_len, rod_len = closed, (closed + stroke) / 2.0
    m_barrel = _positive(item, "mass_barrel", f, ctx, "kg") if "mass_barrel" in item \
        else STEEL_DENSITY * math.pi * (r_out**2 - r_in**2) * barrel_len
    m_rod = _positive(item, "mass_rod", f, ctx, "kg") if "mass_rod" in item \
        else STEEL_DENSITY * math.pi * (rod / 2.0) ** 2 * rod_len
    spec = CylinderSpec(name, names["stroke"], bore, rod, relief, dead_v["bore"], dead_v["rod"])
    axis_list = [float(v) for v in axis_b]
    loop: dict[str, Any] = {
        "name": name, "type": "A", "base": base, "link": link_name,
        "lk1": {"name": names["barrel"],
                "joint": {"name": names["pivot"], "type": "revolute",
                          "origin": {"xyz": [float(v) for v in barrel.xyz],
                                     "rpy": list(barrel.rpy)},
                          "axis": axis_list},
                "inertial": {"mass": m_barrel, "com": [barrel_len / 2.0, 0.0, 0.0],
                             "shape": {"type": "tube", "radius": r_out, "inner_radius": r_in,
                                       "length": barrel_len, "axis": "x"}}},
        "lk2": {"name": names["rod"],
                "joint": {"name": names["stroke"], "type": "prismatic",
                          "origin": {"xyz": [closed, 0.0, 0.0]}, "axis": [1.0, 0.0, 0.0],
                          "limits": {"lower": 0.0, "upper": stroke, "effort": spec.push,
                                     "velocity": velocity}},
                "inertial": {"mass": m_rod, "com": [-rod_len / 2.0, 0.0, 0.0],
                             "shape": {"type": "rod", "radius": rod / 2.0, "length": rod_len,
                                       "axis": "x"}}},
        "closure": {"joint": names["pin"], "kind": "point", "axis": axis_list,
                    "predecessor": {"xyz": [0.0, 0.0, 0.0]},
                    "successor": {"xyz": list(link_pin_raw)}},
    }
    for key in ("assembly_mode", "assembly_hint"):
        if key in item:
            loop[key] = item[key]
    return loop, spec


def check_cylinder_tree(cylinders: Sequence[CylinderSpec], loops: Sequence[LoopSpec],
                        links: Sequence[LinkSpec], ctx: FieldContext) -> None:
    """Each cylinder's link hangs from its base in the resolved tree (the cylinder spans the
    link's joint; its zero-pose geometry used the link's joint origin in the base)."""
    parent = {lk.name: lk.parent for lk in links}
    by_name = {lp.name: lp for lp in loops}
    for cyl in cylinders:
        lp = by_name[cyl.name]
        if parent.get(lp.link) != lp.base:
            raise ctx.err(f"cylinders[{cyl.name}].base", lp.base,
                          f"the body link {lp.link!r} hangs from "
                          f"({parent.get(lp.link)!r}): a cylinder spans that joint (one mounted "
                          "the other way round, its barrel on the link, is a hand-written type-A "
                          "loop with the rod as lk1)")
